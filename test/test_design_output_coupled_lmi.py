"""Tests of seed 004's Theorem 4.1 design (ft_formation.design.output_coupled_ftc_lmi)."""

from ft_formation.design import output_coupled_ftc_lmi as s4
from ft_formation.design.certificate import certify
from ft_formation.studies.liu2018 import cases as printed_cases
import numpy as np
import pytest


def toy(**kw):
    data = {'A': [[-1.0]], 'B': [[1.0]], 'C': [[1.0]], 'F': [[1.0]],
            'laplacian': [[1.0, -1.0], [-1.0, 1.0]], 'gamma': 100.0, 'eps1': 100.0,
            'eps2': 100.0, 'Cxc0': [[0.0]], 'Cecx': [[0.0]], 'Cecf': [[0.0]]}
    data.update(kw)
    return s4.OutputCoupledProblem(**data)


def kinds(pb):
    return {d['kind']: d for d in s4.diagnose_details(pb)}


def test_case1_printed_infeasible_with_causes():
    pb = printed_cases.case1_printed()
    found = kinds(pb)
    assert found['CF_rank']['rank_CF'] == 0
    assert found['CF_rank']['CFv_norm'] < 1e-12
    assert max(abs(x) for x in found['CF_rank']['quad_forms']) < 1e-12
    assert found['B_rank']['rank_B'] == 3 and found['B_rank']['Bv_norm'] < 1e-12
    assert abs(found['unobservable_mode']['eigenvalue']) < 1e-9
    res = s4.design_constant_gain(pb)
    assert not res.feasible
    assert 'rank(C F) = 0 < q = 4' in res.reason
    assert 'rank B = 3 < n_f = q = 4' in res.reason


def test_case2_printed_forces_A_hurwitz():
    found = kinds(printed_cases.case2_printed())
    d = found['A_not_hurwitz']
    assert abs(d['eigenvalue']) < 1e-9 and d['Av_norm'] < 1e-12
    assert abs(d['quad_form_random_Q0']) < 1e-9
    assert 'A Hurwitz' in d['message']


@pytest.mark.parametrize('make', [printed_cases.case1_corrected, printed_cases.case2_corrected])
def test_corrected_cases_blocked_by_equality(make):
    # Honest result: with Q_c0 B = B Q~ the projection N_B^T A N_B has an eigenvalue 0
    # in both cases, so Theorem 4.1 stays infeasible (see module / report).
    found = kinds(make())
    d = found['equality_projection']
    assert abs(d['eigenvalue']) < 1e-9 and d['Bv_norm'] < 1e-12
    assert abs(d['quad_form_random_Q0']) < 1e-9


def test_toy_design_certified_and_hurwitz():
    pb = toy()
    res = s4.design_constant_gain(pb)
    assert res.feasible, res.reason
    assert all(c.ok for c in res.checks)
    assert res.closed_loop_eig.real.max() < 0
    cl = s4.closed_loop_matrix(pb, res.Kx, res.Kg, res.H, res.J1)
    assert np.linalg.eigvals(cl).real.max() < 0


def test_perturbed_gain_breaks_certificate():
    pb = toy()
    res = s4.design_constant_gain(pb)
    v = res.values
    bad = s4.values_from_gains(pb, v['Q0'], v['P1'], v['P2'], res.Kx - 10.0, res.Kg,
                               res.H, res.J1)
    assert not certify(s4.lmi_matrices(pb, bad))[0].ok


def test_modal_equals_full():
    pb = toy()
    res = s4.design_constant_gain(pb)
    v = res.values
    val = s4.values_from_gains(pb, v['Q0'], v['P1'], v['P2'], res.Kx, res.Kg, res.H, res.J1)
    full = certify(s4.lmi_matrices(pb, val))[0].margin
    modal = min(c.margin for c in certify(s4.lmi_matrices(pb, val, modal=True)[:pb.N]))
    assert abs(full - modal) < 1e-9


@pytest.mark.parametrize('kw, text', [
    ({'A': [[1.0, 0.0]]}, 'A must be square'),
    ({'B': [[1.0], [2.0]]}, 'B must have 1 rows'),
    ({'C': [[1.0, 2.0]]}, 'C must have 1 columns'),
    ({'laplacian': [[1.0, -1.0]]}, 'laplacian must be square'),
    ({'laplacian': [[1.0, -1.0], [0.0, 0.0]]}, 'symmetric'),
    ({'gamma': -1.0}, 'gamma must be a positive number'),
    ({'formulation': 'x'}, 'formulation must be one of'),
])
def test_bad_inputs(kw, text):
    with pytest.raises(ValueError, match=text):
        toy(**kw)


def test_case2_theorem42_printed_refused_with_cause():
    pb = printed_cases.case2_printed('thm42')
    found = kinds(pb)
    assert 'LMI (25)' in found['A_not_hurwitz']['message']
    # The solve itself takes minutes for LMI (25) (the CLI runs it); the proof suffices.
    res = s4.design_constant_gain(pb, solve_if_proven=False)
    assert not res.feasible and 'proven infeasible' in res.reason
    assert 'A Hurwitz' in res.reason


def test_theorem42_lmi_shape_and_lambda_column():
    pb = printed_cases.case2_printed('thm42')
    rng = np.random.default_rng(3)
    vals = s4._random_values(pb, rng)
    lmi = s4.lmi_matrices(pb, vals)[0]
    n, q, N, r = pb.n, pb.q, pb.N, pb.r
    assert lmi[0] == 'LMI (25)'
    assert lmi[1].shape[0] == (n * N + (n + q) * N + q * N + n * N + (n + q) * N + r * N
                               + 2 * n * N + n * N + (n + q) * N + 2 * n * N)
    # Omega_d1,10 = diag(lambda) (x) [Q_d0, alpha C^T L_d^T B^T]: zero for lambda_1 = 0.
    start = lmi[1].shape[0] - 2 * n * N
    assert np.allclose(lmi[1][:n, start:start + 2 * n], 0.0)
    lam = np.linalg.eigvalsh(pb.laplacian)
    np.testing.assert_allclose(lmi[1][n:2 * n, start + 2 * n:start + 3 * n],
                               lam[1] * vals['Q0'])
