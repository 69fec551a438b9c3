"""Tests of the exact Laplacian-mode reduction (design/laplacian_modes.py) in seed 000's design."""

from ft_formation.design import delayed_consensus_hinf as s0
from ft_formation.design import laplacian_modes as lm
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import scipy.optimize

A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
B2 = np.array([[0.0], [1.0]])
L_EX1 = np.array([[1.0, 0, 0, -1], [-1, 2, 0, -1], [0, -1, 1, 0], [-1, 0, 0, 1]])
CLARABEL = (s0.CLARABEL_OPTS,)


def ring(N, hops=(1,), directed=False, weight=1.0):
    """Return the Laplacian of a (directed) ring with the given hops (circulant: normal)."""
    adj = np.zeros((N, N))
    for i in range(N):
        for h in hops:
            adj[i, (i - h) % N] = weight
            if not directed:
                adj[i, (i + h) % N] = weight
    return np.diag(adj.sum(axis=1)) - adj


def uniform_fault(N, q=1):
    specs = [{'type': 'failure_distribution', 'agent': i + 1, 'channel': c + 1,
              'rho_min': 0.65, 'rho_tilde': 0.8, 'rho_max': 0.9, 'serious_prob': 0.3}
             for i in range(N) for c in range(q)]
    return s0.remark5_fault(specs, N, q)


def problem(laps, **kw):
    N = laps[0].shape[0]
    data = {'A': A2, 'B': B2, 'C': np.eye(2), 'H': np.array([[1.0, 0.0]]),
            'laplacians': laps, 'tau_bar': 0.2, 'mu_bar': 0.1, 'gamma': 10.0, 'c4': 0.6,
            'deltas': (0.25, 0.25, 0.25), 'fault': uniform_fault(N)}
    data.update(kw)
    return s0.DelayedConsensusProblem(**data)


def random_values(p, rng):
    """Random numeric values of every decision variable (as in the numpy re-check)."""
    def sym(n):
        m = rng.standard_normal((n, n))
        return m + m.T
    n, q = p.n, p.q
    return {'X': [sym(n) for _ in range(p.n_modes)],
            'K1h': [rng.standard_normal((q, n)) for _ in range(p.n_modes)],
            'K2h': [rng.standard_normal((q, n)) for _ in range(p.n_modes)],
            'Q': sym(n), 'R1': sym(n), 'R2': sym(n), 'S': rng.standard_normal((n, n)),
            'g2': 2.0, 'd1': 0.3, 'd2': 0.4, 'd3': 0.5}


def worst_eigs(lmis):
    """Return ``{Psi name: largest eigenvalue}``, components folded into their LMI."""
    out = {}
    for name, mat, sense in lmis:
        if sense == '<':
            key = name.split('[component')[0]
            val = float(np.linalg.eigvalsh(0.5 * (mat + mat.T)).max())
            out[key] = max(out.get(key, -np.inf), val)
    return out


def _identity_gap(p, theorem, seed):
    """Largest |lambda_max(full Psi) - max over components| at random variable values."""
    vals = random_values(p, np.random.default_rng(seed))
    full = worst_eigs(s0.lmi_matrices(p, theorem, vals, 'numpy'))
    red = [lm.reduce_mode(lap, True) for lap in p.laplacians]
    for r in red:
        if not r.exact:
            # Force the components of the eigenvalues anyway (what an inexact
            # reduction would solve), for the companion test.
            r.components = lm.eigen_components(r.eigenvalues)
            r.exact = True
    small = worst_eigs(s0.lmi_matrices(p, theorem, vals, 'numpy', reduction=red))
    assert full.keys() == small.keys()
    return max(abs(full[k] - small[k]) / max(1.0, abs(full[k])) for k in full)


@settings(max_examples=15, deadline=None)
@given(N=st.integers(3, 7), hops=st.sets(st.integers(1, 3), min_size=1, max_size=2),
       directed=st.booleans(), weight=st.floats(0.2, 3.0), seed=st.integers(0, 2 ** 16),
       theorem=st.sampled_from([2, 3]))
def test_largest_eigenvalue_of_full_lmi_equals_that_of_the_components(
        N, hops, directed, weight, seed, theorem):
    # Exactness as an identity: for a normal L the full LMI is unitarily block-diagonal,
    # and an affine LMI's largest eigenvalue is convex in lambda, so its maximum over the
    # eigenvalues is attained at a hull vertex (or the consensus direction).
    laps = [ring(N, sorted(hops), directed, weight), ring(N)]
    p = problem(laps, E=0.2 * np.eye(2), G_a=0.3 * np.eye(2),
                rates_low=np.array([[0.0, 0.2], [0.5, 0.0]]),
                rates_high=np.array([[0.0, 0.8], [1.1, 0.0]]))
    assert lm.reduce_mode(laps[0]).exact
    assert _identity_gap(p, theorem, seed) < 1e-9


def test_directed_circulant_with_eigenvalues_on_a_vertical_line():
    # Found by the test above: a directed circulant (N = 5, 1- and 2-hop links) has its
    # four nonzero eigenvalues on the line Re = 3.59375, equal only up to 2e-15. The hull
    # was built on the raw floats, which that noise ordered, and kept the interior pair
    # 3.59 +- 0.52i as the segment's end: its components missed the full LMI's largest
    # eigenvalue by 0.07-0.78. The hull is now built on the snapped (integer) points.
    lap = ring(5, [1, 2], True, 1.4375)
    lam = np.linalg.eigvals(lap)
    assert lm.is_normal(lap) and np.ptp(lam[np.abs(lam) > 1e-9].real) < 1e-12
    reduction = lm.reduce_mode(lap)
    assert reduction.exact and 'complex' in reduction.reason
    ends = list(lm.hull_vertices(lam[np.abs(lam) > 1e-9]))
    assert len(ends) == 1 and ends[0].imag == pytest.approx(np.abs(lam.imag).max())
    p = problem([lap, ring(5)], E=0.2 * np.eye(2), G_a=0.3 * np.eye(2),
                rates_low=np.array([[0.0, 0.2], [0.5, 0.0]]),
                rates_high=np.array([[0.0, 0.8], [1.1, 0.0]]))
    assert max(_identity_gap(p, 3, seed) for seed in range(4)) < 1e-9


