"""
Weighted communication digraphs and their Laplacians.

Conventions follow seed 000, Sec. 2.1: the graph of ``N`` agents has the weighted
adjacency matrix ``A = [a_ij]`` with ``a_ii = 0`` and ``a_ij > 0`` if and only if agent
``i`` uses agent ``j``'s information (information flows ``j -> i``). The in-degree is
``d_i = sum_j a_ij`` and the Laplacian is ``L = D - A`` with ``D = diag(d_1, ..., d_N)``.

Seed 000 Lemma 1 (under Assumption A1): if the graph has a directed spanning tree, 0 is
a simple eigenvalue of ``L`` with eigenvector ``1_N`` and every other eigenvalue has a
positive real part.

Indices in this module are 0-based; error messages number agents from 1, as users do.
"""

from __future__ import annotations

from collections.abc import Iterable
import operator

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ['Graph']

#: Absolute tolerance (scaled by the row's largest magnitude when that exceeds 1) for
#: the zero row sums of a Laplacian given to :meth:`Graph.from_laplacian`.
LAPLACIAN_ROW_SUM_TOL = 1e-9


def _as_square(matrix: ArrayLike, what: str) -> np.ndarray:
    """Convert ``matrix`` to a finite, real, square float array or raise ValueError."""
    try:
        arr = np.array(matrix)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{what} is not a numeric matrix ({exc})') from None
    if np.iscomplexobj(arr):
        raise ValueError(f'{what} must be real, got complex entries')
    if arr.dtype == object or arr.dtype.kind not in 'biuf':
        raise ValueError(f'{what} must be a numeric matrix, got dtype {arr.dtype}')
    arr = arr.astype(float)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f'{what} must be square, got shape {arr.shape}')
    if arr.shape[0] == 0:
        raise ValueError(f'{what} must have at least one agent, got shape {arr.shape}')
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = bad[0]
        raise ValueError(f'{what} has a non-finite entry at ({i + 1}, {j + 1})')
    return arr


