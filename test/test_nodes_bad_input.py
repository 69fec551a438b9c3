"""Integration: bad input never crashes a node (real processes, real DDS)."""

import json
import math
import os
from pathlib import Path
import subprocess
import time

from ft_formation.launch_util import isolated_ros_env, ProcessGroup, resolve_executable
import pytest

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'
LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'


REPO = Path(__file__).resolve().parents[1]
EXAMPLE1 = YU2024 / 'example1.yaml'

pytestmark = pytest.mark.ros


def _start(group, exe, args, env, tmp_path):
    return group.start(resolve_executable(exe) + ['--ros-args'] + args, env=env,
                       log_path=tmp_path / f'{exe}.log')


def _joint_state(frame, values, stamp, names):
    """Return a JointState as a neighbour would send it (stamp: wall time, default now)."""
    from sensor_msgs.msg import JointState     # ROS only where the ROS tests run
    msg = JointState()
    now = time.time() if stamp is None else stamp
    msg.header.stamp.sec = int(now)
    msg.header.stamp.nanosec = int((now % 1) * 1e9)
    msg.header.frame_id = frame
    msg.position = [float(v) for v in values]
    msg.name = names
    return msg


def test_bad_scenario_exits_2_with_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(EXAMPLE1.read_text().replace('count: 4', 'count: 4\n  colour: red', 1))
    for exe, extra in (('agent', ['-p', 'agent_id:=1']), ('topology_manager', []),
                       ('fault_injector', []), ('reference', []), ('recorder', []),
                       ('vehicles', [])):
        proc = subprocess.run(
            resolve_executable(exe) + ['--ros-args', '-p', f'scenario:={bad}'] + extra,
            env=isolated_ros_env(), capture_output=True, text=True, timeout=60)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2, (exe, proc.stderr)
        assert len(lines) == 1, (exe, lines)
        assert str(bad) in lines[0] and 'colour' in lines[0], lines[0]


@pytest.mark.parametrize('exe, args, key', [
    ('vehicles', ['-p', 'fail_safe:=coast'], 'fail_safe'),
    ('vehicles', ['-p', 'agent_ids:=[1,9]'], 'agent_ids'),
    ('vehicles', ['-p', 'odometry_position:=[0,99]'], 'odometry_position'),
    ('vehicles', ['-p', 'command_timeout:=0.0'], 'hold_after'),
    ('agent', ['-p', 'agent_id:=1', '-p', 'vehicle:=remote'], 'vehicle')])
def test_bad_vehicle_parameters_exit_2_with_one_line(exe, args, key):
    """The vehicles node's and the agent's vehicle parameters: one line naming the key."""
    proc = subprocess.run(
        resolve_executable(exe) + ['--ros-args', '-p', f'scenario:={EXAMPLE1}'] + args,
        env=isolated_ros_env(), capture_output=True, text=True, timeout=60)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and key in lines[0], proc.stderr


