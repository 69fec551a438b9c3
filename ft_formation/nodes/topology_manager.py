"""
ROS 2 node that switches the communication graph and sets the run's clock.

``ros2 run ft_formation topology_manager --ros-args -p scenario:=FILE [-p start_delay:=3.0]
[-p team_wait:=30.0] [-p wait_for:=recorder] [-p start_time:=EPOCH] [-p origin_file:=PATH]``

It samples the same switching path as the offline engine
(:func:`ft_formation.core.engine.switching_path`: the scenario's law and seed) and
publishes the mode in force, its graph and the run's start time, latched
(``msg_schemas/topology.yaml``), at every switch.

Start: the manager fixes the run's origin, ``start_delay`` s ahead, once the team is up
(``ros/team_wait.py``): every agent of the scenario publishes its output and every node
named in ``wait_for`` (comma-separated full names; the run script names the recorder)
subscribes to the topology topic, or ``team_wait`` s have passed (0: fix it at once, as
before). Until then it publishes nothing, so no process starts its clock early.

Restart (issue 13, item 8): with ``-p origin_file:=PATH`` (the run script passes
``logs/origin.json``) the first manager writes the run's start time there and a manager
started again with the same arguments reads it back (``-p start_time:=EPOCH`` gives it
directly), so it keeps the run's time origin and, the path being drawn from the
scenario's seed, its mode path: it announces the mode in force and goes on. Agents
refuse a topology message whose start time differs from the one they run on
(``ros/common.py``, :class:`~ft_formation.ros.common.RunClock`).
"""

from __future__ import annotations

import json
import math
import os

from ft_formation import schemas
from ft_formation.core.engine import switching_path
from ft_formation.ros.common import (
    Diagnostics, float_param, load_scenario_param, ros_now, run_node, str_param)
from ft_formation.ros.qos import message_class, qos_for
from ft_formation.ros.team_wait import extra_nodes, qualified, TeamWait
from rclpy.node import Node


def read_origin(path: str) -> float | None:
    """Return the start time a previous manager wrote to ``path``, or None."""
    if not path or not os.path.exists(path):
        return None
    try:
        with open(path, encoding='utf-8') as f:
            value = float(json.load(f)['start_time'])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return value if math.isfinite(value) and value > 0.0 else None


#: Default of ``announce_lead``: how long before its time a switch is announced (s).
ANNOUNCE_LEAD = 0.25
#: Longest wait between two calls of the announcement timer (s): a long mode still gets a
#: call now and then, so a wall-clock step cannot postpone a switch by more than this.
LONGEST_WAIT = 1.0


def next_wait(times, next_index: int, t: float, lead: float) -> float | None:
    """
    Return the seconds from run time ``t`` until switch ``next_index`` must be announced.

    A switch at ``times[k]`` is announced ``lead`` s before it; None once every switch
    of the path has been announced. The wait is at most :data:`LONGEST_WAIT` and at
    least a millisecond (a switch already due is announced at the next call).
    """
    if next_index >= len(times):
        return None
    return min(max(float(times[next_index]) - lead - t, 1e-3), LONGEST_WAIT)


def write_origin(path: str, start_time: float) -> None:
    """Write the run's start time to ``path`` (atomically), if a path is given."""
    if not path:
        return
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8') as f:
        json.dump({'start_time': start_time}, f)
    os.replace(tmp, path)


