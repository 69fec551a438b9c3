"""
The vehicle topics, checked without ROS: measurements to the agent, commands to the vehicle.

When the vehicle runs apart from its controller (issue 13, item 8; the ``vehicles``
node), the two exchange ``msg_schemas/vehicle_state.yaml`` (measurement ``y_k`` and, from
a simulated vehicle, its ground truth) and ``msg_schemas/vehicle_command.yaml`` (the
command for ``t_k``). Both are stamped on the run's tick grid; the parsers here check a
message against its schema and return the tick it is for, or count a drop by the
schema's reason and return None (fuzzed offline in ``test/test_fuzz_vehicle_inputs.py``).
"""

from __future__ import annotations

import math

from ft_formation import schemas
import numpy as np

#: A stamp counts as on the tick grid when within this fraction of a period of a tick.
GRID_TOLERANCE = 0.05
#: A command may be stamped at most this far (s) ahead of the vehicle's clock.
FUTURE_TOLERANCE = 0.5


class VehicleTruth:
    """
    What a simulated vehicle reports besides ``y_k``: its truth at and before ``t_k``.

    Attributes
    ----------
    x : ndarray
        The true state ``x_k``.
    cmd, u, xi : ndarray
        The command used, the input applied and the interaction term of the step from
        ``t_k-1`` to ``t_k``.

    """

    __slots__ = ('x', 'cmd', 'u', 'xi')

    def __init__(self, x, cmd, u, xi):
        """Keep the four vectors."""
        self.x, self.cmd, self.u, self.xi = x, cmd, u, xi


def _tick(msg, start_time: float, dt: float, what: str, drop) -> int | None:
    """Return the tick of ``msg``'s stamp, or None (drop counted) when off the grid."""
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 - start_time
    if not math.isfinite(stamp):
        drop('malformed', f'{what}: stamp is not finite')
        return None
    k = round(stamp / dt)
    if k < 0 or abs(stamp - k * dt) > GRID_TOLERANCE * dt:
        drop('malformed', f'{what}: stamp {stamp:.6f} s is not a tick of the run '
             f'(period {dt:g} s)')
        return None
    return int(k)


def _sender(msg, agent_id: int, what: str, drop) -> bool:
    if msg.header.frame_id != f'agent_{agent_id}':
        drop('unknown_sender', f'frame_id {msg.header.frame_id!r} on the {what} topic of '
             f'agent {agent_id}')
        return False
    return True


def _values(msg, layouts: dict, what: str, drop):
    """Return ``(layout key, values)`` when the labels are one of ``layouts``, else None."""
    if len(msg.position) != len(msg.name):
        drop('wrong_length', f'{what}: {len(msg.position)} values, {len(msg.name)} names')
        return None
    sizes = {len(labels): key for key, labels in layouts.items()}
    key = sizes.get(len(msg.name))
    if key is None:
        drop('wrong_length', f'{what}: {len(msg.name)} entries, expected one of '
             f'{sorted(sizes)}')
        return None
    if list(msg.name) != layouts[key]:
        drop('malformed', f'{what}: labels {list(msg.name)[:8]} are not '
             f'{layouts[key][:8]}')
        return None
    values = np.asarray(msg.position, dtype=float)
    if not np.all(np.isfinite(values)):
        drop('non_finite', f'{what}: a value is NaN or infinite')
        return None
    return key, values


def _checked(msg, agent_id: int, layouts: dict, start_time: float, dt: float, what: str,
             drop):
    """Return ``(layout key, values, tick)`` of a message that passes, else None."""
    if not _sender(msg, agent_id, what, drop):
        return None
    got = _values(msg, layouts, what, drop)
    if got is None:
        return None
    k = _tick(msg, start_time, dt, what, drop)
    return None if k is None else (got[0], got[1], k)


class StateReader:
    """
    Read ``/agent_<i>/vehicle/state`` for the agent (``msg_schemas/vehicle_state.yaml``).

    Parameters
    ----------
    agent_id : int
        The agent (1-based).
    p, n, q : int
        Measurement, state and input sizes of the agent's model.
    dt : float
        Control period (s).
    drop : callable
        ``drop(reason, detail)``.

    """

    def __init__(self, agent_id: int, p: int, n: int, q: int, dt: float, drop):
        """Build the two accepted label layouts: y only, or y with the truth."""
        self.agent_id, self.p, self.n, self.q, self.dt = int(agent_id), p, n, q, float(dt)
        self.drop = drop
        full = schemas.labels('vehicle_state', {'p': p, 'n': n, 'q': q})
        self.layouts = {'measurement': full[:p], 'simulated': full}

    def read(self, msg, start_time: float):
        """Return ``(k, y_k, VehicleTruth or None)``, or None when dropped."""
        got = _checked(msg, self.agent_id, self.layouts, start_time, self.dt,
                       f'vehicle state of agent {self.agent_id}', self.drop)
        if got is None:
            return None
        key, v, k = got
        y = v[:self.p]
        if key == 'measurement':
            return k, y, None
        n, q, p = self.n, self.q, self.p
        parts = np.split(v[p:], np.cumsum([n, q, q]))
        return k, y, VehicleTruth(*parts)


class CommandReader:
    """
    Read ``/agent_<i>/vehicle/command`` for the vehicle (``msg_schemas/vehicle_command``).

    Parameters
    ----------
    agent_id : int
        The agent (1-based) whose vehicle this is.
    q : int
        Input size of its model.
    dt : float
        Control period (s).
    drop : callable
        ``drop(reason, detail)``.

    """

    def __init__(self, agent_id: int, q: int, dt: float, drop):
        """Build the two accepted label layouts: u, or u with the bypass part."""
        self.agent_id, self.q, self.dt, self.drop = int(agent_id), int(q), float(dt), drop
        full = schemas.labels('vehicle_command', {'q': q})
        self.layouts = {'u': full[:q], 'bypass': full}

    def read(self, msg, start_time: float, t_now: float):
        """Return ``(k, u_k, bypass or None)``, or None when dropped."""
        what = f'vehicle command of agent {self.agent_id}'
        got = _checked(msg, self.agent_id, self.layouts, start_time, self.dt, what, self.drop)
        if got is None:
            return None
        key, v, k = got
        if k * self.dt > t_now + FUTURE_TOLERANCE:
            self.drop('malformed', f'{what}: stamp {k * self.dt:.3f} s is ahead of the '
                      f'clock ({t_now:.3f} s)')
            return None
        return k, v[:self.q], (v[self.q:] if key == 'bypass' else None)
