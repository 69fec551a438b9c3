"""Tests of the output-coupled FTC laws (``core/controllers/output_coupled_ftc.py``)."""

import copy
from pathlib import Path
import warnings

from ft_formation.core.agent import AgentCore
from ft_formation.core.controllers.output_coupled_ftc import (
    closed_loop_matrix, closed_loop_report, fault_gain, OutputCoupledLaw)
from ft_formation.core.plant import LinearPlant
from ft_formation.core.scenario import load_scenario, scenario_from_dict
from ft_formation.core.uio import make_uio
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import yaml

LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'

PARAMS = Path(__file__).resolve().parents[1] / 'params'
CASE1 = LIU2018 / 'case1_printed.yaml'
CASE2 = LIU2018 / 'case2_printed.yaml'

# A small hand-built agent: n = 2, m = 2, p = 1.
B = np.array([[1.0, 0.0], [0.0, 2.0]])
F = np.array([[1.0], [2.0]])
KX = np.array([[1.0, 2.0], [3.0, 4.0]])
KG = np.array([[0.5], [-1.0]])
XI = np.array([[2.0]])


def _case(path):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return load_scenario(path)


def _case2_matrices():
    data = yaml.safe_load(CASE2.read_text())
    model = data['agents']['model']
    gains = data['controller']['gains']
    return (np.array(model['A'], float), np.array(model['B'], float),
            np.array(model['Cy'], float), np.array(gains['Kx'], float),
            np.array(gains['Ld'], float), np.array(gains['Xi'], float))


def test_fault_gain_is_pinv_b_f():
    """K_f = B^+ F (seed 004 below Eq. (12)); for B = F it is the projector B^+ B."""
    assert np.allclose(fault_gain(B, F), np.linalg.pinv(B) @ F)
    sc = _case(CASE1)
    b = sc.model.B
    kf = fault_gain(b, b)
    assert np.allclose(kf, np.eye(4) - 0.25 * np.ones((4, 4)), atol=1e-12)  # notes 5.1.6


def test_constant_command_on_hand_built_numbers():
    """Check u = -Kx x_hat - K_f f_hat + g Kg sum_j a_ij (y_i - y_j), Eq. (12)."""
    ctrl = OutputCoupledLaw('constant', B, F, KX, Kg=KG, g=2.0)
    x_hat, f_hat = np.array([1.0, -1.0]), np.array([0.5])
    consensus = [(1.0, np.array([0.3]), np.array([0.1])),
                 (0.5, np.array([0.2]), np.array([0.6]))]
    rel = 1.0 * (0.3 - 0.1) + 0.5 * (0.2 - 0.6)                     # 0.0
    rel = np.array([rel])
    expected = -KX @ x_hat - np.linalg.pinv(B) @ F @ f_hat + 2.0 * KG @ rel
    assert np.allclose(ctrl.command(x_hat, f_hat, consensus), expected)
    consensus = [(1.0, np.array([0.3]), np.array([0.1]))]
    # By hand: -Kx x_hat = [1, 1]; B^+ F f_hat = [1, 1] * 0.5; 2 Kg 0.2 = [0.2, -0.4].
    assert np.allclose(ctrl.command(x_hat, f_hat, consensus), [0.7, 0.1])
    assert ctrl.coupling == 2.0


def test_neighbour_term_has_the_plus_sign():
    """A neighbour below me (y_i > y_j) ADDS g K_g (y_i - y_j) to the command."""
    ctrl = OutputCoupledLaw('constant', B, F, np.zeros((2, 2)), Kg=np.ones((2, 1)))
    u = ctrl.command(np.zeros(2), None, [(1.0, np.array([1.0]), np.array([0.0]))])
    assert np.all(u > 0) and np.allclose(u, [1.0, 1.0])


def test_printed_case1_gains_stable_with_plus_unstable_with_minus():
    """Notes 5.1.6: I (x) (A - B Kx) + L (x) B Kg C is Hurwitz, with -L (x) ... it is not."""
    sc = _case(CASE1)
    lap = sc.graphs[0].laplacian()
    m = sc.model
    ctrl = sc.controller
    plus = closed_loop_report(m.A, m.B, m.Cy, ctrl.Kx, [lap], ctrl.Kc, 1.0)
    minus = closed_loop_report(m.A, m.B, m.Cy, ctrl.Kx, [lap], -ctrl.Kc, 1.0)
    assert plus['hurwitz'] and plus['modes'][0]['max_real'] == pytest.approx(-0.0478, abs=1e-4)
    assert not minus['hurwitz'] and minus['modes'][0]['max_real'] > 0.1
    assert sc.controller.check['hurwitz']


