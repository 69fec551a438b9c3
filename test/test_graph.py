"""Tests of ft_formation.core.graph (seed 000, Sec. 2.1)."""

from ft_formation.core.graph import Graph
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order


EX1_L = [[1, 0, 0, -1], [-1, 2, 0, -1], [0, -1, 1, 0], [-1, 0, 0, 1]]
EX2_L1 = [[1, 0, 0, -1], [-1, 1, 0, 0], [0, -1, 1, 0], [0, 0, -1, 1]]
EX2_L2 = [[0, 0, 0, 0], [-1, 1, 0, 0], [-1, -1, 2, 0], [0, 0, -1, 1]]
EX2_L3 = [[0, 0, 0, 0], [-1, 2, 0, -1], [0, 0, 1, -1], [-1, 0, 0, 1]]


def _random_adjacency(draw_matrix):
    """Zero the diagonal of a drawn non-negative matrix."""
    a = np.array(draw_matrix, dtype=float)
    np.fill_diagonal(a, 0.0)
    return a


adjacencies = st.integers(1, 7).flatmap(
    lambda n: hnp.arrays(
        float, (n, n),
        elements=st.one_of(st.just(0.0), st.floats(0.0, 10.0, allow_subnormal=False))))


def _brute_roots(a):
    """Return the roots by one BFS per node (reference for Graph.roots)."""
    flow = csr_matrix(np.asarray(a).T > 0)
    n = a.shape[0]
    return [r for r in range(n)
            if breadth_first_order(flow, r, directed=True, return_predecessors=False).size
            == n]


# ------------------------------------------------------------------------ properties
@settings(max_examples=60, deadline=None)
@given(adjacencies)
def test_laplacian_rows_sum_to_zero(raw):
    """Check L = D - A: zero row sums, degrees on the diagonal."""
    a = _random_adjacency(raw)
    g = Graph(a)
    lap = g.laplacian()
    np.testing.assert_allclose(lap.sum(axis=1), 0.0, atol=1e-9)
    np.testing.assert_array_equal(np.diag(lap), a.sum(axis=1))
    off = lap - np.diag(np.diag(lap))
    assert np.all(off <= 0)


