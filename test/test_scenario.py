"""Tests of the scenario loader ``ft_formation.core.scenario``."""

import copy
from pathlib import Path

from ft_formation.core.channel import Link
from ft_formation.core.controllers.delayed_consensus_tracker import feasibility_residual
from ft_formation.core.errors import ConfigError
from ft_formation.core.expr import VectorFunction
from ft_formation.core.graph import Graph
from ft_formation.core.scenario import load_scenario, Scenario, scenario_from_dict
import numpy as np
import pytest
import yaml

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'
LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'


PARAMS = Path(__file__).resolve().parents[1] / 'params'
DEFAULT = PARAMS / 'default.yaml'
EXAMPLE1 = YU2024 / 'example1.yaml'


def _data(path=DEFAULT):
    return yaml.safe_load(path.read_text())


def _write(tmp_path, data, name='bad.yaml'):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def _fails(path, key, fragment=''):
    """Load ``path``; assert a ConfigError naming the file and ``key``; return it."""
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    err = info.value
    text = str(err)
    assert '\n' not in text
    assert text.startswith(f'{path}: ')
    assert err.file == str(path)
    assert err.key == key, text
    assert f': {key}: ' in text
    assert fragment in text, text
    return err


# ------------------------------------------------------------------ the shipped files
def test_default_loads():
    """Check params/default.yaml loads into the documented fields."""
    sc = load_scenario(DEFAULT)
    assert isinstance(sc, Scenario)
    assert sc.name == 'default' and sc.file == str(DEFAULT)
    assert sc.duration == 40.0 and sc.rate == 50.0 and sc.dt == pytest.approx(0.02)
    assert sc.seed == 7 and sc.n_agents == 6
    m = sc.model
    assert (m.n, m.q, m.nw, m.p) == (4, 2, 4, 4)
    assert sc.x0.shape == (6, 4)
    assert len(sc.offsets) == 6 and all(isinstance(h, VectorFunction) for h in sc.offsets)
    assert all(h.size == 4 for h in sc.offsets)
    assert sc.reference.size == 4
    assert sc.disturbance is None
    assert len(sc.graphs) == 3 and all(isinstance(g, Graph) for g in sc.graphs)
    assert [g.name for g in sc.graphs] == ['ring_chord', 'star_chain', 'tree_root4']
    assert all(g.has_spanning_tree() for g in sc.graphs)
    assert sc.switching.n_modes == 3 and sc.initial_mode == 0
    assert sc.link.max_delay() == 0.4 and sc.link.max_age == 2.0
    assert sc.link.delay['mu_bar'] == pytest.approx(0.2, abs=1e-6)
    assert isinstance(sc.link.make_link(0, 1, sc.seed), Link)
    assert [f['agent'] for f in sc.faults] == [2, 5, 3]          # kept 1-based
    assert sc.observer.kind == 'eso' and sc.observer.compensate
    ctrl = sc.controller
    assert ctrl.kind == 'delayed_consensus_tracker' and ctrl.gains_source == 'default_design'
    assert len(ctrl.K1) == 3 and ctrl.K1[0].shape == (2, 4)
    assert ctrl.check['worst'] < 0
    assert ctrl.check['effectiveness_vertices'][:2] == [1.0, 0.4]
    assert ctrl.fault_on_feedforward
    assert sc.raw['name'] == 'default'
    with pytest.raises(ValueError):
        sc.x0[0, 0] = 1.0                                       # read-only
    # the hexagon: radius 3 at every instant
    pos = np.array([h(5.0)[[0, 2]] for h in sc.offsets])
    assert np.linalg.norm(pos, axis=1) == pytest.approx(np.full(6, 3.0))


def test_example1_loads_with_paper_numbers():
    """Check the Example 1 file carries the paper numbers."""
    sc = load_scenario(EXAMPLE1)
    assert sc.n_agents == 4 and sc.rate == 100.0 and sc.duration == 20.0
    assert sc.x0[0].tolist() == [20.0, 16.0, 13.0, 13.6]
    L = sc.graphs[0].laplacian()
    assert L.tolist() == [[1, 0, 0, -1], [-1, 2, 0, -1], [0, -1, 1, 0], [-1, 0, 0, 1]]
    assert sc.controller.gains_source == 'scenario'
    assert sc.controller.K1[0][0].tolist() == [16.0204, 7.2694, 0, 0]
    assert sc.controller.K2[0][1].tolist() == [0, 0, 0.3360, 0.0699]
    assert not sc.controller.fault_on_feedforward
    assert sc.observer.kind == 'none' and not sc.observer.compensate
    assert sc.faults == [] and sc.link.loss == {'type': 'none'}
    assert sc.switching.sample_path(20.0, np.random.default_rng(0)).mode_at(15.0) == 0
    # disturbance of agent 2 at t = 11.2 s: [0.5, 0.32, 0.24, 0.18] * 12 * 22/20
    w = sc.disturbance[1](11.2)
    assert w == pytest.approx(np.array([0.5, 0.32, 0.24, 0.18]) * 12 * 22 / 20)
    assert np.all(sc.disturbance[0](9.99) == 0) and np.all(sc.disturbance[3](12.0) == 0)
    # restored sign: h_i4 = d/dt h_i3, so Eq. (15) holds
    h, r = sc.offsets[2], sc.reference
    res = feasibility_residual(sc.model.A, sc.model.B, h(3.0), h.derivative(3.0), r(3.0),
                               r.derivative(3.0))
    assert res < 1e-6


def test_scenario_from_dict_matches_file():
    """Check a parsed mapping can be loaded without a file."""
    sc = scenario_from_dict(_data(EXAMPLE1), 'inline')
    assert sc.file == 'inline' and sc.n_agents == 4


