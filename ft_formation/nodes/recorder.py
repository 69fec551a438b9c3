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

It stops by itself once every agent's output of the last tick has been recorded and
scenario time exceeds ``duration + 1 s``, or ``duration + 10 s`` at the latest, whatever
is still missing (``report/recording_progress.py``; or on SIGINT / SIGTERM): it closes
the bag (a complete, indexed MCAP plus ``metadata.yaml``), rebuilds the run's Trace from
the bag (``report.bag.scenario_trace_from_bag``), writes ``summary.json`` and
``formation.png`` next to it (``report.summary.write_summary``), prints the headline and
the per-topic counts, and exits 0. A bad scenario file or parameter stops it at start
with one line naming the file / parameter and the problem (exit code 2).

Killed (SIGKILL, a crash): every :data:`~ft_formation.report.bag_writer.FLUSH_PERIOD`
(0.25 s) the open MCAP chunk is closed and handed to the kernel
(``report/bag_writer.py``), so the file holds everything received up to then; the
summary and ``metadata.yaml`` are missing, and ``ft-formation reindex BAG`` rebuilds them
(``report/reindex.py``).

Signals: rclpy is initialised without its own signal handlers
(``SignalHandlerOptions.NO``); the node's SIGINT / SIGTERM handlers only set a flag,
and the main thread, which spins in short slices, finishes the bag and the summary
itself, so a signal can never interrupt a half-written record.
"""

from __future__ import annotations

from pathlib import Path
import sys

from ft_formation import schemas
from ft_formation.core.errors import ConfigError
from ft_formation.core.metrics import link_bounds
from ft_formation.report.bag import (agent_timing, open_bag, scenario_trace_from_bag,
                                     topic_counts)
from ft_formation.report.bag_writer import bag_qos, can_flush, flush_chunk, FLUSH_PERIOD
from ft_formation.report.recording_progress import RecordingProgress
from ft_formation.report.summary import format_headline, write_summary
from ft_formation.ros.common import Diagnostics, load_scenario_param, run_node, str_param
from ft_formation.ros.inputs import parse_topology
from ft_formation.ros.qos import message_class, qos_for
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message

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


class RecorderNode(Node):
    """
    Record the formation topics raw into an MCAP bag; summarise the run at the end.

    Driven by :func:`ft_formation.ros.common.run_node`: it spins until :attr:`finished`
    (the run's duration is over) or a signal, then calls :meth:`close` in the main thread,
    which closes the bag and writes the summary.
    """

    def __init__(self):
        """Read the parameters, open the bag and subscribe (ConfigError on bad input)."""
        super().__init__('recorder')
        self.scenario = None
        self.out_dir: Path | None = None
        self.bag_path: Path | None = None
        self.counts: dict[str, int] = {}
        self.start_time: float | None = None
        self.write_errors = 0
        self.bad_topology = 0
        self.chunks_flushed = 0
        self._writer = None
        self._connections: dict[str, object] = {}
        self._pending_extra: list[str] = []
        self._agent_topics: dict[str, tuple[str, int]] = {}
        self.progress: RecordingProgress | None = None
        self._closed = False
        self.diagnostics: Diagnostics | None = None
        self.stop_reason: str | None = None
        self.exit_code = 0
        self.setup()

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

        self.scenario = load_scenario_param(self)
        self.bounds = link_bounds(self.scenario)      # the delay checks of the summary
        out_dir = str_param(self, 'out_dir', '') or f'runs/{self.scenario.name}'
        try:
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
        self.progress = RecordingProgress(self.scenario.n_agents, self.scenario.duration,
                                          self.scenario.dt)
        for i in range(1, self.scenario.n_agents + 1):
            self._agent_topics[schemas.topic('agent_output', i)] = ('output', i)
            self._agent_topics[schemas.topic('agent_telemetry', i)] = ('telemetry', i)
        self.diagnostics = Diagnostics(self, 'recorder', extra=self._diagnostic_values)
        topology_topic = schemas.topic('topology')
        for topic, name in schema_topics(self.scenario.n_agents):
            spec = schemas.load_schema(name)['qos']
            self._add_topic(topic, schemas.msg_type(name), qos_for(name), bag_qos(spec),
                            parse=(topic == topology_topic))
        for item in extra or ():
            self._add_extra(str(item))
        if self._pending_extra:
            self.create_timer(DIAGNOSTICS_PERIOD, self._resolve_extra)
        if can_flush(writer):
            self.create_timer(FLUSH_PERIOD, self._flush)
        else:
            self.get_logger().warning(
                'this rosbags writer cannot be flushed: a killed recorder loses up to 1 MiB '
                'of messages (report/bag_writer.py)')
        self.get_logger().info(
            f'recording {len(self._connections)} topics of scenario {self.scenario.name!r} '
            f'into {self.bag_path} (rosbag2 v{BAG_VERSION}, mcap)')

    def _add_topic(self, topic: str, msgtype: str, qos, offered, parse: bool = False) -> None:
        """Register one topic in the bag (offered QoS ``offered``) and subscribe to it raw."""
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._typestore, offered_qos_profiles=[offered])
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
        self._add_topic(topic, msgtype, QoSProfile(depth=EXTRA_DEPTH), bag_qos(spec))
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
            agent_topic = self._agent_topics.get(topic)
            if agent_topic is not None:
                self.progress.record(agent_topic[0], agent_topic[1], data, stamp * 1e-9,
                                     self.start_time)
        except Exception as exc:  # noqa: BLE001 - never crash on a message
            self.write_errors += 1
            self.get_logger().error(f'{topic}: not written: {exc}',
                                    throttle_duration_sec=2.0)

    def _flush(self) -> None:
        """Write the open chunk to the file (timer): a SIGKILL loses at most what follows."""
        if self._closed:
            return
        try:
            if flush_chunk(self._writer):
                self.chunks_flushed += 1
        except Exception as exc:  # noqa: BLE001 - never crash on a full disk
            self.write_errors += 1
            self.get_logger().error(f'{self.bag_path}: chunk not flushed: {exc}',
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
                start = parse_topology(text, need_mode=False)['start_time']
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
        values['bag.chunks_flushed'] = self.chunks_flushed
        values.update(self.progress.diagnostic_values())
        return values

    def scenario_time(self) -> float | None:
        """Return the scenario time now (None before the start time is known)."""
        if self.start_time is None:
            return None
        return self.get_clock().now().nanoseconds * 1e-9 - self.start_time

    @property
    def finished(self) -> bool:
        """Return True once the run is over and its last messages are in (see the module)."""
        t = self.scenario_time()
        if t is None or t <= self.scenario.duration + STOP_MARGIN:
            return False
        return self.progress.finished(t, self.get_clock().now().nanoseconds * 1e-9)

    def close(self) -> None:
        """Close the bag and write the summary (called once by run_node)."""
        if not self._closed:
            self.exit_code = self.finish(self.stop_reason or
                                         ('duration' if self.finished else 'shutdown'))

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
        sc = self.scenario
        counts = dict(self.counts)
        try:
            with open_bag(self.bag_path) as bag:
                counts = topic_counts(bag)
                trace = scenario_trace_from_bag(bag, sc)
                timing = agent_timing(bag)
            extra = {'topic_counts': counts, 'bag': str(self.bag_path),
                     'timing': timing,
                     'recorder': {'stopped_by': reason, 'write_errors': self.write_errors,
                                  'lag': self.progress.lag(),
                                  'last_tick_missing': self.progress.missing(),
                                  'topology_not_understood': self.bad_topology,
                                  'start_time': self.start_time,
                                  'bag_version': BAG_VERSION}}
            summary = write_summary(trace, self.out_dir, extra=extra, **self.bounds)
            print(format_headline(summary), flush=True)
        except Exception as exc:  # noqa: BLE001 - the bag is safe; say what failed
            print(f'recorder: summary not written: {type(exc).__name__}: {exc}',
                  file=sys.stderr, flush=True)
        print(f'recorder: stopped by {reason}; bag {self.bag_path}', flush=True)
        for topic, count in counts.items():
            print(f'  {topic}: {count}', flush=True)
        return 0


def main(args=None) -> int:
    """Entry point of ``ros2 run ft_formation recorder``."""
    return run_node(RecorderNode, args, executor='events')


if __name__ == '__main__':
    sys.exit(main())
