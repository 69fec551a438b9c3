"""Tests of seed 004's physical interaction term (``ft_formation.core.interaction``)."""

from pathlib import Path
import warnings

from ft_formation.core.engine import simulate
from ft_formation.core.interaction import bound_report, PhysicsInbox, psd_part, SinCoupling
from ft_formation.core.plant import LinearPlant
from ft_formation.core.scenario import load_scenario, scenario_from_dict
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import scipy.linalg
import yaml

LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'

PARAMS = Path(__file__).resolve().parents[1] / 'params'
CASE2 = LIU2018 / 'case2_printed.yaml'
W = np.array([[0, 0.3299, 0.3299], [0.2772, 0, 0.2772], [0.3299, 0.2772, 0]])
LA = np.array([[0.6598, -0.3299, -0.3299], [-0.2772, 0.5544, -0.2772],
               [-0.3299, -0.2772, 0.6071]])
CA = np.array([[1.0, 0, 0, 0]])


def _coupling(La=LA):
    return SinCoupling(4, W, state=0, row=1, La=La, Ca=CA)


def test_xi_formula_by_hand():
    """xi_i = e_row sum_j w_ij sin(x_i[state] - x_j[state]), every agent and one agent."""
    inter = _coupling()
    X = np.array([[0.3, 5.0, 0, 0], [-0.1, 0, 7.0, 0], [0.2, 0, 0, -3.0]])
    xi = inter.terms(X)
    expect = np.zeros((3, 4))
    expect[0, 1] = 0.3299 * np.sin(0.4) + 0.3299 * np.sin(0.1)
    expect[1, 1] = 0.2772 * np.sin(-0.4) + 0.2772 * np.sin(-0.3)
    expect[2, 1] = 0.3299 * np.sin(-0.1) + 0.2772 * np.sin(0.3)
    assert np.allclose(xi, expect, atol=1e-15)
    for i in range(3):
        others = {j: X[j] for j in inter.coupled(i)}
        assert np.allclose(inter.term(i, X[i], others), xi[i], atol=1e-15)
    assert inter.coupled(0) == (1, 2)


def test_jacobian_matches_finite_differences():
    """Check d xi / d x at 0 is L_w (x) e_row e_state^T."""
    inter = _coupling()
    h = 1e-7
    num = np.zeros((12, 12))
    for c in range(12):
        x = np.zeros(12)
        x[c] = h
        num[:, c] = inter.terms(x.reshape(3, 4)).reshape(-1) / h
    assert np.allclose(num, inter.jacobian(), atol=1e-6)


def test_ete_is_the_clipped_symmetric_part_kron_ca():
    """E^T E = sym(La)_+ (x) Ca^T Ca, PSD, (nN x nN)."""
    inter = _coupling()
    ete = inter.ete()
    assert ete.shape == (12, 12)
    assert np.allclose(ete, ete.T)
    assert np.linalg.eigvalsh(ete).min() >= -1e-12
    plus, eig = psd_part(LA)
    assert eig.min() < 0 < eig.max()                   # the printed La: -0.0005 (notes)
    assert np.allclose(ete, np.kron(plus, CA.T @ CA))


def test_assumption_check_flags_a_violating_bound():
    """A bound ten times too small is flagged; a crude valid bound passes."""
    low = bound_report(_coupling(La=0.1 * LA), seed=1, samples=200)
    assert not low['within_bound'] and low['max_ratio'] > 1.0
    d_max = W.sum(axis=1).max()
    # |xi_i| <= d_i 2 max|delta| gives xi^T xi <= 4 N d_max^2 ||delta||^2.
    ok = bound_report(_coupling(La=4 * 3 * d_max ** 2 * np.eye(3)), seed=1, samples=200)
    assert ok['within_bound'] and ok['max_ratio'] <= 1.0
    assert ok['max_ratio_linearised'] < 1.0 and ok['uncovered_gain'] == 0.0


def test_printed_case2_bound_is_reported_not_an_error():
    """The printed La misses the near-consensus direction after clipping (reported)."""
    with pytest.warns(UserWarning, match='Assumption 2.2'):
        sc = load_scenario(CASE2)
    rep = sc.interaction_report
    assert not rep['within_bound'] and rep['clipped']
    assert rep['uncovered_gain'] > 0 and rep['max_ratio'] == float('inf')
    assert rep['La_asymmetry'] == pytest.approx(0.0527, abs=1e-4)
    assert np.allclose(sc.interaction.ete(), _coupling().ete())


