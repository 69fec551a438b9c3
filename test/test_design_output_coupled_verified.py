"""Tests of the verified seed 004 design (ft_formation.design.output_coupled_ftc_verified)."""

from pathlib import Path

from ft_formation.core.uio_gains import augment, observer_matrices
from ft_formation.design import output_coupled_ftc_lmi as s4
from ft_formation.design import output_coupled_ftc_verified as v
from ft_formation.studies.liu2018 import cases as printed_cases
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'


def toy(**kw):
    """Two scalar agents, unstable open loop, output = state, no interaction."""
    data = {'A': [[0.5]], 'B': [[1.0]], 'C': [[1.0]], 'F': [[1.0]],
            'laplacian': [[1.0, -1.0], [-1.0, 1.0]], 'Cxc0': [[1.0]], 'Cecx': [[0.0]],
            'Cecf': [[0.5]]}
    data.update(kw)
    return s4.OutputCoupledProblem(**data)


def full_matrix(pb, Kx, Kg, H, J1, dvec):
    Ax, Bxe, Me, De, Ge, Cx, Ce = v._closed_loop_blocks(pb, Kx, Kg, H, J1, dvec)
    nx, ne = Ax.shape[0], Me.shape[0]
    a = np.block([[Ax, Bxe], [np.zeros((ne, nx)), Me]])
    b = np.vstack([np.zeros((nx, De.shape[1])), De])
    c = np.hstack([Cx, Ce])
    return a, b, c


def sweep_gain(a, b, c, freqs=np.logspace(-3, 3, 600)):
    """Lower bound of the H-inf norm: the largest singular value on a frequency grid."""
    eye = np.eye(a.shape[0])
    return max(np.linalg.svd(c @ np.linalg.solve(1j * w * eye - a, b),
                             compute_uv=False)[0] for w in freqs)


def test_toy_design_certified_and_bounds_the_frequency_response():
    pb = toy()
    res = v.design_verified(pb, decay=0.5, observer_decay=0.5)
    assert res.feasible, res.reason
    assert all(step.ok for step in res.steps), [v._line(s) for s in res.steps]
    M = observer_matrices(augment(pb.A, pb.B, pb.C, pb.F), res.H, res.J1).M
    assert np.linalg.eigvals(M).real.max() < -0.5
    np.testing.assert_allclose(np.sort_complex(res.eig_M), np.sort_complex(
        np.linalg.eigvals(M)))
    a, b, c = full_matrix(pb, res.Kx, res.Kg, res.H, res.J1, np.full(2, pb.g))
    assert np.linalg.eigvals(a).real.max() < 0
    # Independent check: the certified gamma bounds the sampled frequency response.
    assert sweep_gain(a, b, c) <= res.certificate.gamma * (1 + 1e-6)
    # ... and is not absurdly loose (BRL with full Q, P is exact for xi = 0).
    assert res.certificate.gamma <= 1.05 * sweep_gain(a, b, c, np.logspace(-4, 4, 4000))


def test_certificate_fails_for_destabilising_gain():
    pb = toy()
    res = v.design_verified(pb)
    bad = v.certify_closed_loop(pb, -res.Kx, res.Kg, res.H, res.J1, g=pb.g)
    assert not bad.feasible and bad.gamma == np.inf and bad.eig_max > 0


def test_state_feedback_decay_and_gain_bound():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    Kx, Q0, step = v.design_state_feedback(A, B, decay=1.0)
    assert step.ok
    assert np.linalg.eigvals(A - B @ Kx).real.max() < -1.0 + 1e-6
    assert np.linalg.norm(Kx) <= step.value * (1 + 1e-6)
    # Lyapunov inequality of the returned Q_c0 at the certified decay.
    lyap = Q0 @ (A - B @ Kx) + (A - B @ Kx).T @ Q0 + 2.0 * Q0
    assert np.linalg.eigvalsh(lyap).max() < 0


def test_case1_printed_output_matrix_observer_feasible_with_full_P():
    pb = printed_cases.case1_problem()
    # The printed block-diagonal P cannot work here (rank C F_r = 0) ...
    assert any('rank(C F) = 0' in line for line in s4.diagnose(pb))
    # ... the full P can.
    H, J1, step = v.design_observer(pb, decay=0.5, gain_bound=1000.0)
    assert step.ok, v._line(step)
    M = observer_matrices(augment(pb.A, pb.B, pb.C, pb.F), H, J1).M
    assert np.linalg.eigvals(M).real.max() < -0.5 + 1e-6