class Graph:
    """
    Weighted directed communication graph of ``n`` agents (seed 000, Sec. 2.1).

    Parameters
    ----------
    adjacency : array_like, shape (n, n)
        Weights ``a_ij >= 0``; ``a_ij > 0`` iff agent ``i`` uses agent ``j``'s
        information. The diagonal must be zero.
    name : str, optional
        Label used in reports and error messages.

    Raises
    ------
    ValueError
        If the matrix is not square, has non-finite or negative entries, or a non-zero
        diagonal entry (self-loop). The message numbers agents from 1.

    Attributes
    ----------
    n : int
        Number of agents.
    name : str
        The label given at construction.

    """

    def __init__(self, adjacency: ArrayLike, name: str = ''):
        """Validate and store the parameters (see the class docstring)."""
        arr = _as_square(adjacency, 'adjacency')
        neg = np.argwhere(arr < 0)
        if neg.size:
            i, j = neg[0]
            raise ValueError(f'adjacency has a negative weight at ({i + 1}, {j + 1})')
        loops = np.flatnonzero(np.diag(arr) != 0)
        if loops.size:
            raise ValueError(
                f'adjacency diagonal must be zero (self-loop at {loops[0] + 1})')
        arr = arr + 0.0  # normalise -0.0 to 0.0
        arr.setflags(write=False)
        self._a = arr
        self.n = int(arr.shape[0])
        self.name = str(name)
        self._roots: list[int] | None = None

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_edges(cls, n: int, edges: Iterable[tuple[int, int, float]],
                   name: str = '') -> 'Graph':
        """
        Build a graph from a 0-based edge list.

        Parameters
        ----------
        n : int
            Number of agents, at least 1.
        edges : iterable of (int, int, float)
            Triples ``(i, j, weight)``: receiver ``i`` uses sender ``j``'s information
            with weight ``a_ij = weight > 0``. Indices are 0-based.
        name : str, optional
            Label of the graph.

        Returns
        -------
        Graph
            The graph with ``a_ij = weight`` for every listed edge, 0 elsewhere.

        Raises
        ------
        ValueError
            On a bad ``n``, a malformed triple, an index out of range, a self-loop, a
            non-positive or non-finite weight, or an edge listed twice.

        """
        try:
            n_int = operator.index(n)
        except TypeError:
            raise ValueError(f'number of agents must be an integer, got {n!r}') from None
        if isinstance(n, bool) or n_int < 1:
            raise ValueError(f'number of agents must be at least 1, got {n!r}')
        adj = np.zeros((n_int, n_int))
        seen: set[tuple[int, int]] = set()
        for k, edge in enumerate(edges, start=1):
            try:
                i_raw, j_raw, w_raw = edge
            except (TypeError, ValueError):
                raise ValueError(
                    f'edge {k} must be a triple (receiver, sender, weight), got {edge!r}'
                ) from None
            i = cls._edge_index(i_raw, k, 'receiver', n_int)
            j = cls._edge_index(j_raw, k, 'sender', n_int)
            try:
                w = float(w_raw)
            except (TypeError, ValueError):
                raise ValueError(f'edge {k} weight must be a number, got {w_raw!r}') from None
            if not np.isfinite(w) or w <= 0:
                raise ValueError(
                    f'edge {k} ({j + 1} -> {i + 1}) weight must be finite and > 0, got {w}')
            if i == j:
                raise ValueError(f'edge {k} is a self-loop at agent {i + 1}')
            if (i, j) in seen:
                raise ValueError(f'edge {k} ({j + 1} -> {i + 1}) is listed twice')
            seen.add((i, j))
            adj[i, j] = w
        return cls(adj, name=name)

    @staticmethod
    def _edge_index(value, k: int, role: str, n: int) -> int:
        """Return a validated 0-based agent index taken from edge number ``k``."""
        if isinstance(value, (bool, np.bool_)):
            raise ValueError(f'edge {k} {role} must be an integer index, got {value!r}')
        try:
            idx = operator.index(value)
        except TypeError:
            raise ValueError(
                f'edge {k} {role} must be an integer index, got {value!r}') from None
        if not 0 <= idx < n:
            raise ValueError(
                f'edge {k} {role} index {idx} (agent {idx + 1}) is not an agent 1..{n}')
        return idx

    @classmethod
    def from_laplacian(cls, L: ArrayLike, name: str = '') -> 'Graph':
        """
        Build a graph from its Laplacian ``L = D - A``.

        Parameters
        ----------
        L : array_like, shape (n, n)
            Off-diagonal entries must be ``<= 0`` and every row must sum to zero within
            ``1e-9`` (times the row's largest magnitude when that exceeds 1). The
            diagonal is implied by the row sums.
        name : str, optional
            Label of the graph.

        Returns
        -------
        Graph
            The graph with ``a_ij = -L_ij`` for ``i != j``.

        Raises
        ------
        ValueError
            If ``L`` is not a finite square matrix, has a positive off-diagonal entry
            or a row that does not sum to zero.

        """
        lap = _as_square(L, 'laplacian')
        off = lap - np.diag(np.diag(lap))
        pos = np.argwhere(off > 0)
        if pos.size:
            i, j = pos[0]
            raise ValueError(
                f'laplacian has a positive off-diagonal entry at ({i + 1}, {j + 1}): '
                f'{lap[i, j]:g}')
        sums = lap.sum(axis=1)
        scale = np.maximum(1.0, np.abs(lap).max(axis=1))
        bad = np.flatnonzero(np.abs(sums) > LAPLACIAN_ROW_SUM_TOL * scale)
        if bad.size:
            r = bad[0]
            raise ValueError(f'laplacian row {r + 1} sums to {sums[r]:.3g}, must be 0')
        return cls(-off, name=name)

    # -------------------------------------------------------------------- accessors
    @property
    def adjacency(self) -> np.ndarray:
        """Return the adjacency matrix as a read-only array."""
        return self._a

    def laplacian(self) -> np.ndarray:
        """Return the Laplacian ``L = D - A`` (seed 000, Sec. 2.1) as a new array."""
        return np.diag(self._a.sum(axis=1)) - self._a

    def in_neighbours(self, i: int) -> list[tuple[int, float]]:
        """
        Return the agents whose information agent ``i`` uses.

        Parameters
        ----------
        i : int
            0-based agent index.

        Returns
        -------
        list of (int, float)
            Pairs ``(j, a_ij)`` with ``a_ij > 0``, in increasing ``j``.

        """
        idx = operator.index(i)
        if not 0 <= idx < self.n:
            raise ValueError(f'agent index {idx} (agent {idx + 1}) is not an agent 1..{self.n}')
        row = self._a[idx]
        return [(int(j), float(row[j])) for j in np.flatnonzero(row > 0)]

    def roots(self) -> list[int]:
        """
        Return the nodes from which every node is reachable along information flow.

        Information flows ``j -> i`` when ``a_ij > 0``. The roots are the nodes of the
        unique strongly connected component that receives no information from outside
        it, when there is exactly one such component; otherwise there are none.

        Returns
        -------
        list of int
            0-based indices, sorted; empty if the graph has no directed spanning tree.

        """
        if self._roots is None:
            self._roots = self._compute_roots()
        return list(self._roots)

    def _compute_roots(self) -> list[int]:
        """Find the roots through the condensation of the strong components."""
        # csgraph follows edges M[u, v] from u to v; information flows j -> i, so M = A^T.
        flow = csr_matrix(self._a.T > 0)
        n_comp, labels = connected_components(flow, directed=True, connection='strong')
        senders, receivers = flow.nonzero()
        fed = np.zeros(n_comp, dtype=bool)
        cross = labels[senders] != labels[receivers]
        fed[labels[receivers[cross]]] = True
        sources = np.flatnonzero(~fed)
        if sources.size != 1:
            return []
        return [int(v) for v in np.flatnonzero(labels == sources[0])]

    def has_spanning_tree(self) -> bool:
        """
        Return whether the graph contains a directed spanning tree.

        True iff some root reaches every agent following information flow ``j -> i``
        (seed 000, Assumption A1).
        """
        return bool(self.roots())

    def eigenvalues(self) -> np.ndarray:
        """
        Return the Laplacian eigenvalues sorted by real part, then imaginary part.

        Returns
        -------
        numpy.ndarray of complex, shape (n,)
            Always complex dtype, so the result type does not depend on the graph.

        """
        lam = np.linalg.eigvals(self.laplacian()).astype(complex)
        order = np.lexsort((lam.imag, lam.real))
        return lam[order]

    def __repr__(self) -> str:
        """Return a short description with the name, size and edge count."""
        edges = int(np.count_nonzero(self._a))
        return f'Graph(name={self.name!r}, n={self.n}, edges={edges})'