def test_decentralised_ignores_neighbours():
    """Ref. [15]'s baseline: u = -Kx x_hat - K_f f_hat whatever the neighbours say."""
    ctrl = OutputCoupledLaw('decentralised', B, F, KX)
    x_hat, f_hat = np.array([0.2, 0.4]), np.array([-1.0])
    alone = ctrl.command(x_hat, f_hat, [])
    crowd = ctrl.command(x_hat, f_hat, [(1.0, np.array([5.0]), np.array([-5.0]))])
    assert np.allclose(alone, crowd)
    assert np.allclose(alone, -KX @ x_hat - np.linalg.pinv(B) @ F @ f_hat)
    assert ctrl.coupling == 0.0 and ctrl.advance([]) == 0.0


def test_compensation_off():
    """compensate=False leaves out -K_f f_hat."""
    ctrl = OutputCoupledLaw('decentralised', B, F, KX, compensate=False)
    assert np.allclose(ctrl.command(np.ones(2), np.array([3.0]), []), -KX @ np.ones(2))


def test_adaptive_law_follows_the_print():
    """d_i' = -tau sum_j a_ij y_i^T Xi (y_i - y_j) (Eq. (22)), forward Euler per period."""
    ctrl = OutputCoupledLaw('adaptive', B, F, KX, Ld=KG, Xi=XI, tau=0.5, d0=1.5,
                            dt=0.1)
    consensus = [(1.0, np.array([0.3]), np.array([0.1])),
                 (2.0, np.array([0.3]), np.array([0.4]))]
    # y_i (s_j) paired with each sample; rel = 0.2 + 2 * (-0.1) = 0
    u = ctrl.command(np.zeros(2), None, consensus)
    assert np.allclose(u, 1.5 * KG @ np.array([0.0]))
    rate = -0.5 * (1.0 * 0.3 * 2.0 * 0.2 + 2.0 * 0.3 * 2.0 * (-0.1))
    assert ctrl.adaptation_rate(consensus) == pytest.approx(rate)
    assert ctrl.coupling == 1.5                   # the command used d_i(t_k)
    assert ctrl.advance(consensus) == pytest.approx(1.5 + 0.1 * rate)
    one = [(1.0, np.array([1.0]), np.array([0.0]))]
    before = ctrl.d
    ctrl.advance(one)
    assert ctrl.d == pytest.approx(before - 0.1 * 0.5 * 2.0)      # y_i Xi y_i > 0: d falls


def test_bad_arguments():
    """Missing gains, bad shapes and non-positive parameters are ValueErrors."""
    with pytest.raises(ValueError, match='Kg'):
        OutputCoupledLaw('constant', B, F, KX)
    with pytest.raises(ValueError, match='Xi'):
        OutputCoupledLaw('adaptive', B, F, KX, Ld=KG)
    with pytest.raises(ValueError, match='Kx'):
        OutputCoupledLaw('decentralised', B, F, np.ones((3, 2)))
    with pytest.raises(ValueError, match='g must be > 0'):
        OutputCoupledLaw('constant', B, F, KX, Kg=KG, g=0.0)
    with pytest.raises(ValueError, match='unknown'):
        OutputCoupledLaw('unknown', B, F, KX)


def test_uio_f_hat_is_k_f_times_the_paper_estimate():
    """The UIO's input-units f_hat equals K_f f_hat_paper (Case 1's F on range(B))."""
    sc = _case(CASE1)
    m = sc.model
    obs = make_uio(m.A, m.B, m.Cy, sc.dt, **sc.observer.params)
    obs.reset(np.zeros(6), np.array([0.1, -0.2, 0.3]))
    kf = fault_gain(m.B, np.array(sc.observer.params['F'], float))
    assert np.allclose(obs.f_hat, kf @ obs.f_hat_paper)


