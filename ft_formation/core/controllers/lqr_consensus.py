"""
Leader-following optimal consensus by the Riccati substitute (controller ``lqr_consensus``).

Each follower computes the virtual input

    e_i = sum_j a_ij (x_i - x_j)          (the leader is an in-neighbour: l_i = a_i0)
    v_i = -(l_i + d_i) R^-1 B_v^T P e_i   (A^T P + P A - P B_v R^-1 B_v^T P + Q = 0)

with ``l_i + d_i`` the weighted in-degree of agent ``i`` in the mode in force; an
allocator turns ``v_i`` into actuator commands. Between two agent types the sum runs over
the components both have (the agent pairs the payload entries by name), e.g. a surface
vehicle pairs with an aerial one on ``x, y, vx, vy`` only (notes_002 Sec. 4.1). On the
entries named in ``unshared_zero`` a neighbour of another type that lacks them is read as
0 (the attitude entries ``a, j`` of a surface vehicle, which has none: our reading of
Eq. (19), whose sum runs over all twelve entries of the receiver); on the others (``z,
vz``) the difference is left out. Leaving it out on the attitude too makes the team of
Sec. 5.2 UNSTABLE in continuous time (``test/test_lqr_consensus.py``).

Settings::

    controller:
      type: lqr_consensus
      Q: 50                  # number (times I_n) or n x n
      R: 40                  # number (times I_k) or k x k, k virtual inputs
      input_map: [[...]]     # optional C (k x q): the model's B is B_v C, v acts by B_v
      degree_scaling: true   # the paper's (l_i + d_i) factor (false: 1)
      unshared_zero: [ax, jx]  # entries a neighbour of another type lacking them is 0 on
      gain: riccati          # default; or {integral_horizon: T}: the paper's own gain,
                             # its open-loop integral cut at T seconds (see below)

Without ``input_map`` the law acts on the model's inputs directly (``B_v = B``): the
"traditional optimal FTC" of the paper, whose weight is then ``R_u``.

Departures from the paper (notes_002 Sec. 4.5): its gain is the open-loop integral
``int_0^inf e^(A^T t) 2Q e^(A t) dt``, which DIVERGES for the nilpotent ``A`` of the
integrator chains (its Frobenius norm is ~8.7e6 at 10 s and 9.4e8 at 20 s for Q = 50 I).
We use the Riccati solution ``P`` instead (``lambda = 2 P e``), the LQR form its
Hamiltonian of Eqs. (25)-(27) leads to. ``gain: {integral_horizon: T}`` runs the paper's
gain as far as it exists: ``P_T = int_0^T e^(A^T t) Q e^(A t) dt`` (half the printed
integral, whose factor 2 the law's 0.5 of Eq. (29) cancels), so that the report can show
what it does (``studies/li2025/integral_gain.py``); the paper states no horizon.

The gain check is the homogeneous-team one: for every eigenvalue ``mu`` of ``diag(c) H``
(``H``: the followers' in-degree Laplacian with the pinning on its diagonal, ``c`` the
degrees) ``A - mu B_v K`` is Hurwitz.

:func:`equivalent_input_weight` is the weight of Theorem 1 in its corrected form; the
printed one (:func:`printed_input_weight`) fails Lemma 1 (``test/test_lqr_consensus.py``).

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Eqs. (19)-(20)
(consensus errors), (21)-(22) (costs), (23) and (27)-(29) (the law, signs restored),
Theorem 1 and Lemmas 1-2 (the equivalence weight), Sec. 4 (Q, R per vehicle type).
Harkegard and Glad, Automatica 41 (2005) 137-144 (LQ design and control allocation).
Van Loan, IEEE Trans. Autom. Control 23 (1978) 395-404 (integrals of the matrix
exponential).

"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ft_formation.core import fields
from ft_formation.core.controllers.base import Controller, ControllerConfig
from ft_formation.core.errors import ConfigError, GainError
from ft_formation.core.gains import lqr_gain
from ft_formation.core.registry import Method, register
import numpy as np
import scipy.linalg

__all__ = ['LqrConsensus', 'LqrConsensusConfig', 'METHOD', 'equivalent_input_weight',
           'open_loop_integral', 'printed_input_weight']

#: Largest ``|B_v C - B|`` accepted for ``input_map``.
INPUT_MAP_TOLERANCE = 1e-9


def equivalent_input_weight(C, w, R_v, pinv: bool = False) -> np.ndarray:
    """
    Return ``R_u = W^-1 + C^T (R_v - (C W C^T)^-1) C`` (Theorem 1, corrected).

    With it ``C R_u^-1 C^T = R_v^-1`` (Lemma 1) and ``R_u^-1 C^T = W C^T (C W C^T)^-1
    R_v^-1``: the optimal law in actuator space equals the virtual law allocated by
    Eq. (18) (notes_002 Sec. 3.3). ``pinv`` uses the pseudo-inverse of ``C W C^T`` (the
    printed ``C`` with ``k > m``, where the inverse does not exist).
    """
    C, R_v = np.asarray(C, float), np.asarray(R_v, float)
    W = np.diag(np.asarray(w, float))
    M = C @ W @ C.T
    Minv = np.linalg.pinv(M) if pinv else np.linalg.inv(M)
    return np.linalg.inv(W) + C.T @ (R_v - Minv) @ C


def open_loop_integral(A, Q, horizon: float) -> np.ndarray:
    """
    Return ``X(T) = int_0^T e^(A^T t) Q e^(A t) dt`` for ``T = horizon``.

    On a short step ``h = T / 2^k`` (``|A| h <= 1``) Van Loan's exponential of ``[[-A^T,
    Q], [0, A]] h`` holds ``e^(A h)`` in its lower right and ``e^(-A^T h) X(h)`` in its
    upper right (Van Loan, IEEE TAC 23 (1978) 395-404, Theorem 1); then ``k`` doublings
    ``X(2s) = X(s) + e^(A^T s) X(s) e^(A s)``. In one step over a long horizon the large
    ``e^(-A^T T)`` of a stable ``A`` would swamp the result.
    """
    A, Q = np.asarray(A, float), np.asarray(Q, float)
    n = A.shape[0]
    T = float(horizon)
    k = max(0, int(np.ceil(np.log2(max(T * np.abs(A).sum(axis=0).max(), 1.0)))))
    h = T / 2 ** k
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A.T, Q, A
    E = scipy.linalg.expm(M * h)
    phi = E[n:, n:]
    X = phi.T @ E[:n, n:]
    with np.errstate(over='ignore', invalid='ignore'):     # the caller checks finiteness
        for _ in range(k):
            X = X + phi.T @ X @ phi
            phi = phi @ phi
        return (X + X.T) / 2


def printed_input_weight(C, w, R_v) -> np.ndarray:
    """Return Theorem 1's weight as printed: ``W^-1 + C^T R_v (C W C^T)^-1 C``."""
    C, R_v = np.asarray(C, float), np.asarray(R_v, float)
    W = np.diag(np.asarray(w, float))
    return np.linalg.inv(W) + C.T @ R_v @ np.linalg.inv(C @ W @ C.T) @ C


