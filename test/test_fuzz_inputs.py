"""
Fuzz every subscribed topic's payload handler, offline (issue 13, item 10).

The callbacks are called directly, without ROS spinning, with hypothesis-generated
messages (``fuzz_messages.py``): the agent's neighbour outputs, coupled agents' physics
states, its fault state and the topology (through the real
:class:`~ft_formation.ros.common.RunClock` on a stand-in node, the run clock of every
node), and for the recorder, which records every payload raw, the bag those payloads
end up in, read back by the summary's code (``report/bag.py``). The topology manager
subscribes to nothing; the fault injector's command is fuzzed in
``test_fuzz_fault_commands.py``.

Each case asserts that no exception escapes, that every message was either used or
dropped and counted, and that the node's state stays valid: a finite start time, modes
in range, and a core that still steps (or refuses a non-finite command with the
ValueError the node handles). The numbers of cases are printed (``-s`` or ``-rP``).
"""

import copy
import math
from pathlib import Path
import tempfile
import warnings

from ft_formation.core.agent import AgentCore
from ft_formation.core.scenario import load_scenario
from ft_formation.ros.common import RunClock
from ft_formation.ros.inputs import AgentInputs
import fuzz_messages as fm
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
STUDIES = REPO / 'ft_formation' / 'studies'
START = 1_765_000_000.0          # the run's start time (s since the epoch)
T_NOW = 4.0                      # scenario time of the agent when the messages arrive
CASES = {'outputs': 0, 'physics': 0, 'fault_state': 0, 'topology': 0, 'recorder': 0,
         'messages': 0, 'used': 0, 'dropped': 0}
SETTINGS = {'deadline': None, 'derandomize': True,
            'suppress_health_check': [HealthCheck.too_slow, HealthCheck.data_too_large]}


def _scenario(path):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return load_scenario(path)


EXAMPLE1 = _scenario(STUDIES / 'yu2024/scenarios/example1.yaml')
CASE2 = _scenario(STUDIES / 'liu2018/scenarios/case2_printed.yaml')
CORES = {}


class StandInNode:
    """What RunClock and the logging need of a node: a clock and a logger."""

    def __init__(self, now: float):
        """Tell the time ``now`` (s since the epoch)."""
        self.now = now

    def create_subscription(self, *args, **kwargs):
        """Subscribe to nothing: the test calls the callback itself."""

    def get_clock(self):
        """Return a clock whose ``now().nanoseconds`` is the stand-in time."""
        node = self

        class Stamp:
            nanoseconds = int(node.now * 1e9)

        class Clock:
            @staticmethod
            def now():
                return Stamp()
        return Clock()

    def get_logger(self):
        """Return a logger that keeps quiet."""
        class Logger:
            def warning(self, *args, **kwargs):
                pass
            info = error = warning
        return Logger()


class Agent:
    """An agent's input side as its node builds it, with drops and uses counted."""

    def __init__(self, scenario, agent_id: int, started: bool = True):
        """Build a fresh core (a copy of one built once) at scenario time T_NOW."""
        key = (scenario.name, agent_id)
        if key not in CORES:
            CORES[key] = AgentCore(scenario, agent_id - 1)
        self.scenario = scenario
        self.core = copy.deepcopy(CORES[key])
        self.core.tick = int(round(T_NOW / scenario.dt))
        self.drops: dict[str, int] = {}
        self.used = 0
        self.node = StandInNode(START + T_NOW)
        self.clock = RunClock(self.node, lambda data: self.inputs.on_topology(data))
        self.clock.start_time = START if started else None
        self.inputs = AgentInputs(self.core, scenario, agent_id, self.clock, self.drop)
        for name in ('receive', 'offer_state'):
            setattr(self.core, name, self._counted(getattr(self.core, name)))

    def drop(self, reason: str, detail: str = '') -> None:
        """Count a dropped input as Diagnostics.drop does, after checking its text."""
        assert isinstance(reason, str) and isinstance(detail, str)
        self.drops[reason] = self.drops.get(reason, 0) + 1

    def _counted(self, method):
        def call(*args):
            self.used += 1
            return method(*args)
        return call

    def check(self) -> None:
        """Assert the node's state is valid and its core still steps."""
        start = self.clock.start_time
        assert start is None or math.isfinite(start), f'start time {start}'
        n_modes = len(self.scenario.graphs)
        for since, mode in self.inputs.modes:
            assert since == -math.inf or math.isfinite(since), self.inputs.modes
            assert 0 <= mode < n_modes, self.inputs.modes
        mode = self.inputs.mode_at(T_NOW)
        assert 0 <= mode < n_modes
        if mode != self.core.mode:
            self.core.set_mode(mode)
        for _ in range(3):
            try:
                result = self.core.step()
            except ValueError:         # a non-finite command: the node counts it, goes on
                self.core.tick += 1
                continue
            assert np.all(np.isfinite(result.output)), result.output
        assert np.all(np.isfinite(self.core.plant.x)), self.core.plant.x

    def tally(self, n_messages: int, every_one: bool = True) -> None:
        """Count the case; with ``every_one``, each message was used or dropped once."""
        dropped = sum(self.drops.values())
        if every_one and self.clock.start_time is not None:
            assert self.used + dropped == n_messages, (self.used, self.drops, n_messages)
        CASES['messages'] += n_messages
        CASES['used'] += self.used
        CASES['dropped'] += dropped