def test_case1_design_and_lower_bound_by_decentralised_mode():
    res = v.design_verified(printed_cases.case1_problem(), observer_gain_bound=1000.0)
    assert res.feasible, res.reason
    # The mode 1 (x) x_0 does not see K_g, so the network gain cannot fall below the
    # decentralised one (module docstring); both are certified upper bounds from the same
    # convex problem, so allow the solver tolerance.
    assert res.certificate.gamma >= res.baseline.gamma * (1 - 1e-3)
    assert res.steps[2].margins['decay gained over K_g = 0'] > 0


def test_case2_node_law_certified_on_box_and_cancellation_reported():
    res = v.design_verified(printed_cases.case2_problem(), law='node', decay=2.0,
                            observer_decay=2.0, observer_gain_bound=1e4, d_box=(0.0, 2.0))
    assert res.feasible, res.reason
    assert len(res.certificate.vertices) == 8
    assert 0.0 <= res.cancellation_residual <= 1.0
    pb = printed_cases.case2_problem()
    qbl = res.Q0 @ pb.B @ res.Kg
    np.testing.assert_allclose(res.Xi, np.linalg.pinv(pb.C.T) @ qbl, atol=1e-12)
    resid = np.linalg.norm(qbl - pb.C.T @ res.Xi) / np.linalg.norm(qbl)
    assert res.cancellation_residual == pytest.approx(resid)


def test_weak_design_fails_certificate_with_interaction():
    # Case 2 with the slow defaults: the loop xi -> observer error -> K e -> x -> xi has
    # small-gain 1.2 > 1, and the S-procedure certificate must not pass.
    res = v.design_verified(printed_cases.case2_problem(), law='constant', decay=0.5,
                            observer_decay=0.5, observer_gain_bound=1000.0)
    assert not res.feasible


@settings(max_examples=20, deadline=None)
@given(st.floats(0.1, 5.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_interaction_bound_dominates(scale, a, b):
    la = scale * np.array([[1.0 + a * a, -1.0], [-1.0, 1.0 + b * b]])
    w, u = np.linalg.eigh(la)
    root = u @ np.diag(np.sqrt(np.clip(w, 0, None))) @ u.T
    ca = np.array([[1.0, 0.0, 0.0]])
    pb = s4.OutputCoupledProblem(A=np.eye(3) * -1, B=np.eye(3), C=np.eye(3), F=np.eye(3),
                                 laplacian=[[1.0, -1.0], [-1.0, 1.0]], E=np.kron(root, ca))
    E0 = v.agent_interaction_bound(pb)
    gap = np.kron(np.eye(2), E0.T @ E0) - pb.E.T @ pb.E
    assert np.linalg.eigvalsh(gap).min() >= -1e-9 * max(1.0, np.abs(gap).max())


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_disagreement_abscissa_is_that_of_the_network(kg):
    pb = toy(laplacian=[[2.0, -1, -1], [-1, 1, 0], [-1, 0, 1]])
    Kx = np.array([[1.5]])
    Kg = np.array([[kg[0]]])
    net = (np.kron(np.eye(3), pb.A - pb.B @ Kx)
           + pb.g * np.kron(pb.laplacian, pb.B @ Kg @ pb.C))
    eig = np.sort(np.linalg.eigvals(net).real)
    # The network's eigenvalues are the decentralised one and the disagreement modes.
    expect = max(eig[np.abs(eig - (0.5 - 1.5)) > 1e-9], default=0.5 - 1.5)
    assert v.disagreement_abscissa(pb, Kx, Kg, pb.g) == pytest.approx(expect, abs=1e-9)


def test_bad_law_and_box():
    with pytest.raises(ValueError, match='law'):
        v.design_verified(toy(), law='quadratic')
    with pytest.raises(ValueError, match='d_box'):
        v.certify_closed_loop(toy(), [[1.0]], [[0.0]], np.zeros((2, 1)), np.zeros((2, 1)),
                              d_box=(2.0, 1.0))


def test_modal_certificate_equals_the_full_one():
    from ft_formation.core.gains_file import read_gains_file
    gains = read_gains_file(LIU2018 / 'gains' / 'case1_verified.yaml').gains
    pb = printed_cases.case1_problem()
    args = (pb, gains['Kx'], gains['Kg'], gains['H'], gains['J1'])
    modal = v.certify_closed_loop(*args, modal=True)
    full = v.certify_closed_loop(*args, modal=False)
    assert modal.feasible and full.feasible
    assert 'modal' in modal.step.name and 'modal' not in full.step.name
    # Both re-checked on the N-agent LMI; the decomposition is exact, so equal gamma.
    assert modal.gamma == pytest.approx(full.gamma, rel=1e-3)
    # A destabilising neighbour gain is caught by the modal route too.
    bad = v.certify_closed_loop(pb, gains['Kx'], -50 * gains['Kg'], gains['H'], gains['J1'])
    assert not bad.feasible
