"""
Offline design of the UIO gains ``H, J_1`` by the observer block of seed 004's LMI (15).

The unknown input observer itself (seed 004, Eqs. (3)-(11)) runs in
:mod:`ft_formation.core.uio`; this module only computes its gains, with cvxpy, before any
run: :func:`design_paper` solves the LMI and certifies the recovered gains in numpy,
:func:`structural_obstructions` names the structural cause when it is infeasible, and
:func:`paper_lmi_value` evaluates the LMI at given values (the certificate).
``ft-formation design`` writes the gains to a gains file of kind ``uio``
(:mod:`ft_formation.design.uio_lmi_scenario`), which a scenario's ``observer.file`` reads.

References
----------
.. [1] C. Liu, B. Jiang, R. J. Patton, K. Zhang, IEEE Transactions on Control of Network
   Systems, 2018 ("seed 004"): Theorem 4.1, LMI (15), Eqs. (16), (19);
   ``../shared/papers/notes_004.md`` Secs. 2.4 and 3.1.

"""

from __future__ import annotations

from typing import Any

import cvxpy as cp
from ft_formation.core.observer import positive_number
from ft_formation.core.plant import as_matrix
from ft_formation.core.uio_gains import (AugmentedSystem, DesignReport, observer_matrices,
                                         UioDesignError, UioMatrices,
                                         unobservable_mode_obstructions)
from ft_formation.design.certificate import certify, solve
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['structural_obstructions', 'paper_lmi_value', 'design_paper']

#: Relative singular-value threshold of the rank test (as core/uio.py's PBH test).
_RANK_TOL = 1e-9
#: Strictness margin of the LMIs (the solver sees ``LMI <= -margin I``, ``P >= margin I``).
_LMI_MARGIN = 1e-6


def _null_space(mat: np.ndarray, cols: int) -> np.ndarray:
    """Return an orthonormal basis ``(cols, k)`` of the null space of ``mat``."""
    if mat.size == 0:
        return np.eye(cols)
    _, s, vt = np.linalg.svd(mat)
    tol = _RANK_TOL * max(1.0, s[0] if s.size else 0.0)
    rank = int(np.sum(s > tol))
    return vt[rank:].T.conj()


def structural_obstructions(aug: AugmentedSystem, decay: float = 0.0) -> list[dict]:
    """
    Find what makes the paper's LMI infeasible or no Hurwitz ``M`` exist, with evidence.

    Two obstructions are tested (notes_004 Sec. 2.4):

    * ``'CF_rank'``: rank(C F) < q. The ``(2, 2)`` block of ``He(P M)`` with the
      block-diagonal ``P = diag(P_1, P_2)`` of Theorem 4.1 is ``Omega_c3 = He(-X_5 C F)``
      (seed 004, Eq. (15)); for ``v`` in null(C F) the LMI's quadratic form along
      ``[0_n; v; 0; ...]`` is ``v^T Omega_c3 v + 2 decay v^T P_2 v >= 0`` for every
      ``X_5``, so the strict LMI (15) cannot hold. Evidence: ``||C F v||``.
    * ``'unobservable_mode'``: a mode of ``Abar`` no ``H, J_1`` can move
      (:func:`ft_formation.core.uio_gains.unobservable_mode_obstructions`, PBH test with
      ``[Cbar Abar; Cbar]``; seed 004, Eq. (7)).

    Parameters
    ----------
    aug : AugmentedSystem
        Seed 004's fault-augmented agent, Eq. (3).
    decay : float
        The LMI's decay shift; only modes with ``Re lambda >= -decay`` obstruct it.

    Returns
    -------
    list of dict
        ``'CF_rank'`` first, then ``'unobservable_mode'`` entries: ``kind``, a one-line
        ``message`` and the numbers behind it.

    """
    out = []
    cf = aug.C @ aug.F
    rank_cf = int(np.linalg.matrix_rank(cf, tol=_RANK_TOL * max(1.0, np.abs(cf).max(initial=0))))
    if rank_cf < aug.q:
        v = _null_space(cf, aug.q)[:, 0].real
        out.append({
            'kind': 'CF_rank', 'rank_CF': rank_cf, 'q': aug.q, 'v': v,
            'CFv_norm': float(np.linalg.norm(cf @ v)),
            'message': (f'rank(C F) = {rank_cf} < q = {aug.q}: the fault does not reach the '
                        f'output directly; for v in null(C F) (||C F v|| = '
                        f'{np.linalg.norm(cf @ v):.1e}) the diagonal block Omega_c3 = '
                        f'He(-X5 C F) of LMI (15) vanishes along [0; v] for every X5'),
        })
    return out + unobservable_mode_obstructions(aug, decay)


def _paper_parameters(aug: AugmentedSystem, gamma: float, eps1: float, Ce: ArrayLike | None,
                      decay: float) -> tuple[float, float, np.ndarray, float]:
    gamma = positive_number(gamma, 'gamma')
    eps1 = positive_number(eps1, 'eps1')
    decay = _nonnegative(decay, 'decay')
    na = aug.n + aug.q
    ce = np.ones((1, na)) if Ce is None else as_matrix(np.atleast_2d(Ce), 'Ce', cols=na)
    return gamma, eps1, ce, decay