# ------------------------------------------------------------------ bad inputs
def test_wrong_matrix_shape(tmp_path):
    """Check a B of the wrong height names the expected shape."""
    data = _data()
    data['agents']['model']['B'] = [[0, 0], [1, 0], [0, 1]]
    _fails(_write(tmp_path, data), 'agents.model.B', 'expected a 4x? matrix B')


def test_wrong_initial_state_row(tmp_path):
    """Check a short initial-state row names the agent."""
    data = _data()
    data['agents']['initial_states'][2] = [1.0, 0.0, 2.0]
    _fails(_write(tmp_path, data), 'agents.initial_states[3]', '6x4 matrix')


def test_wrong_initial_state_count(tmp_path):
    """Check a missing initial state is reported."""
    data = _data()
    data['agents']['initial_states'].pop()
    _fails(_write(tmp_path, data), 'agents.initial_states', 'got 5 rows')


def test_wrong_cy_width(tmp_path):
    """Check a Cy of the wrong width is reported."""
    data = _data()
    data['agents']['model']['Cy'] = [[1, 0, 0]]
    _fails(_write(tmp_path, data), 'agents.model.Cy[1]', '?x4 matrix')


@pytest.mark.parametrize('where, key', [
    ((), 'durration'),
    (('links', 'delay'), 'links.delay.maxx'),
    (('observer',), None),
    (('graphs', 'modes', 0), 'graphs.modes[1].weights'),
])
def test_unknown_key(tmp_path, where, key):
    """Check unknown keys are errors at every level."""
    data = _data()
    node = data
    for part in where:
        node = node[part]
    if key is None:
        # observer parameters are checked by make_observer
        node['fault_nois'] = 1.0
        _fails(_write(tmp_path, data), 'observer', "unknown parameter 'fault_nois'")
        return
    node[key.rsplit('.', 1)[-1]] = 1
    _fails(_write(tmp_path, data), key, 'unknown key; expected one of')


@pytest.mark.parametrize('name', ['\n', 'a\nb', ' x', 'tab\t', ''])
def test_an_unknown_key_with_control_characters_is_shown_quoted_on_one_line(tmp_path, name):
    """A key that is a line break put one into the error (found by a fuzzer): now quoted."""
    data = _data()
    data['links'][name] = 1
    with pytest.raises(ConfigError) as info:
        load_scenario(_write(tmp_path, data))
    text = str(info.value)
    assert '\n' not in text and f'links.{name!r}' in text and 'unknown key' in text, text


def test_non_finite_value(tmp_path):
    """Check a .nan matrix entry is reported with its position."""
    text = DEFAULT.read_text().replace('A: [[0, 1, 0, 0],', 'A: [[0, .nan, 0, 0],', 1)
    _fails(_write(tmp_path, text), 'agents.model.A[1][2]', 'not a finite number')


def test_non_finite_scalar(tmp_path):
    """Check a .inf scalar is reported."""
    text = DEFAULT.read_text().replace('duration: 40.0', 'duration: .inf', 1)
    _fails(_write(tmp_path, text), 'duration', 'not a finite number')


def test_graph_without_spanning_tree(tmp_path):
    """Check a mode without a directed spanning tree is refused."""
    data = _data()
    data['graphs']['modes'][1]['edges'] = [[2, 1], [3, 1], [5, 4], [6, 5]]
    _fails(_write(tmp_path, data), 'graphs.modes[2]',
           'mode 2 (star_chain) has no directed spanning tree')


def test_graph_sized_wrong(tmp_path):
    """Check a Laplacian not sized N is refused."""
    data = _data(EXAMPLE1)
    data['graphs']['modes'][0]['laplacian'] = [[1, -1, 0], [0, 0, 0], [0, -1, 1]]
    _fails(_write(tmp_path, data), 'graphs.modes[1].laplacian', '4x4 matrix')


def test_graph_bad_laplacian(tmp_path):
    """Check a Laplacian with a non-zero row sum is refused."""
    data = _data(EXAMPLE1)
    data['graphs']['modes'][0]['laplacian'][0] = [1, 0, 0, 1]
    _fails(_write(tmp_path, data), 'graphs.modes[1].laplacian')


def test_edge_out_of_range(tmp_path):
    """Check an edge naming agent N + 1 is refused."""
    data = _data()
    data['graphs']['modes'][0]['edges'][1] = [7, 2]
    _fails(_write(tmp_path, data), 'graphs.modes[1].edges[2][1]', 'must be <= 6')


def test_infeasible_formation(tmp_path):
    """Check a flipped velocity offset fails Eq. (15)."""
    data = _data()
    data['formation']['offsets'][1] = '-1.2*cos(0.4*t + phi)'
    _fails(_write(tmp_path, data), 'formation.offsets',
           'infeasible formation for agent 1 at t=0.00 s: Eq. (15) residual 2.4 > 1e-06')


def test_infeasible_reference_reported_on_later_agent(tmp_path):
    """Check per-agent offsets and the agent named in the message."""
    data = _data(EXAMPLE1)
    # per-agent offsets: agent 3's velocity offset flipped
    shared = data['formation']['offsets']
    per_agent = [list(shared) for _ in range(4)]
    per_agent[2][3] = '0.77*sin(0.7*t + phi)'
    data['formation']['offsets'] = per_agent
    err = _fails(_write(tmp_path, data), 'formation.offsets',
                 'infeasible formation for agent 3 at t=')
    assert "(h and r must satisfy B~(h'+r'-A(h+r)) = 0)" in str(err)


def test_bad_offset_expression(tmp_path):
    """Check an offset expression error names the component."""
    data = _data()
    data['formation']['offsets'][2] = '3*cos(0.4*t + psi)'
    _fails(_write(tmp_path, data), 'formation.offsets[3]', "unknown name 'psi'")