@dataclass(frozen=True, eq=False, kw_only=True)
class LqrConsensusConfig(ControllerConfig):
    """Settings: gain ``K = R^-1 B_v^T P``, and the degree ``c_i`` per mode and agent."""

    K: np.ndarray
    P: np.ndarray
    B_v: np.ndarray
    degrees: np.ndarray           # (modes, N): l_i + d_i, or ones
    unshared_zero: tuple = ()


def _weight(value: Any, key: str, size: int, what: str) -> np.ndarray:
    """Read a number (times the identity) or a symmetric positive-definite matrix."""
    if isinstance(value, (list, tuple)):
        M = fields.matrix(value, key, rows=size, cols=size, symbol=what)
    else:
        M = fields.real(value, key, lo=0.0, lo_open=True) * np.eye(size)
    if not np.allclose(M, M.T) or np.linalg.eigvalsh((M + M.T) / 2).min() <= 0.0:
        raise ConfigError(key, f'{what} must be symmetric positive definite')
    return M


def _horizon(value: Any, key: str) -> float | None:
    """Read ``gain``: ``riccati`` (None) or ``{integral_horizon: T}`` with ``T > 0``."""
    if value == 'riccati':
        return None
    if not isinstance(value, dict):
        raise ConfigError(key, f"must be 'riccati' or {{integral_horizon: T}}, got {value!r}")
    sec = fields.mapping(value, key, ('integral_horizon',), ('integral_horizon',))
    return fields.real(sec['integral_horizon'], fields.join_key(key, 'integral_horizon'),
                       lo=0.0, lo_open=True)


def _follower_matrix(graph, n_agents: int) -> tuple[np.ndarray, list]:
    """Return ``H`` over the agents with in-neighbours, and those agents (0-based)."""
    followers = [i for i in range(n_agents) if graph.in_neighbours(i)]
    where = {i: k for k, i in enumerate(followers)}
    H = np.zeros((len(followers), len(followers)))
    for i in followers:
        for j, a in graph.in_neighbours(i):
            H[where[i], where[i]] += a
            if j in where:
                H[where[i], where[j]] -= a
    return H, followers