@pytest.mark.parametrize('with_delta', [False, True])
def test_plant_exact_discretisation_with_constant_xi(with_delta):
    """x+ = Phi x + Gamma_u u + Gamma_xi xi against one expm of the block matrix."""
    A = np.array([[0, 1, 0, 0], [0, -0.2941, 30.7999, 0], [0, 0, -2.8571, 2.8571],
                  [0, -0.6366, 0, -10]])
    B = np.array([[0.0], [0], [0], [10]])
    delta = np.diag([0.0, 0.1, 0.0, -0.2]) if with_delta else None
    dt = 0.05
    plant = LinearPlant(A, B, np.zeros((4, 1)), x0=[0.1, -0.2, 0.3, 0.05], dt=dt,
                        delta_A=(lambda t: delta) if with_delta else None, interaction=True)
    x0 = plant.x.copy()
    u, xi = np.array([0.7]), np.array([0.0, 0.4, -0.1, 0.0])
    new = plant.step(u, xi=xi)
    a = A + (delta if with_delta else 0.0)
    block = np.zeros((9, 9))
    block[:4, :4], block[:4, 4:5], block[:4, 5:] = a, B, np.eye(4)
    expo = scipy.linalg.expm(block * dt)
    assert np.allclose(new, expo[:4, :4] @ x0 + expo[:4, 4:5] @ u + expo[:4, 5:] @ xi,
                       rtol=1e-12, atol=1e-14)


def test_plant_without_interaction_rejects_xi():
    """A plant built without interaction=True refuses an interaction term."""
    plant = LinearPlant(np.zeros((2, 2)), np.eye(2), dt=0.1)
    with pytest.raises(ValueError, match='interaction'):
        plant.step([0, 0], xi=[1.0, 0.0])


def _short_case2(duration=3.0):
    data = yaml.safe_load(CASE2.read_text())
    data['duration'] = duration
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return scenario_from_dict(data)


def test_offline_engine_applies_physics_from_true_states():
    """xi_phys of every tick equals the interaction of the TRUE states, not the estimates."""
    sc = _short_case2()
    trace = simulate(sc)
    X = np.transpose(trace.x, (1, 0, 2))                  # (K, N, n)
    Xh = np.transpose(trace.x_hat, (1, 0, 2))
    from_true = np.array([sc.interaction.terms(x) for x in X])
    from_est = np.array([sc.interaction.terms(x) for x in Xh])
    applied = np.transpose(trace.xi_phys, (1, 0, 2))
    assert np.abs(applied).max() > 1e-3
    assert np.allclose(applied, from_true, rtol=0, atol=1e-14)
    assert np.abs(applied - from_est).max() > 1e-6       # estimates differ: not used
    # and the plant really got it: one step of agent 1 reproduced by hand
    plant = LinearPlant(sc.model.A, sc.model.B, sc.model.C, sc.model.Cy, dt=sc.dt,
                        interaction=True)
    k = 50
    plant.reset(trace.x[0, k])
    again = plant.step(trace.u[0, k], xi=trace.xi_phys[0, k])
    assert np.allclose(again, trace.x[0, k + 1], atol=1e-13)
    stats = trace.meta['physics']
    assert all(s['late'] == 0 and s['used'] == trace.t.size for s in stats.values())


def test_physics_inbox_uses_the_newest_state_not_after_the_tick():
    """States <= tick are used; an older one counts as late; future ones wait."""
    inbox = PhysicsInbox([1, 2], {1: np.zeros(2), 2: np.ones(2)}, dt=0.1)
    assert inbox.sources == (1, 2)
    got = inbox.states_at(0)
    assert np.allclose(got[1], 0) and np.allclose(got[2], 1)
    inbox.offer(1, 0.1, np.array([1.0, 1.0]))
    inbox.offer(1, 0.3, np.array([3.0, 3.0]))          # ahead of the next tick
    inbox.offer(2, 0.1, np.array([5.0, 5.0]))
    got = inbox.states_at(1)
    assert np.allclose(got[1], 1) and np.allclose(got[2], 5)
    got = inbox.states_at(2)                            # nothing stamped 0.2 arrived
    assert np.allclose(got[1], 1) and np.allclose(got[2], 5)
    assert inbox.stats[1]['late'] == 1 and inbox.stats[2]['late'] == 1
    got = inbox.states_at(3)
    assert np.allclose(got[1], 3)
    assert inbox.stats[2]['max_lag_ticks'] == 2
    assert not inbox.offer(7, 0.0, np.zeros(2))
    inbox.offer(1, 0.25, np.array([9.0, 9.0]))          # stale: older than the one in use
    assert np.allclose(inbox.states_at(4)[1], 3)


@pytest.mark.parametrize('args, match', [
    ({'weights': -W}, '>= 0'),
    ({'weights': W + np.eye(3)}, 'diagonal'),
    ({'state': 4}, 'state'),
    ({'La': np.eye(2)}, 'La'),
])
def test_bad_interaction_arguments(args, match):
    """Negative weights, self-lines, out-of-range indices and bad shapes are refused."""
    kwargs = {'n': 4, 'weights': W, 'state': 0, 'row': 1, 'La': LA, 'Ca': CA}
    kwargs.update(args)
    with pytest.raises(ValueError, match=match):
        SinCoupling(**kwargs)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_cauchy_schwarz_bound_always_holds(angles, w):
    weights = np.array([[0.0, w[0], w[1]], [w[2], 0.0, w[3]], [w[4], w[5], 0.0]])
    sc = SinCoupling(4, weights, 0, 1, bound='cauchy_schwarz')
    x = np.zeros((3, 4))
    x[:, 0] = angles
    xi = sc.terms(x).reshape(-1)
    xs = x.reshape(-1)
    assert xi @ xi <= xs @ sc.ete() @ xs * (1 + 1e-12) + 1e-12