def test_reserved_variable(tmp_path):
    """Check formation variables cannot shadow t, i, N, pi, e."""
    data = _data()
    data['formation']['variables'] = {'t': '1'}
    _fails(_write(tmp_path, data), 'formation.variables.t', 'reserved')


def test_delay_slope_too_steep(tmp_path):
    """Check a delay slope of 1 or more is refused."""
    data = _data()
    data['links']['delay'] = {'type': 'function', 'expr': '0.6 - 0.6*cos(2*t)', 'max': 1.2}
    _fails(_write(tmp_path, data), 'links.delay.expr', "|tau'(t)| = 1.2")


def test_delay_above_max(tmp_path):
    """Check a delay above its declared max is refused."""
    data = _data()
    data['links']['delay']['max'] = 0.3
    _fails(_write(tmp_path, data), 'links.delay.expr', 'exceeds max 0.3')


def test_negative_delay(tmp_path):
    """Check a negative delay is refused."""
    data = _data()
    data['links']['delay']['expr'] = '0.1*sin(t)'
    _fails(_write(tmp_path, data), 'links.delay.expr', '< 0')


def test_delay_slope_above_declared_mu_bar(tmp_path):
    """Check a delay steeper than its declared mu_bar is refused."""
    data = _data()
    data['links']['delay']['mu_bar'] = 0.1
    _fails(_write(tmp_path, data), 'links.delay.expr', 'mu_bar 0.1')


def test_negative_delay_max(tmp_path):
    """Check a negative delay bound is refused."""
    data = _data()
    data['links']['delay'] = {'type': 'uniform', 'max': -0.1}
    _fails(_write(tmp_path, data), 'links.delay.max', 'must be >= 0')


def test_loss_probability_above_one(tmp_path):
    """Check a loss probability above 1 is refused."""
    data = _data()
    data['links']['loss']['p'] = 1.5
    _fails(_write(tmp_path, data), 'links.loss.p', 'must be <= 1')


def test_bad_fault_spec(tmp_path):
    """Check fault_from_spec errors are wrapped with the fault position."""
    data = _data()
    data['faults'][1]['channel'] = 3
    _fails(_write(tmp_path, data), 'faults[2]', 'channel')
    data = _data()
    data['faults'][0]['type'] = 'leo'
    _fails(_write(tmp_path, data), 'faults[1]', "unknown fault type 'leo'")


def test_fault_agent_out_of_range(tmp_path):
    """Check a fault on agent N + 1 is refused."""
    data = _data()
    data['faults'][2]['agent'] = 7
    _fails(_write(tmp_path, data), 'faults[3]', 'agent: must be in 1..6, got 7')


def test_gains_that_do_not_stabilise(tmp_path):
    """Check negated paper gains fail the stability check."""
    data = _data(EXAMPLE1)
    data['controller']['gains']['K1'] = (-np.array(data['controller']['gains']['K1'])).tolist()
    _fails(_write(tmp_path, data), 'controller.gains', 'mode 1')


def test_gain_shape(tmp_path):
    """Check a gain of the wrong shape names the expected shape."""
    data = _data(EXAMPLE1)
    data['controller']['gains']['K2'] = [[0.3360, 0.0699, 0, 0]]
    _fails(_write(tmp_path, data), 'controller.gains.K2', '2x4 matrix')


def test_per_mode_gains(tmp_path):
    """Check per-mode gains load and need one matrix per mode."""
    data = _data()
    K = [[1.0, 2.0, 0, 0], [0, 0, 1.0, 2.0]]
    K2 = [[0.1, 0.2, 0, 0], [0, 0, 0.1, 0.2]]
    data['controller']['gains'] = {'K1': [K, K, K], 'K2': [K2, K2, K2]}
    data['faults'] = []
    sc = load_scenario(_write(tmp_path, data, 'ok.yaml'))
    assert sc.controller.gains_source == 'scenario' and len(sc.controller.K2) == 3
    data['controller']['gains'] = {'K1': [K, K], 'K2': [K2, K2]}
    _fails(_write(tmp_path, data), 'controller.gains.K1', 'expected 3 gain matrices')


def test_malformed_yaml(tmp_path):
    """Check a YAML syntax error is reported with its line."""
    text = DEFAULT.read_text().replace('rate: 50.0', 'rate: [50.0', 1)
    err = _fails(_write(tmp_path, text), '<yaml>', 'invalid YAML: line ')
    assert 'line' in err.message


def test_duplicate_yaml_key(tmp_path):
    """Check a duplicate YAML key is an error."""
    text = DEFAULT.read_text() + '\nseed: 8\n'
    _fails(_write(tmp_path, text), '<yaml>', "duplicate key 'seed'")


def test_missing_file(tmp_path):
    """Check a missing file is a ConfigError."""
    _fails(tmp_path / 'nope.yaml', '<file>', 'cannot read')


def test_top_level_not_mapping(tmp_path):
    """Check a top level that is not a mapping is refused."""
    _fails(_write(tmp_path, '- 1\n- 2\n'), '<root>', 'expected a mapping')


def test_missing_required(tmp_path):
    """Check a missing required key is reported."""
    data = _data()
    del data['rate']
    _fails(_write(tmp_path, data), 'rate', 'missing required key')


def test_switching_matrix_shape(tmp_path):
    """Check rate bounds must be s x s."""
    data = _data()
    data['switching']['rates_low'] = [[0, 0.2], [0.5, 0]]
    _fails(_write(tmp_path, data), 'switching.rates_low', 'expected a 3x3 matrix')


def test_switching_bounds_crossed(tmp_path):
    """Check a lower rate bound above the upper one is refused."""
    data = _data()
    data['switching']['rates_low'][0][1] = 0.9
    _fails(_write(tmp_path, data), 'switching', 'exceeds the upper one at (1, 2)')


