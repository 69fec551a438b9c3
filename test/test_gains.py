"""Tests of the default gain design and the closed-loop check (seed 000, Eq. (16))."""

from ft_formation.core.errors import GainError
from ft_formation.core.gains import check_gains, design_default_gains
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


A = np.kron(np.eye(2), [[0.0, 1.0], [0.0, 0.0]])
B = np.kron(np.eye(2), [[0.0], [1.0]])
K1_EX1 = np.array([[16.0204, 7.2694, 0, 0], [0, 0, 16.0204, 7.2694]])
K2_EX1 = np.array([[0.3360, 0.0699, 0, 0], [0, 0, 0.3360, 0.0699]])
L_EX1 = np.array([[1, 0, 0, -1], [-1, 2, 0, -1], [0, -1, 1, 0], [-1, 0, 0, 1]], float)
L1 = np.array([[1, 0, 0, -1], [-1, 1, 0, 0], [0, -1, 1, 0], [0, 0, -1, 1]], float)
L2 = np.array([[0, 0, 0, 0], [-1, 1, 0, 0], [-1, -1, 2, 0], [0, 0, -1, 1]], float)
L3 = np.array([[0, 0, 0, 0], [-1, 2, 0, -1], [0, 0, 1, -1], [-1, 0, 0, 1]], float)


def test_paper_example_1_gains_pass():
    """Check: paper example 1 gains pass."""
    report = check_gains(A, B, [K1_EX1], [K2_EX1], [L_EX1], [1.0])
    assert report['modes'][0]['mode'] == 1
    # per-channel poles of A - B K1 are -3.635 +- 1.676j (notes_000, Example 1)
    assert report['worst'] < -1.0


def test_default_design_passes_example_2_laplacians():
    """Check: default design passes example 2 laplacians."""
    assert np.iscomplexobj(np.linalg.eigvals(L1)) and \
        np.max(np.abs(np.linalg.eigvals(L1).imag)) > 0.5    # ring: 1 +- j
    K1s, K2s = design_default_gains(A, B, [L1, L2, L3], effectiveness=(0.65, 1.0))
    assert len(K1s) == len(K2s) == 3
    assert np.allclose(K2s[1], 0.2 * K1s[1])
    assert np.allclose(K1s[0][0, 2:], 0.0)          # decoupled east/north channels
    report = check_gains(A, B, K1s, K2s, [L1, L2, L3], [0.65, 1.0])
    assert [m['mode'] for m in report['modes']] == [1, 2, 3]
    assert all(len(m['max_real_part']) == 2 for m in report['modes'])
    assert report['worst'] < -0.1


def test_negated_gain_raises_naming_the_mode():
    """Check: negated gain raises naming the mode."""
    K1s, K2s = design_default_gains(A, B, [L1, L2, L3], effectiveness=(0.65, 1.0))
    bad = [K1s[0], -K1s[1], K1s[2]]
    with pytest.raises(GainError, match=r'^mode 2: closed loop max Re\(eig\) = .* with '
                                        r'effectiveness 0\.65'):
        check_gains(A, B, bad, K2s, [L1, L2, L3], [0.65, 1.0])


def test_shape_validation_names_the_mode():
    """Check: shape validation names the mode."""
    with pytest.raises(ValueError, match=r'K1\[mode 2\]'):
        check_gains(A, B, [K1_EX1, K1_EX1[:1]], [K2_EX1, K2_EX1], [L1, L2], [1.0])
    with pytest.raises(ValueError, match=r'K2\[mode 1\]'):
        check_gains(A, B, [K1_EX1], [K2_EX1.T], [L1], [1.0])
    with pytest.raises(ValueError, match='N\\*q = 8'):
        check_gains(A, B, [K1_EX1], [K2_EX1], [L1], [[1.0, 0.5]])
    with pytest.raises(ValueError, match='sum to zero'):
        check_gains(A, B, [K1_EX1], [K2_EX1], [L1 + np.eye(4)], [1.0])


def test_vector_vertex_one_dead_channel_is_caught():
    # agent 3 loses its east actuator entirely: its east error is a double integrator
    # with only consensus-free dynamics -> marginal eigenvalue 0, not Hurwitz
    """Check: vector vertex one dead channel is caught."""
    vert = np.ones(8)
    vert[4] = 0.0
    K1s, K2s = design_default_gains(A, B, [L1])
    with pytest.raises(GainError, match='mode 1'):
        check_gains(A, B, K1s, K2s, [L1], [vert])


DI = np.array([[0.0, 1.0], [0.0, 0.0]])
BI = np.array([[0.0], [1.0]])


@settings(max_examples=60, deadline=None)
@given(rho=st.floats(0.3, 1.0))
def test_default_design_hurwitz_for_uniform_rho(rho):
    # default design (rho_min = 1, kappa = 1): blocks A - rho (1 + 0.2 lambda_k) B K_lqr;
    # on the ring lambda = 1 +- j this mu is complex with Re mu = 1.2 rho, possibly < 1/2,
    # so the LQR margin does not cover it: verified numerically here.
    """Check: default design hurwitz for uniform rho."""
    K1s, K2s = design_default_gains(DI, BI, [L1])
    report = check_gains(DI, BI, K1s, K2s, [L1], [rho])
    assert report['worst'] < 0.0


@settings(max_examples=60, deadline=None)
@given(rho=st.lists(st.floats(0.3, 1.0), min_size=4, max_size=4),
       weights=st.lists(st.floats(0.0, 3.0), min_size=12, max_size=12),
       coupling=st.floats(0.0, 5.0))
def test_design_for_rho_min_hurwitz_on_any_graph(rho, weights, coupling):
    # the design argument: with kappa = 1 / rho_min, Re(kappa mu_k) >= 1 by Gershgorin,
    # for any non-negative weights (even without a spanning tree) and any coupling
    """Check: design for rho min hurwitz on any graph."""
    adj = np.zeros((4, 4))
    adj[~np.eye(4, dtype=bool)] = weights
    lap = np.diag(adj.sum(axis=1)) - adj
    K1s, K2s = design_default_gains(DI, BI, [lap], effectiveness=(0.3,), coupling=coupling)
    report = check_gains(DI, BI, K1s, K2s, [lap], [np.asarray(rho)])
    assert report['worst'] < 0.0