@settings(max_examples=60, deadline=None)
@given(adjacencies)
def test_roots_match_bfs_and_round_trip(raw):
    """Check roots against one BFS per node and the Laplacian round trip."""
    a = _random_adjacency(raw)
    g = Graph(a)
    assert g.roots() == _brute_roots(a)
    assert g.has_spanning_tree() == bool(_brute_roots(a))
    back = Graph.from_laplacian(g.laplacian())
    np.testing.assert_allclose(back.adjacency, a, rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(adjacencies)
def test_zero_is_eigenvalue_and_sorted(raw):
    """Check 0 is an eigenvalue and the sort by real part."""
    g = Graph(_random_adjacency(raw))
    lam = g.eigenvalues()
    assert lam.dtype.kind == 'c'
    assert np.all(np.diff(lam.real) >= -1e-12)
    assert np.min(np.abs(lam)) < 1e-6 * max(1.0, np.abs(lam).max())


# ------------------------------------------------------------------- spanning trees
@pytest.mark.parametrize('n', [1, 2, 5])
def test_directed_ring_has_spanning_tree_every_node_a_root(n):
    """Check a directed ring: spanning tree, every node a root."""
    edges = [((k + 1) % n, k, 1.0) for k in range(n)] if n > 1 else []
    g = Graph.from_edges(n, edges)
    assert g.has_spanning_tree()
    assert g.roots() == list(range(n))


def test_star_rooted_at_centre():
    """Check a broadcasting star has its centre as only root."""
    # Agent 3 (index 2) broadcasts to everyone.
    g = Graph.from_edges(5, [(i, 2, 0.5) for i in range(5) if i != 2])
    assert g.has_spanning_tree()
    assert g.roots() == [2]


def test_reversed_star_has_no_spanning_tree():
    """Check a star pointing inwards has no root."""
    # Everyone sends to agent 1 only: no single node reaches all the others.
    g = Graph.from_edges(4, [(0, j, 1.0) for j in range(1, 4)])
    assert not g.has_spanning_tree()
    assert g.roots() == []


def test_two_components_have_no_spanning_tree():
    """Check disconnected components and the empty graph have no spanning tree."""
    ring_a = [(1, 0, 1.0), (0, 1, 1.0)]
    ring_b = [(3, 2, 1.0), (2, 3, 1.0)]
    g = Graph.from_edges(4, ring_a + ring_b)
    assert not g.has_spanning_tree()
    assert g.roots() == []
    assert not Graph(np.zeros((3, 3))).has_spanning_tree()


def test_chain_root_is_head():
    """Check a chain is rooted at its head; check in-neighbours."""
    g = Graph.from_edges(4, [(1, 0, 1.0), (2, 1, 2.0), (3, 2, 3.0)])
    assert g.roots() == [0]
    assert g.in_neighbours(2) == [(1, 2.0)]
    assert g.in_neighbours(0) == []


# ----------------------------------------------------------------- paper examples
def test_seed000_example1_laplacian():
    """Check seed 000 Example 1: eigenvalues {0, 1, 2, 2}, root 1."""
    g = Graph.from_laplacian(EX1_L, name='G_bar')
    np.testing.assert_allclose(g.eigenvalues(), [0, 1, 2, 2], atol=1e-9)
    assert g.has_spanning_tree()
    # Agent 1 is the root named in the paper; agents 1 and 4 exchange information,
    # so agent 4 is a root as well.
    assert 0 in g.roots()
    assert g.roots() == [0, 3]
    assert g.in_neighbours(1) == [(0, 1.0), (3, 1.0)]
    np.testing.assert_array_equal(g.laplacian(), EX1_L)
    assert g.name == 'G_bar'


def test_seed000_example2_laplacians():
    """Check seed 000 Example 2: spectra of L1, L2 and L3."""
    lam1 = Graph.from_laplacian(EX2_L1).eigenvalues()
    np.testing.assert_allclose(lam1, [0, 1 - 1j, 1 + 1j, 2], atol=1e-9)
    for lap in (EX2_L2, EX2_L3):
        g = Graph.from_laplacian(lap)
        np.testing.assert_allclose(g.eigenvalues(), [0, 1, 1, 2], atol=1e-7)
        assert g.roots() == [0]


def test_from_edges_matches_adjacency():
    """Check the 0-based edge list constructor."""
    g = Graph.from_edges(3, [(0, 2, 1.5), (1, 0, 2.0)], name='x')
    expected = np.array([[0, 0, 1.5], [2.0, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(g.adjacency, expected)
    assert g.n == 3
    assert 'x' in repr(g)


def test_adjacency_is_read_only_copy():
    """Check the adjacency is a read-only private copy."""
    a = np.array([[0.0, 1.0], [1.0, 0.0]])
    g = Graph(a)
    a[0, 1] = 5.0
    assert g.adjacency[0, 1] == 1.0
    with pytest.raises(ValueError):
        g.adjacency[0, 1] = 3.0
    lap = g.laplacian()
    lap[0, 0] = 99.0
    assert g.laplacian()[0, 0] == 1.0


# --------------------------------------------------------------------- validation
@pytest.mark.parametrize('matrix, message', [
    (np.zeros((3, 4)), r'adjacency must be square, got shape \(3, 4\)'),
    (np.zeros(3), r'adjacency must be square, got shape \(3,\)'),
    (np.zeros((0, 0)), r'at least one agent'),
    ([[0, 1], [-1, 0]], r'adjacency has a negative weight at \(2, 1\)'),
    ([[0, 0, 0], [0, 0, 0], [0, 0, 2]], r'adjacency diagonal must be zero \(self-loop at 3\)'),
    ([[0, np.nan], [1, 0]], r'adjacency has a non-finite entry at \(1, 2\)'),
    ([[0, 1], [np.inf, 0]], r'non-finite entry at \(2, 1\)'),
    ([[0, 1j], [1, 0]], r'must be real'),
    ([['a', 'b'], ['c', 'd']], r'numeric matrix'),
    ([[0, 1], [1]], r'not a numeric matrix'),
])
def test_adjacency_validation(matrix, message):
    """Check every adjacency validation error and its message."""
    with pytest.raises(ValueError, match=message):
        Graph(matrix)


@pytest.mark.parametrize('n, edges, message', [
    (0, [], r'at least 1'),
    (2.5, [], r'must be an integer'),
    (True, [], r'at least 1'),
    (3, [(0, 1)], r'edge 1 must be a triple'),
    (3, [5], r'edge 1 must be a triple'),
    (3, [(0, 1, 1.0), (3, 1, 1.0)], r'edge 2 receiver index 3 \(agent 4\) is not an agent 1..3'),
    (3, [(0, -1, 1.0)], r'edge 1 sender index -1 \(agent 0\)'),
    (3, [(0.0, 1, 1.0)], r'edge 1 receiver must be an integer index'),
    (3, [(True, 1, 1.0)], r'edge 1 receiver must be an integer index'),
    (3, [(0, 1, 0.0)], r'edge 1 \(2 -> 1\) weight must be finite and > 0'),
    (3, [(0, 1, -2.0)], r'weight must be finite and > 0'),
    (3, [(0, 1, np.inf)], r'weight must be finite and > 0'),
    (3, [(0, 1, 'x')], r'edge 1 weight must be a number'),
    (3, [(1, 1, 1.0)], r'edge 1 is a self-loop at agent 2'),
    (3, [(0, 1, 1.0), (0, 1, 2.0)], r'edge 2 \(2 -> 1\) is listed twice'),
])
def test_from_edges_validation(n, edges, message):
    """Check every edge-list validation error and its message."""
    with pytest.raises(ValueError, match=message):
        Graph.from_edges(n, edges)


@pytest.mark.parametrize('matrix, message', [
    ([[1, -1, 0], [0, 0, 0]], r'laplacian must be square, got shape \(2, 3\)'),
    ([[-1, 1], [0, 0]], r'laplacian has a positive off-diagonal entry at \(1, 2\)'),
    ([[1, -1], [0, 0.5]], r'laplacian row 2 sums to 0.5, must be 0'),
    ([[1, -1], [-1, 1 + 1e-6]], r'laplacian row 2 sums to 1e-06'),
    ([[1, -1], [np.nan, 1]], r'laplacian has a non-finite entry at \(2, 1\)'),
])
def test_from_laplacian_validation(matrix, message):
    """Check every Laplacian validation error and its message."""
    with pytest.raises(ValueError, match=message):
        Graph.from_laplacian(matrix)


def test_from_laplacian_tolerates_rounding():
    """Check row sums within tolerance are accepted."""
    g = Graph.from_laplacian([[1, -1], [-1, 1 + 1e-12]])
    assert g.adjacency[1, 0] == 1.0


def test_in_neighbours_validation():
    """Check in_neighbours rejects a bad index."""
    g = Graph(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r'agent index 2 \(agent 3\) is not an agent 1..2'):
        g.in_neighbours(2)
    with pytest.raises(TypeError):
        g.in_neighbours(1.5)


def test_pinned_laplacian_and_leader_reach():
    """Pinning one root makes L + G nonsingular; pinning a non-root leaves some unreached."""
    from ft_formation.core.graph import leader_reaches_all, pinned_laplacian
    chain = Graph.from_edges(3, [(1, 0, 1.0), (2, 1, 1.0)])   # 0 -> 1 -> 2
    assert leader_reaches_all(chain, [1.0, 0.0, 0.0])
    assert not leader_reaches_all(chain, [0.0, 0.0, 1.0])
    eig = np.linalg.eigvals(pinned_laplacian(chain, [1.0, 0.0, 0.0]))
    assert np.all(eig.real > 0)
    eig = np.linalg.eigvals(pinned_laplacian(chain, [0.0, 0.0, 1.0]))
    assert np.min(np.abs(eig)) < 1e-12
    with pytest.raises(ValueError, match='pinning'):
        pinned_laplacian(chain, [1.0, -1.0, 0.0])
    with pytest.raises(ValueError, match='3 entries'):
        pinned_laplacian(chain, [1.0])