def read(section: Any, key: str, ctx) -> LqrConsensusConfig:
    """Validate the section, solve the Riccati equation, check the team's closed loop."""
    sec = fields.mapping(section or {}, key, ('type', 'Q', 'R', 'input_map',
                                              'degree_scaling', 'unshared_zero', 'gain'),
                         ('Q', 'R'))
    horizon = _horizon(sec.get('gain', 'riccati'), fields.join_key(key, 'gain'))
    ukey = fields.join_key(key, 'unshared_zero')
    unshared = tuple(fields.string(v, fields.join_key(ukey, k))
                     for k, v in enumerate(fields.sequence(sec.get('unshared_zero', []), ukey)))
    model = ctx.model
    B = np.asarray(model.B, float)
    if sec.get('input_map') is not None:
        ckey = fields.join_key(key, 'input_map')
        C = fields.matrix(sec['input_map'], ckey, cols=model.q, symbol='C (k x q)')
        if np.linalg.matrix_rank(C) != C.shape[0]:
            raise ConfigError(ckey, 'C must have full row rank')
        B_v = B @ C.T @ np.linalg.inv(C @ C.T)
        if np.abs(B_v @ C - B).max() > INPUT_MAP_TOLERANCE * max(1.0, np.abs(B).max()):
            raise ConfigError(ckey, "the model's B is not B_v C for any B_v: C does not "
                              'describe these actuators')
    else:
        B_v = B
    Q = _weight(sec['Q'], fields.join_key(key, 'Q'), model.n, 'Q (n x n)')
    R = _weight(sec['R'], fields.join_key(key, 'R'), B_v.shape[1], 'R (k x k)')
    if horizon is None:
        try:
            with np.errstate(over='raise', invalid='raise'):
                K = lqr_gain(model.A, B_v, Q, R)
                P = scipy.linalg.solve_continuous_are(np.asarray(model.A, float), B_v, Q, R)
        except (GainError, np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            msg = ' '.join(str(exc).split())
            raise ConfigError(fields.join_key(key, 'R'), f'no Riccati gain: {msg}') from None
        source = "Riccati substitute (the paper's integral diverges)"
    else:
        P = open_loop_integral(model.A, Q, horizon)
        if not np.all(np.isfinite(P)):
            raise ConfigError(fields.join_key(key, 'gain'), f'the integral overflows at '
                              f'integral_horizon {horizon:g} s')
        K = np.linalg.solve(R, B_v.T @ P)
        source = f"the paper's open-loop integral cut at {horizon:g} s"
    scaling = fields.boolean(sec.get('degree_scaling', True),
                             fields.join_key(key, 'degree_scaling'))
    degrees = np.ones((len(ctx.graphs), ctx.n_agents))
    worst = -np.inf
    for m, graph in enumerate(ctx.graphs):
        if scaling:
            degrees[m] = [sum(a for _, a in graph.in_neighbours(i)) or 1.0
                          for i in range(ctx.n_agents)]
        H, followers = _follower_matrix(graph, ctx.n_agents)
        if not followers:
            continue
        mus = np.linalg.eigvals(np.diag(degrees[m, followers]) @ H)
        for mu in mus:
            worst = max(worst, float(np.linalg.eigvals(model.A - mu * B_v @ K).real.max()))
    if worst >= 0.0 and horizon is not None:
        raise ConfigError(fields.join_key(key, 'gain'), 'the team closed loop is not stable '
                          f'with the integral cut at {horizon:g} s: max Re eig(A - mu B_v K) '
                          f'= {worst:.4g} >= 0')
    if worst >= 0.0:
        raise ConfigError(fields.join_key(key, 'R'), 'the team closed loop is not stable: '
                          f'max Re eig(A - mu B_v K) = {worst:.4g} >= 0 (is every follower '
                          'reached from the leader?)')
    check = {'K': K.tolist(), 'max_real_eig': worst, 'degrees': degrees.tolist(),
             'gain': source}
    return LqrConsensusConfig(kind='lqr_consensus', gains_source='scenario', check=check,
                              K=fields.frozen(K), P=fields.frozen(P), B_v=fields.frozen(B_v),
                              degrees=fields.frozen(degrees),
                              unshared_zero=unshared)


class LqrConsensus(Controller):
    """One follower of the law ``v = -c_i K sum_j a_ij (x_i - x_j)``."""

    def __init__(self, config: LqrConsensusConfig, ctx):
        """Keep the gain and this agent's degrees."""
        self.K = np.asarray(config.K)
        self.c = np.asarray(config.degrees)[:, ctx.index]
        self.unshared_zero = config.unshared_zero
        self.payload_size = ctx.model.n
        self._zero = np.zeros(ctx.model.n)

    def payload(self, inp) -> np.ndarray:
        """Return ``x_hat - h`` (what neighbours pair their state with)."""
        return inp.x_hat - inp.h

    def command(self, inp, consensus):
        """Return the virtual input ``v_i`` (through the allocator and the faults)."""
        e = self._zero.copy()
        for a_ij, own, theirs in consensus:
            e += a_ij * (own - theirs)
        return -self.c[inp.mode] * (self.K @ e), None


METHOD = register(Method(
    kind='controller', name='lqr_consensus',
    summary='leader-following optimal consensus, Riccati gain, (l_i + d_i) scaling '
            '(seed 002 Eqs. (19)-(29), the LQR substitute of its diverging integral)',
    read=read, build=LqrConsensus,
    traits={'payload': 'x_hat - h (n entries)', 'payload_space': 'state'}))
