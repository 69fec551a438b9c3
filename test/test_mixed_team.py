"""
Teams of several agent types (issue 8, item 5): ``params/mixed_team.yaml``.

A planar leader driven open loop, two planar and two spatial followers: each type with
its own model, dimensions and methods, the formation error over the declared formation
components, the payload crossing between types on the shared entries only.
"""

import copy
import json
from pathlib import Path
import subprocess

from ft_formation.core.agent import AgentCore
from ft_formation.core.engine import simulate
from ft_formation.core.errors import ConfigError
from ft_formation.core.metrics import summarize
from ft_formation.core.run_trace import trace_layout
from ft_formation.core.scenario import load_scenario, scenario_from_dict
from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
MIXED = REPO / 'params' / 'mixed_team.yaml'
DURATION = 20.0


@pytest.fixture(scope='module')
def scenario():
    return load_scenario(MIXED)


@pytest.fixture(scope='module')
def raw():
    return yaml.safe_load(MIXED.read_text())


@pytest.fixture(scope='module')
def trace(scenario):
    return simulate(scenario, duration=DURATION)


def _load(data):
    return scenario_from_dict(data, 'mixed.yaml')


def test_types_members_and_payload_names(scenario):
    assert not scenario.uniform
    assert [t.name for t in scenario.types] == ['leader', 'planar', 'spatial']
    assert scenario.agent_types == (0, 1, 1, 2, 2)
    assert [scenario.agent_type(i).model.n for i in range(5)] == [4, 4, 4, 6, 6]
    assert scenario.agent_type(0).controller.kind == 'open_loop'
    assert scenario.agent_type(3).controller.kind == 'delayed_consensus_tracker'
    assert scenario.agent_type(3).payload == ('x', 'vx', 'y', 'vy', 'z', 'vz')
    assert scenario.space.leader == 0 and scenario.space.position == (0, 2, 4)
    assert [len(row) for row in scenario.x0] == [4, 4, 4, 6, 6]


def test_a_single_model_scenario_is_one_type_with_the_top_level_methods():
    sc = load_scenario(REPO / 'params' / 'default.yaml')
    assert sc.uniform and len(sc.types) == 1 and sc.agent_types == (0,) * 6
    kind = sc.agent_type(2)
    assert kind.model is sc.model and kind.controller is sc.controller
    assert sc.space.components == ('x1', 'x2', 'x3', 'x4') and trace_layout(sc) is None


def test_the_payload_of_another_type_is_read_on_the_shared_entries(scenario):
    core = AgentCore(scenario, 3)                    # spatial agent 4, fed by the leader
    dst, src = core._maps[0]
    assert list(dst) == [0, 1, 2, 3] and list(src) == [0, 1, 2, 3]
    assert 3 not in core._maps                       # agent 5 is of its own type
    assert AgentCore(scenario, 1)._maps == {}         # planar agent 2: leader is planar too


def test_a_planar_agents_error_has_no_z_part_and_the_leader_none(trace):
    err = trace.error
    assert err.shape == (5, trace.t.size, 6)
    assert np.all(np.isnan(err[0]))                   # the leader is the reference
    assert np.all(err[1:3, :, 4:] == 0.0)             # planar: no z, vz
    # Agent 4 on x: x_4 - h_4 - (x_1 - h_1), from the raw arrays.
    k = 300
    expected = (trace.x[3, k, 0] - trace.h[3, k, 0]) - (trace.x[0, k, 0] - trace.h[0, k, 0])
    assert err[3, k, 0] == pytest.approx(expected, abs=1e-12)
    # and on z against r(t) (the leader has no z): r_z = 1, h_z = 3
    assert err[3, k, 4] == pytest.approx(trace.x[3, k, 4] - 4.0, abs=1e-12)
    assert np.all(trace.x[1, :, 4:] == 0.0)           # padding of the smaller agents


def test_the_mixed_team_holds_its_formation(trace):
    summary = summarize(trace)
    per_agent = summary['formation_error']['full']['per_agent']
    assert per_agent[0] is None                       # the leader is not measured
    assert all(0.0 < e < 0.02 for e in per_agent[1:]), per_agent
    # the spatial followers climbed to r_z + h_z = 4
    assert np.all(np.abs(trace.x[3:, -1, 4] - 4.0) < 0.02)
    assert summary['formation_error']['position_index'] == [0, 2, 4]


