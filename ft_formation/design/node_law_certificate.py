"""
A certificate of seed 004's node-based law whose size does not grow with N.

The vertex certificate
(:func:`~ft_formation.design.output_coupled_ftc_verified.certify_closed_loop` with
``d_box``) imposes the bounded-real inequality of Eq. (24) at every one of the ``2^N``
vertices of the box ``d_i in [d_lo, d_hi]``, with one full ``Q`` and ``P``. This module
proves the same property -- for every time variation of ``d_i(t)`` inside the box and every
interaction ``xi`` within its bound, ``||z||_2 < gamma ||d||_2`` (Definition 2.1, from rest)
-- by a sufficient condition of fixed size:

1. **Nominal coupling plus a bounded perturbation.** ``d_i = d_0 + delta_i`` with ``d_0 =
   (d_lo + d_hi) / 2`` and ``|delta_i| <= r = (d_hi - d_lo) / 2``. The coupling of Eq. (24)
   is ``diag(d) L (x) B L_d C = d_0 L (x) B L_d C + (I (x) B) w``, ``w = (Delta (x) I_m)
   v``, ``v = (L (x) L_d C) x``, ``Delta = diag(delta_i)``. Every such ``w`` satisfies the
   aggregated quadratic constraint ``r^2 v^T (I (x) T) v - w^T (I (x) T) w >= 0`` for any
   ``T > 0`` (``m x m``): an S-procedure (scaled small-gain) multiplier, a decision
   variable.
2. **Interaction bound per agent.** ``xi^T xi <= x^T E^T E x <= x^T (I (x) E_0^T E_0) x``
   with ``E_0`` of :func:`~ft_formation.design.output_coupled_ftc_verified.agent_interaction_bound`
   (one S-procedure multiplier ``tau``, as in the vertex certificate).
3. **Agent-identical Lyapunov function.** ``V = x^T (I (x) Q_0) x + e^T (I (x) P_0) e``.

With these choices every block is ``I_N (x) .``, ``L (x) .`` or ``L^2 (x) .``, and so is
every multiplier; the orthogonal change ``U (x) I`` (``L = U Lambda U^T``, ``L``
symmetric, Lemma 2.1) keeps the constraints and splits the inequality into one LMI per
eigenvalue ``lambda`` of ``L`` in ``(x, e, d, xi, w, z)`` with the per-agent data. That LMI
is ``F_0 + lambda F_1 + lambda^2 F_2`` with ``F_2 = r^2 (L_d C)^T T (L_d C) >= 0``: convex
in ``lambda``, so it holds on ``[0, lambda_max]`` once it holds at ``0`` and ``lambda_max``.
The certificate is **two small LMIs** for any N (and any undirected graph with the same
``lambda_max``), re-checked in numpy on the full ``N``-agent inequality before the
diagonalisation.

What it gives up against the vertex certificate (it can only certify less):

* the multiplier ``I (x) T`` covers every ``w = Delta_full v`` with ``Delta_full^T (I (x)
  T) Delta_full <= r^2 (I (x) T)`` -- full, agent-coupling and matrix-valued perturbations,
  not only ``diag(delta_i) (x) I_m`` -- so it is robust to more than the box;
* ``Q``, ``P`` are block-diagonal and agent-identical instead of full;
* the interaction is bounded agent by agent (``I (x) E_0^T E_0 >= E^T E``).

So a certificate here implies the vertex certificate with the same ``gamma`` (``Q = I (x)
Q_0``, ``P = I (x) P_0``, same ``tau``; :func:`vertex_margins` evaluates that), never the
converse; the tests show a case the vertex certificate proves and this one cannot.

References
----------
.. [1] Liu, Jiang, Patton, Zhang, IEEE TCNS 2018 ("seed 004"): the node-based law
   Eqs. (21)-(22), closed loop Eq. (24), Definition 2.1, Assumption 2.2, Lemma 2.1.
.. [2] Boyd, El Ghaoui, Feron, Balakrishnan, "Linear Matrix Inequalities in System and
   Control Theory", SIAM 1994: S-procedure (Sec. 2.6.3) and norm-bounded / diagonal
   uncertainty with scaling multipliers (Secs. 8.1, 8.2).
.. [3] Fax & Murray, IEEE TAC 49(9), 2004: decomposition of identical-agent networks
   along the eigenvalues of ``L``.

"""