def paper_lmi_value(aug: AugmentedSystem, P1: np.ndarray, P2: np.ndarray, mats: UioMatrices,
                    gamma: float, eps1: float, Ce: np.ndarray, decay: float = 0.0
                    ) -> np.ndarray:
    """
    Evaluate the observer block of seed 004's LMI (15) at given ``P`` and gains.

    The block is rows/columns 2, 3, 5, 6 of Eq. (15) (one agent; the ``I_N (x)`` blocks
    are block diagonal)::

        [ He(P M) + 2 decay P   P Dbar      P Gamma     Ce^T ]
        [ *                     -gamma I    0           0    ]
        [ *                     *           -eps1 I     0    ]
        [ *                     *           *           -I   ]

    with ``P = diag(P_1, P_2)``; ``He(P M)`` expands to ``Omega_c1, Omega_c2, Omega_c3``,
    ``P Dbar = Omega_c23``, ``P Gamma = Omega_c25``, ``Ce^T = Omega_c26``. The term
    ``2 decay P`` is our addition (``decay = 0`` is the printed LMI).

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system.
    P1, P2 : numpy.ndarray
        ``(n, n)`` and ``(q, q)`` Lyapunov blocks.
    mats : UioMatrices
        The observer matrices.
    gamma, eps1 : float
        ``gamma_c`` and ``eps_1c``.
    Ce : numpy.ndarray
        ``(r, n+q)`` performance weight ``[C_ecx, C_ecf]``.
    decay : float
        Decay-rate shift.

    Returns
    -------
    numpy.ndarray
        The symmetric LMI matrix, which must be negative definite.

    """
    na = aug.n + aug.q
    q, r = aug.q, Ce.shape[0]
    p = scipy.linalg.block_diag(P1, P2)
    pm = p @ mats.M
    top = np.hstack([pm + pm.T + 2.0 * decay * p, p @ aug.Dbar, p @ mats.Gamma, Ce.T])
    row2 = np.hstack([(p @ aug.Dbar).T, -gamma * np.eye(q), np.zeros((q, na + r))])
    row3 = np.hstack([(p @ mats.Gamma).T, np.zeros((na, q)), -eps1 * np.eye(na),
                      np.zeros((na, r))])
    row4 = np.hstack([Ce, np.zeros((r, q + na)), -np.eye(r)])
    lmi = np.vstack([top, row2, row3, row4])
    return 0.5 * (lmi + lmi.T)