def pinned_laplacian(graph: Graph, pinning: ArrayLike) -> np.ndarray:
    """
    Return ``L + diag(g)``: the Laplacian with leader pinning gains.

    Parameters
    ----------
    graph : Graph
        The followers' communication graph.
    pinning : array_like, shape (N,)
        ``g_i > 0`` iff follower i receives the leader's information (leader-follower
        form used by seed 001; seed 000 has no pinned leader, r(t) being known to all).

    Returns
    -------
    ndarray, shape (N, N)

    """
    g = np.asarray(pinning, dtype=float)
    if g.shape != (graph.n,):
        raise ValueError(f'pinning must have {graph.n} entries, got shape {g.shape}')
    if not np.all(np.isfinite(g)) or np.any(g < 0.0):
        raise ValueError('pinning gains must be finite and non-negative')
    return graph.laplacian() + np.diag(g)


def leader_reaches_all(graph: Graph, pinning: ArrayLike) -> bool:
    """
    Return True if the leader's information reaches every follower.

    True iff the graph augmented with a leader node (edges leader -> i where g_i > 0)
    has a directed spanning tree rooted at the leader; then ``L + diag(g)`` is
    nonsingular with all eigenvalues in the open right half-plane.
    """
    pinned_laplacian(graph, pinning)  # validates
    n = graph.n
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n] = graph.adjacency
    augmented[:n, n] = np.asarray(pinning, dtype=float)
    return n in Graph(augmented).roots()
