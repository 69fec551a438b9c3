"""
Delay-dependent H-infinity design of a networked dynamic output-feedback loop.

One routine serves both loops of the delayed leader-follower FE/FTC (seed 001): the
fault-estimation error system (14) and the dynamic-compensation FTC closed loop (36).
Both are, over N identical agents coupled by ``H = L + G``,

    x'   = (I (x) A) x + (I (x) A_d) x(t - d) + (I (x) B_u) u + (I (x) B_w) w
    x_c' = (I (x) A_c) x_c + (I (x) B_c) (H (x) C) x
    u    = (I (x) C_c) x_c + (I (x) D_c) (H (x) C) x
    z    = (I (x) C_z) x + (I (x) D_zu) u + (I (x) D_zw) w

with the gains ``K = [D_c C_c; B_c A_c]`` unknown. Observer: ``x = e_x``, ``x_c = x_f``,
``B_u = -E`` (``-E fhat``), ``B_w = [E F]``, ``z = [e_x; e_f]`` so ``C_z = [I; 0]``,
``D_zu = [0; -I]``, ``D_zw = [0 0; I 0]`` (Eqs. (9)-(15)). FTC: ``x = e``,
``x_c = psi``, ``B_u = B``, ``B_w = [E F]``, ``z = e`` (Eqs. (36)-(37)).

**Functional and inequality.** With ``zeta = [x; x_c]`` and ``Pi zeta = x``,

    V = zeta^T P zeta + int_{t-d}^t x^T Q x ds + d int_{-d}^0 int_{t+th}^t x'^T R x' ds dth,

whose last term is the delay-dependent one. Jensen's integral inequality
``d int_{t-d}^t x'^T R x' >= (x - x(t-d))^T R (x - x(t-d))`` bounds its derivative, and
the descriptor method adds ``0 = 2 (zeta^T P_2^T + zeta'^T P_3^T)(-zeta' + A_cl zeta +
A_dcl x(t-d) + B_cl w)``; ``V' + z^T z / beta - beta w^T w < 0`` gives
``||z||_2 < beta ||w||_2`` for zero initial functions (the normalisation of Lemma 2,
Eq. (18), so ``beta`` is the paper's delta_1 or gamma_1). In
``xi = [zeta; zeta'; x(t-d); w]``, with a Schur complement on ``z``:

    [ Phi_11   P - P_2^T + A_cl^T P_3   P_2^T A_dcl + Pi^T R   P_2^T B_cl   H_cl^T ]
    [ *        -He(P_3) + d^2 Pi^T R Pi  P_3^T A_dcl            P_3^T B_cl   0      ]
    [ *        *                         -Q - R                 0            0      ] < 0
    [ *        *                         *                      -beta I      D_cl^T ]
    [ *        *                         *                      *            -beta I]

with ``Phi_11 = He(P_2^T A_cl) + Pi^T (Q - R) Pi``

(``primal_matrix``; ``He(M) = M + M^T``). For fixed gains it is an LMI in ``P``,
``P_2``, ``P_3`` (general square), ``Q``, ``R`` and ``beta`` (:func:`analyse`).

**Design by a direct parametrisation (no recovery).** For fixed multipliers ``P_2``,
``P_3`` the matrix is affine in the gains ``K = (D_c, C_c, B_c, A_c)`` themselves
(``A_cl``, ``H_cl`` are affine in ``K``): :func:`gain_step` solves for ``K``, ``P``,
``Q``, ``R`` and the least ``beta``. :func:`design_loop` alternates the two convex
steps (analysis: multipliers for the current gains; gain step: gains for those
multipliers), each step keeping the previous point feasible, so ``beta`` does not
increase; the gains are variables of the LMI, so they need no recovery and what is
certified is exactly what the run-time methods get. The iteration needs a first
stabilising gain set at which the analysis LMI is feasible (a local method: it finds a
certified design near its start, not a global optimum); a trust region (each gain entry
moves by at most ``step`` times its matrix's largest entry per iteration) and a cap (no
entry larger in magnitude than the start's largest entry of the same matrix) keep the
gains within what the 2 ms sampled run-time laws reproduce (a departure from a pure
H-infinity optimum, for the sampled implementation).

Tried and not kept: the convexification ``P_3 = eps P_2``, ``X = P_2^-1`` with
Kronecker-structured ``X = diag(I (x) X_1, I (x) X_2)`` and the exact-recovery
constraint ``C X_1 = M C`` (Fridman and Shaked's state-feedback route): infeasible on the
paper's plant already at ``d = 1`` for every ``eps`` in [0.05, 1] (Clarabel).

The certificate (:func:`certificate`) re-assembles the primal matrix in numpy from the
final gains and the final multipliers and checks its eigenvalues (``certificate.certify``).

References
----------
E. Fridman and U. Shaked, "An improved stabilization method for linear time-delay
systems", IEEE Trans. Automat. Control 47(11), 2002 (descriptor method, ``P_3 = eps
P_2``); E. Fridman and U. Shaked, "A descriptor system approach to H-infinity control
of linear time-delay systems", IEEE Trans. Automat. Control 47(2), 2002 (the H-infinity
form); K. Gu, V. L. Kharitonov and J. Chen, Stability of Time-Delay Systems,
Birkhauser 2003, Prop. B.8 (Jensen's integral inequality); E. Fridman, Introduction to
Time-Delay Systems, Birkhauser 2014, Secs. 3.5-3.6 (the functional with the double
integral). Seed 001 (J. Control Sci. Eng. 2022, NSFC 61973278): Eqs. (9)-(15),
(36)-(37) (the loops), Lemma 2 (18) (the normalisation of the level).

"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import cvxpy as cp
from ft_formation.design.certificate import certify, solve
import numpy as np

__all__ = ['LoopData', 'LoopDesign', 'analyse', 'certificate', 'closed_loop', 'design_loop',
           'gain_step', 'primal_matrix']

#: Strictness margin of the LMIs in the solve (relative to the identity).
MARGIN = 1e-7
#: Upper bound of the level (keeps an infeasible solve bounded).
BETA_MAX = 1e3
#: Solvers tried in turn (an interior-point solver only: SCS does not converge here).
SOLVERS = ('CLARABEL',)


@dataclass(frozen=True)
class LoopData:
    """Agent-level matrices of the loop (module docstring) and the coupling ``H``."""

    A: np.ndarray
    A_d: np.ndarray
    B_u: np.ndarray
    B_w: np.ndarray
    C: np.ndarray
    C_z: np.ndarray
    D_zu: np.ndarray
    D_zw: np.ndarray
    H: np.ndarray

    @property
    def sizes(self) -> tuple[int, int, int, int, int]:
        """``(N, n, q, m, nw)``: agents, states, inputs, outputs, disturbances."""
        return (self.H.shape[0], self.A.shape[0], self.B_u.shape[1], self.C.shape[0],
                self.B_w.shape[1])


@dataclass
class LoopDesign:
    """Gains, certified level, certificate checks and the level after each iteration."""

    gains: dict
    beta: float
    checks: list
    history: list = field(default_factory=list)
    multipliers: dict = field(default_factory=dict)


def closed_loop(loop: LoopData, K: dict) -> tuple[np.ndarray, ...]:
    """
    Return ``(A_cl, A_dcl, B_cl, H_cl, D_cl)`` of the loop with gains ``K``.

    ``K`` has ``'D', 'C', 'B', 'A'`` (``D_c``, ``C_c``, ``B_c``, ``A_c``);
    ``A_dcl`` multiplies ``x(t - d)`` only (``zeta`` rows by ``N n`` columns).
    """
    N, n, _, _, _ = loop.sizes
    nc = K['A'].shape[0]
    eye = np.eye(N)
    A_cl = np.block([
        [np.kron(eye, loop.A) + np.kron(loop.H, loop.B_u @ K['D'] @ loop.C),
         np.kron(eye, loop.B_u @ K['C'])],
        [np.kron(loop.H, K['B'] @ loop.C), np.kron(eye, K['A'])]])
    A_dcl = np.vstack([np.kron(eye, loop.A_d), np.zeros((N * nc, N * n))])
    B_cl = np.vstack([np.kron(eye, loop.B_w), np.zeros((N * nc, N * loop.B_w.shape[1]))])
    H_cl = np.hstack([np.kron(eye, loop.C_z) + np.kron(loop.H, loop.D_zu @ K['D'] @ loop.C),
                      np.kron(eye, loop.D_zu @ K['C'])])
    D_cl = np.kron(eye, loop.D_zw)
    return A_cl, A_dcl, B_cl, H_cl, D_cl


def primal_matrix(loop: LoopData, K: dict, delay: float, beta: float, P, P2, P3, Q, R
                  ) -> np.ndarray:
    """Return the descriptor/Jensen matrix of the module docstring (numpy)."""
    A_cl, A_dcl, B_cl, H_cl, D_cl = closed_loop(loop, K)
    ns, nx = A_cl.shape[0], A_dcl.shape[1]
    nw, nz = B_cl.shape[1], H_cl.shape[0]
    Pi = np.hstack([np.eye(nx), np.zeros((nx, ns - nx))])
    Z = np.zeros
    return np.block([
        [P2.T @ A_cl + A_cl.T @ P2 + Pi.T @ (Q - R) @ Pi, P - P2.T + A_cl.T @ P3,
         P2.T @ A_dcl + Pi.T @ R, P2.T @ B_cl, H_cl.T],
        [(P - P2.T + A_cl.T @ P3).T, -P3 - P3.T + delay ** 2 * Pi.T @ R @ Pi, P3.T @ A_dcl,
         P3.T @ B_cl, Z((ns, nz))],
        [(P2.T @ A_dcl + Pi.T @ R).T, (P3.T @ A_dcl).T, -Q - R, Z((nx, nw)), Z((nx, nz))],
        [(P2.T @ B_cl).T, (P3.T @ B_cl).T, Z((nw, nx)), -beta * np.eye(nw), D_cl.T],
        [H_cl, Z((nz, ns)), Z((nz, nx)), D_cl, -beta * np.eye(nz)]])


def _sym(var):
    return 0.5 * (var + var.T)


def _lmi(loop: LoopData, A_cl, H_cl, delay: float, beta, P, P2, P3, Q, R):
    """Return :func:`primal_matrix` as a cvxpy expression (any argument may be a variable)."""
    N, n, _, _, nwa = loop.sizes
    ns = A_cl.shape[0]
    nx, nw, nz = N * n, N * nwa, H_cl.shape[0]
    A_dcl = np.vstack([np.kron(np.eye(N), loop.A_d), np.zeros((ns - nx, nx))])
    B_cl = np.vstack([np.kron(np.eye(N), loop.B_w), np.zeros((ns - nx, nw))])
    D_cl = np.kron(np.eye(N), loop.D_zw)
    Pi = np.hstack([np.eye(nx), np.zeros((nx, ns - nx))])
    Z = np.zeros
    top = P - P2.T + A_cl.T @ P3
    return cp.bmat([
        [P2.T @ A_cl + A_cl.T @ P2 + Pi.T @ (Q - R) @ Pi, top, P2.T @ A_dcl + Pi.T @ R,
         P2.T @ B_cl, H_cl.T],
        [top.T, -P3 - P3.T + delay ** 2 * Pi.T @ R @ Pi, P3.T @ A_dcl, P3.T @ B_cl,
         Z((ns, nz))],
        [(P2.T @ A_dcl + Pi.T @ R).T, (P3.T @ A_dcl).T, -Q - R, Z((nx, nw)), Z((nx, nz))],
        [(P2.T @ B_cl).T, (P3.T @ B_cl).T, Z((nw, nx)), -beta * np.eye(nw), D_cl.T],
        [H_cl, Z((nz, ns)), Z((nz, nx)), D_cl, -beta * np.eye(nz)]])


def _constraints(lmi, P, Q, R, beta) -> list:
    ns, nx = P.shape[0], Q.shape[0]
    return [_sym(lmi) << -MARGIN * np.eye(lmi.shape[0]), P >> MARGIN * np.eye(ns),
            Q >> MARGIN * np.eye(nx), R >> MARGIN * np.eye(nx), beta <= BETA_MAX]


def analyse(loop: LoopData, K: dict, delay: float):
    """
    Return ``(beta, multipliers)`` of the analysis LMI for gains ``K`` (None if infeasible).

    ``beta`` is the least level the functional certifies at ``delay``; ``multipliers`` has
    ``P, P2, P3, Q, R`` (numpy).
    """
    A_cl, A_dcl, _, H_cl, _ = closed_loop(loop, K)
    ns, nx = A_cl.shape[0], A_dcl.shape[1]
    P, Q, R = (cp.Variable((k, k), symmetric=True) for k in (ns, nx, nx))
    P2, P3 = cp.Variable((ns, ns)), cp.Variable((ns, ns))
    beta = cp.Variable()
    lmi = _lmi(loop, A_cl, H_cl, delay, beta, P, P2, P3, Q, R)
    report = solve(cp.Problem(cp.Minimize(beta), _constraints(lmi, P, Q, R, beta)),
                   solvers=SOLVERS)
    if not report.feasible:
        return None, None
    return float(beta.value), {k: v.value for k, v in
                               (('P', P), ('P2', P2), ('P3', P3), ('Q', Q), ('R', R))}


def _closed_loop_cp(loop: LoopData, K: dict):
    """``(A_cl, H_cl)`` with cvxpy gains (the layout of :func:`closed_loop`)."""
    N = loop.H.shape[0]
    eye, H, C = np.eye(N), loop.H, loop.C
    A_cl = cp.bmat([[np.kron(eye, loop.A) + cp.kron(H, loop.B_u @ K['D'] @ C),
                     cp.kron(eye, loop.B_u @ K['C'])],
                    [cp.kron(H, K['B'] @ C), cp.kron(eye, K['A'])]])
    H_cl = cp.hstack([np.kron(eye, loop.C_z) + cp.kron(H, loop.D_zu @ K['D'] @ C),
                      cp.kron(eye, loop.D_zu @ K['C'])])
    return A_cl, H_cl


def gain_step(loop: LoopData, K0: dict, multipliers: dict, delay: float, step: float,
              cap: dict | None = None, scale: float | None = None):
    """
    Return ``(beta, K)``: the least level and its gains for fixed ``P_2, P_3``.

    Each entry of each gain matrix moves by at most ``step`` times that matrix's largest
    absolute entry of ``K0`` (trust region; ``step * scale`` for every matrix when
    ``scale`` is given), and stays within ``+-cap[name]`` when given. None, None when
    infeasible.
    """
    K = {k: cp.Variable(np.shape(v)) for k, v in K0.items()}
    A_cl, H_cl = _closed_loop_cp(loop, K)
    ns, nx = A_cl.shape[0], multipliers['Q'].shape[0]
    P, Q, R = (cp.Variable((k, k), symmetric=True) for k in (ns, nx, nx))
    beta = cp.Variable()
    lmi = _lmi(loop, A_cl, H_cl, delay, beta, P, multipliers['P2'], multipliers['P3'], Q, R)
    cons = _constraints(lmi, P, Q, R, beta)
    for k, v in K0.items():
        size = float(np.abs(v).max()) if scale is None else float(scale)
        cons.append(cp.abs(K[k] - v) <= step * max(size, 1e-3))
        if cap is not None:
            cons.append(cp.abs(K[k]) <= cap[k])
    report = solve(cp.Problem(cp.Minimize(beta), cons), solvers=SOLVERS)
    if not report.feasible:
        return None, None
    return float(beta.value), {k: np.asarray(v.value, float) for k, v in K.items()}


def certificate(loop: LoopData, K: dict, multipliers: dict, delay: float, beta: float
                ) -> list:
    """Re-check the primal LMI in numpy for gains ``K`` and ``multipliers``; return checks."""
    m = {k: np.asarray(v, float) for k, v in multipliers.items()}
    P, Q, R = (0.5 * (m[k] + m[k].T) for k in ('P', 'Q', 'R'))
    phi = primal_matrix(loop, K, delay, beta, P, m['P2'], m['P3'], Q, R)
    return certify([('descriptor/Jensen LMI at d', phi, '<'), ('P > 0', P, '>'),
                    ('Q > 0', Q, '>'), ('R > 0', R, '>')])


def design_loop(loop: LoopData, K0: dict, delay: float, beta_target: float,
                iterations: int = 3, step: float = 0.2,
                say: Callable[[str], object] = lambda line: None,
                common_scale: bool = False) -> LoopDesign | None:
    """
    Alternate analysis and gain steps from ``K0``; return the certified design or None.

    Stops after ``iterations`` gain steps, or earlier when a step no longer lowers the
    level by 1 % (``beta_target`` only labels the result: the iteration always lowers the
    level as far as it goes, so that the gains are designed, not just the start's). The
    level is certified with a 1 % slack above the solver's optimum (the strict LMI needs
    room). None when the analysis of ``K0`` is infeasible or no
    iterate is certified; the returned design's ``beta`` may exceed ``beta_target``
    (the caller reports it). ``common_scale``: the trust region and the cap use the
    largest entry of all of ``K0`` for every matrix (a start whose compensator matrices
    are zero, ``design/delay_static_start.py``, could not move them otherwise).
    """
    K = {k: np.asarray(v, float) for k, v in K0.items()}
    # No entry larger than the start's largest of the same matrix: the sampled run-time
    # laws (2 ms) are stable for the start's high-gain inner loops, not for stiffer ones
    # (a first design without this cap had D_k(2) = -73 and its run diverged at 0.12 s).
    largest = max(float(np.abs(v).max()) for v in K.values())
    scale = largest if common_scale else None
    cap = {k: largest if common_scale else float(np.abs(v).max()) for k, v in K.items()}
    beta, mult = analyse(loop, K, delay)
    if beta is None:
        say(f'analysis of the starting gains at d = {delay:g}: infeasible')
        return None
    say(f'start: certified level {beta:.4g}')
    history, best = [beta], None

    def keep(K, beta, mult):
        level = 1.01 * beta
        checks = certificate(loop, K, mult, delay, level)
        if all(c.ok for c in checks):
            return LoopDesign({k: v.copy() for k, v in K.items()}, level, checks,
                              list(history), mult)
        return None

    best = keep(K, beta, mult)
    for it in range(iterations):
        new_beta, new_K = gain_step(loop, K, mult, delay, step, cap, scale)
        if new_K is None:
            break
        new_beta, new_mult = analyse(loop, new_K, delay)
        if new_beta is None:
            break
        say(f'iteration {it + 1}: certified level {new_beta:.4g}')
        history.append(new_beta)
        improved = new_beta < 0.99 * beta
        K, beta, mult = new_K, new_beta, new_mult
        found = keep(K, beta, mult)
        if found is not None and (best is None or found.beta <= best.beta):
            best = found
        if not improved:
            break
    if best is not None:
        best.history = history
    return best
