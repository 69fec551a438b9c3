"""
Integration: bursts of hypothesis-generated garbage on a running agent's topics (item 10).

One agent of the yu2024 Example 1 runs as its own process in this session's domain
(localhost only). The test process publishes bursts drawn from the strategies of
``fuzz_messages.py`` on every topic the agent subscribes to: its in-neighbour's
``/agent_4/output`` (JointState), its ``/agent_1/fault_state`` and
``/formation/topology`` (String; start times of the real run only, so that the clock a
valid-looking message sets is the run's). Then it puts the run's topology and an empty
fault state back and checks that the agent is alive, keeps publishing its telemetry and
counted the dropped messages on ``/diagnostics``. The number of messages sent is printed.
"""

import json
from pathlib import Path
import time

from ft_formation.launch_util import ProcessGroup, resolve_executable
import fuzz_messages as fm
from hypothesis import given, HealthCheck, Phase, settings, strategies as st
import pytest
from ros_probe import ProbeNode

REPO = Path(__file__).resolve().parents[1]
EXAMPLE1 = REPO / 'ft_formation/studies/yu2024/scenarios/example1.yaml'
SENT = {'bursts': 0, 'output': 0, 'fault_state': 0, 'topology': 0}

pytestmark = [pytest.mark.ros, pytest.mark.slow]


class Probe(ProbeNode):
    """The test's node: the publishers of the agent's inputs, its telemetry, its counters."""

    def __init__(self, env):
        """Join the session's domain and create the publishers and subscriptions."""
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from ft_formation.ros.qos import qos_for
        super().__init__(env, 'fuzz_probe')
        self.pubs = {
            'output': self.node.create_publisher(JointState, '/agent_4/output',
                                                 qos_for('agent_output')),
            'fault_state': self.node.create_publisher(String, '/agent_1/fault_state',
                                                      qos_for('fault_state')),
            'topology': self.node.create_publisher(String, '/formation/topology',
                                                   qos_for('topology'))}
        self.telemetry = 0
        self.counters: dict[str, str] = {}
        self.node.create_subscription(JointState, '/agent_1/telemetry', self._tick,
                                      qos_for('agent_telemetry'))
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 10)
        self.start = time.time() + 1.0
        self.topology = json.dumps({
            'sender': 'topology_manager', 'start_time': self.start, 'mode': 1,
            'since': 0.0, 'name': 'fixed', 'switch_index': 0,
            'adjacency': [[0, 0, 0, 1], [1, 0, 0, 1], [0, 1, 0, 0], [1, 0, 0, 0]]})

    def _tick(self, msg) -> None:
        self.telemetry += 1

    def _diag(self, msg) -> None:
        for status in msg.status:
            if status.hardware_id == 'agent_1':
                self.counters.update({kv.key: kv.value for kv in status.values})

    def restore(self) -> None:
        """Publish the run's topology and an empty fault state (latched, last wins)."""
        from std_msgs.msg import String
        self.pubs['topology'].publish(String(data=self.topology))
        self.pubs['fault_state'].publish(String(data=json.dumps(
            {'sender': 'fault_injector', 'agent': 1, 'revision': 0, 'faults': []})))


@pytest.fixture(scope='module')
def agent(ros_env, tmp_path_factory):
    """Start agent 1 (a long duration) and the probe; yield ``(process, probe, log)``."""
    log = tmp_path_factory.mktemp('fuzz_agent') / 'agent.log'
    probe = Probe(ros_env)
    try:
        with ProcessGroup() as group:
            proc = group.start(resolve_executable('agent') + [
                '--ros-args', '-p', f'scenario:={EXAMPLE1}', '-p', 'agent_id:=1',
                '-p', 'duration:=600'], env=ros_env, log_path=log)
            probe.restore()
            assert probe.spin(30, lambda: all(p.get_subscription_count()
                                              for p in probe.pubs.values())), log.read_text()
            assert probe.spin(20, lambda: probe.telemetry > 5), log.read_text()
            yield proc, probe, log
    finally:
        probe.close()


@settings(max_examples=10, phases=[Phase.generate], database=None, deadline=None,
          suppress_health_check=list(HealthCheck))
@given(st.data())
def test_bursts_of_garbage_on_every_input_topic(agent, data):
    proc, probe, log = agent
    now = time.time()
    burst = data.draw(st.lists(st.one_of(
        st.tuples(st.just('output'), fm.joint_states(['agent_4'], [f'out.{k}' for k in
                                                                   range(4)], now)),
        st.tuples(st.just('fault_state'), fm.fault_states(1, 2)),
        st.tuples(st.just('topology'), fm.topologies(probe.start, 1, spread=0.0))),
        min_size=40, max_size=80))
    for topic, msg in burst:
        probe.pubs[topic].publish(msg)
        SENT[topic] += 1
    SENT['bursts'] += 1
    probe.spin(0.5)
    assert proc.poll() is None, f'the agent died on a burst:\n{log.read_text()[-3000:]}'


def test_the_agent_keeps_publishing_after_the_bursts(agent):
    proc, probe, log = agent
    print(f'agent burst fuzzer: {SENT}')
    assert SENT['bursts'] >= 10 and sum(SENT[k] for k in ('output', 'fault_state',
                                                          'topology')) >= 400
    probe.restore()
    before = probe.telemetry
    assert probe.spin(20, lambda: probe.telemetry > before + 50), log.read_text()[-3000:]
    assert probe.spin(5, lambda: int(probe.counters.get('dropped.malformed', 0)) > 0
                      and int(probe.counters.get('dropped.wrong_length', 0)) > 0), \
        probe.counters
    assert proc.poll() is None
