"""
Rightmost characteristic roots of ``x' = A_0 x + A_1 x(t - tau)`` (independent of any LMI).

The roots of ``det(s I - A_0 - A_1 exp(-s tau)) = 0`` are the eigenvalues of the
infinitesimal generator of the solution operator on ``C([-tau, 0], R^n)``. The generator
is discretised by Chebyshev collocation (pseudospectral differentiation on the ``M + 1``
Chebyshev extremal points of ``[-tau, 0]``; the row at ``theta = 0`` carries the
dynamics ``A_0 phi(0) + A_1 phi(-tau)``); its eigenvalues converge to the rightmost roots
at a spectral rate in ``M``. Each approximate root is then refined by Newton's method on
``det Delta(s)`` (``d/ds log det Delta = tr(Delta^-1 Delta')``,
``Delta' = I + tau A_1 exp(-s tau)``), and the residual ``sigma_min(Delta(s))`` is
reported. ``test/test_delay_roots.py`` checks the method against the closed form of the
scalar case, ``s_k = a + W_k(b tau exp(-a tau)) / tau`` (Lambert W).

Also here: the two closed loops of seed 001 whose stability the roots decide, the
observer error system (14)-(15) and the FTC closed loop (36)-(37).

References
----------
Breda, Maset and Vermiglio, "Pseudospectral differencing methods for characteristic
roots of delay differential equations", SIAM J. Sci. Comput. 27(2), 2005 (the
discretised generator). Trefethen, Spectral Methods in MATLAB, SIAM 2000, Ch. 6 (the
Chebyshev differentiation matrix). Asl and Ulsoy, J. Dyn. Sys. Meas. Control 125, 2003
(roots of the scalar case by the Lambert W function). Seed 001 (J. Control Sci. Eng.
2022, NSFC 61973278): Eqs. (14)-(15) and (36)-(37).

"""

from __future__ import annotations

import numpy as np

__all__ = ['chebyshev_differentiation', 'ftc_closed_loop', 'observer_error_system',
           'rightmost_roots', 'spectral_abscissa']


def chebyshev_differentiation(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(D, x)``: the differentiation matrix on ``x_j = cos(j pi / m)``, j = 0..m."""
    if m == 0:
        return np.zeros((1, 1)), np.ones(1)
    x = np.cos(np.pi * np.arange(m + 1) / m)
    c = np.ones(m + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(m + 1)
    dx = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dx + np.eye(m + 1))
    D -= np.diag(D.sum(axis=1))        # negative sum trick: rows of D sum to zero
    return D, x


def _generator(A0: np.ndarray, A1: np.ndarray, tau: float, m: int) -> np.ndarray:
    n = A0.shape[0]
    D, _ = chebyshev_differentiation(m)
    D = D * (2.0 / tau)                # x in [-1, 1] -> theta = tau (x - 1) / 2
    G = np.kron(D, np.eye(n))
    G[:n, :] = 0.0
    G[:n, :n] = A0                     # theta = 0 (x = 1) is node 0
    G[:n, m * n:] = A1                 # theta = -tau (x = -1) is node m
    return G


def _newton(A0, A1, tau, s, steps: int = 30) -> tuple[complex, float]:
    n = A0.shape[0]
    eye = np.eye(n)
    for _ in range(steps):
        ex = np.exp(-s * tau)
        delta = s * eye - A0 - A1 * ex
        try:
            step = 1.0 / np.trace(np.linalg.solve(delta, eye + tau * A1 * ex))
        except np.linalg.LinAlgError:
            break
        s = s - step
        if abs(step) < 1e-13 * max(1.0, abs(s)):
            break
    delta = s * eye - A0 - A1 * np.exp(-s * tau)
    return complex(s), float(np.linalg.svd(delta, compute_uv=False)[-1])


def rightmost_roots(A0, A1, tau: float, count: int = 6, m: int = 40,
                    refine: bool = True) -> list[dict]:
    """
    Return the ``count`` rightmost characteristic roots, rightmost first.

    Parameters
    ----------
    A0, A1 : array_like
        ``(n, n)`` matrices of ``x' = A_0 x + A_1 x(t - tau)``.
    tau : float
        The delay (> 0).
    count : int
        How many roots (complex pairs count twice).
    m : int
        Chebyshev degree (``m + 1`` nodes).
    refine : bool
        Newton-refine each collocation eigenvalue (default); False returns them raw.

    Returns
    -------
    list of dict
        ``{'root': complex, 'residual': sigma_min(Delta(root)), 'collocation': complex}``.

    """
    A0 = np.atleast_2d(np.asarray(A0, dtype=float))
    A1 = np.atleast_2d(np.asarray(A1, dtype=float))
    values = np.linalg.eigvals(_generator(A0, A1, float(tau), int(m)))
    values = values[np.argsort(-values.real)]
    out, seen = [], []
    for guess in values[:max(3 * count, count + 4)]:
        root, residual = _newton(A0, A1, float(tau), complex(guess), 30 if refine else 0)
        if any(abs(root - other) < 1e-7 * max(1.0, abs(root)) for other in seen):
            continue
        seen.append(root)
        out.append({'root': root, 'residual': residual, 'collocation': complex(guess)})
    out.sort(key=lambda r: -r['root'].real)
    return out[:count]


def spectral_abscissa(A0, A1, tau: float, m: int = 14) -> float:
    """
    Return the largest real part of the collocation eigenvalues (no Newton refinement).

    The cheap figure a search over gains evaluates many times (``m`` small); its
    rightmost value converges to the rightmost root's real part as ``m`` grows
    (:func:`rightmost_roots` refines and reports the roots themselves).
    """
    A0 = np.atleast_2d(np.asarray(A0, dtype=float))
    A1 = np.atleast_2d(np.asarray(A1, dtype=float))
    return float(np.linalg.eigvals(_generator(A0, A1, float(tau), int(m))).real.max())


def observer_error_system(A, A_d, E, C, H, A_f, B_f, C_f, D_f) -> tuple[np.ndarray, ...]:
    """
    Return ``(calA, calA_d)`` of the observer error system, seed 001 Eqs. (14)-(15).

    ``zeta = [e_x; x_f]`` stacked over the N followers, ``H = L + G``.
    """
    N = H.shape[0]
    eye = np.eye(N)
    top = np.hstack([np.kron(eye, A) - np.kron(H, E @ D_f @ C), -np.kron(eye, E @ C_f)])
    bottom = np.hstack([np.kron(H, B_f @ C), np.kron(eye, A_f)])
    calA = np.vstack([top, bottom])
    n = np.asarray(A).shape[0]
    calA_d = np.zeros_like(calA)
    calA_d[:N * n, :N * n] = np.kron(eye, A_d)
    return calA, calA_d


def ftc_closed_loop(A, A_d, B, C, H, A_k, B_k, C_k, D_k) -> tuple[np.ndarray, ...]:
    """
    Return ``(calA_c, calA_dc)`` of the FTC closed loop, seed 001 Eqs. (36)-(37).

    ``S = [e; psi]`` stacked over the N followers, ``H = L + G``.
    """
    N = H.shape[0]
    eye = np.eye(N)
    top = np.hstack([np.kron(eye, A) + np.kron(H, B @ D_k @ C), np.kron(eye, B @ C_k)])
    bottom = np.hstack([np.kron(H, B_k @ C), np.kron(eye, A_k)])
    calA = np.vstack([top, bottom])
    n = np.asarray(A).shape[0]
    calA_d = np.zeros_like(calA)
    calA_d[:N * n, :N * n] = np.kron(eye, A_d)
    return calA, calA_d
