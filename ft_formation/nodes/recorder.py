"""
The ``recorder`` node: a rosbag2 MCAP bag of the formation topics, then the summary.

``ros2 run ft_formation recorder --ros-args -p scenario:=FILE [-p out_dir:=DIR]
[-p extra_topics:="['/topic', '/other:std_msgs/msg/String']"]``

It subscribes *raw* to every topic of ``msg_schemas/`` (per-agent topics for agents
1..N of the scenario) with the schema's QoS and writes each serialized message, bytes as
received, into ``out_dir/bag`` (rosbag2 version 9, MCAP, message definitions from the
rosbags Jazzy typestore, offered QoS from the schema; timestamp = receive time in ns).
Nothing is decoded on the way in except a copy of ``/formation/topology``, from whose
latched JSON it learns the run's ``start_time``; a malformed message is recorded as it
came and cannot disturb the bag.

It stops by itself once scenario time exceeds ``duration + 1 s`` (or on SIGINT /
SIGTERM): it closes the bag (a complete, indexed MCAP plus ``metadata.yaml``), rebuilds
the run's Trace from the bag (``report.bag.trace_from_bag``), writes ``summary.json`` and
``formation.png`` next to it (``report.summary.write_summary``), prints the headline and
the per-topic counts, and exits 0. A bad scenario file or parameter stops it at start
with one line naming the file / parameter and the problem (exit code 2).

Signals: rclpy is initialised without its own signal handlers
(``SignalHandlerOptions.NO``); the node's SIGINT / SIGTERM handlers only set a flag,
and the main thread, which spins in short slices, finishes the bag and the summary
itself, so a signal can never interrupt a half-written record.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path
import signal
import sys
from typing import Callable

from ft_formation import schemas
from ft_formation.core.errors import ConfigError
from ft_formation.report.bag import topic_counts, trace_from_bag
from ft_formation.report.summary import format_headline, write_summary
from ft_formation.ros.common import Diagnostics, load_scenario_param
from ft_formation.ros.qos import message_class, qos_for
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
import yaml

#: rosbag2 metadata version written: 9 is what Jazzy's rosbag2 (0.26) writes and reads
#: (QoS profiles stored by policy name, rosbag2 PR #1476); rosbags writes 8 or 9.
BAG_VERSION = 9

#: Seconds past ``duration`` (scenario time) after which the recorder stops by itself.
STOP_MARGIN = 1.0
#: Spin slice of the main loop (s): the longest a signal waits to be noticed.
SPIN_SLICE = 0.1
#: Period of the recorder's own /diagnostics status (s).
DIAGNOSTICS_PERIOD = 1.0
#: QoS depth of subscriptions to extra topics (reliable, volatile).
EXTRA_DEPTH = 50


@dataclass
class ScenarioInfo:
    """
    What the recorder needs of a scenario.

    Attributes
    ----------
    name : str
        Scenario name.
    n_agents, n, q : int
        Number of agents, state and input dimensions.
    dt, duration : float
        Control period and run duration (s).
    tau : callable or None
        ``tau(stamp)`` of the link delay for the summary's delay check (None if unknown).

    """

    name: str
    n_agents: int
    n: int
    q: int
    dt: float
    duration: float
    tau: Callable[[float], float] | None = None


def _tau_of(link) -> Callable[[float], float] | None:
    """Return ``tau(stamp)``, the minimum artificial delay of a scenario's link model."""
    try:
        delay = dict(link.delay)
        kind = delay.get('type')
        if kind in ('none', 'uniform'):
            return lambda stamp: 0.0
        if kind == 'constant':
            value = float(delay['value'])
            return lambda stamp: value
        if kind == 'function':
            # The link model clips the function into [0, max] (core.channel.FunctionDelay).
            from ft_formation.core.expr import TimeFunction
            fn = TimeFunction(delay['expr'])
            high = float(delay.get('max') or math.inf)
            return lambda stamp: min(max(fn(stamp), 0.0), high)
    except Exception:  # noqa: BLE001 - the delay check is optional
        return None
    return None


def _shape(value, key: str, file: str) -> tuple[int, int]:
    """Return the (rows, cols) of a YAML matrix (fallback scenario reader)."""
    if not isinstance(value, list) or not value or not all(
            isinstance(row, list) and row for row in value):
        raise ConfigError(key, 'expected a non-empty list of rows', file)
    return len(value), len(value[0])


