"""What every ft_formation node shares: start-up, the run clock, diagnostics, shutdown."""

from __future__ import annotations

import math
import os
import signal
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from ft_formation import schemas
from ft_formation.core.errors import ConfigError
from ft_formation.ros.inputs import parse_topology
from ft_formation.ros.qos import message_class, qos_for
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


def _param(node: Node, name: str, default, convert, what: str):
    """Declare ``name`` with any type allowed and convert it, or raise ConfigError."""
    descriptor = ParameterDescriptor(dynamic_typing=True)
    value = node.declare_parameter(name, default, descriptor).value
    try:
        out = convert(value)
    except (TypeError, ValueError):
        raise ConfigError(name, f'must be {what}, got {value!r}', file='--ros-args') from None
    if isinstance(out, float) and not math.isfinite(out):
        raise ConfigError(name, f'must be finite, got {value!r}', file='--ros-args')
    return out


def float_param(node: Node, name: str, default: float) -> float:
    """Return parameter ``name`` as a float (``-p x:=4`` and ``-p x:=4.0`` both work)."""
    return _param(node, name, float(default), float, 'a number')


def int_param(node: Node, name: str, default: int) -> int:
    """Return parameter ``name`` as an integer (``-p agent_id:=3``)."""
    def convert(value):
        number = float(value)
        if not number.is_integer():
            raise ValueError(value)
        return int(number)
    return _param(node, name, int(default), convert, 'an integer')


def int_list_param(node: Node, name: str) -> list[int]:
    """Return parameter ``name`` as a list of integers (``-p agent_ids:=[1,2,3]``), [] unset."""
    def convert(value):
        if value is None or value == '':
            return []
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            value = [value]
        out = []
        for item in value:
            number = float(item)
            if isinstance(item, bool) or not number.is_integer():
                raise ValueError(item)
            out.append(int(number))
        return out
    return _param(node, name, '', convert, 'a list of integers such as [1,2,3]')


def bool_param(node: Node, name: str, default: bool) -> bool:
    """Return parameter ``name`` as a boolean (``-p x:=true`` / ``false``, not 0 or 1)."""
    def convert(value):
        if not isinstance(value, bool):
            raise ValueError(value)
        return value
    return _param(node, name, bool(default), convert, 'true or false')


def str_param(node: Node, name: str, default: str = '') -> str:
    """Return parameter ``name`` as a string."""
    return _param(node, name, str(default), str, 'a string')


def load_scenario_param(node: Node):
    """Declare the ``scenario`` parameter and load the file it names."""
    from ft_formation.core.scenario import load_scenario
    path = str_param(node, 'scenario', '')
    if not path:
        raise ConfigError('scenario', 'parameter not set (use -p scenario:=FILE)',
                          file='--ros-args')
    scenario = load_scenario(path)
    duration = float_param(node, 'duration', 0.0)
    if duration < 0.0:
        raise ConfigError('duration', f'must be > 0 (0 keeps the file value), got {duration}',
                          file='--ros-args')
    from ft_formation.core.engine import with_duration
    return with_duration(scenario, duration if duration > 0.0 else None)


def stamp_to_seconds(stamp) -> float:
    """Return a ``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(seconds: float, msg_stamp) -> None:
    """Fill ``msg_stamp`` (a ``builtin_interfaces/Time``) with ``seconds``."""
    sec = int(seconds // 1)
    msg_stamp.sec = sec
    msg_stamp.nanosec = min(int(round((seconds - sec) * 1e9)), 999_999_999)


def ros_now(node: Node) -> float:
    """Return the node's ROS time in seconds."""
    return node.get_clock().now().nanoseconds * 1e-9


#: Largest change of the run's start time (s) taken as the same origin (JSON round trip).
ORIGIN_TOLERANCE = 1e-6


class RunClock:
    """
    The run's time origin, learned from the latched topology message.

    Scenario time is ``t = now - start_time``, where ``start_time`` is chosen by the
    topology manager (the run's clock master) and carried in ``/formation/topology``.
    Every node of a run shares it, so stamps compare across processes. Once known the
    origin does not change: a message with another start time is dropped and counted
    (:attr:`origin_refused`), so a restarted manager cannot move the run's clock.
    """

    def __init__(self, node: Node, on_topology=None):
        self._node = node
        self.start_time: float | None = None
        self.topology: dict | None = None
        self._on_topology = on_topology
        self.bad_messages = 0
        self.origin_refused = 0
        node.create_subscription(message_class('topology'), schemas.topic('topology'),
                                 self._received, qos_for('topology'))

    def _received(self, msg) -> None:
        try:
            data = parse_topology(msg.data)    # ros/inputs.py: a finite start time
            start = data['start_time']
        except ValueError as err:
            self.bad_messages += 1
            self._node.get_logger().warning(f'topology message dropped: {err}')
            return
        if self.start_time is not None and abs(start - self.start_time) > ORIGIN_TOLERANCE:
            # A manager restarted without the run's start time: the run keeps its origin.
            self.origin_refused += 1
            self._node.get_logger().warning(
                f'topology message dropped: start time {start:.3f} is not the run '
                f'origin {self.start_time:.3f} (a topology manager restarted without -p '
                'start_time:=?)', throttle_duration_sec=5.0)
            return
        self.start_time = start
        self.topology = data
        if self._on_topology is not None:
            self._on_topology(data)

    def now(self) -> float:
        """Return ROS time in seconds."""
        return ros_now(self._node)

    def t(self) -> float | None:
        """Return scenario time, or None before the start time is known."""
        return None if self.start_time is None else self.now() - self.start_time


