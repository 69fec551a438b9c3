"""
Default gain design and the closed-loop check of the delay-free error system.

Error system (seed 000, Eq. (16), with ``tau = 0``, ``Delta A = 0``, ``w = 0``)::

    e' = [ I_N (x) A - (I_N (x) B) F (I_N (x) K_a1) - (I_N (x) B) F (L_a (x) K_a2) ] e

``F`` is the ``(N q, N q)`` diagonal fault-effectiveness matrix (agent-major: entry
``i q + j`` is agent ``i``'s channel ``j``, 0-based).

Default design (:func:`design_default_gains`) and its argument
--------------------------------------------------------------
``K1 = kappa R^-1 B^T P`` with ``P`` the stabilising solution of the LQR Riccati
equation ``A^T P + P A - P B R^-1 B^T P + Q = 0`` (``Q = q_weight I``,
``R = r_weight I``), ``kappa = max(1, 1 / rho_min)`` where ``rho_min`` is the smallest
effectiveness designed for, and ``K_a2 = c_a K1`` with ``c_a = coupling >= 0``.

*Decoupling.* If every agent's channels share one effectiveness ``rho_i`` (``F = D (x)
I_q``, ``D = diag(rho_i)``), the closed loop is ``I (x) A - (D (I + c L)) (x) (B K1)``
and, in a (Jordan/Schur) basis of ``M = D (I + c L)``, it is block triangular with
diagonal blocks ``A - mu_k B K1``, ``mu_k`` the eigenvalues of ``M``.

*Where the mu_k lie.* Row ``i`` of ``M`` has diagonal ``rho_i (1 + c d_i)`` and
off-diagonal absolute row sum ``rho_i c d_i``, so by Gershgorin every ``mu_k``, real or
complex, has ``Re mu_k >= min_i rho_i``. (For uniform ``F = rho I`` simply
``mu_k = rho (1 + c lambda_k)`` and ``Re lambda_k(L) >= 0``.)

*Why A - mu B K_lqr is Hurwitz for complex mu with Re mu >= 1/2.* With ``K_lqr = R^-1
B^T P`` and ``A_mu = A - mu B K_lqr``: ``A_mu^H P + P A_mu = -Q - (2 Re mu - 1)
K_lqr^T R K_lqr < 0``, and ``P > 0``, so ``A_mu`` is Hurwitz (Lyapunov, valid for complex
matrices). This is LQR's gain-reduction margin of 1/2; the Lyapunov form shows it holds
for complex ``mu`` too, not only on the real axis, because ``mu`` is a scalar.

*Conclusion.* With ``K1 = kappa K_lqr`` the blocks are ``A - (kappa mu_k) B K_lqr`` and
``Re(kappa mu_k) >= kappa rho_min >= 1``: at the weakest vertex the loop still has at
least the nominal LQR gain, hence the LQR margins, for every Laplacian with
non-negative weights and every ``c >= 0``. What is *not* covered, and is therefore
verified numerically by :func:`check_gains` (the design calls it): per-channel
effectiveness that differs within one agent on a plant whose channels are coupled,
and anything with delay or switching. Per-mode Hurwitz stability of the delay-free
error system is necessary, not sufficient, for stability under semi-Markov switching
and delays; seed 000's sufficient conditions are its LMIs (Theorems 1-3), not
implemented here.

Departure from seed 000: the paper obtains ``K_a1, K_a2`` from its LMIs; this default
is an LQR design meant as a verified, dependable starting point.
"""

from __future__ import annotations

from typing import Any, Sequence

from ft_formation.core.errors import GainError
from ft_formation.core.plant import as_matrix
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg


__all__ = ['design_default_gains', 'check_gains', 'closed_loop_matrix', 'lqr_gain']


def _model(A: ArrayLike, B: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    a = as_matrix(A, 'A')
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f'A must be square, got shape {a.shape}')
    return a, as_matrix(B, 'B', rows=n)


def _laplacians(laplacians: Sequence[ArrayLike]) -> list[np.ndarray]:
    if isinstance(laplacians, np.ndarray) and laplacians.ndim == 2:
        laplacians = [laplacians]
    mats = []
    size = None
    for k, lap in enumerate(laplacians):
        name = f'laplacians[mode {k + 1}]'
        mat = as_matrix(lap, name)
        if mat.shape[0] != mat.shape[1]:
            raise ValueError(f'{name} must be square, got shape {mat.shape}')
        if size is None:
            size = mat.shape[0]
        elif mat.shape[0] != size:
            raise ValueError(f'{name} is {mat.shape[0]}x{mat.shape[0]} but mode 1 is '
                             f'{size}x{size}')
        off = mat - np.diag(np.diag(mat))
        if np.any(off > 1e-12):
            raise ValueError(f'{name} has a positive off-diagonal entry; a Laplacian has '
                             f'-a_ij <= 0 off the diagonal')
        if np.max(np.abs(mat.sum(axis=1))) > 1e-9 * max(1.0, np.max(np.abs(mat))):
            raise ValueError(f'{name} rows must sum to zero (L = D - A)')
        mats.append(mat)
    if not mats:
        raise ValueError('laplacians must contain at least one mode')
    return mats