class TopologyManager(Node):
    """Publish sigma(t) and its graph; the clock master of a run."""

    def __init__(self):
        super().__init__('topology_manager')
        self.scenario = load_scenario_param(self)
        delay = float_param(self, 'start_delay', 3.0)
        # Switches are announced this long before they take effect (the message carries
        # the switch time): every process then changes mode at the same scenario time,
        # as seed 000's mode-dependent gains K_sigma(t) assume, whatever the transport
        # latency. 0 announces a switch when it happens.
        self.lead = float_param(self, 'announce_lead', ANNOUNCE_LEAD)
        self.path = switching_path(self.scenario)
        given = float_param(self, 'start_time', 0.0)
        origin_file = str_param(self, 'origin_file', '')
        team_wait = float_param(self, 'team_wait', 30.0)
        self._start_delay = delay
        self._origin_file = origin_file
        self._wait = TeamWait(tuple(range(1, self.scenario.n_agents + 1)),
                              extra_nodes(str_param(self, 'wait_for', '')), team_wait,
                              ros_now(self))
        # The origin: given, else the one a previous manager of this run wrote (a
        # restart: no wait), else start_delay from the moment the team is up.
        self.start_time = given if given > 0.0 else read_origin(origin_file)
        self._next = 0
        self._msg_type = message_class('topology')
        self._topic = schemas.topic('topology')
        self._pub = self.create_publisher(self._msg_type, self._topic, qos_for('topology'))
        # Called when the next switch is due for announcement, not polled every few ms:
        # a 200 Hz poll cost a fifth of a core (rclpy's classic executor) for nothing.
        self.timer_calls = 0
        self._announcer = self.create_timer(LONGEST_WAIT, self._on_announcer)
        self._announcer.cancel()
        self.team_wait_values: dict = {}      # how the team wait ended, once it has
        self.diagnostics = Diagnostics(self, 'topology_manager', lambda: {
            'switches': max(self._next - 1, 0), 'timer_calls': self.timer_calls,
            **self.team_wait_values})
        self.get_logger().info(
            f'{len(self.scenario.graphs)} modes, {len(self.path.times) - 1} switches planned')
        if self.start_time is not None or team_wait <= 0.0:
            self._fix_origin()
        else:
            self.get_logger().info(
                f'waiting up to {team_wait:g} s for {len(self._wait.missing())} nodes '
                f'(team_wait) before fixing the origin')
            self._waiting = self.create_timer(0.1, self._check_team)

    def _check_team(self) -> None:
        if self.start_time is not None:
            return
        agents = [i for i in self._wait.missing_agents()
                  if self.count_publishers(schemas.topic('agent_output', i)) > 0]
        nodes = [qualified(info.node_namespace, info.node_name)
                 for info in self.get_subscriptions_info_by_topic(self._topic)]
        now = ros_now(self)
        if self._wait.check(agents, nodes, now):
            self._waiting.cancel()
            self.team_wait_values = {'team_wait.waited_s': round(now - self._wait.started, 3),
                                     'team_wait.missing': len(self._wait.missing())}
            self.get_logger().info(self._wait.outcome(now))
            self._fix_origin()

    def _fix_origin(self) -> None:
        if self.start_time is None:
            self.start_time = ros_now(self) + self._start_delay
            write_origin(self._origin_file, self.start_time)
        self._publish_due()
        self.get_logger().info(f'run starts in {self.start_time - ros_now(self):.1f} s')

    def _on_announcer(self) -> None:
        self.timer_calls += 1
        self._publish_due()

    def _publish_due(self) -> None:
        if self.start_time is None:
            return
        t = ros_now(self) - self.start_time
        while self._next < len(self.path.times) and (
                self._next == 0 or self.path.times[self._next] <= t + self.lead):
            k = self._next
            mode = int(self.path.modes[k])
            graph = self.scenario.graphs[mode]
            msg = self._msg_type()
            msg.data = json.dumps({
                'sender': 'topology_manager', 'start_time': self.start_time,
                'mode': mode + 1, 'name': graph.name, 'since': float(self.path.times[k]),
                'previous_mode': int(self.path.modes[k - 1]) + 1 if k else mode + 1,
                'switch_index': k, 'adjacency': graph.adjacency.tolist()})
            self._pub.publish(msg)
            if k:
                self.get_logger().info(f't={self.path.times[k]:.2f} s: mode {mode + 1} '
                                       f'({graph.name})')
            self._next += 1
        wait = next_wait(self.path.times, self._next, ros_now(self) - self.start_time,
                         self.lead)
        if wait is None:
            self._announcer.cancel()
            return
        self._announcer.timer_period_ns = max(int(round(wait * 1e9)), 1)
        self._announcer.reset()


def discovery_environment(env) -> dict:
    """
    Return what the manager adds to its environment ``env`` before DDS starts.

    With a Fast DDS discovery server (``ROS_DISCOVERY_SERVER``) a client learns only the
    endpoints it matches, so the manager, which subscribes to no agent output, would
    never see the agents its team wait looks for and would wait all of ``team_wait``
    (60 s in the two-host run). A super client (``ROS_SUPER_CLIENT``, read by Fast DDS
    at start-up) sees the whole graph; a value the user set is kept.
    """
    if env.get('ROS_DISCOVERY_SERVER', '').strip() and 'ROS_SUPER_CLIENT' not in env:
        return {'ROS_SUPER_CLIENT': 'TRUE'}
    return {}


def main(args=None) -> int:
    """Entry point of ``ros2 run ft_formation topology_manager``."""
    os.environ.update(discovery_environment(os.environ))
    return run_node(TopologyManager, args)


if __name__ == '__main__':
    raise SystemExit(main())