from __future__ import annotations

import itertools

import cvxpy as cp
from ft_formation.core.uio_gains import augment, observer_matrices
from ft_formation.design.certificate import certify, solve
from ft_formation.design.lmi_blocks import CvxpyOps, NumpyOps, symmetric
from ft_formation.design.output_coupled_ftc_verified import (
    agent_interaction_bound, ClosedLoopCertificate, Step)
import numpy as np

__all__ = ['certify_node_law', 'vertex_margins', 'agent_data']

#: Clarabel first; an inaccurate answer moves on to SCS (certificate.solve), capped at 10 s
#: because on these small LMIs it rarely improves on Clarabel, and the numpy re-check
#: decides either way.
_SOLVERS = ('CLARABEL', ('SCS', {'time_limit_secs': 10.0}))
_MARGIN = 1e-7


def agent_data(pb, Kx, Ld, H, J1) -> dict:
    """Return the per-agent matrices of Eq. (24): ``A_cl, B K, M, Dbar, G, C_x, C_e``."""
    aug = augment(pb.A, pb.B, pb.C, pb.F)
    obs = observer_matrices(aug, np.asarray(H, float), np.asarray(J1, float))
    K = np.hstack([np.asarray(Kx, float), pb.Kf])
    return {'Acl': pb.A - pb.B @ np.asarray(Kx, float), 'BLdC': pb.B @ np.asarray(Ld) @ pb.C,
            'LdC': np.asarray(Ld, float) @ pb.C, 'BK': pb.B @ K, 'M': obs.M, 'D': aug.Dbar,
            'G': obs.Gamma @ np.vstack([np.eye(pb.n), np.zeros((pb.q, pb.n))]),
            'Cx': pb.Cxc0, 'Ce': np.hstack([pb.Cecx, pb.Cecf]), 'B': pb.B}


def _lmi(blk: dict, v: dict, ops, r: float, with_xi: bool):
    """
    Dissipation inequality in ``(x, e, d, [xi], [w], z)`` (module docstring, steps 1-3).

    ``blk``: ``Ax`` (nominal, ``d_0``), ``Bxe``, ``Me``, ``De``, ``Ge``, ``Cx``, ``Ce``,
    ``Bw``, ``V`` (``v = V x``), ``W`` (interaction bound); ``v``: ``Q, P, s, tau, T``
    (``T`` already the full multiplier of ``w``).
    """
    Q, P = v['Q'], v['P']
    nx, ne, nd = blk['Ax'].shape[0], blk['Me'].shape[0], blk['De'].shape[1]
    b = {(0, 0): Q @ blk['Ax'] + (Q @ blk['Ax']).T, (0, 1): Q @ blk['Bxe'],
         (1, 1): P @ blk['Me'] + (P @ blk['Me']).T, (1, 2): P @ blk['De'],
         (2, 2): -v['s'] * np.eye(nd)}
    dims = [nx, ne, nd]
    if with_xi:
        b[(0, 0)] = b[(0, 0)] + v['tau'] * blk['W']
        b[(0, 3)], b[(1, 3)] = Q, P @ blk['Ge']
        b[(3, 3)] = -v['tau'] * np.eye(nx)
        dims.append(nx)
    if r > 0:
        # r^2 v^T T v - w^T T w >= 0 (S-procedure for w = (Delta (x) I) v, |delta_i| <= r).
        b[(0, 0)] = b[(0, 0)] + r * r * (blk['V'].T @ v['T'] @ blk['V'])
        k = len(dims)
        b[(0, k)] = Q @ blk['Bw']
        b[(k, k)] = -v['T']
        dims.append(blk['Bw'].shape[1])
    k = len(dims)
    b[(0, k)], b[(1, k)] = blk['Cx'].T, blk['Ce'].T
    b[(k, k)] = -np.eye(blk['Cx'].shape[0])
    dims.append(blk['Cx'].shape[0])
    return symmetric(b, dims, ops)


