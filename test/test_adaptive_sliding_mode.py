"""
The adaptive sliding-mode formation law (``core/controllers/adaptive_sliding_mode.py``).

Checks and failing cases:

* the errors and the sliding variable ``Z = O e + e'`` from the link pairs (Eqs. (12)-(15))
  against a hand computation, and the command ``u = a_hat E`` of Eq. (19);
* the proof's gain condition ``K_i1 > 1/(2 eta^2) I``: Table 2 fails it (warned and
  reported), gains above the bound pass;
* bad input (no disturbance observer, wrong sizes, ``eta`` out of range) is one line;
* the printed term ``A^-1 O e'`` over the topics equals the stacked computation with
  ``(L + B)^-1``; a communication graph without a link it needs is refused (the path
  graph alone fails), and so is a formation graph without a path from the leader;
* the erratum (``../shared/papers/notes_003.md``, Sec. 9): the printed NNESO drifts in Z
  with ``a_hat`` stuck at ``1/eta``, the nominal-input fix tracks (the printed run is
  the failing case of the tracking check).
"""

from pathlib import Path
import warnings

from ft_formation.core.agent import AgentCore
from ft_formation.core.controllers.adaptive_sliding_mode import sliding_variable
from ft_formation.core.controllers.base import ControlInput, NeighbourSample
from ft_formation.core.engine import simulate
from ft_formation.core.errors import ConfigError
from ft_formation.core.scenario import scenario_from_dict
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / 'ft_formation' / 'studies' / 'zhang2025' / 'scenarios'
PRINTED = SCENARIOS / 'distributed_printed.yaml'
FULL = SCENARIOS / 'printed.yaml'


def _data():
    return yaml.safe_load(PRINTED.read_text())


def _load(data):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return scenario_from_dict(data, str(PRINTED))


@pytest.fixture(scope='module')
def scenario():
    return _load(_data())


vec3 = st.lists(st.floats(-100, 100), min_size=3, max_size=3)


@settings(max_examples=100, deadline=None)
@given(slope=st.lists(st.floats(0.01, 20), min_size=3, max_size=3), e=vec3, e_dot=vec3)
def test_sliding_variable(slope, e, e_dot):
    Z = sliding_variable(slope, e, e_dot)
    for k in range(3):
        assert Z[k] == pytest.approx(slope[k] * e[k] + e_dot[k])


def test_errors_and_command_by_hand(scenario):
    agent = AgentCore(scenario, 1)          # paper follower 1: pinned, neighbour follower 2
    ctrl = agent.controller
    own = np.array([1.0, 0.5, 2.0, -0.5, 3.0, 0.2])
    leader = np.array([0.0, 2.0, 0.0, 1.25, 15.0, -0.7])
    other = np.array([0.5, 0.1, 1.0, 0.0, 2.0, 0.0])
    consensus = [(1.0, own, leader), (1.0, own, other)]
    e, e_dot, weight = ctrl.errors(consensus)
    np.testing.assert_allclose(e, (own - leader)[[0, 2, 4]] + (own - other)[[0, 2, 4]])
    np.testing.assert_allclose(e_dot, (own - leader)[[1, 3, 5]] + (own - other)[[1, 3, 5]])
    assert weight == 2.0
    t = 3.0
    inp = ControlInput(t, 0, own, own, np.zeros(3), np.zeros(6), np.zeros(6))
    u, bypass = ctrl.command(inp, consensus)
    slope, K1 = np.array([5.0, 5, 5]), np.array([3.0, 3, 1])
    Z = slope * e + e_dot
    acc = np.array([0.0, -0.3125 * np.sin(0.25 * t),
                    -0.1 * np.cos(0.1 * t + 1) - 0.005 * np.sin(0.05 * t)])
    E = (-np.array([0, 0, -9.8]) - agent.observer.d_hat - slope * e_dot / 2.0 - K1 * Z
         - 0.2 * np.tanh(Z / 1.0) + acc)
    assert bypass is None
    np.testing.assert_allclose(u, 1.0 * E)
    assert ctrl.coupling == 1.0
    # The fault observer moves a_hat by Eq. (38) with nu = E^T Z.
    ctrl.advance(inp, consensus)
    nu = E @ Z
    expected = np.clip(1.0 + 0.005 * ((-nu if nu < 0 else 0.0)), 1.0, 5.0)
    assert ctrl.a_hat == pytest.approx(expected)