def test_agent_id_out_of_range_exits_2():
    proc = subprocess.run(
        resolve_executable('agent') + ['--ros-args', '-p', f'scenario:={EXAMPLE1}',
                                       '-p', 'agent_id:=9'],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert 'agent_id' in proc.stderr and '1..4' in proc.stderr


@pytest.fixture
def ros_node():
    """Yield an rclpy node of the test process in a fresh isolated domain."""
    env = isolated_ros_env()
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_probe', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor, env
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def _spin_until(executor, predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if predicate():
            return True
    return False


def test_agent_drops_and_counts_bad_messages(ros_node, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from ft_formation.ros.qos import qos_for
    node, executor, env = ros_node
    topo = node.create_publisher(String, '/formation/topology', qos_for('topology'))
    start = time.time() + 1.0
    adjacency = [[0, 0, 0, 1], [1, 0, 0, 1], [0, 1, 0, 0], [1, 0, 0, 0]]
    topo.publish(String(data=json.dumps({
        'sender': 'topology_manager', 'start_time': start, 'mode': 1, 'since': 0.0,
        'name': 'fixed', 'switch_index': 0, 'adjacency': adjacency})))
    counters = {}

    def on_diag(msg):
        for status in msg.status:
            if status.hardware_id == 'agent_1':
                counters.update({kv.key: kv.value for kv in status.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    telemetry = []
    node.create_subscription(JointState, '/agent_1/telemetry',
                             lambda m: telemetry.append(m), qos_for('agent_telemetry'))
    bad = node.create_publisher(JointState, '/agent_4/output', qos_for('agent_output'))
    scenario = tmp_path / 'example1_max_age.yaml'   # Example 1 with expiring samples
    scenario.write_text(EXAMPLE1.read_text().replace(
        '  loss: {type: none}', '  loss: {type: none}\n  max_age: 1.0', 1))
    with ProcessGroup() as group:
        agent = _start(group, 'agent', ['-p', f'scenario:={scenario}', '-p', 'agent_id:=1'],
                       env, tmp_path)
        assert _spin_until(executor, lambda: bad.get_subscription_count() > 0, 20)
        assert _spin_until(executor, lambda: len(telemetry) > 5, 20)

        def sample(frame='agent_4', values=(0.0, 0.0, 0.0, 0.0), stamp=None, names=None):
            return _joint_state(frame, values, stamp, names or
                                [f'out.{k}' for k in range(len(values))])
        for msg in (sample(frame='agent_7'), sample(frame='intruder'),
                    sample(values=(0.0, 1.0)), sample(values=(0.0, math.nan, 0.0, 0.0)),
                    sample(stamp=time.time() + 30.0), sample(stamp=time.time() - 5.0),
                    sample(names=['a', 'b', 'c', 'd']), sample(values=(math.inf,) * 4)):
            bad.publish(msg)
        wanted = {'dropped.unknown_sender': 2, 'dropped.wrong_length': 1,
                  'dropped.non_finite': 2, 'dropped.malformed': 2, 'dropped.stale': 1}

        def all_counted():
            return all(int(counters.get(k, 0)) >= v for k, v in wanted.items())
        assert _spin_until(executor, all_counted, 15), counters
        before = len(telemetry)
        assert _spin_until(executor, lambda: len(telemetry) > before + 20, 10)
        assert agent.poll() is None, 'the agent died on bad input'


def _injector_probe(node):
    """Subscribe to the injector's answers and agent 2's faults; return them and a publisher."""
    from std_msgs.msg import String
    from ft_formation.ros.qos import qos_for
    responses, states = [], []
    node.create_subscription(String, '/fault_injector/response',
                             lambda m: responses.append(m.data), qos_for('fault_response'))
    node.create_subscription(String, '/agent_2/fault_state',
                             lambda m: states.append(json.loads(m.data)), qos_for('fault_state'))
    cmd = node.create_publisher(String, '/fault_injector/command', qos_for('fault_command'))
    return responses, states, cmd


def test_fault_command_out_of_range_is_rejected_and_state_kept(ros_node, tmp_path):
    from std_msgs.msg import String
    node, executor, env = ros_node
    responses, states, cmd = _injector_probe(node)
    with ProcessGroup() as group:
        injector = _start(group, 'fault_injector', ['-p', f'scenario:={EXAMPLE1}'], env,
                          tmp_path)
        assert _spin_until(executor, lambda: states and cmd.get_subscription_count(), 20)
        first = states[-1]
        for text in ('agent=2 channel=1 type=loe value=1.5 start=now',
                     'agent=9 channel=1 type=bias value=0.1',
                     'agent=2 channel=3 type=bias value=0.1',
                     'agent=2 colour=red'):
            cmd.publish(String(data=text))
        assert _spin_until(executor, lambda: len(responses) >= 4, 10), responses
        assert all(r.startswith('rejected: ') for r in responses[:4]), responses
        assert 'value' in responses[0] or '[0, 1]' in responses[0], responses[0]
        assert states[-1] == first, 'a rejected command changed the fault state'
        cmd.publish(String(data='agent=2 channel=1 type=loe value=0.5 start=now'))
        assert _spin_until(executor, lambda: len(responses) >= 5 and len(states) >= 2, 10)
        assert responses[4].startswith('accepted: ')
        assert states[-1]['revision'] == first['revision'] + 1
        assert states[-1]['faults'][-1]['type'] == 'loe'
        assert injector.poll() is None


def test_fault_injector_survives_accepted_and_rejected_commands_in_turn(ros_node, tmp_path):
    """
    Accepted and rejected commands in turn never stop the injector (issue 13, item 5).

    The sequence that killed it: an accepted lock, four rejected commands (agent out of
    range, value out of range, unknown name in an expression, garbage), an accepted clear,
    and one more accepted command whose answer must still come.
    """
    from std_msgs.msg import String
    from ft_formation.ros.qos import qos_for
    node, executor, env = ros_node
    responses = []
    node.create_subscription(String, '/fault_injector/response',
                             lambda m: responses.append(m.data), qos_for('fault_response'))
    cmd = node.create_publisher(String, '/fault_injector/command', qos_for('fault_command'))
    sequence = ['agent=1 channel=1 type=lock start=now', 'agent=7 channel=1 type=bias value=1',
                'agent=1 channel=1 type=loe value=3', 'agent=1 channel=1 type=loe value=sinx(t)',
                'garbage !!', 'clear agent=1', 'agent=2 channel=2 type=bias value=0.1']
    expected = ['accepted', 'rejected', 'rejected', 'rejected', 'rejected', 'accepted',
                'accepted']
    with ProcessGroup() as group:
        injector = _start(group, 'fault_injector', ['-p', f'scenario:={EXAMPLE1}'], env,
                          tmp_path)
        assert _spin_until(executor, lambda: cmd.get_subscription_count() > 0, 20)
        for k, text in enumerate(sequence):
            cmd.publish(String(data=text))
            assert _spin_until(executor, lambda: len(responses) > k, 10), (text, responses)
            time.sleep(0.2)              # a node that dies on its log call is gone by now
            assert injector.poll() is None, (text, (tmp_path / 'fault_injector.log').read_text())
        assert [r.split(':')[0] for r in responses] == expected, responses


def test_live_fault_command_from_the_cli(ros_node, tmp_path):
    """
    ``ft-formation fault`` prints the injector's answer: 0 accepted, 1 rejected, 2 none.

    Issue 13, item 6: it used to print 'sent' for commands that never arrived.
    """
    from std_msgs.msg import String
    from ft_formation.ros.qos import qos_for
    node, executor, env = ros_node
    states = []
    node.create_subscription(String, '/agent_3/fault_state',
                             lambda m: states.append(json.loads(m.data)), qos_for('fault_state'))
    fault = resolve_executable('ft-formation') + ['fault']
    proc = subprocess.run(fault + ['--wait', '1', 'agent=3', 'channel=2', 'type=bias',
                                   'value=0.25'], env=env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and 'no fault_injector' in proc.stderr, proc.stderr
    with ProcessGroup() as group:
        _start(group, 'fault_injector', ['-p', f'scenario:={EXAMPLE1}'], env, tmp_path)
        assert _spin_until(executor, lambda: bool(states), 20)
        proc = subprocess.run(fault + ['agent=3', 'channel=2', 'type=bias', 'value=0.25',
                                       'start=now'], env=env, capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith('accepted: agent 3') and '[id=' not in proc.stdout
        assert _spin_until(executor, lambda: len(states) >= 2, 10)
        assert states[-1]['faults'][-1]['value'] == pytest.approx(0.25)
        revision = states[-1]['revision']
        proc = subprocess.run(fault + ['agent=3', 'channel=2', 'type=loe', 'value=7'],
                              env=env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 1 and proc.stdout.startswith('rejected: '), proc.stdout
        _spin_until(executor, lambda: False, 1.0)
        assert states[-1]['revision'] == revision      # nothing applied


def test_live_commands_off_means_no_command_subscription(ros_node, tmp_path):
    """``-p live_commands:=false``: nobody on the domain can change the faults (item 7)."""
    from std_msgs.msg import String
    node, executor, env = ros_node
    responses, states, cmd = _injector_probe(node)
    with ProcessGroup() as group:
        injector = _start(group, 'fault_injector', ['-p', f'scenario:={EXAMPLE1}', '-p',
                                                    'live_commands:=false'], env, tmp_path)
        assert _spin_until(executor, lambda: bool(states), 20)   # it is up and publishing
        _spin_until(executor, lambda: False, 1.0)
        assert cmd.get_subscription_count() == 0
        cmd.publish(String(data='agent=2 channel=1 type=bias value=0.1'))
        _spin_until(executor, lambda: False, 1.5)
        assert responses == [] and len(states) == 1 and injector.poll() is None
    with ProcessGroup() as group:
        proc = _start(group, 'fault_injector', ['-p', f'scenario:={EXAMPLE1}', '-p',
                                                'live_commands:=1'], env, tmp_path)
        assert proc.wait(timeout=30) == 2
        assert 'live_commands: must be true or false' in (tmp_path / 'fault_injector.log'
                                                          ).read_text()


def test_a_resent_command_id_is_applied_once(ros_node, tmp_path):
    """The same ``id=`` twice: two identical answers, one change of the fault state."""
    from std_msgs.msg import String
    node, executor, env = ros_node
    responses, states, cmd = _injector_probe(node)
    with ProcessGroup() as group:
        _start(group, 'fault_injector', ['-p', f'scenario:={EXAMPLE1}'], env, tmp_path)
        assert _spin_until(executor, lambda: states and cmd.get_subscription_count(), 20)
        for _ in range(2):
            cmd.publish(String(data='agent=2 channel=1 type=bias value=0.1 id=abc123'))
        assert _spin_until(executor, lambda: len(responses) >= 2, 10), responses
        _spin_until(executor, lambda: False, 0.5)
        assert responses[0] == responses[1] and responses[0].endswith(' [id=abc123]')
        assert responses[0].startswith('accepted: ')
        assert states[-1]['revision'] == states[0]['revision'] + 1
        assert len(states[-1]['faults']) == len(states[0]['faults']) + 1


def test_agent_drops_and_counts_bad_physics_messages(ros_node, tmp_path):
    """A seed 004 agent validates /agent_<j>/physics_state like neighbour samples."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from ft_formation.ros.qos import qos_for
    node, executor, env = ros_node
    topo = node.create_publisher(String, '/formation/topology', qos_for('topology'))
    topo.publish(String(data=json.dumps({
        'sender': 'topology_manager', 'start_time': time.time() + 1.0, 'mode': 1,
        'since': 0.0, 'name': 'complete_K3', 'switch_index': 0,
        'adjacency': [[0, 1, 1], [1, 0, 1], [1, 1, 0]]})))
    counters = {}

    def on_diag(msg):
        for status in msg.status:
            if status.hardware_id == 'agent_1':
                counters.update({kv.key: kv.value for kv in status.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    telemetry = []
    node.create_subscription(JointState, '/agent_1/telemetry',
                             lambda m: telemetry.append(m), qos_for('agent_telemetry'))
    bad = node.create_publisher(JointState, '/agent_2/physics_state', qos_for('physics_state'))
    scenario = LIU2018 / 'case2_printed.yaml'
    with ProcessGroup() as group:
        agent = _start(group, 'agent', ['-p', f'scenario:={scenario}', '-p', 'agent_id:=1'],
                       env, tmp_path)
        assert _spin_until(executor, lambda: bad.get_subscription_count() > 0, 30)
        assert _spin_until(executor, lambda: len(telemetry) > 5, 20)

        def state(frame='agent_2', values=(0.0, 0.0, 0.0, 0.0), stamp=None, names=None):
            return _joint_state(frame, values, stamp, names or
                                [f'x.{k}' for k in range(len(values))])
        for msg in (state(frame='agent_3'), state(values=(0.0, 1.0)),
                    state(values=(0.0, math.nan, 0.0, 0.0)), state(stamp=time.time() + 30.0),
                    state(names=['a', 'b', 'c', 'd']), state(values=(math.inf,) * 4)):
            bad.publish(msg)
        wanted = {'dropped.physics.unknown_sender': 1, 'dropped.physics.wrong_length': 1,
                  'dropped.physics.non_finite': 2, 'dropped.physics.malformed': 2}

        def all_counted():
            return all(int(counters.get(k, 0)) >= v for k, v in wanted.items())
        assert _spin_until(executor, all_counted, 15), counters
        before = len(telemetry)
        assert _spin_until(executor, lambda: len(telemetry) > before + 20, 10)
        assert agent.poll() is None, 'the agent died on bad physics input'
        # agents 2 and 3 are not running: agent 1 keeps using their initial states (late)
        assert int(counters.get('physics.2.late', 0)) > 0, counters
