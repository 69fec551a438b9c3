"""
What the ROS tests that talk to node processes share (a test helper, not a test module).

* :class:`ProbeNode`: a node of the test process on the session's domain (localhost
  discovery), spun by hand, left cleanly;
* :func:`two_agents`: the smallest scenario text a team run needs (two double
  integrators, one mode, no faults).
"""

import os
import time


def two_agents(name: str, duration: float, rate: float) -> str:
    """Return the YAML of a two-agent scenario ``name`` (``duration`` s at ``rate`` Hz)."""
    return f"""\
name: {name}
duration: {duration:g}
rate: {rate:g}
agents:
  count: 2
  model:
    A: [[0, 1], [0, 0]]
    B: [[0], [1]]
  initial_states: [[0, 0], [1, 0]]
formation:
  offsets: [[-1, 0], [1, 0]]
  reference: [0, 0]
graphs:
  modes:
    - edges: [[1, 2], [2, 1]]
"""


class ProbeNode:
    """A node named ``name`` of the test process in the domain of ``env``."""

    def __init__(self, env: dict, name: str):
        """Join the domain of ``env`` (localhost only) with one node and its executor."""
        import rclpy
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float, until=None) -> bool:
        """Spin for ``seconds`` or until ``until()`` is true; return whether it became true."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return False

    def close(self) -> None:
        """Leave the domain."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)
