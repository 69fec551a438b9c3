"""
Rebuild a run's :class:`~ft_formation.core.run_trace.Trace` from a recorder's MCAP bag.

Reads with rosbags (``AnyReader``, Jazzy typestore as the fallback for bags without
embedded definitions), never rclpy, so a bag is analysed on any machine. Every message is
decoded on its own: one that does not decode or does not fit its schema is skipped and
counted in ``trace.meta['bag_skipped']``, never fatal. A bag that cannot be opened (no
``metadata.yaml``, an MCAP file without its footer: a killed recorder) is one
:class:`~ft_formation.core.errors.ConfigError` line that names ``ft-formation reindex``.
"""

from __future__ import annotations

from contextlib import contextmanager
import json
import math
from pathlib import Path
import re

from ft_formation import schemas
from ft_formation.core.errors import ConfigError
from ft_formation.core.run_trace import trace_layout, TraceBuilder
import numpy as np

_AGENT = re.compile(r'^agent_(\d+)$')
_LINK_KEY = re.compile(r'^link\.(\d+)\.([A-Za-z_]+)$')
_COUNTERS = ('sent', 'delivered', 'dropped', 'expired', 'discarded')


def _typestore():
    """Return the ROS 2 Jazzy typestore of rosbags."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


class OpenBag:
    """
    A bag opened once for several readings (:func:`open_bag`).

    Every reader of this module takes one in place of a directory: opening a bag parses
    its ``metadata.yaml``, one YAML document per topic's QoS (about 0.3 s of CPU for the
    recorder's 47 topics), which the recorder's summary otherwise paid three times.
    """

    def __init__(self, path: Path, reader):
        """Keep the directory and the open ``AnyReader``."""
        self.path = path
        self.reader = reader

    def __str__(self) -> str:
        """Return the bag directory."""
        return str(self.path)


@contextmanager
def open_bag(bag_dir):
    """
    Open one rosbag2 directory for reading (a context manager yielding :class:`OpenBag`).

    Raises
    ------
    ConfigError
        One line: no such bag, no ``metadata.yaml`` or a bag rosbags cannot open; when an
        ``.mcap`` file is there, the line says to run ``ft-formation reindex``.

    """
    from rosbags.highlevel import AnyReader
    bag = Path(bag_dir)
    reindex = f'if its recorder was killed, run: ft-formation reindex {bag}'
    if not bag.is_dir():
        raise ConfigError('bag', 'no such bag directory', str(bag))
    if not (bag / 'metadata.yaml').is_file():
        if any(bag.glob('*.mcap')):
            raise ConfigError('bag', f'no metadata.yaml next to the MCAP file; {reindex}',
                              str(bag))
        raise ConfigError('bag', 'not a rosbag2 directory (no metadata.yaml)', str(bag))
    reader = AnyReader([bag], default_typestore=_typestore())
    try:
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags' errors on a bag it cannot open
        raise ConfigError('bag', f'cannot be opened ({exc}); {reindex}', str(bag)) from None
    try:
        yield OpenBag(bag, reader)
    finally:
        reader.close()


@contextmanager
def _reader(bag):
    """Yield the ``AnyReader`` of ``bag``: an :class:`OpenBag` as it is, else opened."""
    if isinstance(bag, OpenBag):
        yield bag.reader
        return
    with open_bag(bag) as opened:
        yield opened.reader


def last_diagnostics(bag_dir) -> dict[str, tuple[float, dict[str, str]]]:
    """
    Return ``{hardware id: (stamp, {key: value})}``: each node's last ``/diagnostics`` status.

    ``stamp`` is the message's header stamp (epoch seconds, the publisher's clock).
    """
    out = {}
    with _reader(bag_dir) as reader:
        conns = [c for c in reader.connections if c.topic == schemas.topic('diagnostics')]
        for conn, _, raw in reader.messages(connections=conns):
            # Found by the fuzzer: a message that does not decode, or a hardware id
            # 'agent_x', stopped the summary; such a message is skipped.
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = _stamp(msg.header)
                statuses = list(msg.status)
            except Exception:  # noqa: BLE001 - recorded raw: anything may be there
                continue
            for status in statuses:
                out[str(status.hardware_id)] = (stamp, {str(kv.key): str(kv.value)
                                                        for kv in status.values})
    return out


def last_agent_diagnostics(bag_dir) -> dict[int, dict[str, str]]:
    """Return ``{agent id: {key: value}}`` of each agent's last ``/diagnostics`` status."""
    out = {}
    for hardware_id, (_, values) in last_diagnostics(bag_dir).items():
        match = _AGENT.match(hardware_id)
        if match and len(match.group(1)) < 10:
            out[int(match.group(1))] = values
    return out


#: A run fell behind real time when more than this share of its ticks ran late.
LATE_SHARE_LIMIT = 0.01


