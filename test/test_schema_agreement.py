"""Prove that what the running nodes do on DDS is what ``msg_schemas/`` says."""

import json
from pathlib import Path
import subprocess
import time

from ft_formation import schemas
from ft_formation.launch_util import isolated_ros_env, ProcessGroup, resolve_executable
import pytest
import yaml

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'
LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'

REPO = Path(__file__).resolve().parents[1]
EXAMPLE1 = YU2024 / 'example1.yaml'
CASE2 = LIU2018 / 'case2_printed.yaml'


def test_every_schema_file_is_known_and_complete():
    """Each file in msg_schemas/ is loaded by the code and has the required sections."""
    files = {p.stem for p in (REPO / 'msg_schemas').glob('*.yaml')}
    assert files == set(schemas.SCHEMA_NAMES)
    for name in schemas.SCHEMA_NAMES:
        data = yaml.safe_load((REPO / 'msg_schemas' / f'{name}.yaml').read_text())
        assert {'topic', 'type', 'qos', 'fields', 'publishers'} <= set(data), name
        assert data['qos']['why'], name


def test_telemetry_labels_match_schema_groups():
    """The agent core's telemetry vector is labelled exactly as the schema lists it."""
    from ft_formation.core.agent import AgentCore
    from ft_formation.core.scenario import load_scenario
    agent = AgentCore(load_scenario(EXAMPLE1), 1)
    result = agent.step()
    groups = [label.split('.')[0] for label in result.telemetry_names]
    # The allocator group is empty for the direct allocator (it reports nothing).
    expected = [g for g in schemas.load_schema('agent_telemetry')['labels']
                if g not in ('used_stamp', 'alloc')]
    assert list(dict.fromkeys(groups)) == expected
    assert len(result.telemetry_names) == len(result.telemetry_values)


def test_allocator_telemetry_is_the_alloc_group_before_used_stamp(tmp_path):
    """An allocator's named values are the group alloc, in the schema's place."""
    from ft_formation.core.agent import AgentCore
    from ft_formation.core.scenario import load_scenario
    data = yaml.safe_load(EXAMPLE1.read_text())
    q = len(data['agents']['model']['B'][0])
    data['allocator'] = {'type': 'fault_weighted_qp',
                         'effectiveness': [[float(i == j) for j in range(q)] for i in range(q)]}
    path = tmp_path / 'alloc.yaml'
    path.write_text(yaml.safe_dump(data))
    agent = AgentCore(load_scenario(path), 1)
    result = agent.step()
    groups = [label.split('.')[0] for label in result.telemetry_names]
    expected = [g for g in schemas.load_schema('agent_telemetry')['labels'] if g != 'used_stamp']
    assert list(dict.fromkeys(groups)) == expected
    alloc = [n for n in result.telemetry_names if n.startswith('alloc.')]
    assert alloc == [f'alloc.{name}' for name in agent.allocator.telemetry_names]
    assert 'allocator' in schemas.load_schema('agent_telemetry')['sizes']
    assert len(result.telemetry_names) == len(result.telemetry_values)


def test_seed004_telemetry_output_and_physics_labels_match_schemas():
    """Seed 004 agents: telemetry groups as listed, output of p entries, physics of n."""
    import warnings
    from ft_formation.core.agent import AgentCore
    from ft_formation.core.scenario import load_scenario
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        sc = load_scenario(CASE2)
    agent = AgentCore(sc, 0)
    result = agent.step()
    groups = [label.split('.')[0] for label in result.telemetry_names]
    expected = [g for g in schemas.load_schema('agent_telemetry')['labels']
                if g not in ('used_stamp', 'alloc')]
    assert list(dict.fromkeys(groups)) == expected
    assert len(result.telemetry_names) == len(result.telemetry_values)
    assert agent.out_size == sc.model.p == len(result.output)
    assert schemas.labels('agent_output', {'n_out': agent.out_size}) == ['out.0', 'out.1']
    assert schemas.load_schema('agent_output')['labels'] == {'out': 'n_out'}
    assert 'n_out' in schemas.load_schema('agent_output')['sizes']
    assert schemas.labels('physics_state', {'n': sc.model.n}) == [f'x.{k}' for k in range(4)]
    assert len(result.state_after) == sc.model.n
    seed000 = AgentCore(load_scenario(EXAMPLE1), 0)
    assert seed000.out_size == seed000.n
    phys = schemas.load_schema('physics_state')
    assert phys['topic'] == '/agent_{id}/physics_state'
    assert phys['type'] == 'sensor_msgs/msg/JointState'
    assert (phys['qos']['reliability'], phys['qos']['history'], phys['qos']['depth']) == (
        'reliable', 'keep_last', 10)
    assert set(schemas.drop_reasons('physics_state')) == {
        'unknown_sender', 'wrong_length', 'malformed', 'non_finite'}


