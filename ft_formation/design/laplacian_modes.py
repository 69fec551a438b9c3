"""
Exact reduction of identical-agent LMIs along the modes of each graph Laplacian.

An LMI of ``N`` identical agents whose every block is ``X (x) M`` with ``X`` one of ``I_N``,
``L``, ``L^T`` or ``D = I_N - 1 1^T / N`` (``M`` small, the same for every agent) is, after
the congruence by ``U (x) I`` with ``L = U T U^*`` (``U`` unitary, first column
``1 / sqrt(N)``), an LMI whose blocks are ``T (x) M``, ``T^* (x) M``, ``I (x) M`` and
``diag(0, 1, ..., 1) (x) M``. When ``L`` is **normal** (``L L^T = L^T L``), ``T`` is
diagonal and the LMI is block-diagonal: one small LMI per eigenvalue ``lambda_k`` (a
Hermitian one for complex ``lambda_k``, written in the real form ``[[Re, -Im], [Im,
Re]]``), all sharing the same small variables. Two further exact steps:

* **consensus component**: ``lambda_1 = 0`` with ``D -> 0`` (the direction ``1``); the
  other zero eigenvalues of a disconnected graph keep ``D -> 1``;
* **convex hull**: every block is affine in ``lambda`` (the matrix of the reduced LMI is
  affine in ``(Re lambda, Im lambda)``), so the LMI holds at every point of the convex
  hull of the eigenvalues (``D -> 1``) as soon as it holds at the hull's vertices; the
  vertices are eigenvalues, so checking only them is equivalent, not a relaxation. For
  an undirected graph the hull is ``[lambda_2, lambda_max]``: two LMIs.

Modes do not need to be simultaneously diagonalisable: in the designs that use this
module each mode's LMI contains only its own Laplacian (the other modes enter through
``I_N (x) X_b``, which every ``U (x) I`` leaves unchanged), so every mode gets its own
basis. Exactness needs, besides a normal ``L``, data identical for all agents (in the
seed 000 design, the nominal effectiveness and the fault radii of Theorem 3 the same for
every agent, channel by channel); otherwise the mode keeps the full-size LMI.

References
----------
.. [1] Yu et al., Drones 2024 ("seed 000"), Eq. (16) (the error system ``I_N (x) .`` and
   ``L_sigma (x) .``) and Theorems 1-3; the one-mode decoupling is in the docstring of
   :mod:`ft_formation.design.delayed_consensus_hinf`.
.. [2] Fax & Murray, "Information flow and cooperative control of vehicle formations",
   IEEE TAC 49(9), 2004: the decomposition of identical-agent networks along the
   eigenvalues of ``L``.
.. [3] Boyd, El Ghaoui, Feron, Balakrishnan, "Linear Matrix Inequalities in System and
   Control Theory", SIAM 1994, Sec. 2.1: an LMI affine in a parameter holds on a
   polytope iff it holds at its vertices; Hermitian LMIs in real form.

"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['ModeReduction', 'reduce_mode', 'eigen_components', 'hull_vertices', 'is_normal',
           'summary']

#: Relative tolerance of the normality test and of equal eigenvalues.
TOL = 1e-9


def is_normal(lap: np.ndarray, tol: float = TOL) -> bool:
    """Return True when ``L L^T = L^T L`` (relative to the largest entry)."""
    lap = np.asarray(lap, float)
    scale = max(1.0, float(np.max(np.abs(lap))))
    return bool(np.max(np.abs(lap @ lap.T - lap.T @ lap)) <= tol * scale * scale)


def hull_vertices(points: np.ndarray, tol: float = TOL) -> list[complex]:
    """
    Return the vertices of the convex hull of complex ``points`` (``Im >= 0`` only).

    Andrew's monotone chain on ``(Re, Im)``; collinear and repeated points are dropped,
    so a real segment gives its two ends and a single point itself. The points are
    assumed closed under conjugation (eigenvalues of a real matrix), so the hull is
    symmetric and the vertices with ``Im < 0`` are the conjugates of kept ones.

    Parameters
    ----------
    points : array_like of complex
        The points (non-empty).
    tol : float
        Relative tolerance for equal points and for collinearity.

    Returns
    -------
    list of complex
        Hull vertices with ``Im >= 0``, sorted by real part.

    """
    pts = np.asarray(points, complex).ravel()
    if pts.size == 0:
        raise ValueError('hull of no points')
    scale = max(1.0, float(np.max(np.abs(pts))))
    snap = tol * scale
    # The hull is built on integer keys (the points on a grid of ``snap``), in exact
    # integer arithmetic, and the vertices returned are the original points (no rounding
    # of the eigenvalues). On the raw floats, eigenvalues on one vertical line (a
    # directed circulant's, Re equal up to 2e-15) were ordered by their rounding noise,
    # and the chain kept an interior point as the "end" of the segment.
    first: dict = {}
    for p in pts:
        first.setdefault((round(p.real / snap), round(p.imag / snap)), p)
    keys = sorted(first)
    if len(keys) <= 2:
        hull = keys
    else:
        def cross(o, a, b):
            return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        lower: list = []
        upper: list = []
        for seq, out in ((keys, lower), (keys[::-1], upper)):
            for k in seq:
                while len(out) >= 2 and cross(out[-2], out[-1], k) <= 0:
                    out.pop()
                out.append(k)
        hull = lower[:-1] + upper[:-1]
    kept = {}
    for key in hull:
        if key[1] >= 0:               # the conjugates of the others are kept ones
            z = first[key]
            kept[key] = complex(z.real, abs(z.imag)) if key[1] > 0 else complex(z.real, 0.0)
    return [kept[k] for k in sorted(kept)]


@dataclass
class ModeReduction:
    """
    How one mode's LMI is solved.

    Attributes
    ----------
    exact : bool
        The reduction applies and is exact; False: solve the full ``N``-agent LMI.
    reason : str
        Why it is exact, or why not.
    components : list of (ndarray, ndarray)
        ``(lap_k, D_k)`` replacing ``(L, D)``: ``(0, 0)`` for the consensus direction,
        ``([[lambda]], [[1]])`` for a real hull vertex, the real form ``[[Re, -Im], [Im,
        Re]]`` with ``I_2`` for a complex one. Empty when not exact.
    eigenvalues : ndarray
        All eigenvalues of ``L`` (for the record).

    """

    exact: bool
    reason: str
    components: list
    eigenvalues: np.ndarray


def eigen_components(lam: np.ndarray) -> list:
    """
    Return the components ``(lap_k, D_k)`` for the eigenvalues ``lam`` of a normal ``L``.

    The consensus direction ``(0, 0)`` first, then one per hull vertex of the other
    eigenvalues (:class:`ModeReduction`).
    """
    lam = np.asarray(lam, complex)
    comps = [(np.zeros((1, 1)), np.zeros((1, 1)))]          # 1 / sqrt(N): D -> 0
    # The consensus direction takes one zero eigenvalue; further zeros (a disconnected
    # graph) are disagreement directions with lambda = 0 and D -> 1.
    rest = lam[np.argsort(np.abs(lam))[1:]]
    if rest.size:
        for z in hull_vertices(rest):
            if z.imag == 0.0:
                comps.append((np.array([[z.real]]), np.ones((1, 1))))
            else:
                comps.append((np.array([[z.real, -z.imag], [z.imag, z.real]]), np.eye(2)))
    return comps


def reduce_mode(lap: np.ndarray, agents_identical: bool = True,
                why_not_identical: str = 'agent data differ') -> ModeReduction:
    """
    Return the exact reduction of one mode (module docstring), or why there is none.

    Parameters
    ----------
    lap : array_like (N, N)
        The mode's Laplacian (rows summing to 0).
    agents_identical : bool
        Whether every agent's data (model, fault data) is the same.
    why_not_identical : str
        The reason printed when they are not.

    Returns
    -------
    ModeReduction
        The components (exact) or the reason for the full LMI.

    """
    lap = np.asarray(lap, float)
    N = lap.shape[0]
    lam = np.linalg.eigvals(lap) if N else np.zeros(0)
    scale = max(1.0, float(np.max(np.abs(lap)))) if N else 1.0
    if not agents_identical:
        return ModeReduction(False, why_not_identical, [], lam)
    if np.max(np.abs(lap.sum(axis=1)), initial=0.0) > TOL * scale:
        return ModeReduction(False, 'rows of L do not sum to 0', [], lam)
    if not is_normal(lap):
        return ModeReduction(False, 'L is not normal (L L^T != L^T L: a directed graph that '
                             'is not balanced and circulant-like)', [], lam)
    comps = eigen_components(lam)
    kind = 'complex' if np.any(np.abs(lam.imag) > TOL * scale) else 'real'
    reason = (f'L normal (eigenvalues {kind}), identical agents: {len(comps) - 1} hull '
              f'vertices of its {max(N - 1, 0)} disagreement eigenvalues + the consensus '
              'direction')
    return ModeReduction(True, reason, comps, lam)


def summary(reductions: list, n_agents: int) -> str:
    """
    Return the one-line account of a design's reduction.

    ``reduced along N-1 Laplacian modes (exact because ...)`` when every mode is reduced,
    ``not reduced: ... (full-size LMI)`` when none is, and the split otherwise.
    """
    exact = [k for k, r in enumerate(reductions) if r.exact]
    if len(exact) == len(reductions):
        sizes = ', '.join(str(len(r.components)) for r in reductions)
        return (f'reduced along {n_agents - 1} Laplacian modes (exact because every L_sigma '
                f'is normal and the agents are identical; the LMI is affine in lambda, so '
                f"only the hull vertices of each mode's eigenvalues and the consensus "
                f'direction are solved: {sizes} small LMIs per mode and vertex)')
    if not exact:
        return f'not reduced: {reductions[0].reason} (full-size LMI)'
    full = [k + 1 for k, r in enumerate(reductions) if not r.exact]
    why = reductions[full[0] - 1].reason
    return (f'reduced along the Laplacian modes in modes {[k + 1 for k in exact]} (exact: L '
            f'normal, identical agents); not reduced in modes {full}: {why} (full-size LMI)')