def _read_numbers(path: str) -> ScenarioInfo:
    """
    Read name, agent count, n, q, rate and duration with ``yaml.safe_load``.

    The fallback when ``ft_formation.core.scenario`` is not available.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except OSError as exc:
        raise ConfigError('<file>', exc.strerror or str(exc), path) from None
    except yaml.YAMLError as exc:
        raise ConfigError('<yaml>', str(exc).replace('\n', ' '), path) from None
    if not isinstance(data, dict):
        raise ConfigError('<top>', 'expected a mapping', path)
    try:
        agents = data['agents']
        count = int(agents['count'])
        n, _ = _shape(agents['model']['A'], 'agents.model.A', path)
        _, q = _shape(agents['model']['B'], 'agents.model.B', path)
        rate = float(data['rate'])
        duration = float(data['duration'])
    except ConfigError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError('agents/rate/duration', f'missing or invalid: {exc}', path) from None
    if count < 1 or not rate > 0 or not duration > 0 or not math.isfinite(duration):
        raise ConfigError('agents.count/rate/duration', 'must be positive', path)
    name = str(data.get('name') or Path(path).stem)
    return ScenarioInfo(name, count, n, q, 1.0 / rate, duration)


def schema_topics(n_agents: int) -> list[tuple[str, str]]:
    """Return ``(topic, schema name)`` of every schema topic for agents 1..n_agents."""
    out = []
    for name in schemas.SCHEMA_NAMES:
        pattern = schemas.load_schema(name)['topic']
        if '{id}' in pattern:
            out.extend((schemas.topic(name, i), name) for i in range(1, n_agents + 1))
        else:
            out.append((schemas.topic(name), name))
    return out


def _bag_qos(spec: dict):
    """Return the rosbags ``Qos`` of a schema ``qos`` section (offered QoS in the bag)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    zero = QosTime(0, 0)
    return Qos(
        history=QosHistory[spec['history'].upper()],
        depth=int(spec['depth']),
        reliability=QosReliability[spec['reliability'].upper()],
        durability=QosDurability[spec['durability'].upper()],
        deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)


def free_bag_path(out_dir: Path) -> Path:
    """Return ``out_dir/bag``, or ``bag_2``, ``bag_3``, ... if it exists (never overwrite)."""
    path = out_dir / 'bag'
    k = 2
    while path.exists():
        path = out_dir / f'bag_{k}'
        k += 1
    return path


def _message_class(msgtype: str):
    """Import the Python class of ``pkg/msg/Type``."""
    package, kind, name = msgtype.split('/')
    module = __import__(f'{package}.{kind}', fromlist=[name])
    return getattr(module, name)


def _scenario_from_params(node: Node) -> ScenarioInfo:
    """Declare ``scenario`` (and ``duration``) and read the scenario they name."""
    try:
        import ft_formation.core.scenario  # noqa: F401 - probe only
    except ImportError:
        path = node.declare_parameter('scenario', '').value
        if not path:
            raise ConfigError('scenario', 'parameter not set (use -p scenario:=FILE)',
                              file='--ros-args') from None
        info = _read_numbers(path)
        duration = float(node.declare_parameter('duration', 0.0).value)
        if duration > 0.0:
            info.duration = duration
        return info
    scenario = load_scenario_param(node)
    return ScenarioInfo(scenario.name, int(scenario.n_agents), int(scenario.model.n),
                        int(scenario.model.q), float(scenario.dt),
                        float(scenario.duration), _tau_of(scenario.link))