def test_table2_gains_fail_the_proofs_condition():
    with pytest.warns(UserWarning, match=r'K_i1 > 1/\(2 eta\^2\) I = 12.5 I fails'):
        sc = scenario_from_dict(_data(), str(PRINTED))
    check = sc.agent_type(1).controller.check
    assert not check['holds'] and set(check['failing']) == {'agent 2', 'agent 3', 'agent 4'}
    data = _data()
    data['controller']['reaching_gain'] = 13.0
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        sc = scenario_from_dict(data, str(PRINTED))
    assert sc.agent_type(1).controller.check['holds']


@pytest.mark.parametrize('section, change, key', [
    ('observer', {'type': 'none'}, 'controller.type'),
    ('controller', {'sliding_gain': [[5, 5, 5], [3, 15, 5]]}, 'controller.sliding_gain'),
    ('controller', {'reaching_gain': [1, 2]}, 'controller.reaching_gain'),
    ('controller', {'boundary_layer': [1, 0, 1]}, 'controller.boundary_layer'),
    ('controller', {'adaptation': {'rate': 1, 'leakage': 1, 'eta': 1.5}},
     'controller.adaptation.eta'),
    ('controller', {'adaptation': {'rate': 1, 'leakage': 1, 'eta': 0.2, 'initial': 6}},
     'controller.adaptation.initial'),
    ('controller', {'adaptation': {'rate': [1, 2], 'leakage': 1, 'eta': 0.2}},
     'controller.adaptation.rate'),
    ('controller', {'coupling': 'global'}, 'controller.coupling'),
    ('controller', {'leader_acceleration': [0, 0]}, 'controller.leader_acceleration'),
])
def test_bad_input_is_one_line(section, change, key):
    data = _data()
    if section == 'observer':
        data['observer'] = change
    else:
        data['controller'].update(change)
    with pytest.raises(ConfigError) as err:
        _load(data)
    assert err.value.key == key and '\n' not in str(err.value)


def _final_z_errors(trace, t_end):
    k = int(round(t_end / trace.dt))
    return trace.error[1:, k, 4]


def test_printed_law_drifts_and_the_fix_tracks():
    data = _data()
    data['duration'] = 20.0
    printed = simulate(_load(data))
    ez = _final_z_errors(printed, 20.0)
    assert np.all(ez < -3.0)                          # the erratum: Z drifts down
    assert np.all(printed.coupling[1:, -1] > 4.9)     # a_hat stuck at 1/eta = 5
    data['observer']['nominal_input'] = True
    fixed = simulate(_load(data))
    assert np.all(np.abs(_final_z_errors(fixed, 20.0)) < 0.05)
    xy = fixed.error[1:, -1][:, [0, 2]]
    assert np.all(np.abs(xy) < 0.05)


def _full():
    return yaml.safe_load(FULL.read_text())


def test_printed_formation_graph_and_needs():
    sc = _load(_full())
    graph = sc.agent_type(1).controller.formation
    assert graph.leader == 0 and graph.members == (1, 2, 3)
    np.testing.assert_allclose(graph.inverse, np.array([[3, 2, 1], [2, 4, 2], [1, 2, 3]]) / 4)
    assert graph.needs == {1: (0, 2, 3), 2: (0, 1, 3), 3: (0, 1, 2)}


def test_printed_term_is_the_stacked_inverse():
    sc = _load(_full())
    agents = [AgentCore(sc, i) for i in range(4)]
    rng = np.random.default_rng(5)
    states = rng.normal(size=(4, 6))
    vel = states[:, [1, 3, 5]]
    LB = np.array([[2.0, -1, 0], [-1, 2, -1], [0, -1, 2]])
    slopes = np.array([[5.0, 5, 5], [3, 15, 5], [5, 5, 5]])
    # Stacked: e' = ((L + B) (x) I)(v - v_0), C = A^-1 O e'.
    e_dot = LB @ (vel[1:] - vel[0])
    C = np.linalg.inv(LB) @ (slopes * e_dot)
    for i in (1, 2, 3):
        ctrl = agents[i].controller
        consensus = [NeighbourSample(1.0, states[i], states[j], j, 0.0)
                     for j in range(4) if j != i]
        inp = ControlInput(0.0, 0, states[i], states[i], np.zeros(3), np.zeros(6), np.zeros(6))
        np.testing.assert_allclose(ctrl.printed_term(inp, consensus), C[i - 1], atol=1e-12)
        # The distributed variant is another term (the departure is not a no-op).
        assert not np.allclose(slopes[i - 1] * e_dot[i - 1] / 2.0, C[i - 1])