def _blocks(ad: dict, lap: np.ndarray, d0: float, W: np.ndarray | None) -> dict:
    """Stacked data for a Laplacian ``lap`` (``N x N``; ``[[lambda]]`` for one mode)."""
    N = lap.shape[0]
    eye = np.eye(N)
    return {'Ax': np.kron(eye, ad['Acl']) + d0 * np.kron(lap, ad['BLdC']),
            'Bxe': np.kron(eye, ad['BK']), 'Me': np.kron(eye, ad['M']),
            'De': np.kron(eye, ad['D']), 'Ge': np.kron(eye, ad['G']),
            'Cx': np.kron(eye, ad['Cx']), 'Ce': np.kron(eye, ad['Ce']),
            'Bw': np.kron(eye, ad['B']), 'V': np.kron(lap, ad['LdC']),
            'W': None if W is None else np.kron(eye, W)}


def _centre_abscissa(ad: dict, lap: np.ndarray, d0: float) -> float:
    """Return the largest real part of the closed loop (24) at ``d_i = d_0``, ``xi = 0``."""
    blk = _blocks(ad, lap, d0, None)
    ne = blk['Me'].shape[0]
    mat = np.block([[blk['Ax'], blk['Bxe']], [np.zeros((ne, blk['Ax'].shape[0])), blk['Me']]])
    return float(np.linalg.eigvals(mat).real.max())


def _lifted(vals: dict, N: int) -> dict:
    eye = np.eye(N)
    return {'Q': np.kron(eye, vals['Q']), 'P': np.kron(eye, vals['P']), 's': vals['s'],
            'tau': vals['tau'], 'T': np.kron(eye, vals['T'])}