def _is_scalar(value: Any) -> bool:
    return np.isscalar(value) or (isinstance(value, np.ndarray) and value.ndim == 0)


def _vertex(vertex: Any, nq: int, k: int) -> np.ndarray:
    vec = np.asarray(vertex, float).reshape(-1)
    if vec.size == 1:
        vec = np.full(nq, float(vec[0]))
    if vec.size != nq:
        raise ValueError(f'effectiveness vertex {k + 1} must be a scalar or have N*q = {nq} '
                         f'entries, got {vec.size}')
    if not np.all(np.isfinite(vec)) or np.any(vec < 0.0):
        raise ValueError(f'effectiveness vertex {k + 1} must be finite and >= 0, got {vec}')
    return vec


def _describe(vertex: Any) -> str:
    vec = np.asarray(vertex, float).reshape(-1)
    if vec.size == 1 or np.all(vec == vec[0]):
        return f'{vec[0]:g} (all channels)'
    return '[' + ', '.join(f'{v:g}' for v in vec) + ']'


def closed_loop_matrix(A: np.ndarray, B: np.ndarray, K1: np.ndarray, K2: np.ndarray,
                       L: np.ndarray, effectiveness: np.ndarray) -> np.ndarray:
    """
    Return the ``(N n, N n)`` delay-free error-system matrix of seed 000, Eq. (16).

    ``I (x) A - (I (x) B) F (I (x) K1) - (I (x) B) F (L (x) K2)``,
    ``F = diag(effectiveness)``.

    Parameters
    ----------
    A, B, K1, K2, L : numpy.ndarray
        ``(n, n)``, ``(n, q)``, ``(q, n)``, ``(q, n)``, ``(N, N)``.
    effectiveness : numpy.ndarray
        ``(N q,)`` diagonal of ``F`` (agent-major).

    Returns
    -------
    numpy.ndarray
        The closed-loop matrix.

    """
    N = L.shape[0]
    eye = np.eye(N)
    bf = np.kron(eye, B) * effectiveness[None, :]
    return np.kron(eye, A) - bf @ (np.kron(eye, K1) + np.kron(L, K2))


def check_gains(A: ArrayLike, B: ArrayLike, K1s: Sequence[ArrayLike],
                K2s: Sequence[ArrayLike], laplacians: Sequence[ArrayLike],
                effectiveness_vertices: Sequence[Any], margin: float = 1e-6) -> dict:
    """
    Check that every mode's delay-free error system is Hurwitz at every fault vertex.

    For each mode ``a`` and each vertex, compute the largest real part of the
    eigenvalues of the full closed-loop matrix of seed 000, Eq. (16) with ``tau = 0``
    (:func:`closed_loop_matrix`).

    Parameters
    ----------
    A, B : array_like
        ``(n, n)``, ``(n, q)`` agent matrices.
    K1s, K2s : sequence of array_like
        One ``(q, n)`` matrix per mode.
    laplacians : sequence of array_like
        One ``(N, N)`` Laplacian per mode.
    effectiveness_vertices : sequence
        Fault-effectiveness vertices: each a scalar (all channels of all agents) or a
        vector of ``N q`` entries (agent-major).
    margin : float
        Required stability margin: fail if ``max Re(eig) >= -margin``.

    Returns
    -------
    dict
        ``modes``: list of ``{'mode': a (1-based), 'max_real_part': [one per vertex]}``;
        ``worst``: the largest value found; ``worst_mode`` (1-based); ``worst_vertex``
        (1-based); ``margin``; ``n_agents``.

    Raises
    ------
    ValueError
        Bad shapes (named ``K1[mode 2]`` etc.) or inconsistent numbers of modes.
    GainError
        ``'mode 2: closed loop max Re(eig) = 0.13 >= -1e-06 with effectiveness ...'``
        for the first failing mode and vertex.

    """
    a, b = _model(A, B)
    n, q = b.shape
    laps = _laplacians(laplacians)
    s = len(laps)
    if len(K1s) != s or len(K2s) != s:
        raise ValueError(f'need one K1 and one K2 per mode: {s} Laplacians, '
                         f'{len(K1s)} K1, {len(K2s)} K2')
    k1 = [as_matrix(k, f'K1[mode {i + 1}]', rows=q, cols=n) for i, k in enumerate(K1s)]
    k2 = [as_matrix(k, f'K2[mode {i + 1}]', rows=q, cols=n) for i, k in enumerate(K2s)]
    N = laps[0].shape[0]
    if _is_scalar(effectiveness_vertices):
        effectiveness_vertices = [effectiveness_vertices]
    verts = [_vertex(v, N * q, i) for i, v in enumerate(effectiveness_vertices)]
    if not verts:
        raise ValueError('effectiveness_vertices must contain at least one vertex')
    modes = []
    failures = []
    worst = (-np.inf, 0, 0)
    for m in range(s):
        values = []
        for v_idx, vert in enumerate(verts):
            mat = closed_loop_matrix(a, b, k1[m], k2[m], laps[m], vert)
            val = float(np.max(np.linalg.eigvals(mat).real))
            values.append(val)
            if val > worst[0]:
                worst = (val, m + 1, v_idx + 1)
            if not val < -margin:
                failures.append((m, v_idx, val))
        modes.append({'mode': m + 1, 'max_real_part': values})
    if failures:
        m, v_idx, val = failures[0]
        more = f' (and {len(failures) - 1} more mode/vertex pairs)' if len(failures) > 1 else ''
        raise GainError(f'mode {m + 1}: closed loop max Re(eig) = {val:.4g} >= {-margin:.3g} '
                        f'with effectiveness {_describe(effectiveness_vertices[v_idx])}'
                        f'{more}')
    return {'modes': modes, 'worst': worst[0], 'worst_mode': worst[1],
            'worst_vertex': worst[2], 'margin': float(margin), 'n_agents': N}