def test_printed_coupling_refuses_missing_links():
    data = _full()
    data['graphs']['modes'][0]['edges'] = [[2, 1], [4, 1], [2, 3], [3, 2], [3, 4], [4, 3]]
    with pytest.raises(ConfigError) as err:
        _load(data)
    assert err.value.key == 'graphs.modes[1]'
    assert 'agent 2 to receive from agents 4' in str(err.value)


@pytest.mark.parametrize('edges, key', [
    ([[2, 3], [3, 2], [3, 4], [4, 3]], 'controller.formation_graph.edges'),
    ([[2, 1], [3, 1], [4, 1], [2, 1]], 'controller.formation_graph.edges[4]'),
    ([[1, 2]], 'controller.formation_graph.edges[1]'),
    ([[2, 1, -1.0]], 'controller.formation_graph.edges[1]'),
])
def test_bad_formation_graph(edges, key):
    data = _full()
    data['controller']['formation_graph']['edges'] = edges
    with pytest.raises(ConfigError) as err:
        _load(data)
    assert err.value.key == key


def test_formation_graph_only_with_printed_coupling():
    data = _full()
    data['controller']['coupling'] = 'distributed'
    with pytest.raises(ConfigError) as err:
        _load(data)
    assert err.value.key == 'controller.formation_graph'


def test_agent_core_tells_the_law_who_sent_each_sample():
    seen = []
    sc = _load(_full())
    agents = [AgentCore(sc, i) for i in range(4)]
    law = agents[2].controller
    original = law.command

    def spy(inp, consensus):
        seen.append([(s.sender, s.stamp) for s in consensus])
        return original(inp, consensus)
    law.command = spy
    for _ in range(3):
        results = [(i, a.step()) for i, a in enumerate(agents)]
        for sender, res in results:
            for j, other in enumerate(agents):
                if j != sender:
                    other.receive(sender, res.t, res.tick, res.output)
    assert seen[0] == []
    assert sorted(s for s, _ in seen[2]) == [0, 1, 3]      # leader and both followers
    assert all(stamp == pytest.approx(sc.dt) for _, stamp in seen[2])
    a_ij, own, theirs = NeighbourSample(0.5, np.zeros(2), np.ones(2), 7, 1.5)
    assert a_ij == 0.5 and theirs.tolist() == [1.0, 1.0]


def _printed_term_by_hand(ctrl, inp, consensus):
    """Return the term summed sample by sample: the reference for missing samples."""
    graph = ctrl.formation
    vel = {s.sender: s[2][ctrl.vel] for s in consensus}
    vel[ctrl.index] = inp.x_hat[ctrl.vel]
    out = np.zeros(len(ctrl.vel))
    for col, k in enumerate(graph.members):
        m_ik = graph.inverse[graph.members.index(ctrl.index), col]
        if k not in vel:
            continue
        e_dot_k = sum((w * (vel[k] - vel[j]) for j, w in graph.neighbours[k] if j in vel),
                      np.zeros(len(ctrl.vel)))
        out += m_ik * ctrl.slopes[k] * e_dot_k
    return out


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), present=st.lists(st.booleans(), min_size=4,
                                                          max_size=4))
def test_printed_term_with_missing_samples_is_the_sum_by_hand(seed, present):
    """
    Senders whose sample is missing drop out exactly as in the term summed by hand.

    Failing case: reading a missing velocity as 0 (not leaving it out) differs.
    """
    sc = _load(_full())
    agents = [AgentCore(sc, i) for i in range(4)]
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(4, 6))
    for i in (1, 2, 3):
        ctrl = agents[i].controller
        consensus = [NeighbourSample(1.0, states[i], states[j], j, 0.0)
                     for j in range(4) if j != i and present[j]]
        inp = ControlInput(0.0, 0, states[i], states[i], np.zeros(3), np.zeros(6), np.zeros(6))
        got = ctrl.printed_term(inp, consensus)
        np.testing.assert_allclose(got, _printed_term_by_hand(ctrl, inp, consensus),
                                   atol=1e-12)
        zeros = [NeighbourSample(1.0, states[i], states[j] if present[j] else np.zeros(6), j,
                                 0.0) for j in range(4) if j != i]
        if not all(present[j] for j in range(4) if j != i):
            assert not np.allclose(ctrl.printed_term(inp, zeros), got)