def _names(inputs, kind):
    return inputs.names_out if kind == 'output' else inputs.names_x


@settings(max_examples=300, **SETTINGS)
@given(st.data(), st.booleans())
def test_neighbour_outputs_are_used_or_dropped(data, started):
    agent = Agent(EXAMPLE1, 1, started)
    senders = [j + 1 for j in agent.core.possible_in_neighbours()]
    frames = [f'agent_{j}' for j in senders]
    messages = data.draw(st.lists(st.tuples(st.sampled_from(senders), fm.joint_states(
        frames, agent.inputs.names_out, START + T_NOW)), min_size=1, max_size=20))
    for sender, msg in messages:
        agent.inputs.on_output(sender, msg)
    CASES['outputs'] += 1
    agent.tally(len(messages))
    agent.check()


@settings(max_examples=200, **SETTINGS)
@given(st.data())
def test_physics_states_are_used_or_dropped(data):
    agent = Agent(CASE2, 1)
    senders = [j + 1 for j in agent.core.physics.sources]
    frames = [f'agent_{j}' for j in senders]
    messages = data.draw(st.lists(st.tuples(st.sampled_from(senders), fm.joint_states(
        frames, agent.inputs.names_x, START + T_NOW)), min_size=1, max_size=20))
    for sender, msg in messages:
        agent.inputs.on_physics(sender, msg)
    CASES['physics'] += 1
    agent.tally(len(messages))
    agent.check()


@settings(max_examples=250, **SETTINGS)
@given(st.lists(fm.fault_states(1, EXAMPLE1.model.q), min_size=1, max_size=6))
def test_fault_states_are_applied_or_dropped(messages):
    agent = Agent(EXAMPLE1, 1)
    applied = []
    agent.inputs.log = applied.append
    for msg in messages:
        agent.inputs.on_fault_state(msg)
    CASES['fault_state'] += 1
    assert len(applied) + sum(agent.drops.values()) == len(messages), agent.drops
    agent.used = len(applied)
    agent.tally(len(messages))
    agent.check()


@settings(max_examples=250, **SETTINGS)
@given(st.lists(fm.topologies(START, 3), min_size=1, max_size=6), st.booleans())
def test_topology_messages_set_the_clock_and_modes_or_are_dropped(messages, started):
    agent = Agent(EXAMPLE1, 1, started)
    for msg in messages:
        agent.clock._received(msg)          # the subscription callback of every node
    CASES['topology'] += 1
    agent.tally(len(messages), every_one=False)
    agent.check()