def test_vertical_segment_with_rounding_noise_keeps_its_ends():
    # Companion of the above on the hull alone: four points on Re = 1 whose real parts
    # differ in the last bits, the interior pair with the larger ones.
    x = 1.0 + 2.0 ** -50
    pts = np.array([x + 0.5j, x - 0.5j, 1.0 + 2j, 1.0 - 2j])
    assert lm.hull_vertices(pts) == [1.0 + 2j]


def test_identity_fails_for_a_non_normal_laplacian():
    # Companion: solving along the eigenvalues of a non-normal L (Example 1's graph) is
    # not the full LMI, so the identity above must break.
    p = problem([L_EX1])
    assert not lm.is_normal(L_EX1)
    assert max(_identity_gap(p, 1, seed) for seed in range(3)) > 1e-3


def test_reduced_and_full_designs_agree_on_feasibility_and_gamma():
    # Two undirected modes (real eigenvalues), then a directed ring (complex ones).
    for laps in ([ring(3, weight=2.0), ring(3)], [ring(4, [1], True, 1.5), ring(4)]):
        p = problem(laps, fault=None, deltas=(None, None, None))
        base = s0.design(p, 1, solvers=CLARABEL)
        assert base.feasible, base.reason
        assert base.sizes['laplacian_reduction'].startswith('reduced along')
        gains = (base.K1s, base.K2s)
        gammas = []
        for reduce in (True, False):
            res = s0.design(p, 1, solvers=CLARABEL, free_gamma=True, fixed_gains=gains,
                            reduce_modes=reduce)
            assert res.feasible, res.reason
            gammas.append(np.sqrt(res.values['g2']) / p.c4)
        # The same gains: the smallest certified gamma is attained; both problems give it
        # to the solver's tolerance.
        assert gammas[0] == pytest.approx(gammas[1], rel=1e-4)
        # Both refuse a level below it.
        for reduce in (True, False):
            low = s0.design(p.with_(gamma=0.9 * min(gammas)), 1, solvers=CLARABEL,
                            fixed_gains=gains, reduce_modes=reduce)
            assert not low.feasible


def test_exactness_conditions_and_the_output_line():
    assert lm.reduce_mode(ring(6), True).exact
    comps = lm.reduce_mode(ring(6), True).components
    # Undirected ring: consensus direction, lambda_2 = 1 and lambda_max = 4.
    assert [float(c[0][0, 0]) for c in comps] == pytest.approx([0.0, 1.0, 4.0])
    odd = lm.reduce_mode(L_EX1, True)
    assert not odd.exact and 'not normal' in odd.reason
    assert not lm.reduce_mode(ring(4), False, 'faults differ').exact
    bad_rows = ring(4) + np.eye(4)
    assert 'sum to 0' in lm.reduce_mode(bad_rows, True).reason
    fault = uniform_fault(4)
    fault['nominal'][2] = 0.5                       # agent 3 differs
    p = problem([ring(4)], fault=fault)
    line = lm.summary(s0.mode_reductions(p, 3), 4)
    assert line.startswith('not reduced:') and line.endswith('(full-size LMI)')
    assert 'fault data differ' in line
    mixed = lm.summary(s0.mode_reductions(problem([ring(4), L_EX1]), 3), 4)
    assert 'not reduced in modes [2]' in mixed and 'modes [1]' in mixed
    every = lm.summary(s0.mode_reductions(problem([ring(4)]), 3), 4)
    assert every.startswith('reduced along 3 Laplacian modes (exact because')


def _in_hull(z, verts):
    pts = np.array([[v.real, v.imag] for v in verts] + [[v.real, -v.imag] for v in verts])
    res = scipy.optimize.linprog(np.zeros(len(pts)), A_eq=np.vstack([pts.T, np.ones(len(pts))]),
                                 b_eq=[z.real, z.imag, 1.0], bounds=(0, None))
    return res.status == 0


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(-20, 20), st.integers(0, 20)), min_size=1, max_size=8))
def test_hull_vertices_are_points_and_contain_every_point(raw):
    # On a grid of 1/4: the LP membership test is exact there (no 1e-38 coordinates).
    pts = np.array([complex(a, b) / 4.0 for a, b in raw])
    pts = np.concatenate([pts, pts.conj()])
    verts = lm.hull_vertices(pts)
    assert all(v.imag >= 0 for v in verts)
    assert all(np.min(np.abs(pts - v)) < 1e-6 for v in verts)
    assert all(_in_hull(z, verts) for z in pts)


def test_hull_drops_interior_and_collinear_points_and_rejects_nothing():
    pts = np.array([0.0, 1.0, 2.0, 3.0, 1 + 1j, 1 - 1j, 1.0 + 0.2j, 1.0 - 0.2j])
    assert lm.hull_vertices(pts) == [0.0, 1 + 1j, 3.0]
    # Companion: the interior point is not a vertex, and the hull without a vertex
    # misses a point.
    assert not _in_hull(3.0, [0.0, 1 + 1j])
    with pytest.raises(ValueError):
        lm.hull_vertices(np.array([]))