def agent_timing(bag_dir) -> dict:
    """
    Return how late the agents ran their ticks, from their last ``/diagnostics`` status.

    Returns
    -------
    dict
        ``per_agent`` (``{id: {ticks, late, worst_lateness_s, caught_up, burst_max,
        calls, lateness_p50_s, lateness_p99_s}}``), the worst agent's ``lateness_p50_s``
        and ``lateness_p99_s`` (percentiles of how late its ticks ran),
        ``ticks``, ``late_fraction`` (late ticks over all ticks; late: run more than one
        period after it was due), ``worst_lateness_s``, ``burst_max`` and ``fell_behind``
        (``late_fraction > LATE_SHARE_LIMIT``); None values when no agent reported;
        ``exchange_lag``, the lag of the neighbour exchange (:func:`exchange_lag`).

    """
    diagnostics = last_agent_diagnostics(bag_dir)
    per_agent = {}
    for agent, values in sorted(diagnostics.items()):
        entry = {key[len('timing.'):]: _number(value) for key, value in values.items()
                 if key.startswith('timing.')}
        # Found by the fuzzer: a status whose counters are not numbers ('nan') or do not
        # add up (more late ticks than ticks) made the late share NaN or above 1; such
        # an agent's timing is not read.
        readable = all(math.isfinite(v) and v >= 0 for v in entry.values())
        if entry and readable and entry.get('late', 0.0) <= entry.get('ticks', 0.0):
            per_agent[agent] = entry
    ticks = sum(e.get('ticks', 0.0) for e in per_agent.values())
    late = sum(e.get('late', 0.0) for e in per_agent.values())
    share = late / ticks if ticks else None
    return {
        'per_agent': per_agent, 'ticks': ticks,
        'late_fraction': share,
        'worst_lateness_s': max((e.get('worst_lateness_s', 0.0) for e in per_agent.values()),
                                default=None),
        'burst_max': max((e.get('burst_max', 0.0) for e in per_agent.values()), default=None),
        **{key: max((e[key] for e in per_agent.values() if key in e), default=None)
           for key in ('lateness_p50_s', 'lateness_p99_s')},
        'fell_behind': None if share is None else bool(share > LATE_SHARE_LIMIT),
        'exchange_lag': exchange_lag(diagnostics),
    }


def timing_verdict(timing: dict | None) -> str:
    """Return a report's words for :func:`agent_timing`: kept or fell behind, with figures."""
    if not timing or timing.get('fell_behind') is None:
        return 'no timing recorded'
    verdict = 'fell behind' if timing['fell_behind'] else 'kept'
    return (f"{verdict} ({timing['late_fraction']:.1%} of ticks late, worst "
            f"{timing['worst_lateness_s'] * 1e3:.1f} ms)")


def exchange_lag(diagnostics: dict) -> dict:
    """
    Return the lag of the neighbour exchange, from the agents' last ``/diagnostics`` status.

    Parameters
    ----------
    diagnostics : dict
        ``{agent id: {key: value}}``, as :func:`last_agent_diagnostics` returns.

    Returns
    -------
    dict
        ``per_agent`` (``{id: {messages, p50_s, p99_s, max_s, above_dt}}``: receive time
        minus stamp of the neighbour outputs the agent received, ``ros/inputs.py``), and
        the worst agent's ``p50_s``, ``p99_s`` and ``max_s`` (None when no agent reported
        a lag).

    """
    per_agent = {}
    for agent, values in sorted(diagnostics.items()):
        entry = {key[len('exchange_lag.'):]: _number(value) for key, value in values.items()
                 if key.startswith('exchange_lag.')}
        # Only an agent that received something, with readable figures ('nan' is none).
        if entry.get('messages', 0.0) > 0 and all(math.isfinite(v) for v in entry.values()):
            per_agent[agent] = entry
    worst = {key: max((e[key] for e in per_agent.values() if key in e), default=None)
             for key in ('p50_s', 'p99_s', 'max_s')}
    return {'per_agent': per_agent, **worst}


def topic_counts(bag_dir) -> dict[str, int]:
    """
    Return the number of messages per topic of a bag.

    Parameters
    ----------
    bag_dir : str, Path or OpenBag
        The rosbag2 directory (holding ``metadata.yaml`` and the ``.mcap``).

    Returns
    -------
    dict
        Topic name to message count (topics without messages included), sorted by name.

    """
    with _reader(bag_dir) as reader:
        return {name: int(info.msgcount) for name, info in sorted(reader.topics.items())}