def test_switching_initial_mode_range(tmp_path):
    """Check the initial mode must be a graph mode."""
    data = _data()
    data['switching']['initial_mode'] = 4
    _fails(_write(tmp_path, data), 'switching.initial_mode', 'must be <= 3')


def test_other_switching_laws(tmp_path):
    """Check the semi_markov, markov and fixed laws load and validate."""
    data = _data()
    data['switching'] = {'law': 'semi_markov', 'initial_mode': 2,
                         'jump': [[0, 0.5, 0.5], [0.3, 0, 0.7], [1, 0, 0]],
                         'sojourn': [{'law': 'weibull', 'shape': 2, 'scale': 4},
                                     {'law': 'exponential', 'rate': 0.5},
                                     {'law': 'uniform', 'low': 1, 'high': 3}]}
    sc = load_scenario(_write(tmp_path, data, 'sm.yaml'))
    assert sc.initial_mode == 1 and sc.switching.n_modes == 3
    data['switching'] = {'law': 'markov', 'generator': [[0, 1, 1], [1, 0, 1], [1, 1, 0]]}
    assert load_scenario(_write(tmp_path, data, 'mk.yaml')).switching.n_modes == 3
    data['switching'] = {'law': 'fixed', 'schedule': [[0.0, 2], [10.0, 3]]}
    sc = load_scenario(_write(tmp_path, data, 'fx.yaml'))
    assert sc.initial_mode == 1
    assert sc.switching.sample_path(40.0).mode_at(12.0) == 2
    data['switching'] = {'law': 'fixed', 'schedule': [[1.0, 2]]}
    _fails(_write(tmp_path, data), 'switching.schedule[1]', 'start at time 0.0')
    data['switching'] = {'law': 'semi_markov', 'jump': [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
                         'sojourn': [{'law': 'weibull', 'shape': 2}] * 3}
    _fails(_write(tmp_path, data), 'switching.sojourn[1].scale', 'missing required key')


def test_unknown_observer_kind(tmp_path):
    """Check an unknown observer kind is refused."""
    data = _data()
    data['observer'] = {'type': 'kalman'}
    _fails(_write(tmp_path, data), 'observer.type', "unknown observer 'kalman'; expected one of")


def test_other_link_models(tmp_path):
    """Check constant delay and Gilbert-Elliott loss load."""
    data = _data()
    data['links'] = {'delay': {'type': 'constant', 'value': 0.1},
                     'loss': {'type': 'gilbert_elliott', 'p_gb': 0.05, 'p_bg': 0.5}}
    sc = load_scenario(_write(tmp_path, data, 'ge.yaml'))
    assert sc.link.max_delay() == 0.1 and sc.link.max_age is None
    assert sc.link.loss == {'type': 'gilbert_elliott', 'p_gb': 0.05, 'p_bg': 0.5,
                            'loss_good': 0.0, 'loss_bad': 1.0}
    assert isinstance(sc.link.make_link(2, 3, 1), Link)


def test_numeric_string_accepted(tmp_path):
    """Check numbers PyYAML reads as strings are accepted."""
    # PyYAML reads 1e-6 (no dot) as a string; numeric fields accept it.
    text = DEFAULT.read_text().replace('feasibility_tolerance: 1.0e-6',
                                       'feasibility_tolerance: 1e-6', 1)
    load_scenario(_write(tmp_path, text, 'ok.yaml'))


def test_bad_disturbance(tmp_path):
    """Check disturbance length and evaluation errors."""
    data = _data(EXAMPLE1)
    data['agents']['disturbance'] = data['agents']['disturbance'][:3]
    _fails(_write(tmp_path, data), 'agents.disturbance', 'expected 4 expressions')
    data = _data(EXAMPLE1)
    data['agents']['disturbance'][0] = 'log(t - 5)'
    _fails(_write(tmp_path, data), 'agents.disturbance', 'math domain error')


def test_raw_is_independent_copy(tmp_path):
    """Check loading does not modify the given mapping."""
    data = _data(EXAMPLE1)
    before = copy.deepcopy(data)
    scenario_from_dict(data, 'x')
    assert data == before


def test_max_age_below_delay(tmp_path):
    """Check max_age must exceed the largest delay."""
    data = _data()
    data['links']['max_age'] = 0.3
    _fails(_write(tmp_path, data), 'links.max_age', 'must exceed the largest delay 0.4 s')


# ------------------------------------------------------------------ Delta A, design, gains file
EXAMPLE2 = YU2024 / 'example2.yaml'
EXAMPLE3 = YU2024 / 'example3.yaml'


def test_example2_and_3_load():
    """Check the Example 2 and 3 files load with the paper's numbers."""
    sc2 = load_scenario(EXAMPLE2)
    assert sc2.n_agents == 4 and len(sc2.graphs) == 3 and sc2.link.max_delay() == 0.0
    assert sc2.graphs[1].laplacian().tolist() == [[0, 0, 0, 0], [-1, 1, 0, 0],
                                                  [-1, -1, 2, 0], [0, 0, -1, 1]]
    assert len(sc2.faults) == 8 and sc2.controller.gains_source == 'default_design'
    assert sc2.uncertainty_report is None and sc2.model.delta_A is None
    assert sc2.design == {'method': 'delayed_consensus_hinf_uncertain_faults', 'gamma': 10.5,
                          'c4': 0.6, 'delta': [0.25, 0.25, 0.25], 'tau_bar': 0.01,
                          'mu_bar': 0.0, 'vertices': 2, 'H': [[1, 0, 0, 0], [0, 0, 1, 0]]}
    sc3 = load_scenario(EXAMPLE3)
    assert (sc3.n_agents, sc3.model.n, sc3.model.q) == (6, 6, 3)
    assert sc3.link.max_delay() == 1.2 and sc3.link.delay['mu_bar'] == 0.6
    assert sc3.controller.gains_source == 'scenario'
    assert sc3.controller.K1[2][2].tolist() == [0, 0, 0, 0, 0.2605, 1.0671]
    dA = sc3.model.delta_A(1.0)
    assert dA[1, 5] == pytest.approx(np.sin(1.0)) and dA[2, 3] == pytest.approx(np.cos(1.0))
    assert dA[4, 5] == pytest.approx(np.sin(1.0)) and np.count_nonzero(dA) == 3
    assert np.allclose(sc3.model.E, 0.5 * np.eye(6)) and np.allclose(sc3.model.G_a, sc3.model.E)
    assert sc3.design['gamma'] == 5.5 and sc3.design['E'] == sc3.design['G_a']
    # the six offsets sum to zero: the formation centre is mean(x_i - h_i) = mean(x_i)
    assert np.allclose(sum(h(3.7) for h in sc3.offsets), 0.0, atol=1e-12)


def _with_delta(data, delta=None, unc=None):
    model = data['agents']['model']
    if delta is not None:
        model['delta_A'] = delta
    if unc is not None:
        model['uncertainty'] = unc
    return data


def test_delta_a_loads_as_time_matrix(tmp_path):
    """Check agents.model.delta_A becomes a picklable t -> (n, n) callable."""
    import pickle
    delta = [[0, 0, 0, 0], ['0.1*sin(t)', 0, 0, 0], [0, 0, 0, 0.2], [0, 0, 0, 0]]
    sc = load_scenario(_write(tmp_path, _with_delta(_data(EXAMPLE1), delta)))
    dA = sc.model.delta_A
    assert dA(2.0)[1, 0] == pytest.approx(0.1 * np.sin(2.0)) and dA(2.0)[2, 3] == 0.2
    assert dA.shape == (4, 4) and not dA.is_constant
    again = pickle.loads(pickle.dumps(dA))
    assert np.array_equal(again(0.7), dA(0.7))
    rep = sc.uncertainty_report
    assert rep['within_bound'] is False and rep['design_bound_norm'] == 0.0
    assert rep['max_delta_A_norm'] == pytest.approx(0.2, abs=1e-6)
    assert rep['first_violation_t'] == 0.0
    # the nominal A is what the controller and the gain check use
    assert np.array_equal(sc.model.A, load_scenario(EXAMPLE1).model.A)


@pytest.mark.parametrize('delta, key, fragment', [
    ([[0, 0], [0, 0]], 'agents.model.delta_A', 'expected a 4x4 matrix'),
    ([[0, 0, 0, 0]] * 3 + [[0, 0, 0]], 'agents.model.delta_A[4]', 'row has 3 entries'),
    ([[0, 0, 0, 0]] * 3 + [[0, 0, 'x', 0]], 'agents.model.delta_A[4][3]', "unknown name 'x'"),
    ([[0, 0, 0, 0]] * 3 + [[0, True, 0, 0]], 'agents.model.delta_A[4][2]', 'a boolean'),
    ([[0, 0, 0, 0]] * 3 + [[0, 0, 0, 'log(t - 1)']], 'agents.model.delta_A',
     'cannot evaluate'),
    ([[0, 0, 0, 0]] * 3 + [[0, 0, 0, '1/(t - 1)']], 'agents.model.delta_A', 'division'),
])
def test_bad_delta_a(tmp_path, delta, key, fragment):
    """Check malformed delta_A entries name the entry."""
    _fails(_write(tmp_path, _with_delta(_data(EXAMPLE1), delta)), key, fragment)


def test_uncertainty_report_invertible_and_within(tmp_path):
    """Check a Delta A inside E F G_a is reported within the bound (||E^-1 dA G^-1||)."""
    delta = [[0, 0, 0, 0], [0, 0, 0, '0.2*cos(t)'], [0, 0, 0, 0], [0, 0, 0, 0]]
    unc = {'E': (0.5 * np.eye(4)).tolist(), 'G_a': (0.5 * np.eye(4)).tolist()}
    sc = load_scenario(_write(tmp_path, _with_delta(_data(EXAMPLE1), delta, unc)))
    rep = sc.uncertainty_report
    assert rep['within_bound'] is True and rep['violations'] == 0
    assert rep['test'] == '||E^-1 Delta A(t) G_a^-1||_2 <= 1'
    assert rep['max_F_norm'] == pytest.approx(0.8, rel=1e-6)
    assert rep['max_F_norm_t'] == pytest.approx(0.0)
    assert rep['grid_points'] == 2001 and rep['grid_step'] == pytest.approx(0.01)
    assert rep['design_bound_norm'] == pytest.approx(0.25)
    # uncertainty alone: the simulated Delta A = 0 is trivially within
    data = _with_delta(_data(EXAMPLE1), None, unc)
    rep0 = scenario_from_dict(data, 'x').uncertainty_report
    assert rep0['within_bound'] is True and rep0['max_F_norm'] == 0.0


def test_uncertainty_report_singular_e_checks_the_range(tmp_path):
    """Check a rank-deficient E: range condition plus ||E^+ dA G^+||_2 (pseudo-inverse)."""
    E = np.zeros((4, 1))
    E[1, 0] = 1.0                            # uncertainty only in the east acceleration row
    G = np.array([[0.0, 0.0, 0.0, 2.0]])     # driven by the north velocity
    unc = {'E': E.tolist(), 'G_a': G.tolist()}
    inside = [[0, 0, 0, 0], [0, 0, 0, '1.5*sin(t)'], [0, 0, 0, 0], [0, 0, 0, 0]]
    rep = scenario_from_dict(_with_delta(_data(EXAMPLE1), inside, unc), 'x') \
        .uncertainty_report
    assert rep['within_bound'] is True and 'E^+' in rep['test']
    assert rep['max_F_norm'] == pytest.approx(0.75, rel=1e-4)
    too_big = [[0, 0, 0, 0], [0, 0, 0, '2.5*sin(t)'], [0, 0, 0, 0], [0, 0, 0, 0]]
    rep = scenario_from_dict(_with_delta(_data(EXAMPLE1), too_big, unc), 'x') \
        .uncertainty_report
    assert rep['within_bound'] is False and rep['max_F_norm'] == pytest.approx(1.25, rel=1e-4)
    outside = [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, '0.1'], [0, 0, 0, 0]]   # wrong row
    rep = scenario_from_dict(_with_delta(_data(EXAMPLE1), outside, unc), 'x') \
        .uncertainty_report
    assert rep['within_bound'] is False and rep['max_range_residual'] == pytest.approx(0.1)
    assert rep['violations'] == rep['grid_points']


