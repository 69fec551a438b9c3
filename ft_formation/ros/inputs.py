"""
What the nodes do with a received message, without ROS (issue 13, item 10).

The subscription callbacks of the nodes are thin: they hand the message object to the
functions here, which check it against ``msg_schemas/`` and apply it, so the fuzzers
(``test/test_fuzz_inputs.py``) can call them offline with any content. Nothing here
imports rclpy: a message is any object with the fields of its ROS type
(``header.stamp.sec``, ``name``, ``position``, ``data``...).

* :func:`parse_topology`: the JSON of ``/formation/topology`` (every node's run clock,
  the recorder's start time);
* :class:`AgentInputs`: an agent's neighbour outputs, coupled agents' physics states,
  its fault state and the topology modes, with the drops counted by reason.
"""

from __future__ import annotations

import json
import math

from ft_formation import schemas
from ft_formation.report.lag_window import LagWindow
import numpy as np

FUTURE_TOLERANCE = 0.5  # s; msg_schemas/agent_output.yaml, reason 'malformed'


def _finite(data: dict, key: str, default=None) -> float:
    """Return ``data[key]`` as a finite float (ValueError / KeyError / TypeError)."""
    value = float(data[key] if default is None else data.get(key, default))
    if not math.isfinite(value):
        raise ValueError(f'{key} is not finite: {value}')
    return value


def _integer(data: dict, key: str, default=None) -> int:
    """Return ``data[key]`` as an int (ValueError for inf / NaN, KeyError, TypeError)."""
    value = data[key] if default is None else data.get(key, default)
    try:
        return int(value)
    except OverflowError:                      # int(inf): JSON 1e400 is a float inf
        raise ValueError(f'{key} is not finite: {value}') from None


def parse_topology(text: str, need_mode: bool = True) -> dict:
    """
    Return the JSON object of a ``/formation/topology`` message, checked.

    Parameters
    ----------
    text : str
        The ``data`` of the ``std_msgs/String``.
    need_mode : bool
        Also require an integer ``mode`` (the run clock does; the recorder, which only
        learns the start time, does not).

    Returns
    -------
    dict
        The object, with ``start_time`` a finite float.

    Raises
    ------
    ValueError
        One line: not JSON (also nested too deeply to parse), not an object, no finite
        ``start_time`` or (``need_mode``) no integer ``mode``.

    """
    try:
        data = json.loads(text)
    except RecursionError:
        raise ValueError('topology JSON nested too deeply') from None
    except ValueError as exc:
        raise ValueError(f'topology is not JSON: {exc}') from None
    if not isinstance(data, dict):
        raise ValueError(f'topology is a JSON {type(data).__name__}, not an object')
    try:
        data['start_time'] = _finite(data, 'start_time')
        if need_mode:
            _integer(data, 'mode')
    except KeyError as exc:
        raise ValueError(f'topology without {exc}') from None
    except (TypeError, ValueError) as exc:
        raise ValueError(f'topology: {" ".join(str(exc).split())[:200]}') from None
    return data


def apply_fault_state(msg, agent_id: int, set_faults, drop) -> int | None:
    """
    Check a ``/agent_<i>/fault_state`` message and hand its specs to ``set_faults``.

    Parameters
    ----------
    msg : object
        The ``std_msgs/String`` (its ``data``: ``msg_schemas/fault_state.yaml``).
    agent_id : int
        The 1-based agent the message must be for.
    set_faults : callable
        ``set_faults(specs)``: the agent's (or its vehicle's) fault setter; a spec it
        rejects (ValueError, KeyError, TypeError) is a malformed message.
    drop : callable
        ``drop(reason, detail)`` for a message that is not applied.

    Returns
    -------
    int or None
        The state's revision when applied, None when dropped.

    """
    try:
        data = json.loads(msg.data)
        if not isinstance(data, dict):
            raise TypeError(f'a JSON {type(data).__name__}, not an object')
        if _integer(data, 'agent') != int(agent_id):
            raise ValueError(f"agent {data['agent']} is not {agent_id}")
        revision = _integer(data, 'revision', 0)
        faults = data['faults']
        if not isinstance(faults, list):
            raise TypeError(f'faults is a {type(faults).__name__}, not a list')
        set_faults(faults)
    except RecursionError:
        drop('malformed', 'fault state: JSON nested too deeply')
        return None
    except (ValueError, KeyError, TypeError) as err:
        drop('malformed', f'fault state: {err}')
        return None
    return revision