class Diagnostics:
    """Counters published on ``/diagnostics`` once a second (msg_schemas/diagnostics.yaml)."""

    def __init__(self, node: Node, hardware_id: str, extra=None):
        self._node = node
        self.hardware_id = hardware_id
        self.counts: dict[str, int] = {}
        self._extra = extra
        self._pub = node.create_publisher(message_class('diagnostics'),
                                          schemas.topic('diagnostics'),
                                          qos_for('diagnostics'))
        node.create_timer(1.0, self.publish)

    def drop(self, reason: str, detail: str = '') -> None:
        """Count a dropped input under ``dropped.<reason>`` and log it (throttled)."""
        key = f'dropped.{reason}'
        self.counts[key] = self.counts.get(key, 0) + 1
        self._node.get_logger().warning(f'dropped ({reason}): {detail}',
                                        throttle_duration_sec=2.0)

    def publish_last(self) -> None:
        """Publish the final counters at shutdown; a context already gone is no error."""
        try:
            self.publish()
        except Exception:  # noqa: BLE001 - shutting down; the context may be gone
            pass

    def publish(self) -> None:
        """Publish the current counters (and the ``extra()`` key-values)."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        status = DiagnosticStatus()
        status.name = f'ft_formation/{self._node.get_name()}'
        status.hardware_id = self.hardware_id
        dropped = sum(self.counts.values())
        status.level = DiagnosticStatus.WARN if dropped else DiagnosticStatus.OK
        status.message = f'{dropped} inputs dropped' if dropped else 'ok'
        values = dict(self.counts)
        if self._extra is not None:
            values.update(self._extra())
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        msg.status = [status]
        self._pub.publish(msg)


def make_executor(kind: str = 'single'):
    """
    Return the executor the nodes of a process spin in.

    rclpy's ``SingleThreadedExecutor`` rebuilds its wait set in Python on every
    ``spin_once``: about a millisecond per callback here, so an agent's 200 Hz timer and
    its subscriptions cost a fifth of a core before any control work (issue 12). The
    events executor (``rclpy.experimental``, in Jazzy since rclpy 7.1.4) dispatches from
    C++: the agent and vehicles nodes ask for it (``kind='events'``), and get the classic
    one from an rclpy without it; so does the recorder (its streaming CPU in a six-agent run
    fell from ~45 % to ~18 % of a core; its SIGINT test, which once failed under this
    executor, passes with rclpy 7.1.x here, and a signal sent while it spins reaches
    :func:`run_node`'s handler). The other nodes keep the classic one.
    ``FT_EXECUTOR=single`` or ``events`` overrides the choice for every node.
    """
    choice = os.environ.get('FT_EXECUTOR', kind)
    if choice not in ('events', 'single'):
        raise ConfigError('FT_EXECUTOR', f"must be 'events' or 'single', got {choice!r}",
                          file='environment')
    if choice == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            return SingleThreadedExecutor()
        return EventsExecutor()
    return SingleThreadedExecutor()


def run_node(factory, args=None, executor: str = 'single') -> int:
    """
    Create the node(s) with ``factory()`` and spin them until SIGINT or SIGTERM.

    ``factory`` returns one node or a list of nodes (several agents in one process, all
    spun by one executor, ``executor``: :func:`make_executor`); the run ends when every
    node is ``finished``.

    rclpy's own signal handlers are disabled: they invalidate the context while a
    callback may still be publishing. Here a signal only sets a flag; the loop then ends,
    the node's ``close()`` runs with a valid context, and the process exits 0. A
    configuration error ends the program at start with one line on stderr and exit 2.
    """
    stop = []

    def request_stop(signum, frame):
        stop.append(signum)

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # Kept installed until the process exits: a late signal must not interrupt the end.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, request_stop)
    nodes = []
    try:
        made = factory()
        nodes = list(made) if isinstance(made, (list, tuple)) else [made]
        spinner = make_executor(executor)
        for node in nodes:
            spinner.add_node(node)
        while not stop and rclpy.ok():
            spinner.spin_once(timeout_sec=0.05)
            if all(getattr(node, 'finished', False) for node in nodes):
                break
        if stop:
            for node in nodes:
                node.stop_reason = signal.Signals(stop[0]).name
    except ConfigError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    except ParameterException as err:
        print(f'error: --ros-args: {" ".join(str(err).split())}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            closing = getattr(node, 'close', None)
            if closing is not None:
                closing()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return max((int(getattr(node, 'exit_code', 0) or 0) for node in nodes), default=0)