def test_example3_uncertainty_report_violates_the_bound():
    """Check seed 000 Ex. 3: ||E^-1 dA G_a^-1|| = 4 max(|cos t|, sqrt 2 |sin t|) > 1."""
    rep = load_scenario(EXAMPLE3).uncertainty_report
    assert rep['within_bound'] is False
    assert rep['max_F_norm'] == pytest.approx(4 * np.sqrt(2), rel=1e-4)
    assert rep['violations'] == rep['grid_points'] == 1501
    assert rep['max_delta_A_norm'] == pytest.approx(np.sqrt(2), rel=1e-4)


@pytest.mark.parametrize('unc, key, fragment', [
    ({'E': [[1.0]]}, 'agents.model.uncertainty.G_a', 'missing required key'),
    ({'E': [[1.0]], 'G_a': [[1.0]]}, 'agents.model.uncertainty.E', 'expected a 4x? matrix'),
    ({'E': np.eye(4).tolist(), 'G_a': [[1.0, 0.0]]}, 'agents.model.uncertainty.G_a[1]',
     'row has 2 numbers'),
    ({'E': np.eye(4).tolist(), 'G_a': np.eye(4).tolist(), 'F': 1}, 'agents.model.uncertainty.F',
     'unknown key'),
    ([1, 2], 'agents.model.uncertainty', 'expected a mapping'),
])
def test_bad_uncertainty(tmp_path, unc, key, fragment):
    """Check malformed agents.model.uncertainty entries."""
    _fails(_write(tmp_path, _with_delta(_data(EXAMPLE1), None, unc)), key, fragment)