def _stamp(header) -> float:
    """Return a header stamp in seconds."""
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def _number(text: str) -> float:
    """Parse a diagnostic value (NaN if it is not a number)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _agent_diagnostics(status, agent_ids) -> tuple[int, dict] | None:
    """Return ``(agent id, {'links': {j: {...}}, 'dropped': {...}})`` of an agent status."""
    match = _AGENT.match(str(status.hardware_id))
    if match is None or int(match.group(1)) not in agent_ids:
        return None
    links: dict[int, dict] = {}
    dropped: dict[str, float] = {}
    for item in status.values:
        key, value = str(item.key), _number(item.value)
        link = _LINK_KEY.match(key)
        if link:
            j, name = int(link.group(1)), link.group(2)
            if name in _COUNTERS:
                value = int(value) if math.isfinite(value) else None
            links.setdefault(j, {})[name] = value
        elif key.startswith('dropped.'):
            dropped[key.split('.', 1)[1]] = value
    return int(match.group(1)), {'links': links, 'dropped': dropped,
                                 'level': int.from_bytes(bytes(status.level), 'little')
                                 if isinstance(status.level, (bytes, bytearray))
                                 else int(status.level)}


def _topology_entry(text: str) -> dict | None:
    """Parse a topology JSON message; None when it is not usable."""
    try:
        data = json.loads(text)
        mode = int(data['mode'])
        since = float(data.get('since', 0.0))
    except (TypeError, ValueError, KeyError, json.JSONDecodeError):
        return None
    if not math.isfinite(since) or mode < 1:
        return None
    start = data.get('start_time')
    try:
        start = float(start) if start is not None else None
    except (TypeError, ValueError):
        start = None
    return {'mode': mode, 'since': since, 'start_time': start,
            'switch_index': data.get('switch_index')}


def trace_from_bag(bag_dir, name: str, agent_ids, n: int, q: int, dt: float,
                   n_ticks: int, layout=None):
    """
    Rebuild the :class:`~ft_formation.core.run_trace.Trace` of a ROS run from its bag.

    Parameters
    ----------
    bag_dir : str, Path or OpenBag
        The rosbag2 directory written by the recorder.
    name : str
        Scenario name.
    agent_ids : sequence of int
        1-based ids of the agents to read.
    n, q : int
        State and input dimensions.
    dt : float
        Control period (s).
    n_ticks : int
        Number of ticks of the run.
    layout : ft_formation.core.run_trace.TraceLayout, optional
        For a typed team or one with a leader (:func:`scenario_trace_from_bag` finds it).

    Returns
    -------
    Trace
        Filled from ``/agent_<i>/telemetry`` (labelled JointState,
        ``msg_schemas/agent_telemetry.yaml``); ``switches`` from ``/formation/topology``
        (``(since, mode)`` per distinct message); ``links`` (``'j->i'``) from the last
        ``/diagnostics`` status of each agent. ``meta`` holds ``source='ros'``, the bag,
        ``start_time``, the agents' drop counters and ``bag_skipped`` (messages that did
        not decode or fit).

    Raises
    ------
    ConfigError
        The bag cannot be opened (one line; a killed recorder's bag: run
        ``ft-formation reindex``).

    """
    agent_ids = tuple(int(a) for a in agent_ids)
    builder = TraceBuilder(name, agent_ids, n, q, dt, n_ticks, layout)
    telemetry = {schemas.topic('agent_telemetry', a): a for a in agent_ids}
    topology_topic = schemas.topic('topology')
    diagnostics_topic = schemas.topic('diagnostics')
    wanted = set(telemetry) | {topology_topic, diagnostics_topic}
    skipped: dict[str, int] = {}
    entries: list[dict] = []
    last_diag: dict[int, dict] = {}
    stored = 0

    def skip(topic: str) -> None:
        skipped[topic] = skipped.get(topic, 0) + 1

    with _reader(bag_dir) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        for conn, _, raw in reader.messages(connections=connections):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception:  # noqa: BLE001 - a bad message is skipped, never fatal
                skip(conn.topic)
                continue
            try:
                if conn.topic in telemetry:
                    agent = telemetry[conn.topic]
                    names = [str(s) for s in msg.name]
                    values = np.asarray(msg.position, dtype=float)
                    if (msg.header.frame_id != f'agent_{agent}'
                            or not builder.add(agent, names, values)):
                        skip(conn.topic)
                    else:
                        stored += 1
                elif conn.topic == topology_topic:
                    entry = _topology_entry(msg.data)
                    if entry is None:
                        skip(conn.topic)
                    else:
                        entries.append(entry)
                else:
                    for status in msg.status:
                        found = _agent_diagnostics(status, agent_ids)
                        if found is not None:
                            last_diag[found[0]] = found[1]
            except Exception:  # noqa: BLE001
                skip(conn.topic)

    switches: list[tuple[float, int]] = []
    for entry in entries:
        item = (entry['since'], entry['mode'])
        if item not in switches:
            switches.append(item)
    switches.sort(key=lambda s: s[0])
    starts = [e['start_time'] for e in entries if e['start_time'] is not None]
    links: dict[str, dict] = {}
    dropped: dict[str, dict] = {}
    for agent, diag in sorted(last_diag.items()):
        for j, stats in sorted(diag['links'].items()):
            links[f'{j}->{agent}'] = stats
        dropped[f'agent_{agent}'] = diag['dropped']
    meta = {'source': 'ros', 'bag': str(bag_dir),
            'start_time': starts[-1] if starts else None,
            'telemetry_stored': stored, 'dropped': dropped, 'bag_skipped': skipped}
    return builder.build(links=links, switches=switches, meta=meta)


def scenario_trace_from_bag(bag_dir, scenario, n_ticks: int | None = None):
    """Rebuild a ROS run of ``scenario`` from its bag (every agent, the scenario's layout)."""
    if n_ticks is None:
        n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    ids = range(1, scenario.n_agents + 1)
    return trace_from_bag(bag_dir, scenario.name, ids, scenario.model.n, scenario.model.q,
                          scenario.dt, n_ticks, trace_layout(scenario, ids))