def lqr_gain(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> np.ndarray:
    """
    Return the continuous LQR gain ``R^-1 B^T P`` (``scipy.linalg.solve_continuous_are``).

    Raises
    ------
    GainError
        If the Riccati equation has no stabilising solution (e.g. ``(A, B)`` not
        stabilisable).

    """
    a, b = _model(A, B)
    try:
        P = scipy.linalg.solve_continuous_are(a, b, np.asarray(Q, float), np.asarray(R, float))
    except (np.linalg.LinAlgError, ValueError) as exc:
        msg = ' '.join(str(exc).split())
        raise GainError(f'LQR Riccati equation has no stabilising solution: {msg}') from None
    gain = np.linalg.solve(np.asarray(R, float), b.T @ P)
    # Round-off of the Riccati solver leaves ~1e-16 cross terms between decoupled
    # channels; zero them so structured plants get structured gains.
    gain[np.abs(gain) < 1e-12 * max(1.0, float(np.max(np.abs(gain))))] = 0.0
    return gain


def design_default_gains(A: ArrayLike, B: ArrayLike, laplacians: Sequence[ArrayLike],
                         effectiveness: Sequence[Any] = (1.0,), q_weight: float = 1.0,
                         r_weight: float = 1.0, coupling: float | Sequence[float] = 0.2
                         ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """
    Design ``K1 = kappa K_lqr`` and ``K_a2 = c_a K1`` and verify them with :func:`check_gains`.

    See the module docstring for the argument: for per-agent uniform effectiveness
    ``>= rho_min`` the design is stable for every Laplacian with non-negative weights
    and every ``c >= 0`` (delay-free); the remaining cases are verified numerically.

    Parameters
    ----------
    A, B : array_like
        ``(n, n)``, ``(n, q)`` agent matrices.
    laplacians : sequence of array_like
        One ``(N, N)`` Laplacian per mode.
    effectiveness : sequence
        Effectiveness vertices to design for and to verify (scalars or ``N q`` vectors,
        entries > 0). ``rho_min`` is their smallest entry. Default ``(1.0,)`` (no fault).
    q_weight, r_weight : float
        ``Q = q_weight I_n``, ``R = r_weight I_q``, both > 0.
    coupling : float or sequence of float
        ``c_a >= 0``, one for all modes or one per mode.

    Returns
    -------
    K1s, K2s : list of numpy.ndarray
        One ``(q, n)`` matrix per mode (``K1`` is the same for all modes).

    Raises
    ------
    ValueError
        Bad arguments.
    GainError
        If the LQR problem is unsolvable or the verification fails.

    """
    a, b = _model(A, B)
    n, q = b.shape
    laps = _laplacians(laplacians)
    s = len(laps)
    N = laps[0].shape[0]
    for name, val in (('q_weight', q_weight), ('r_weight', r_weight)):
        if not np.isfinite(val) or val <= 0.0:
            raise ValueError(f'{name} must be finite and > 0, got {val}')
    if _is_scalar(effectiveness):
        effectiveness = [effectiveness]
    verts = [_vertex(v, N * q, i) for i, v in enumerate(effectiveness)]
    if not verts:
        raise ValueError('effectiveness must contain at least one vertex')
    rho_min = min(float(np.min(v)) for v in verts)
    if rho_min <= 0.0:
        raise ValueError('effectiveness entries must be > 0 for a design (an outage '
                         'cannot be compensated by gain)')
    cs = np.asarray(coupling, float).reshape(-1)
    if cs.size == 1:
        cs = np.full(s, float(cs[0]))
    if cs.size != s:
        raise ValueError(f'coupling must be a scalar or have one entry per mode ({s}), '
                         f'got {cs.size}')
    if not np.all(np.isfinite(cs)) or np.any(cs < 0.0):
        raise ValueError(f'coupling must be finite and >= 0, got {cs}')
    kappa = max(1.0, 1.0 / rho_min)
    k_lqr = lqr_gain(a, b, q_weight * np.eye(n), r_weight * np.eye(q))
    k1 = kappa * k_lqr
    K1s = [k1.copy() for _ in range(s)]
    K2s = [c * k1 for c in cs]
    check_gains(a, b, K1s, K2s, laps, effectiveness)
    return K1s, K2s