def test_design_passthrough(tmp_path):
    """Check the top-level design mapping is exposed unchanged; {} when absent."""
    assert load_scenario(DEFAULT).design == {}
    data = _data(EXAMPLE1)
    data['design'] = {'method': 'anything', 'nested': {'k': [1, 2]}, 'gamma': 3.0}
    sc = load_scenario(_write(tmp_path, data))
    assert sc.design == data['design']
    sc.design['nested']['k'].append(3)          # a copy: the raw data is untouched
    assert sc.raw['design']['nested']['k'] == [1, 2]
    data['design'] = [1, 2]
    _fails(_write(tmp_path, data), 'design', 'expected a mapping')


def _example1_gains(tmp_path, K1=None, K2=None, modes=1, name='g.yaml'):
    from ft_formation.core.gains_file import write_gains_file
    sc = load_scenario(EXAMPLE1)
    k1 = np.array(sc.controller.K1[0]) if K1 is None else np.array(K1)
    k2 = np.array(sc.controller.K2[0]) if K2 is None else np.array(K2)
    write_gains_file(tmp_path / 'gains' / name, 'delayed_consensus_tracker',
                     modes=[{'K1': k1, 'K2': k2}] * modes, scenario='seed000_example1',
                     method='test', meta={'gamma': 12.5})
    data = _data(EXAMPLE1)
    data['controller']['gains'] = {'file': f'gains/{name}'}
    return data


def test_gains_file_loads_relative_to_the_scenario(tmp_path, monkeypatch):
    """Check controller.gains.file is read relative to the scenario's directory."""
    data = _example1_gains(tmp_path)
    path = _write(tmp_path, data, 'scn.yaml')
    monkeypatch.chdir('/')
    sc = load_scenario(path)
    assert sc.controller.gains_source == 'file'
    assert sc.controller.K1[0].tolist() == load_scenario(EXAMPLE1).controller.K1[0].tolist()
    gf = sc.controller.gains_file
    assert gf['file'] == str(tmp_path / 'gains' / 'g.yaml')
    assert gf['method'] == 'test' and gf['design'] == {'gamma': 12.5}
    assert sc.controller.check['worst'] < 0


def test_gains_file_errors(tmp_path):
    """Check gains-file problems are ConfigErrors at controller.gains.file."""
    key = 'controller.gains.file'
    data = _data(EXAMPLE1)
    data['controller']['gains'] = {'file': 'missing.yaml'}
    _fails(_write(tmp_path, data), key, 'cannot read gains file')
    (tmp_path / 'junk.yaml').write_text('kind: other\n')
    data['controller']['gains'] = {'file': 'junk.yaml'}
    _fails(_write(tmp_path, data), key, 'not a gains file')
    (tmp_path / 'broken.yaml').write_text('kind: [unclosed\n')
    data['controller']['gains'] = {'file': 'broken.yaml'}
    _fails(_write(tmp_path, data), key, 'gains file')
    data['controller']['gains'] = {'file': 'junk.yaml', 'design': 'default'}
    _fails(_write(tmp_path, data), 'controller.gains.design', 'unknown key')
    data['controller']['gains'] = {'file': 3}
    _fails(_write(tmp_path, data), key, 'expected a string')
    # number of modes must match the graphs
    _fails(_write(tmp_path, _example1_gains(tmp_path, modes=2)), key,
           'has 2 modes, the scenario has 1 graph modes')
    # wrong shape
    _fails(_write(tmp_path, _example1_gains(tmp_path, K1=[[1.0, 2.0]])), key,
           'modes[1].K1 must be 2x4')
    # gains that do not stabilise fail check_gains, at the same key
    bad = -np.array(load_scenario(EXAMPLE1).controller.K1[0])
    _fails(_write(tmp_path, _example1_gains(tmp_path, K1=bad)), key, 'closed loop max Re')