def certify_node_law(pb, Kx, Ld, H, J1, d_box: tuple = (0.0, 2.0),
                     name: str = 'scalable certificate',
                     solvers: tuple = _SOLVERS) -> ClosedLoopCertificate:
    """
    Certify the node-based law (24) for every ``d_i(t)`` in ``d_box`` by two small LMIs.

    Parameters
    ----------
    pb : OutputCoupledProblem
        Problem data (symmetric ``L``, ``E``, weights).
    Kx, Ld, H, J1 : array_like
        The gains (``Ld`` = ``L_d`` of Eq. (21)).
    d_box : (float, float)
        ``[d_lo, d_hi]`` of the coupling weights.
    name : str
        Label of the step.
    solvers : tuple
        Solver entries of :func:`~ft_formation.design.certificate.solve` (Clarabel, then
        SCS capped at 10 s).

    Returns
    -------
    ClosedLoopCertificate
        ``gamma`` (``inf`` if none); ``vertices`` holds ``[d_lo, d_hi]``; ``step.margins``
        the numpy re-check of the full ``N``-agent inequality and of the small LMIs;
        ``eig_max`` is taken at the box centre ``d_i = d_0`` only (not every vertex).

    Raises
    ------
    ValueError
        ``d_lo > d_hi`` or a non-finite bound.

    """
    lo, hi = (float(x) for x in d_box)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise ValueError(f'd_box must be finite with lo <= hi, got {d_box}')
    d0, r = 0.5 * (lo + hi), 0.5 * (hi - lo)
    ad = agent_data(pb, Kx, Ld, H, J1)
    E0 = agent_interaction_bound(pb)
    W = None if E0 is None else E0.T @ E0
    with_xi = W is not None
    lams = np.linalg.eigvalsh(pb.laplacian)
    # The LMI is convex in lambda (module docstring): lambda = 0 and lambda_max suffice.
    ends = sorted({0.0, float(max(lams.max(), 0.0))})
    n, nq, m = pb.n, pb.n + pb.q, pb.m
    v = {'Q': cp.Variable((n, n), symmetric=True, name='Q0'),
         'P': cp.Variable((nq, nq), symmetric=True, name='P0'),
         's': cp.Variable(name='gamma2'), 'tau': cp.Variable(name='tau'),
         'T': cp.Variable((m, m), symmetric=True, name='T')}

    def lmis(vals, ops):
        out = [(f'BRL[lambda = {lam:.4g}]',
                _lmi(_blocks(ad, np.array([[lam]]), d0, W), vals, ops, r, with_xi), '<')
               for lam in ends]
        out += [('Q0', vals['Q'], '>'), ('P0', vals['P'], '>'), ('T', vals['T'], '>')]
        if with_xi:
            out.append(('tau', ops.bmat([[vals['tau'] * np.eye(1)]]), '>'))
        return out

    def constraints(margin):
        cons = []
        for _, mat, sense in lmis(v, CvxpyOps):
            k = mat.shape[0]
            sym = 0.5 * (mat + mat.T)
            cons.append(sym << -margin * np.eye(k) if sense == '<' else
                        sym >> margin * np.eye(k))
        return cons

    sizes = [int(mat.shape[0]) for _, mat, _ in lmis(v, CvxpyOps)]
    # Each solver in turn, for the whole certificate: the first whose point passes the
    # numpy re-check is taken. Solving with the list at once (certificate.solve) let an
    # inaccurate Clarabel answer give way to SCS's low-accuracy "optimal": on the ring of
    # 6 and 12 of scripts/bench_design_scale.py SCS's minimum was too small (at 2 % above
    # it no point met the LMIs: largest common margin -0.07, -0.23) and the law was not
    # certified, while at N = 30, where SCS did not finish, Clarabel's point passed
    # (gamma 16.88). The small LMIs are the same for every even N here.
    spent, first, last = 0.0, None, None
    for entry in solvers:
        report = solve(cp.Problem(cp.Minimize(v['s']), constraints(_MARGIN)),
                       solvers=(entry,))
        spent += report.time_s
        first = first or report
        if not report.feasible or v['s'].value is None:
            continue
        # The minimum sits on the boundary, where the solver's tolerance decides the sign
        # of the re-check: at 2 % above it take the most interior point (the largest
        # common margin t <= 1 of every inequality), which is what is certified.
        s_cert = 1.02 * float(v['s'].value) + 1e-6
        t = cp.Variable(name='interior')
        interior = constraints(t) + [v['s'] == s_cert, t <= 1.0]
        again = solve(cp.Problem(cp.Maximize(t), interior), solvers=(entry,))
        spent += again.time_s
        if not again.feasible or v['Q'].value is None:
            continue
        num = {k: np.asarray(x.value, dtype=float) for k, x in v.items()
               if x.value is not None}
        num['s'] = s_cert
        num['tau'] = float(num.get('tau', 0.0)) if with_xi else 0.0
        checks = certify(lmis(num, NumpyOps))
        # The re-check that decides: the N-agent inequality before the diagonalisation.
        full = _lmi(_blocks(ad, pb.laplacian, d0, W), _lifted(num, pb.N), NumpyOps, r,
                    with_xi)
        checks += certify([('full N-agent inequality', full, '<')])
        step = Step(name, report.status, report.solver, spent, sizes,
                    {c.name: c.margin for c in checks}, float(np.sqrt(num['s'])))
        if all(c.ok for c in checks):
            cert = ClosedLoopCertificate(True, float(np.sqrt(num['s'])), step, [lo, hi],
                                         _centre_abscissa(ad, pb.laplacian, d0))
            cert.values = num
            return cert
        last = (step, num)
    if last is not None:            # a point was found and failed the re-check
        step, num = last
        cert = ClosedLoopCertificate(False, float('inf'), step, [lo, hi],
                                     _centre_abscissa(ad, pb.laplacian, d0))
        cert.values = num
        return cert
    step = Step(name, first.status, first.solver, spent, sizes)
    return ClosedLoopCertificate(False, float('inf'), step, [lo, hi], float('nan'))


def vertex_margins(pb, Kx, Ld, H, J1, d_box: tuple, values: dict) -> list[float]:
    """
    Return the margins of the ``2^N`` vertex inequalities at the lifted certificate.

    Evaluates the vertex certificate's bounded-real inequality (full ``E^T E``, Eq. (24)
    at each vertex ``d``, no ``w`` channel) at ``Q = I (x) Q_0``, ``P = I (x) P_0`` and the
    same ``tau``, ``gamma^2``: all positive is the implication of the module docstring.
    For small N only (``2^N`` matrices).
    """
    ad = agent_data(pb, Kx, Ld, H, J1)
    N = pb.N
    ete = pb.E.T @ pb.E
    with_xi = bool(np.any(ete))
    lifted = _lifted(values, N)
    out = []
    for corner in itertools.product(tuple(d_box), repeat=N):
        blk = _blocks(ad, np.diag(corner) @ pb.laplacian, 1.0, None)
        blk['W'] = ete
        mat = _lmi(blk, lifted, NumpyOps, 0.0, with_xi)
        out.append(-float(np.linalg.eigvalsh(0.5 * (mat + mat.T)).max()))
    return out