def test_a_wrong_cross_type_mapping_is_seen(raw):
    """
    The z check above can fail: a receiver that took z = 0 from the leader would miss z.

    Written as a scenario, that mistake is a spatial leader at altitude 0: the spatial
    agents, pulled towards it, no longer reach r_z + h_z = 4.
    """
    wrong = copy.deepcopy(raw)
    wrong['agents']['types']['leader'] = copy.deepcopy(wrong['agents']['types']['spatial'])
    wrong['agents']['types']['leader']['observer'] = {'type': 'none'}
    wrong['agents']['types']['leader']['controller'] = {
        'type': 'open_loop', 'input': [0, '-0.02*sin(0.1*t)', 0]}
    wrong['agents']['initial_states'][0] = [0.0, 0.5, 0.0, 0.2, 0.0, 0.0]
    bad = simulate(_load(wrong), duration=DURATION)
    assert np.max(np.abs(bad.x[3:, -1, 4] - 4.0)) > 0.1   # the good run: < 0.02


@pytest.mark.parametrize('edit, key', [
    (lambda d: d['agents'].update(members=['leader', 'planar', 'boat', 'spatial',
                                           'spatial']), 'agents.members[3]'),
    (lambda d: d['agents']['initial_states'].__setitem__(3, [0, 0, 0, 0]),
     'agents.initial_states[4]'),
    (lambda d: d['agents']['types']['planar'].update(components=['x', 'vx', 'y']),
     'agents.types.planar.components'),
    (lambda d: d['agents']['types']['planar'].update(components=['x', 'x', 'y', 'vy']),
     'agents.types.planar.components[2]'),
    (lambda d: d['formation'].update(components=['x', 'vx', 'y', 'vy', 'z', 'w']),
     'formation.components[6]'),
    (lambda d: d['formation'].update(components=['z', 'vz'], offsets=[0, 0],
                                     reference=[0, 0]), 'formation.components'),
    (lambda d: d['formation'].update(position=['x', 'q']), 'formation.position[2]'),
    (lambda d: d['formation'].update(leader=9), 'formation.leader'),
    (lambda d: d['agents'].update(count=4), 'agents.count'),
    (lambda d: d['formation']['offsets'].__setitem__(1, [0, 0, 0, 0]),
     'formation.offsets[2]'),
    (lambda d: d['faults'].append({'agent': 2, 'channel': 3, 'type': 'bias',
                                   'value': 1.0}), 'faults[3]'),
    (lambda d: d['agents']['types']['spatial'].update(components=['a', 'b', 'c', 'd', 'z',
                                                                  'vz']),
     'graphs.modes[1]'),
    (lambda d: d['agents'].update(disturbance=['0', '0']), 'agents.disturbance'),
    (lambda d: d['agents']['types']['planar'].update(colour='red'),
     'agents.types.planar.colour'),
    (lambda d: d.update(interaction={'type': 'sin_coupling'}), 'interaction'),
])
def test_bad_typed_teams_are_one_line_errors(raw, edit, key):
    data = copy.deepcopy(raw)
    edit(data)
    with pytest.raises(ConfigError) as info:
        _load(data)
    text = str(info.value)
    assert '\n' not in text and f': {key}:' in text, text


def test_a_fault_on_a_channel_the_agent_has_is_accepted(raw):
    data = copy.deepcopy(raw)
    data['faults'].append({'agent': 4, 'channel': 3, 'type': 'bias', 'value': 0.2})
    assert len(_load(data).faults) == 3


def test_check_reports_every_type(tmp_path):
    proc = subprocess.run(['ft-formation', 'check', str(MIXED)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report['leader'] == 1
    assert report['types']['spatial']['agents'] == [4, 5]
    assert report['types']['leader']['controller'] == 'open_loop'


@pytest.mark.ros
@pytest.mark.slow
def test_the_mixed_team_over_ros_as_offline(tmp_path, scenario):
    from ft_formation.report.bag import scenario_trace_from_bag
    out = tmp_path / 'ros'
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario',
                           str(MIXED), '--duration', str(DURATION), '--out', str(out),
                           '--start-delay', '4'], env=isolated_ros_env(),
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    short = simulate(scenario, duration=DURATION)
    from ft_formation.core.engine import with_duration
    ros = scenario_trace_from_bag(out / 'bag', with_duration(scenario, DURATION))
    assert ros.x.shape == short.x.shape
    # The leader's 4-entry samples reached the spatial agent 4 (6 entries) and were used.
    used = ros.used_stamp[3].get(1)
    assert used is not None and np.mean(np.isfinite(used)) > 0.9
    assert ros.links['1->4']['delivered'] > 0.9 * DURATION / scenario.dt * 0.9
    window = ros.t > 2.0
    assert_rms_parity(ros.error[1:], short.error[1:], window)
    # the spatial agents' z came through the bag at its place
    assert np.all(np.abs(ros.x[3:, -1, 4] - 4.0) < 0.05)