# ------------------------------------------------------------------ seed 004
CASE1 = LIU2018 / 'case1_printed.yaml'
CASE2 = LIU2018 / 'case2_printed.yaml'


@pytest.fixture
def quiet():
    """Silence the expected load-time warnings (Case 2's Assumption 2.2 report)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        yield


def test_seed004_cases_load(quiet):
    """The four seed 004 files load; printed gains give Hurwitz loops; sizes as printed."""
    for name, kind in (('case1_printed', 'output_coupled_constant'),
                       ('case1_decentralised', 'decentralised_ftc'),
                       ('case2_printed', 'output_coupled_adaptive'),
                       ('case2_decentralised', 'decentralised_ftc')):
        sc = load_scenario(LIU2018 / f'{name}.yaml')
        assert sc.controller.kind == kind and sc.controller.law in ('constant', 'adaptive',
                                                                    'decentralised')
        assert sc.controller.check['hurwitz'], name
        assert sc.observer.kind == 'uio'
    c1 = load_scenario(CASE1)
    assert (c1.model.n, c1.model.q, c1.model.p) == (6, 4, 3)
    assert np.linalg.matrix_rank(c1.model.B) == 3             # rank-deficient: allowed
    assert c1.controller.Kx.shape == (4, 6) and c1.controller.Kc.shape == (4, 3)
    assert c1.controller.g == 1.0 and c1.interaction is None
    c2 = load_scenario(CASE2)
    assert c2.controller.tau == (1.0, 1.0, 1.0) and c2.controller.d0 == (1.0, 1.0, 1.0)
    assert c2.controller.Xi.shape == (2, 2) and c2.interaction.kind == 'sin_coupling'
    assert c2.model.A[3, 1] == -0.6366


def _case(path=CASE2):
    return yaml.safe_load(path.read_text())


@pytest.mark.parametrize('change, key, fragment', [
    (lambda d: d['controller']['gains'].update(Kx=[[1.0, 2.0]]), 'controller.gains.Kx[1]',
     'expected a 1x4 matrix'),
    (lambda d: d['controller']['gains'].update(Ld=[[1.0, 2.0, 3.0]]),
     'controller.gains.Ld[1]', '1x2'),
    (lambda d: d['controller']['gains'].update(Xi=[[1.0, 2.0]]), 'controller.gains.Xi',
     '2x2'),
    (lambda d: d['controller']['gains'].update(Xi=[[1.0, '.nan'], [0, 1]]),
     'controller.gains.Xi[1][2]', 'expected a number'),
    (lambda d: d['controller']['gains'].pop('Xi'), 'controller.gains.Xi', 'missing'),
    (lambda d: d['controller'].update(tau=-1.0), 'controller.tau', 'must be > 0'),
    (lambda d: d['controller'].update(tau=[1.0, 2.0]), 'controller.tau', 'expected 3'),
    (lambda d: d['controller'].update(d0='x'), 'controller.d0', 'expected a number'),
    (lambda d: d['controller'].update(g=1.0), 'controller.g', 'unknown key'),
    (lambda d: d['controller'].update(type='seed004_other'), 'controller.type',
     "unknown controller 'seed004_other'; expected one of"),
    (lambda d: d['controller'].update(fault_on_feedforward=True),
     'controller.fault_on_feedforward', 'unknown key'),
    (lambda d: d['observer'].update(type='eso', design=None) or d['observer'].pop('design'),
     'observer.type', 'needs an observer that estimates the fault'),
    (lambda d: d['graphs']['modes'][0].update(edges=[[1, 2], [2, 1], [1, 3], [3, 1],
                                                     [2, 3]]),
     'graphs.modes[1]', 'undirected'),
    (lambda d: d['formation'].update(offsets=[0, 0, 0, 'sin(t)']), 'formation.offsets',
     'must be 0 for output_coupled_adaptive'),
    (lambda d: d['formation'].update(reference=[0.1, 0, 0, 0]), 'formation.reference',
     'must be 0 for output_coupled_adaptive'),
    (lambda d: d['interaction'].update(state=5), 'interaction.state', 'must be <= 4'),
    (lambda d: d['interaction'].update(row=0), 'interaction.row', 'must be >= 1'),
    (lambda d: d['interaction'].update(type='spring'), 'interaction.type', 'unknown value'),
    (lambda d: d['interaction'].update(weights=[[0, 1], [1, 0]]), 'interaction.weights',
     '3x3'),
    (lambda d: d['interaction']['weights'][0].__setitem__(1, -0.3),
     'interaction.weights[1][2]', '>= 0'),
    (lambda d: d['interaction']['weights'][1].__setitem__(1, 0.3),
     'interaction.weights[2][2]', 'diagonal'),
    (lambda d: d['interaction']['bound'].update(La=[[1.0]]), 'interaction.bound.La', '3x3'),
    (lambda d: d['interaction']['bound'].update(Ca=[[1.0, 0.0]]),
     'interaction.bound.Ca[1]', '4 numbers'),
    (lambda d: d['interaction'].pop('bound'), 'interaction.bound', 'missing'),
    (lambda d: d['interaction'].update(colour='red'), 'interaction.colour', 'unknown key'),
])
def test_seed004_bad_input_names_the_key(tmp_path, quiet, change, key, fragment):
    """Every seed 004 key's bad value is a one-line ConfigError naming that key."""
    data = _case()
    change(data)
    _fails(_write(tmp_path, data), key, fragment)