class RecorderNode(Node):
    """
    Record the formation topics raw into an MCAP bag; summarise the run at the end.

    Call :meth:`setup` after construction (it reads the parameters and opens the bag),
    spin, poll :meth:`should_stop`, then call :meth:`finish` from the main thread.
    """

    def __init__(self):
        """Create the node; nothing is read or opened before :meth:`setup`."""
        super().__init__('recorder')
        self.info: ScenarioInfo | None = None
        self.out_dir: Path | None = None
        self.bag_path: Path | None = None
        self.counts: dict[str, int] = {}
        self.start_time: float | None = None
        self.write_errors = 0
        self.bad_topology = 0
        self._writer = None
        self._connections: dict[str, object] = {}
        self._pending_extra: list[str] = []
        self._closed = False
        self.diagnostics: Diagnostics | None = None

    # ------------------------------------------------------------------ start-up
    def setup(self) -> None:
        """
        Read the parameters, open the bag and subscribe to every topic.

        Raises
        ------
        ConfigError
            A bad scenario file or parameter.

        """
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        try:
            self.info = _scenario_from_params(self)
            out_dir = (self.declare_parameter('out_dir', '').value
                       or f'runs/{self.info.name}')
            # Declared by type: a default of [] would make rclpy infer a byte array.
            extra = self.declare_parameter('extra_topics', Parameter.Type.STRING_ARRAY).value
        except ParameterException as exc:
            raise ConfigError('parameters', str(exc), file='--ros-args') from None
        self.out_dir = Path(out_dir)
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError('out_dir', f'cannot create {out_dir}: {exc.strerror}',
                              file='--ros-args') from None
        self.bag_path = free_bag_path(self.out_dir)
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        try:
            writer = Writer(self.bag_path, version=BAG_VERSION,
                            storage_plugin=StoragePlugin.MCAP)
            writer.open()
        except Exception as exc:  # noqa: BLE001 - one line, exit 2, as for bad input
            raise ConfigError('out_dir', f'cannot open the bag {self.bag_path}: {exc}',
                              file='--ros-args') from None
        self._writer = writer
        self.diagnostics = Diagnostics(self, 'recorder', extra=self._diagnostic_values)
        topology_topic = schemas.topic('topology')
        for topic, name in schema_topics(self.info.n_agents):
            spec = schemas.load_schema(name)['qos']
            self._add_topic(topic, schemas.msg_type(name), qos_for(name), _bag_qos(spec),
                            parse=(topic == topology_topic))
        for item in extra or ():
            self._add_extra(str(item))
        if self._pending_extra:
            self.create_timer(DIAGNOSTICS_PERIOD, self._resolve_extra)
        self.get_logger().info(
            f'recording {len(self._connections)} topics of scenario {self.info.name!r} '
            f'into {self.bag_path} (rosbag2 v{BAG_VERSION}, mcap)')

    def _add_topic(self, topic: str, msgtype: str, qos, bag_qos, parse: bool = False) -> None:
        """Register one topic in the bag and subscribe to it raw."""
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._typestore, offered_qos_profiles=[bag_qos])
        self.counts[topic] = 0
        callback = self._topology_callback(topic) if parse else self._raw_callback(topic)
        self.create_subscription(_message_class(msgtype), topic, callback, qos, raw=True)

    def _add_extra(self, item: str) -> None:
        """Add an ``extra_topics`` entry ``'/topic'`` or ``'/topic:pkg/msg/Type'``."""
        topic, _, msgtype = item.partition(':')
        topic = topic.strip()
        if not topic or topic in self._connections:
            return
        if not msgtype:
            self._pending_extra.append(topic)
            return
        self._try_extra(topic, msgtype.strip())

    def _try_extra(self, topic: str, msgtype: str) -> bool:
        """Subscribe to an extra topic; log and skip it if the type is unusable."""
        try:
            self._typestore.get_msgdef(msgtype)  # type known to the Jazzy typestore
            _message_class(msgtype)
        except Exception as exc:  # noqa: BLE001 - an unusable extra topic is skipped
            self.get_logger().error(f'extra topic {topic}: type {msgtype!r} unusable ({exc})')
            return False
        spec = {'history': 'keep_last', 'depth': EXTRA_DEPTH, 'reliability': 'reliable',
                'durability': 'volatile'}
        self._add_topic(topic, msgtype, QoSProfile(depth=EXTRA_DEPTH), _bag_qos(spec))
        return True

    def _resolve_extra(self) -> None:
        """Look up the types of extra topics given without one (once a second)."""
        if not self._pending_extra or self._closed:
            return
        known = dict(self.get_topic_names_and_types())
        for topic in list(self._pending_extra):
            types = known.get(topic)
            if types:
                self._pending_extra.remove(topic)
                self._try_extra(topic, types[0])

    # ------------------------------------------------------------------ recording
    def _write(self, topic: str, data: bytes) -> None:
        """Write one serialized message as received (receive time, ns)."""
        if self._closed:
            return
        try:
            stamp = self.get_clock().now().nanoseconds
            self._writer.write(self._connections[topic], stamp, bytes(data))
            self.counts[topic] += 1
        except Exception as exc:  # noqa: BLE001 - never crash on a message
            self.write_errors += 1
            self.get_logger().error(f'{topic}: not written: {exc}',
                                    throttle_duration_sec=2.0)

    def _raw_callback(self, topic: str):
        """Return the subscription callback of ``topic``."""
        return lambda data: self._write(topic, data)

    def _topology_callback(self, topic: str):
        """Return the callback of the topology topic: record, then learn start_time."""
        msg_class = message_class('topology')

        def callback(data: bytes) -> None:
            self._write(topic, data)
            try:
                text = deserialize_message(bytes(data), msg_class).data
                start = float(json.loads(text)['start_time'])
                if not math.isfinite(start):
                    raise ValueError('start_time not finite')
            except Exception as exc:  # noqa: BLE001 - malformed input is counted
                self.bad_topology += 1
                self.get_logger().warning(f'topology message not understood: {exc}',
                                          throttle_duration_sec=2.0)
                return
            if self.start_time != start:
                self.get_logger().info(f'run start time {start:.3f}')
            self.start_time = start

        return callback

    def _diagnostic_values(self) -> dict:
        """Return the recorder's diagnostic key-values (per-topic counts)."""
        values = {f'topic.{topic}': count for topic, count in self.counts.items()}
        values['dropped.write_error'] = self.write_errors
        values['topology.not_understood'] = self.bad_topology
        return values

    def scenario_time(self) -> float | None:
        """Return the scenario time now (None before the start time is known)."""
        if self.start_time is None:
            return None
        return self.get_clock().now().nanoseconds * 1e-9 - self.start_time

    def should_stop(self) -> str | None:
        """Return why the recording should end now, or None to go on."""
        t = self.scenario_time()
        if t is not None and self.info is not None and t > self.info.duration + STOP_MARGIN:
            return 'duration'
        return None

    # ------------------------------------------------------------------ the end
    def close_bag(self) -> bool:
        """Stop recording and close the bag; return True if it closed cleanly."""
        if self._closed or self._writer is None:
            return self._writer is not None
        self._closed = True
        try:
            self._writer.close()
            return True
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f'closing {self.bag_path} failed: {exc}')
            return False

    def close_quietly(self) -> None:
        """Close the bag if that did not happen yet (used on the way out)."""
        if not self._closed and self._writer is not None:
            self.close_bag()

    def finish(self, reason: str) -> int:
        """Close the bag, write the summary and print it; return the exit code."""
        if self.diagnostics is not None:
            try:
                self.diagnostics.publish()
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
        if not self.close_bag():
            print(f'recorder: the bag {self.bag_path} could not be closed', file=sys.stderr,
                  flush=True)
            return 1
        info = self.info
        counts = dict(self.counts)
        try:
            counts = topic_counts(self.bag_path)
            trace = trace_from_bag(self.bag_path, info.name, range(1, info.n_agents + 1),
                                   info.n, info.q, info.dt,
                                   int(round(info.duration / info.dt)) + 1)
            extra = {'topic_counts': counts, 'bag': str(self.bag_path),
                     'recorder': {'stopped_by': reason, 'write_errors': self.write_errors,
                                  'topology_not_understood': self.bad_topology,
                                  'start_time': self.start_time,
                                  'bag_version': BAG_VERSION}}
            summary = write_summary(trace, self.out_dir, tau=info.tau, extra=extra)
            print(format_headline(summary), flush=True)
        except Exception as exc:  # noqa: BLE001 - the bag is safe; say what failed
            print(f'recorder: summary not written: {type(exc).__name__}: {exc}',
                  file=sys.stderr, flush=True)
        print(f'recorder: stopped by {reason}; bag {self.bag_path}', flush=True)
        for topic, count in counts.items():
            print(f'  {topic}: {count}', flush=True)
        return 0


def main(args=None) -> int:
    """
    Run the recorder until the run ends or a signal arrives; return the exit code.

    rclpy's own signal handlers are not installed: SIGINT and SIGTERM only set a flag
    here, and the main thread, spinning in slices of ``SPIN_SLICE`` s, then closes the
    bag and writes the summary itself.
    """
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = signal.Signals(signum).name

    # Kept installed until the process exits: a late signal must not interrupt the end.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    node = None
    try:
        rclpy.init(args=sys.argv if args is None else args,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = RecorderNode()
        try:
            node.setup()
        except ConfigError as exc:
            print(f'error: {exc}', file=sys.stderr, flush=True)
            return 2
        reason = None
        while reason is None:
            if stop['signal'] is not None:
                reason = stop['signal']
                break
            rclpy.spin_once(node, timeout_sec=SPIN_SLICE)
            reason = node.should_stop()
        return node.finish(stop['signal'] or reason)
    finally:
        if node is not None:
            node.close_quietly()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