@settings(max_examples=40, **SETTINGS)
@given(st.data())
def test_the_recorder_summary_survives_whatever_was_recorded(data):
    """Garbage recorded raw, then what the recorder's finish reads from its bag."""
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    from ft_formation import schemas
    from ft_formation.report.bag import agent_timing, open_bag, topic_counts, trace_from_bag
    from ft_formation.report.bag_writer import bag_qos
    sc = EXAMPLE1
    agent = Agent(sc, 1)
    names = agent.inputs.names_out
    telemetry_names = list(agent.core.step().telemetry_names)
    now = START + T_NOW
    streams = {
        '/agent_1/telemetry': ('agent_telemetry', fm.joint_states(
            ['agent_1'], telemetry_names, now)),
        '/agent_2/output': ('agent_output', fm.joint_states(['agent_2'], names, now)),
        '/formation/topology': ('topology', fm.topologies(START, 1)),
        '/agent_1/fault_state': ('fault_state', fm.fault_states(1, sc.model.q)),
        '/diagnostics': ('diagnostics', fm.diagnostic_arrays())}
    picks = data.draw(st.lists(st.sampled_from(sorted(streams)), min_size=1, max_size=25))
    store = get_typestore(Stores.ROS2_JAZZY)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bag'
        writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        conns = {t: writer.add_connection(t, schemas.msg_type(n), typestore=store,
                                          offered_qos_profiles=[bag_qos(
                                              schemas.load_schema(n)['qos'])])
                 for t, (n, _) in streams.items()}
        for k, topic in enumerate(picks):
            if data.draw(st.integers(0, 9)) == 0:
                raw = data.draw(st.binary(max_size=64))      # not even CDR
            else:
                raw = serialize_message(data.draw(streams[topic][1]))
            writer.write(conns[topic], int(now * 1e9) + k, raw)
        writer.close()
        with open_bag(bag) as opened:     # the recorder's way: one open for all three
            counts = topic_counts(opened)
            trace = trace_from_bag(opened, sc.name, range(1, sc.n_agents + 1), sc.model.n,
                                   sc.model.q, sc.dt, int(round(sc.duration / sc.dt)) + 1)
            timing = agent_timing(opened)
    assert sum(counts.values()) == len(picks)
    assert trace.x.shape[:2] == (sc.n_agents, int(round(sc.duration / sc.dt)) + 1)
    stored = trace.meta['telemetry_stored'] + sum(trace.meta['bag_skipped'].values())
    assert stored <= len(picks)
    assert timing['late_fraction'] is None or 0.0 <= timing['late_fraction'] <= 1.0
    CASES['recorder'] += 1
    CASES['messages'] += len(picks)


@pytest.mark.parametrize('sec', [0, -2**31, int(START) - 60])
def test_a_sample_stamped_before_the_run_is_dropped(sec):
    """Found by the fuzzer: stamp 0 made a negative sequence number, a ValueError."""
    from sensor_msgs.msg import JointState
    agent = Agent(EXAMPLE1, 1)
    msg = JointState(name=agent.inputs.names_out, position=[0.0] * 4)
    msg.header.frame_id = 'agent_4'
    msg.header.stamp.sec = sec
    agent.inputs.on_output(4, msg)
    assert agent.drops == {'malformed': 1} and agent.used == 0


DEEP = '[' * 5000 + ']' * 5000


@pytest.mark.parametrize('text', [
    DEEP, '{"start_time": 1e400, "mode": 1}', '{"start_time": NaN, "mode": 1}',
    '{"start_time": 1, "mode": 1e400}', '[1, 2]', '{"start_time": "x", "mode": 1}'])
def test_a_bad_topology_leaves_the_clock_as_it_was(text):
    """Found by the fuzzer: deep JSON, mode 1e400 escaped RunClock; inf became the start."""
    from std_msgs.msg import String
    agent = Agent(EXAMPLE1, 1)
    agent.clock._received(String(data=text))
    assert agent.clock.start_time == START and agent.clock.bad_messages == 1
    agent.clock._received(String(data=f'{{"start_time": {START!r}, "mode": 1, '
                                      '"since": 1e400}'))
    assert agent.clock.start_time == START and agent.drops == {'malformed': 1}  # since inf


