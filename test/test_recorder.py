"""
The recorder node as a separate process: bag contents, self-stop and signals.

The test process plays the other nodes: it publishes a latched topology message (the
run's start time) and a few telemetry / output messages, then reads the MCAP bag back
with rosbags and compares every value with what it sent.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_probe import two_agents

REPO = Path(__file__).resolve().parents[1]
DURATION = 3.0
START_DELAY = 1.0
TELEMETRY_TICKS = 6

TINY = two_agents('tiny', 3, 20)

pytestmark = pytest.mark.ros


@pytest.fixture
def ros_test_env():
    """Return an environment with a ROS domain of this test alone, localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(40 + (os.getpid() + int(time.time() * 1000)) % 50)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONPATH'] = os.pathsep.join(
        p for p in (str(REPO), env.get('PYTHONPATH', '')) if p)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def scenario_file(tmp_path):
    """Write the tiny 2-agent, 1-D double-integrator scenario (20 Hz, 3 s)."""
    path = tmp_path / 'tiny.yaml'
    path.write_text(TINY, encoding='utf-8')
    return path


class Player:
    """The test's own ROS node: publishes what the run's nodes would."""

    def __init__(self, env, extra=()):
        """Create the node in its own context and domain, with its publishers."""
        import rclpy
        from rclpy.context import Context
        from ft_formation import schemas
        from ft_formation.ros.qos import message_class, qos_for
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']),
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node('recorder_test_player', context=self.context)
        self.schemas = schemas
        self.pubs = {}
        self.message_class = message_class
        for name, agent in (('topology', None), ('agent_telemetry', 1),
                            ('agent_telemetry', 2), ('agent_output', 1)):
            topic = schemas.topic(name, agent)
            self.pubs[topic] = self.node.create_publisher(message_class(name), topic,
                                                          qos_for(name))
        for topic in extra:
            self.pubs[topic] = self.node.create_publisher(message_class('topology'), topic,
                                                          10)

    def wait_for_recorder(self, proc, timeout=20.0) -> None:
        """Wait until the recorder has subscribed to every topic we publish."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                time.sleep(0.3)   # let the matching finish on both sides
                return
            assert proc.poll() is None, 'recorder died at start'
            time.sleep(0.05)
        raise AssertionError('recorder did not subscribe in time')

    def now(self) -> float:
        """Return ROS time in seconds."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def publish_topology(self, start_time: float) -> dict:
        """Publish the latched topology JSON; return it."""
        data = {'sender': 'topology_manager', 'start_time': start_time, 'mode': 1,
                'name': 'ring', 'since': 0.0, 'switch_index': 0,
                'adjacency': [[0, 1], [1, 0]]}
        msg = self.message_class('topology')(data=json.dumps(data))
        self.pubs[self.schemas.topic('topology')].publish(msg)
        return data

    def publish_telemetry(self, start_time: float) -> dict:
        """Publish TELEMETRY_TICKS ticks per agent (+ one malformed); return what was sent."""
        sent = {}
        for agent in (1, 2):
            neighbours = (3 - agent,)
            names = self.schemas.labels('agent_telemetry', {'n': 2, 'q': 1}, neighbours)
            topic = self.schemas.topic('agent_telemetry', agent)
            sent[topic] = []
            for tick in range(TELEMETRY_TICKS):
                values = np.arange(len(names), dtype=float) * 0.5 + 10 * agent + tick
                values[names.index('tick')] = tick
                values[names.index('mode')] = 1
                msg = self.message_class('agent_telemetry')()
                stamp = start_time + tick * 0.05
                msg.header.stamp.sec = int(stamp)
                msg.header.stamp.nanosec = int(round((stamp % 1.0) * 1e9)) % 1_000_000_000
                msg.header.frame_id = f'agent_{agent}'
                msg.name = names
                msg.position = values.tolist()
                self.pubs[topic].publish(msg)
                sent[topic].append((names, values.tolist()))
            bad = self.message_class('agent_telemetry')()   # wrong length: recorded as is
            bad.header.frame_id = f'agent_{agent}'
            bad.name = ['tick', 'x.0']
            bad.position = [float('nan')]
            self.pubs[topic].publish(bad)
            sent[topic].append((['tick', 'x.0'], [float('nan')]))
        out = self.message_class('agent_output')()
        out.header.frame_id = 'agent_1'
        out.name = ['xi.0', 'xi.1']
        out.position = [1.5, -2.5]
        self.pubs[self.schemas.topic('agent_output', 1)].publish(out)
        sent[self.schemas.topic('agent_output', 1)] = [(out.name, out.position.tolist())]
        return sent

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def start_recorder(env, scenario, out_dir, extra_topics=()):
    """Start the recorder as its own process (own process group)."""
    cmd = [sys.executable, '-m', 'ft_formation.nodes.recorder', '--ros-args',
           '-p', f'scenario:={scenario}', '-p', f'out_dir:={out_dir}']
    if extra_topics:
        cmd += ['-p', 'extra_topics:=[' + ', '.join(f"'{t}'" for t in extra_topics) + ']']
    return subprocess.Popen(cmd, env=env, cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def stop_process(proc) -> None:
    """Kill a recorder left running by a failed test (its own process group only)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)


def read_bag(bag_dir):
    """Return {topic: [(timestamp, msg)]}, the connections and the metadata version."""
    import yaml
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    out = {}
    with AnyReader([Path(bag_dir)],
                   default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = {c.topic: c for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw,
                                                                             conn.msgtype)))
    meta = yaml.safe_load((Path(bag_dir) / 'metadata.yaml').read_text())
    return out, conns, meta['rosbag2_bagfile_information']


def check_bag(out_dir, sent, topology):
    """Assert the bag holds exactly what was published, value for value."""
    from ft_formation import schemas
    bag = Path(out_dir) / 'bag'
    assert (bag / 'metadata.yaml').is_file()
    assert list(bag.glob('*.mcap')), 'no MCAP file'
    messages, conns, meta = read_bag(bag)
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    # every schema topic has a connection with the schema's type and offered QoS
    for name in schemas.SCHEMA_NAMES:
        pattern = schemas.load_schema(name)['topic']
        topics = ([pattern.format(id=i) for i in (1, 2)] if '{id}' in pattern
                  else [pattern])
        for topic in topics:
            assert conns[topic].msgtype == schemas.msg_type(name)
    by_topic = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    qos = by_topic['/formation/topology']['topic_metadata']['offered_qos_profiles'][0]
    assert qos['durability'] == 'transient_local' and qos['reliability'] == 'reliable'
    for topic, expected in sent.items():
        got = messages.get(topic, [])
        assert len(got) == len(expected), topic
        assert by_topic[topic]['message_count'] == len(expected)
        for (_, msg), (names, values) in zip(got, expected):
            assert list(msg.name) == list(names)
            np.testing.assert_array_equal(np.asarray(msg.position), np.asarray(values))
    topo = messages['/formation/topology']
    assert len(topo) == 1 and json.loads(topo[0][1].data) == topology
    stamps = [s for s, _ in messages['/agent_1/telemetry']]
    assert stamps == sorted(stamps) and stamps[0] > 1e18   # receive time, ns since epoch
    return messages


def check_summary(out_dir):
    """Assert summary.json (with the rebuilt telemetry) and formation.png exist."""
    summary = json.loads((Path(out_dir) / 'summary.json').read_text())
    assert 'headline' in summary and summary['bag'].endswith('bag')
    assert summary['topic_counts']['/agent_1/telemetry'] == TELEMETRY_TICKS + 1
    assert summary['meta']['telemetry_stored'] == 2 * TELEMETRY_TICKS
    assert summary['meta']['bag_skipped'] == {'/agent_1/telemetry': 1,
                                              '/agent_2/telemetry': 1}
    assert summary['topology']['initial_mode'] == 1
    assert (Path(out_dir) / 'formation.png').is_file()
    return summary


def run_case(env, scenario_file, tmp_path, stop_signal=None, extra=False):
    """
    Start the recorder, play the run, optionally signal it; return output and rc.

    With ``extra``, the recorder also records ``/chatter`` (type given) and ``/auto``
    (type looked up in the graph), and one String is published on each.
    """
    out_dir = tmp_path / 'out'
    topics = ('/chatter', '/auto') if extra else ()
    proc = start_recorder(env, scenario_file, out_dir,
                          ('/chatter:std_msgs/msg/String', '/auto') if extra else ())
    player = Player(env, topics)
    try:
        player.wait_for_recorder(proc)
        start = player.now() + START_DELAY
        topology = player.publish_topology(start)
        sent = player.publish_telemetry(start)
        for topic in topics:
            player.pubs[topic].publish(player.message_class('topology')(data=topic))
        began = time.monotonic()
        if stop_signal is not None:
            time.sleep(1.0)
            assert proc.poll() is None, 'recorder stopped before the signal'
            os.kill(proc.pid, stop_signal)
        output, _ = proc.communicate(timeout=25)
        elapsed = time.monotonic() - began
    finally:
        stop_process(proc)
        player.close()
    return out_dir, proc.returncode, output, sent, topology, elapsed


def test_recorder_stops_by_itself_after_duration(ros_test_env, scenario_file, tmp_path):
    """Record, stop once t > duration + 1 s, then write the summary; exit 0."""
    out_dir, rc, output, sent, topology, elapsed = run_case(
        ros_test_env, scenario_file, tmp_path, extra=True)
    assert rc == 0, output
    # it must have waited for the scenario's end: start delay + duration + 1 s
    assert elapsed >= START_DELAY + DURATION + 1.0 - 0.5, output
    assert 'stopped by duration' in output
    assert '/agent_1/telemetry: 7' in output
    messages = check_bag(out_dir, sent, topology)
    for topic in ('/chatter', '/auto'):
        assert [m.data for _, m in messages[topic]] == [topic]
    summary = check_summary(out_dir)
    assert summary['recorder']['stopped_by'] == 'duration'


@pytest.mark.parametrize('stop_signal', [signal.SIGTERM, signal.SIGINT],
                         ids=['SIGTERM', 'SIGINT'])
def test_recorder_closes_the_bag_on_a_signal(ros_test_env, scenario_file, tmp_path,
                                             stop_signal):
    """On SIGTERM / SIGINT mid-run: a valid MCAP, the summary, exit 0."""
    out_dir, rc, output, sent, topology, elapsed = run_case(
        ros_test_env, scenario_file, tmp_path, stop_signal)
    assert rc == 0, output
    # The recorder says what stopped it (the duration would say 'duration'). Not the
    # process's lifetime: closing the bag and writing the summary after the signal took
    # 4.0-4.3 s on a slow day, past the duration's end, though the signal had stopped it.
    assert f'stopped by {signal.Signals(stop_signal).name}' in output
    check_bag(out_dir, sent, topology)
    summary = check_summary(out_dir)
    assert summary['recorder']['stopped_by'] == signal.Signals(stop_signal).name


def test_recorder_bad_scenario_exits_2(ros_test_env, tmp_path):
    """A malformed scenario stops the recorder at start with one line and exit code 2."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('duration: [\n', encoding='utf-8')
    proc = start_recorder(ros_test_env, bad, tmp_path / 'out')
    try:
        output, _ = proc.communicate(timeout=30)
    finally:
        stop_process(proc)
    assert proc.returncode == 2, output
    assert str(bad) in output
    assert not (tmp_path / 'out' / 'bag').exists()
