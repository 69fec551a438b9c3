"""
Integration: the topology manager fixes the run's origin once the team is up.

Real processes on this session's domain (localhost discovery). A manager started before
its agents publishes nothing, not even the latched first topology message, until both
agents of the scenario publish their outputs; it then fixes ``t = 0`` ``start_delay``
after that moment (checked from both sides against when this test saw the agents).
With ``team_wait`` short and no agent it starts anyway, and says which were missing.
The failing case is the previous manager (``team_wait:=0``): its message comes at once.
"""

import time

from ft_formation.launch_util import ProcessGroup, resolve_executable
import pytest
from ros_probe import ProbeNode, two_agents

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = two_agents('team_wait_test', 10, 50)
START_DELAY = 1.0
#: How far apart the manager and this test may see the agents' publishers appear (DDS
#: discovery of each pair on its own, two loaded cores: seconds, see docs/topics.md).
DISCOVERY = 3.0


class Probe(ProbeNode):
    """The test's node: the topology messages, and whether agents are up."""

    def __init__(self, env):
        """Join the session's domain and subscribe to the topology."""
        from ft_formation import schemas
        from ft_formation.ros.qos import message_class, qos_for
        super().__init__(env, 'team_wait_probe')
        self.schemas = schemas
        self.messages = []
        self.node.create_subscription(
            message_class('topology'), schemas.topic('topology'),
            lambda msg: self.messages.append((time.time(), msg.data)), qos_for('topology'))

    def publishers(self, name: str, agent=None) -> int:
        """Return how many publishers topic ``name`` (of ``agent``) has now."""
        return self.node.count_publishers(self.schemas.topic(name, agent))


def _start_time(data: str) -> float:
    return float(__import__('json').loads(data)['start_time'])


@pytest.fixture
def run(tmp_path, ros_env):
    """Yield ``start(team_wait)`` (the manager of a two-agent scenario) and the probe."""
    scenario = tmp_path / 'team_wait.yaml'
    scenario.write_text(SCENARIO, encoding='utf-8')
    probe = Probe(ros_env)
    try:
        with ProcessGroup() as group:
            def start(exe, *params):
                group.start(resolve_executable(exe) + [
                    '--ros-args', '-p', f'scenario:={scenario}', '-p',
                    f'start_delay:={START_DELAY}'] + [a for p in params for a in ('-p', p)],
                    env=ros_env, log_path=tmp_path / f'{exe}_{len(group.processes)}.log')
            yield start, probe
    finally:
        probe.close()


def _log(tmp_path) -> str:
    return (tmp_path / 'topology_manager_0.log').read_text()


def test_the_origin_waits_for_the_team(run, tmp_path):
    start, probe = run
    start('topology_manager', 'team_wait:=60')
    assert probe.spin(30, lambda: probe.publishers('topology') > 0), 'no manager'
    probe.spin(3.0)
    assert probe.messages == [], 'the manager fixed the origin with no agent up'
    for agent in (1, 2):
        start('agent', f'agent_id:={agent}')
    assert probe.spin(60, lambda: all(probe.publishers('agent_output', i) > 0
                                      for i in (1, 2))), 'the agents did not start'
    up = time.time()
    assert probe.spin(DISCOVERY + 5.0, lambda: probe.messages), 'no origin fixed'
    fixed = _start_time(probe.messages[0][1]) - START_DELAY
    assert up - DISCOVERY <= fixed <= up + DISCOVERY, (fixed - up)
    assert 'team up after' in _log(tmp_path) and '(2 of 2)' in _log(tmp_path)


def test_without_the_team_it_starts_after_team_wait_naming_the_missing(run, tmp_path):
    start, probe = run
    start('topology_manager', 'team_wait:=1.5')
    assert probe.spin(30, lambda: probe.publishers('topology') > 0), 'no manager'
    seen = time.time()
    assert probe.spin(10, lambda: probe.messages), 'no origin after team_wait'
    assert 0.0 <= probe.messages[0][0] - seen <= 1.5 + DISCOVERY, probe.messages[0][0] - seen
    assert ('2 of 2 not up (agent 1, agent 2); starting without them'
            in _log(tmp_path)), _log(tmp_path)