class AgentInputs:
    """
    The inputs of one agent node: checked against the schemas, then given to its core.

    Parameters
    ----------
    core : AgentCore
        The agent's core (``core/agent.py``).
    scenario : Scenario
        The run's scenario.
    agent_id : int
        1-based id of the agent.
    clock : object
        ``t()`` (scenario time or None) and ``start_time`` (the node's RunClock).
    drop : callable
        ``drop(reason, detail)``: counts a dropped input (the node's Diagnostics).
    log : callable, optional
        ``log(text)``: an information line (the node's logger).

    """

    def __init__(self, core, scenario, agent_id: int, clock, drop, log=None):
        """Keep the collaborators; no mode known yet, no fault state applied yet."""
        self.core = core
        self.scenario = scenario
        self.agent_id = int(agent_id)
        self.clock = clock
        self.drop = drop
        self.log = log or (lambda text: None)
        self.names_out = schemas.labels('agent_output', {'n_out': core.out_size})
        # What each in-neighbour sends: its own payload (of its own size in a team of
        # several agent types, core/scenario/agent_types.py).
        self.names_in = {j + 1: schemas.labels('agent_output',
                                               {'n_out': core.sender_payload_size(j)})
                         for j in core.possible_in_neighbours()}
        self.names_x = schemas.labels('physics_state', {'n': core.n})
        self.modes: list[tuple[float, int]] = []
        self.fault_revision = -1
        # The exchange's lag (issue 12), receive time minus the sample's stamp (its tick's
        # due time): tick lateness, step, publication and transport, at the hop the
        # controller depends on; ``exchange_lag.*`` on /diagnostics.
        self.exchange_lag = LagWindow(scenario.dt)

    def on_topology(self, data: dict) -> None:
        """Note a (possibly announced) mode switch of a topology message's JSON."""
        try:
            mode = _integer(data, 'mode') - 1
            since = _finite(data, 'since', 0.0)
            previous = _integer(data, 'previous_mode', mode + 1) - 1
        except (KeyError, TypeError, ValueError) as err:
            self.drop('malformed', f'topology: {err}')
            return
        n_modes = len(self.scenario.graphs)
        if not (0 <= mode < n_modes and 0 <= previous < n_modes):
            self.drop('malformed', f'topology mode {mode + 1} out of range')
            return
        if not self.modes:
            # A late joiner may first hear an announced switch: the mode before it holds.
            self.modes.append((-math.inf, previous))
        self.modes.append((since, mode))
        self.modes.sort()

    def mode_at(self, t: float) -> int:
        """Return the 0-based mode in force at scenario time ``t``."""
        mode = self.core.mode
        for since, m in self.modes:
            if since <= t + 1e-9:
                mode = m
        return mode

    def on_fault_state(self, msg) -> None:
        """Apply ``/agent_<i>/fault_state`` (JSON fault specs); drop what is malformed."""
        revision = apply_fault_state(msg, self.agent_id, self.core.set_faults, self.drop)
        if revision is not None:
            self.fault_revision = revision
            self.log(f'fault state revision {revision}')

    def validated(self, sender: int, msg, names: list, prefix: str, what: str):
        """
        Return ``(t_now, stamp, values)`` of a neighbour message, or None (drop counted).

        The checks of ``msg_schemas/agent_output.yaml`` (and ``physics_state.yaml``, whose
        reasons carry the prefix ``physics.``), in their order: sender, length, labels,
        finite values, a stamp not ahead of the clock.
        """
        if msg.header.frame_id != f'agent_{sender}':
            self.drop(prefix + 'unknown_sender', f'frame_id {msg.header.frame_id!r} on the '
                      f'{what}topic of agent {sender}')
            return None
        n = len(names)
        if len(msg.position) != n or len(msg.name) != n:
            self.drop(prefix + 'wrong_length', f'agent {sender}: {len(msg.position)} values, '
                      f'{len(msg.name)} names, expected {n}')
            return None
        if list(msg.name) != names:
            self.drop(prefix + 'malformed', f'agent {sender}: labels {list(msg.name)}')
            return None
        values = np.asarray(msg.position, dtype=float)
        if not np.all(np.isfinite(values)):
            self.drop(prefix + 'non_finite', f'agent {sender}')
            return None
        t_now = self.clock.t()
        if t_now is None:
            return None
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 - self.clock.start_time
        if stamp > t_now + FUTURE_TOLERANCE or not math.isfinite(stamp):
            self.drop(prefix + 'malformed', f'agent {sender}: stamp {stamp:.3f} s is ahead '
                      f'of the clock ({t_now:.3f} s)')
            return None
        return t_now, stamp, values

    def on_output(self, sender: int, msg) -> None:
        """Validate a neighbour sample (msg_schemas/agent_output.yaml) and offer it."""
        checked = self.validated(sender, msg, self.names_in.get(sender, self.names_out), '', '')
        if checked is None:
            return
        t_now, stamp, values = checked
        self.exchange_lag.add(t_now - stamp)
        max_age = self.scenario.link.max_age
        if max_age is not None and t_now - stamp > max_age:
            self.drop('stale', f'agent {sender}: sample {t_now - stamp:.3f} s old')
            return
        if stamp < -0.5 * self.scenario.dt:
            # Found by the fuzzer: a stamp before the run (0, an unset header) made a
            # negative sequence number, which the link refused with a ValueError.
            self.drop('malformed', f'agent {sender}: stamp {stamp:.3f} s is before the run '
                      'started')
            return
        seq = int(round(stamp / self.scenario.dt))
        self.core.receive(sender - 1, seq * self.scenario.dt, seq, values)

    def on_physics(self, sender: int, msg) -> None:
        """Validate a coupled agent's true state (msg_schemas/physics_state.yaml)."""
        checked = self.validated(sender, msg, self.names_x, 'physics.', 'physics ')
        if checked is not None:
            self.core.offer_state(sender - 1, checked[1], checked[2])