def test_seed004_constant_bad_g_and_kg(tmp_path, quiet):
    """controller.g must be > 0; K_g must be m x p."""
    data = _case(CASE1)
    data['controller']['g'] = 0.0
    _fails(_write(tmp_path, data), 'controller.g', 'must be > 0')
    data = _case(CASE1)
    data['controller']['gains']['Kg'] = [[1.0, 2.0, 3.0]]
    _fails(_write(tmp_path, data), 'controller.gains.Kg', 'expected a 4x3 matrix')


def test_seed000_still_requires_full_rank_b(tmp_path):
    """Only seed 004 controllers accept a rank-deficient B (Case 1); seed 000 does not."""
    data = _case(CASE1)
    data['controller'] = {'type': 'delayed_consensus_tracker'}   # Case 1's UIO kept
    _fails(_write(tmp_path, data), 'agents.model.B', 'full column rank')


def test_seed004_unstable_gains_warn_but_load(tmp_path, quiet):
    """A closed loop that is not Hurwitz is warned about, not refused (printed gains run)."""
    import warnings
    data = _case(CASE1)
    data['controller']['gains']['Kg'] = (-np.array(data['controller']['gains']['Kg'])).tolist()
    path = _write(tmp_path, data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        sc = load_scenario(path)
    assert not sc.controller.check['hurwitz']
    assert any('not Hurwitz' in str(w.message) for w in caught)


def test_seed004_gains_files(tmp_path, quiet):
    """controller.gains.file and observer.file read seed 004 gains files (relative)."""
    from ft_formation.core.gains_file import write_gains_file
    printed = load_scenario(CASE2)
    write_gains_file(tmp_path / 'g' / 'c2.yaml', 'output_coupled_adaptive',
                     gains={'Kx': printed.controller.Kx, 'Ld': printed.controller.Kc,
                            'Xi': printed.controller.Xi, 'Kg': [[9.0, 9.0]]},
                     meta={'theorem': '4.2', 'note': 'printed'})
    data = _case()
    data['controller']['gains'] = {'file': 'g/c2.yaml'}
    sc = load_scenario(_write(tmp_path, data))
    assert sc.controller.gains_source == 'file'
    assert np.array_equal(sc.controller.Xi, printed.controller.Xi)
    assert sc.controller.gains_file['meta'] == {'theorem': '4.2', 'note': 'printed'}
    # the UIO from a file: H and J1 of the placement design, design 'given' implied
    from ft_formation.core.uio import make_uio
    m = printed.model
    obs = make_uio(m.A, m.B, m.Cy, printed.dt, design='placement')
    write_gains_file(tmp_path / 'g' / 'uio.yaml', 'uio',
                     gains={'H': obs.matrices.H, 'J1': obs.matrices.J1})
    write_gains_file(tmp_path / 'g' / 'h_only.yaml', 'output_coupled_constant',
                     gains={'H': obs.matrices.H, 'J1': obs.matrices.J1})
    data['observer'] = {'type': 'uio', 'file': 'g/uio.yaml'}
    sc = load_scenario(_write(tmp_path, data))
    assert sc.observer.params['design'] == 'given'
    assert np.allclose(sc.observer.params['H'], obs.matrices.H)
    assert sc.observer.gains_file['file'] == str(tmp_path / 'g' / 'uio.yaml')
    # errors: one line naming the key
    data['controller'] = {'type': 'seed004_constant', 'gains': {'file': 'g/uio.yaml'}}
    _fails(_write(tmp_path, data), 'controller.gains.file', "the gains are for 'uio'")
    data['controller'] = {'type': 'seed004_constant', 'gains': {'file': 'g/h_only.yaml'}}
    _fails(_write(tmp_path, data), 'controller.gains.file', 'has no Kx')
    data = _case()
    data['controller']['gains'] = {'file': 'nowhere.yaml'}
    _fails(_write(tmp_path, data), 'controller.gains.file', 'cannot read gains file')
    (tmp_path / 'bad.yaml').write_text('format: ft_formation/seed004-gains-v1\nKx: [[1, 2]]\n')
    data['controller']['gains'] = {'file': 'bad.yaml'}
    _fails(_write(tmp_path, data, 'scn.yaml'), 'controller.gains.file', 'has no Ld')
    (tmp_path / 'short.yaml').write_text('format: ft_formation/seed004-gains-v1\n'
                                         'Kx: [[1, 2]]\nLd: [[1, 2]]\nXi: [[1, 2], [3, 4]]\n')
    data['controller']['gains'] = {'file': 'short.yaml'}
    _fails(_write(tmp_path, data, 'scn.yaml'), 'controller.gains.file', 'Kx')
    data = _case()
    data['observer'] = {'type': 'uio', 'file': 'g/c2.yaml'}
    _fails(_write(tmp_path, data), 'observer.file', 'has no H')
    data['observer'] = {'type': 'eso', 'file': 'g/uio.yaml'}
    _fails(_write(tmp_path, data), 'observer.file', 'takes no gains file')
    data['observer'] = {'type': 'uio', 'file': 'g/uio.yaml', 'design': 'paper'}
    _fails(_write(tmp_path, data), 'observer.design', "must be 'given'")
    data['observer'] = {'type': 'uio', 'file': 'g/uio.yaml', 'H': [[1.0]]}
    _fails(_write(tmp_path, data), 'observer.H', 'not both')