def test_the_run_clock_keeps_its_origin():
    """
    A topology message with another start time is refused and counted (issue 13, item 8).

    A topology manager restarted without ``-p start_time:=`` would otherwise move every
    agent's clock (the failing case: a clock without an origin takes the first one).
    """
    from std_msgs.msg import String
    agent = Agent(EXAMPLE1, 1, started=False)
    agent.clock._received(String(data='{"start_time": 1.5, "mode": 1}'))
    assert agent.clock.start_time == 1.5 and agent.clock.origin_refused == 0
    agent.clock._received(String(data='{"start_time": 2.5, "mode": 1, "since": 2}'))
    assert agent.clock.start_time == 1.5 and agent.clock.origin_refused == 1
    assert agent.inputs.modes == [(-np.inf, 0), (0.0, 0)]      # the switch not taken
    agent.clock._received(String(data='{"start_time": 1.5000000001, "mode": 1, "since": 3}'))
    assert agent.clock.origin_refused == 1 and agent.inputs.modes[-1] == (3.0, 0)


@pytest.mark.parametrize('text', [DEEP, '{"agent": 1e400, "faults": []}',
                                  '{"agent": 1, "faults": {"a": 1}}', '[1]'])
def test_a_bad_fault_state_is_dropped(text):
    """Found by the fuzzer: a fault state nested too deeply escaped the callback."""
    from std_msgs.msg import String
    agent = Agent(EXAMPLE1, 1)
    agent.inputs.on_fault_state(String(data=text))
    assert agent.drops == {'malformed': 1} and agent.inputs.fault_revision == -1


def test_the_summary_skips_a_diagnostic_it_cannot_read(tmp_path):
    """
    Found by the fuzzer: hardware id 'agent_x' or bytes that are not CDR stopped it.

    And counters that are not numbers or do not add up made the late share NaN or > 1.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    from ft_formation.report.bag import agent_timing
    writer = Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                                 typestore=get_typestore(Stores.ROS2_JAZZY))
    good = DiagnosticStatus(hardware_id='agent_2',
                            values=[KeyValue(key='timing.ticks', value='10')])
    not_a_number = DiagnosticStatus(hardware_id='agent_3',
                                    values=[KeyValue(key='timing.ticks', value='nan')])
    more_late_than_run = DiagnosticStatus(
        hardware_id='agent_4', values=[KeyValue(key='timing.ticks', value='5'),
                                       KeyValue(key='timing.late', value='9')])
    for k, raw in enumerate([
            b'\x07garbage', serialize_message(DiagnosticArray(status=[
                DiagnosticStatus(hardware_id='agent_x')])),
            serialize_message(DiagnosticArray(status=[good, not_a_number,
                                                      more_late_than_run]))]):
        writer.write(conn, 10**18 + k, raw)
    writer.close()
    timing = agent_timing(tmp_path / 'bag')
    assert timing['ticks'] == 10.0 and timing['late_fraction'] == 0.0
    assert sorted(timing['per_agent']) == [2]


def test_the_fuzzers_ran_their_cases():
    """Report and check the number of cases the input fuzzers ran (runs after them)."""
    print(f'input fuzzers: {CASES}')
    assert CASES['outputs'] >= 300 and CASES['physics'] >= 200
    assert CASES['fault_state'] >= 250 and CASES['topology'] >= 250
    assert CASES['recorder'] >= 40
    # Both branches exercised: messages taken and messages dropped. The counts are of
    # random cases (a CI run had 278 used, below the first bound of 300); a fuzzer whose
    # messages are never taken gives 0.
    assert CASES['used'] > 100 and CASES['dropped'] > 1000


def test_an_open_bag_is_opened_once(tmp_path, monkeypatch):
    """open_bag parses the bag's metadata once for every reading of it."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    from ft_formation.report.bag import agent_timing, open_bag, topic_counts
    writer = Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    writer.add_connection('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                          typestore=get_typestore(Stores.ROS2_JAZZY))
    writer.close()
    opens = []
    real_open = AnyReader.open
    monkeypatch.setattr(AnyReader, 'open', lambda self: opens.append(1) or real_open(self))
    with open_bag(tmp_path / 'bag') as bag:
        assert topic_counts(bag) == {'/diagnostics': 0}
        assert agent_timing(bag)['ticks'] == 0
    assert len(opens) == 1
    topic_counts(tmp_path / 'bag')
    agent_timing(tmp_path / 'bag')
    assert len(opens) == 3                    # by path: one open per reading