def test_recorder_records_the_physics_topic():
    """The recorder subscribes to every schema topic, physics_state included."""
    from ft_formation.nodes.recorder import schema_topics
    topics = dict(schema_topics(3))
    assert topics['/agent_3/physics_state'] == 'physics_state'


@pytest.mark.ros
def test_publishers_use_the_schema_topic_type_and_qos(tmp_path):
    """Start the nodes and compare every publisher's type and QoS with its schema."""
    env = isolated_ros_env()
    import rclpy
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('schema_probe', context=context)
    try:
        with ProcessGroup() as group:
            common = ['--ros-args', '-p', f'scenario:={EXAMPLE1}']
            for exe, extra in (('topology_manager', []), ('fault_injector', []),
                               ('reference', []), ('agent', ['-p', 'agent_id:=1'])):
                group.start(resolve_executable(exe) + common + extra, env=env,
                            log_path=tmp_path / f'{exe}.log')
            checks = {'agent_output': 1, 'agent_telemetry': 1, 'topology': None,
                      'fault_state': 1, 'fault_response': None, 'reference': None,
                      'diagnostics': None}
            deadline = time.monotonic() + 30
            seen = {}
            while time.monotonic() < deadline and len(seen) < len(checks):
                for name, agent in checks.items():
                    topic = schemas.topic(name, agent)
                    infos = node.get_publishers_info_by_topic(topic)
                    if infos:
                        seen[name] = infos
                time.sleep(0.2)
            assert set(seen) == set(checks), sorted(set(checks) - set(seen))
            # Agent 1 subscribes to the outputs of its possible in-neighbours only.
            from ft_formation.core.scenario import load_scenario
            graphs = load_scenario(EXAMPLE1).graphs
            sources = {j + 1 for g in graphs for j, _ in g.in_neighbours(0)}
            assert sources and sources != {2, 3, 4}
            expected = {j: int(j in sources) for j in (2, 3, 4)}
            # Discovery of the agent's subscriptions may lag that of its publishers (a CI
            # run saw no subscriber yet): poll, then judge. A subscription to a wrong
            # source still fails after the wait.
            deadline = time.monotonic() + 15
            while True:
                counts = {j: node.count_subscribers(schemas.topic('agent_output', j))
                          for j in (2, 3, 4)}
                if counts == expected or time.monotonic() > deadline:
                    break
                time.sleep(0.2)
            assert counts == expected, (counts, sources)
            for name, infos in seen.items():
                spec = schemas.load_schema(name)
                for info in infos:
                    assert info.topic_type == spec['type'], (name, info.topic_type)
                    qos = info.qos_profile
                    want_rel = {'reliable': ReliabilityPolicy.RELIABLE,
                                'best_effort': ReliabilityPolicy.BEST_EFFORT}
                    want_dur = {'volatile': DurabilityPolicy.VOLATILE,
                                'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}
                    assert qos.reliability == want_rel[spec['qos']['reliability']], name
                    assert qos.durability == want_dur[spec['qos']['durability']], name
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_cli_simulate_and_bad_scenario(tmp_path):
    """``ft-formation simulate`` writes summary and plot; a bad file exits 2, one line."""
    out = tmp_path / 'sim'
    proc = subprocess.run(resolve_executable('ft-formation') + [
        'simulate', str(EXAMPLE1), '--duration', '3', '--out', str(out)],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['headline']['settling_time'] is not None
    assert (out / 'formation.png').stat().st_size > 10_000
    bad = tmp_path / 'bad.yaml'
    bad.write_text(EXAMPLE1.read_text().replace('rate: 100.0', 'rate: .nan'))
    proc = subprocess.run(resolve_executable('ft-formation') + ['check', str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(bad) in lines[0] and 'rate' in lines[0], lines