def design_paper(aug: AugmentedSystem, gamma: float = 1.0, eps1: float = 100.0,
                 Ce: ArrayLike | None = None, decay: float = 0.0,
                 solvers: tuple = ('CLARABEL', 'SCS')) -> tuple[np.ndarray, np.ndarray,
                                                                DesignReport]:
    """
    Design ``H, J_1`` with the observer block of seed 004's LMI (15) (Theorem 4.1).

    Decision variables (seed 004, Theorem 4.1): ``P_c1 = P_1 > 0`` (n x n),
    ``P_c2 = P_2 > 0`` (q x q), ``X_3, X_4`` (n x p), ``X_5, X_6`` (q x p), with

    ``Omega_c1 = He(P_1 A - X_3 C A - X_4 C)``,
    ``Omega_c2 = P_1 F - X_3 C F - A^T C^T X_5^T - C^T X_6^T``,
    ``Omega_c3 = He(-X_5 C F)``, ``Omega_c23 = [0; P_2]``,
    ``Omega_c25 = [[P_1 - X_3 C, 0], [-X_5 C, P_2]]``, ``Omega_c26 = [C_ecx, C_ecf]^T``;

    the LMI is rows/columns 2, 3, 5, 6 of (15) (see :func:`paper_lmi_value`), a
    principal sub-matrix of (15) and hence necessary for it; on its own it is the H-inf
    condition of the error system (10): ``V = e^T P e`` gives
    ``V' + z_e^T z_e < gamma d^T d + eps1 xibar^T xibar`` (seed 004, Eqs. (16), (19)).
    The controller rows of (15) (``Q_c0, X_1, X_2``) are the FTC part (not here). Gains
    as the paper recovers them: ``H_1 = P_1^-1 X_3``, ``J_11 = P_1^-1 X_4``,
    ``H_2 = P_2^-1 X_5``, ``J_12 = P_2^-1 X_6``, ``H = [H_1; H_2]``,
    ``J_1 = [J_11; J_12]``.

    Before solving, :func:`structural_obstructions` looks for the causes of
    infeasibility; the solver still runs, and the recovered gains are certified
    (``ft_formation.design.certificate.certify``) on the LMI *re-evaluated* from
    ``P_1, P_2, H, J_1`` in numpy.

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system.
    gamma : float
        ``gamma_c``: attenuation of ``d = f'`` (as printed, ``-gamma I`` in (15), i.e.
        ``||z_e|| < sqrt(gamma) ||d||``; notes Sec. 3.1 on gamma vs gamma^2). Default 1.
    eps1 : float
        ``eps_1c``, the multiplier of the interaction channel. Default 100: our agents have
        no interaction (``E = 0``), so ``(eps_1c + eps_2c) E^T E`` in ``Omega_c11`` vanishes
        for any ``eps_1c`` and a large value removes the weight on the absent channel
        (the paper's 1 makes the LMI infeasible for a double integrator with ``F = B``:
        an interaction along ``B`` is indistinguishable from a fault).
    Ce : array_like, optional
        ``(r, n+q)`` performance weight ``[C_ecx, C_ecf]``; default a row of ones.
    decay : float
        Extra ``2 decay P`` on ``He(P M)`` (departure, not in the paper): guarantees
        ``Re eig(M) < -decay``. ``0`` is the printed LMI.
    solvers : tuple of str
        cvxpy solvers, tried in order.

    Returns
    -------
    H, J1 : numpy.ndarray
        The design unknowns.
    report : DesignReport
        Solver report, certificates, eigenvalues.

    Raises
    ------
    UioDesignError
        Infeasible (message: the structural cause if one was found, else the solver
        status) or the recovered gains fail their certificate.

    """
    gamma, eps1, ce, decay = _paper_parameters(aug, gamma, eps1, Ce, decay)
    n, q, p = aug.n, aug.q, aug.p
    na, r = n + q, ce.shape[0]
    a, f, c = aug.A, aug.F, aug.C
    obstructions = structural_obstructions(aug, decay)
    p1 = cp.Variable((n, n), symmetric=True, name='P_c1')
    p2 = cp.Variable((q, q), symmetric=True, name='P_c2')
    x3, x4 = cp.Variable((n, p), name='X_3'), cp.Variable((n, p), name='X_4')
    x5, x6 = cp.Variable((q, p), name='X_5'), cp.Variable((q, p), name='X_6')
    z = np.zeros
    om1 = p1 @ a - x3 @ c @ a - x4 @ c                      # seed 004, Eq. (15), Omega_c1
    om2 = p1 @ f - x3 @ c @ f - a.T @ c.T @ x5.T - c.T @ x6.T   # Omega_c2
    om3 = -x5 @ c @ f                                        # Omega_c3 = He(-X5 C F)
    om22 = cp.bmat([[om1 + om1.T + 2 * decay * p1, om2],
                    [om2.T, om3 + om3.T + 2 * decay * p2]])
    om23 = cp.vstack([z((n, q)), p2])                        # Omega_c23 = P Dbar
    om25 = cp.bmat([[p1 - x3 @ c, z((n, q))], [-x5 @ c, p2]])  # Omega_c25 = P Gamma
    lmi = cp.bmat([
        [om22, om23, om25, ce.T],
        [om23.T, -gamma * np.eye(q), z((q, na)), z((q, r))],
        [om25.T, z((na, q)), -eps1 * np.eye(na), z((na, r))],
        [ce, z((r, q)), z((r, na)), -np.eye(r)],
    ])
    size = lmi.shape[0]
    lmi_sym = 0.5 * (lmi + lmi.T)
    problem = cp.Problem(cp.Minimize(0), [
        lmi_sym << -_LMI_MARGIN * np.eye(size),
        p1 >> _LMI_MARGIN * np.eye(n), p2 >> _LMI_MARGIN * np.eye(q)])
    report = solve(problem, solvers=solvers)
    params = {'gamma': gamma, 'eps1': eps1, 'Ce': ce, 'decay': decay}
    if not report.feasible or p1.value is None:
        if obstructions:
            cause = '; '.join(o['message'] for o in obstructions)
        else:
            cause = f'solver status {report.status!r} ({report.solver}), no structural cause found'
        raise UioDesignError(f'uio paper design (seed 004, Eq. (15)) infeasible: {cause}',
                             obstructions, report)
    v1, v2 = np.asarray(p1.value), np.asarray(p2.value)
    h = np.vstack([np.linalg.solve(v1, x3.value), np.linalg.solve(v2, x5.value)])
    j1 = np.vstack([np.linalg.solve(v1, x4.value), np.linalg.solve(v2, x6.value)])
    mats = observer_matrices(aug, h, j1)
    checks = certify([
        ('observer block of LMI (15)', paper_lmi_value(aug, v1, v2, mats, gamma, eps1, ce,
                                                       decay), '<'),
        ('P_c1', v1, '>'), ('P_c2', v2, '>')])
    bad = [chk for chk in checks if not chk.ok]
    if bad:
        raise UioDesignError(
            f'uio paper design: solver reported {report.status!r} but the recovered gains '
            f'fail the certificate of {bad[0].name} (margin {bad[0].margin:.3g})',
            obstructions, report)
    rep = DesignReport('paper', 'paper', obstructions=obstructions, solve=report,
                       checks=checks, parameters=params)
    return h, j1, rep


def _nonnegative(value: Any, name: str) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not np.isfinite(val) or val < 0.0:
        raise ValueError(f'{name} must be finite and >= 0, got {val}')
    return val
