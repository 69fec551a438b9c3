"""
ROS 2 node that publishes the formation centre r(t).

``ros2 run ft_formation reference --ros-args -p scenario:=FILE [-p rate:=10.0]``

Seed 000 assumes r(t) known to every agent in real time (Assumption A3), so agents
evaluate it from the scenario themselves; this node publishes the same r(t) for
``ros2 topic echo``, recording and plots (``msg_schemas/reference.yaml``).
"""

from __future__ import annotations

from ft_formation import schemas
from ft_formation.ros.common import (
    Diagnostics, float_param, load_scenario_param, run_node, RunClock, seconds_to_stamp)
from ft_formation.ros.qos import message_class, qos_for
from rclpy.node import Node


class ReferenceNode(Node):
    """Publish r(t) at a fixed rate once the run has started."""

    def __init__(self):
        super().__init__('reference')
        self.scenario = load_scenario_param(self)
        rate = float_param(self, 'rate', 10.0)
        self.clock = RunClock(self)
        self._type = message_class('reference')
        self._pub = self.create_publisher(self._type, schemas.topic('reference'),
                                          qos_for('reference'))
        self._names = schemas.labels('reference', {'n': len(self.scenario.reference)})
        self.diagnostics = Diagnostics(self, 'reference')
        self.create_timer(1.0 / rate, self._tick)
        # Every node logs once it is up: run_formation.sh takes a restarted one that has
        # not as hung (--restart-timeout).
        self.get_logger().info(f'reference r(t) of {self.scenario.name!r} at {rate:g} Hz')

    def _tick(self) -> None:
        t = self.clock.t()
        if t is None or t < 0.0 or t > self.scenario.duration:
            return
        msg = self._type()
        seconds_to_stamp(self.clock.start_time + t, msg.header.stamp)
        msg.header.frame_id = 'reference'
        msg.name = self._names
        msg.position = [float(v) for v in self.scenario.reference(t)]
        self._pub.publish(msg)


def main(args=None) -> int:
    """Entry point of ``ros2 run ft_formation reference``."""
    return run_node(ReferenceNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