def _simulate_ideal(x0, steps, dt=0.02):
    """Case 2 printed gains, full state (x_hat = x), no fault, no interaction."""
    A, Bm, C, Kx, Ld, Xi = _case2_matrices()
    lap = np.array([[2.0, -1, -1], [-1, 2, -1], [-1, -1, 2]])
    plants = [LinearPlant(A, Bm, np.zeros((4, 1)), C, x0=x, dt=dt) for x in x0]
    ctrls = [OutputCoupledLaw('adaptive', Bm, Bm, Kx, Ld=Ld, Xi=Xi, tau=1.0,
                              d0=1.0, dt=dt) for _ in x0]
    d_hist, budget, rates = [], np.zeros(3), []
    for _ in range(steps):
        ys = [p.output() for p in plants]
        us = []
        for i, (p, c) in enumerate(zip(plants, ctrls)):
            cons = [(-lap[i, j], ys[i], ys[j]) for j in range(3) if j != i]
            us.append(c.command(p.x, None, cons))
            rel = sum(a * (yi - yj) for a, yi, yj in cons)
            budget[i] += dt * abs(np.linalg.norm(Xi, 2) * np.linalg.norm(ys[i])
                                  * np.linalg.norm(rel))
            rates.append(c.adaptation_rate(cons))
            c.advance(cons)
        for p, u in zip(plants, us):
            p.step(u)
        d_hist.append([c.d for c in ctrls])
    return np.array(d_hist), budget, np.array(rates).reshape(steps, 3), plants


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-0.5, 0.5), min_size=12, max_size=12))
def test_adaptive_coupling_stays_bounded_on_a_stable_loop(values):
    """Property: on Case 2's stable loop d_i(t) stays within tau ||Xi|| int |y||rel| of d0."""
    x0 = np.array(values).reshape(3, 4)
    d, budget, rates, plants = _simulate_ideal(x0, steps=600)      # 12 s at 50 Hz
    assert np.all(np.isfinite(d))
    assert np.all(np.abs(d - 1.0).max(axis=0) <= budget + 1e-12)
    scale = max(1e-12, float(np.abs(x0).max()) ** 2)
    assert np.all(np.abs(rates[-1]) <= 1e-3 * scale + 1e-15)        # converged
    assert max(np.linalg.norm(p.x) for p in plants) <= 0.01 * np.linalg.norm(x0) + 1e-12


def test_closed_loop_matrix_weights_rows():
    """(W L) (x) B Kc C: a weight d_i scales agent i's block row (Eq. (24))."""
    A, Bm, C, Kx, Ld, _ = _case2_matrices()
    lap = np.array([[1.0, -1.0], [-1.0, 1.0]])
    full = closed_loop_matrix(A, Bm, C, Kx, lap, Ld, [2.0, 3.0])
    blk = Bm @ Ld @ C
    assert np.allclose(full[:4, 4:], -2.0 * blk) and np.allclose(full[4:, :4], -3.0 * blk)
    assert np.allclose(full[:4, :4], A - Bm @ Kx + 2.0 * blk)


def _delayed_case1():
    data = yaml.safe_load(CASE1.read_text())
    data['links'] = {'delay': {'type': 'constant', 'value': 0.05}}
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return scenario_from_dict(data)


def test_delay_pairing_uses_own_output_at_the_senders_stamp():
    """With a 5-tick delay the relative output is y_i(s) - y_j(s), both at stamp s."""
    sc = _delayed_case1()
    agents = [AgentCore(sc, i) for i in range(3)]
    seen = []
    original = agents[0].controller.command

    def spy(inp, consensus):
        seen.append((agents[0].tick, copy.deepcopy(consensus)))
        return original(inp, consensus)
    agents[0].controller.command = spy
    outputs = {i: {} for i in range(3)}
    stamps = {}
    for k in range(40):
        results = [a.step() for a in agents]
        for i, res in enumerate(results):
            outputs[i][k] = res.output.copy()
            assert np.allclose(res.output, sc.model.Cy @ res.telemetry_values[2:8])
        names = list(results[0].telemetry_names)
        stamps[k] = {j: results[0].telemetry_values[names.index(f'used_stamp.{j + 1}')]
                     for j in (1, 2) if f'used_stamp.{j + 1}' in names}
        for s_, res in enumerate(results):
            for r_, a in enumerate(agents):
                if r_ != s_:
                    a.receive(s_, res.t, res.tick, res.output)
    used = [(k, c) for k, c in seen if c]
    assert used and used[0][0] >= 5                  # nothing usable before the delay
    lags = set()
    for k, consensus in used:
        assert len(consensus) == 2                   # agent 1 hears agents 2 and 3
        for (a_ij, own, theirs), j in zip(consensus, (1, 2)):
            s = int(round(stamps[k][j] / sc.dt))     # the stamp of j's sample in use
            lags.add(k - s)
            assert a_ij == 1.0
            assert np.array_equal(own, outputs[0][s])     # MY output at j's stamp
            assert np.array_equal(theirs, outputs[j][s])
    assert min(lags) >= 5


def test_agent_core_telemetry_coupling_and_payload_size():
    """Seed 004 agents publish y (p entries) and record the coupling weight in force."""
    sc = _case(CASE2)
    agent = AgentCore(sc, 0)
    res = agent.step()
    assert res.output.shape == (2,) and np.allclose(res.output, sc.model.Cy @ sc.x0[0])
    names = list(res.telemetry_names)
    assert res.telemetry_values[names.index('coupling')] == 1.0     # d_1(0) = d0
    assert [n for n in names if n.startswith('xi_phys.')] == [
        f'xi_phys.{k}' for k in range(4)]
