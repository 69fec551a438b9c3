"""
ROS 2 node of the simulated vehicles: ``ros2 run ft_formation vehicles --ros-args -p ...``.

The vehicle outlives its controller (issue 13, item 8): this node simulates the plants
(:class:`~ft_formation.core.vehicle_core.VehicleCore`: the actuator faults act here, the
disturbance and the physical interaction too), one per agent of ``-p agent_ids:=[...]``
(all agents by default), and the agent nodes run with ``-p vehicle:=topic``: they get
the measurement on ``/agent_<i>/vehicle/state`` and send the command on
``/agent_<i>/vehicle/command``. An agent node that dies and restarts finds its vehicle
where it left it, and rejoins from its measurements.

Timing (the same arithmetic as the offline engine, which steps both halves in one
call): vehicle i publishes ``y_k`` once the run clock reaches ``t_k`` (the agent runs
its tick k when ``y_k`` arrives); its step ``k -> k+1`` uses the command stamped
``t_k`` and runs as soon as that command arrives, or, without it, once the clock passes
``t_k+1 + hold_after`` (default 0.2 s) with the last command held (``command.held`` on
``/diagnostics``). While it waits, the vehicle falls behind the clock by up to
``hold_after``, as a lockstep simulator does; it catches up once commands come in time.
After ``command_timeout`` s without a command the vehicle applies its ``fail_safe``:
``hold`` (the last command still) or ``zero``. So a run whose commands all arrive in
time is, tick by tick, the offline engine's run; each held step is counted.

Physics: a scenario ``interaction`` couples vehicles through their true states; they
must all be in this process, where vehicle i's step k waits until every vehicle coupled
to it has published tick k (the exact ``x_j(t_k)``, as offline).

With ``-p odometry_position:=[..] -p odometry_velocity:=[..]`` (state indices) every
vehicle also publishes its true pose as ``nav_msgs/Odometry`` on
``/agent_<i>/vehicle/odom``, for Foxglove or RViz straight from a bag.
"""

from __future__ import annotations

from ft_formation import schemas
from ft_formation.core.errors import ConfigError
from ft_formation.core.vehicle_core import VehicleCore
from ft_formation.ros.common import (
    Diagnostics, float_param, int_list_param, load_scenario_param, run_node, RunClock,
    seconds_to_stamp, str_param)
from ft_formation.ros.inputs import apply_fault_state
from ft_formation.ros.qos import message_class, qos_for
from ft_formation.ros.vehicle_inputs import CommandReader
import numpy as np
from rclpy.node import Node

FAIL_SAFES = ('hold', 'zero')
#: Default wait (s) for a late command past its period before the vehicle holds the last
#: one. A simulated vehicle may wait (its agent is slow, not gone: the run stays the
#: offline engine's); a real one cannot: ``-p hold_after:=0`` holds at once.
HOLD_AFTER = 0.2


class SimulatedVehicle:
    """One vehicle of the node: its core, its command buffer and its counters."""

    def __init__(self, scenario, agent_id: int, drop):
        self.agent_id = int(agent_id)
        self.core = VehicleCore(scenario, self.agent_id - 1)
        self.reader = CommandReader(self.agent_id, self.core.q, scenario.dt, drop)
        self.commands: dict[int, tuple] = {}
        self.last = (np.zeros(self.core.q), None)
        self.last_tick = None          # the tick of the newest command received
        self.published = -1            # the newest tick whose state is out
        self.previous = None           # the Actuation of the last step
        self.counts = {'received': 0, 'used': 0, 'held': 0, 'fail_safe': 0, 'late': 0}

    def take(self, k: int, t_now: float, timeout: float, fail_safe: str):
        """Return the command for step k: its own, else the held one or the fail-safe."""
        cmd = self.commands.pop(k, None)
        for old in [j for j in self.commands if j < k]:
            del self.commands[old]
        if cmd is not None:
            self.counts['used'] += 1
            self.last = cmd
            return cmd
        self.counts['held'] += 1
        stale = self.last_tick is None or t_now - self.last_tick * self.core.dt > timeout
        if stale and fail_safe == 'zero':
            self.counts['fail_safe'] += 1
            return np.zeros(self.core.q), None
        self.counts['fail_safe'] += int(stale)
        return self.last


class VehiclesNode(Node):
    """The simulated vehicles of a team (or of the agents ``agent_ids``)."""

    def __init__(self):
        """Read the parameters, build the vehicles and their topics (ConfigError if bad)."""
        super().__init__('vehicles')
        self.scenario = load_scenario_param(self)
        scenario = self.scenario
        ids = int_list_param(self, 'agent_ids') or list(range(1, scenario.n_agents + 1))
        bad = [i for i in ids if not 1 <= i <= scenario.n_agents]
        if bad or len(set(ids)) != len(ids):
            raise ConfigError('agent_ids', f'must be distinct ids in 1..{scenario.n_agents}, '
                              f'got {ids}', file='--ros-args')
        self.hold_after = float_param(self, 'hold_after', HOLD_AFTER)
        self.command_timeout = float_param(self, 'command_timeout', 0.5)
        self.fail_safe = str_param(self, 'fail_safe', 'hold')
        if self.fail_safe not in FAIL_SAFES:
            raise ConfigError('fail_safe', f'must be one of {FAIL_SAFES}, got '
                              f'{self.fail_safe!r}', file='--ros-args')
        if self.hold_after < 0 or self.command_timeout <= 0:
            raise ConfigError('hold_after', 'hold_after must be >= 0 and command_timeout '
                              '> 0', file='--ros-args')
        self.odom_pos = int_list_param(self, 'odometry_position')
        self.odom_vel = int_list_param(self, 'odometry_velocity')
        self.diagnostics = Diagnostics(self, 'vehicles', self._values)
        self.clock = RunClock(self)
        self.vehicles = {i: SimulatedVehicle(scenario, i, self.diagnostics.drop) for i in ids}
        self._check_physics(ids)
        self._check_odometry()
        self._n_steps = int(round(scenario.duration / scenario.dt)) + 1
        self._state_type = message_class('vehicle_state')
        self._odom_type = message_class('vehicle_odometry')
        self._pubs, self._odom_pubs, self._msgs = {}, {}, {}
        for i, vehicle in self.vehicles.items():
            self._pubs[i] = self.create_publisher(
                self._state_type, schemas.topic('vehicle_state', i), qos_for('vehicle_state'))
            if self.odom_pos:
                self._odom_pubs[i] = self.create_publisher(
                    self._odom_type, schemas.topic('vehicle_odometry', i),
                    qos_for('vehicle_odometry'))
            self.create_subscription(
                message_class('vehicle_command'), schemas.topic('vehicle_command', i),
                lambda msg, v=vehicle: self._on_command(v, msg), qos_for('vehicle_command'))
            self.create_subscription(
                message_class('fault_state'), schemas.topic('fault_state', i),
                lambda msg, v=vehicle: apply_fault_state(
                    msg, v.agent_id, v.core.set_faults, self.diagnostics.drop),
                qos_for('fault_state'))
            msg = self._state_type()
            msg.header.frame_id = f'agent_{i}'
            msg.name = schemas.labels('vehicle_state', {'p': vehicle.core.plant.p,
                                                        'n': vehicle.core.n,
                                                        'q': vehicle.core.q})
            self._msgs[i] = msg
        self.create_timer(scenario.dt / 4.0, self._on_timer)
        self.get_logger().info(
            f'vehicles {ids} of {scenario.name!r} ready: fail-safe {self.fail_safe}, hold '
            f'after {self.hold_after:g} s, command timeout {self.command_timeout:g} s')

    def _check_physics(self, ids) -> None:
        self._coupled = {i: () for i in ids}
        self._dependents = {i: [] for i in ids}     # who is coupled to vehicle i
        interaction = getattr(self.scenario, 'interaction', None)
        if interaction is None:
            return
        for i in ids:
            coupled = tuple(j + 1 for j in interaction.coupled(i - 1))
            missing = sorted(set(coupled) - set(ids))
            if missing:
                raise ConfigError('agent_ids', f'vehicle {i} is physically coupled to '
                                  f'{missing}, which this process does not simulate: a '
                                  'scenario interaction needs its coupled vehicles in one '
                                  'vehicles process', file='--ros-args')
            self._coupled[i] = coupled
        for i, coupled in self._coupled.items():
            for j in coupled:
                self._dependents[j].append(i)

    def _check_odometry(self) -> None:
        if not self.odom_pos and not self.odom_vel:
            return
        for key, idx in (('odometry_position', self.odom_pos),
                         ('odometry_velocity', self.odom_vel)):
            for vehicle in self.vehicles.values():
                if len(idx) > 3 or any(not 0 <= k < vehicle.core.n for k in idx):
                    raise ConfigError(key, f'at most 3 state indices in 0..'
                                      f'{vehicle.core.n - 1}, got {idx}', file='--ros-args')
        if not self.odom_pos:
            raise ConfigError('odometry_position', 'needed with odometry_velocity',
                              file='--ros-args')

    # ------------------------------------------------------------- inputs
    def _on_command(self, vehicle: SimulatedVehicle, msg) -> None:
        t_now = self.clock.t()
        if t_now is None:
            return
        got = vehicle.reader.read(msg, self.clock.start_time, t_now)
        if got is None:
            return
        k, u, bypass = got
        vehicle.counts['received'] += 1
        if k < vehicle.core.tick:
            vehicle.counts['late'] += 1
            self.diagnostics.drop('late', f'command of agent {vehicle.agent_id} for tick '
                                  f'{k}: the vehicle is at tick {vehicle.core.tick}')
            return
        vehicle.commands[k] = (u, bypass)
        vehicle.last_tick = k if vehicle.last_tick is None else max(vehicle.last_tick, k)
        if t_now >= 0.0:
            self._advance(vehicle, t_now)      # step now: the command is there

    # --------------------------------------------------------------- step
    def _on_timer(self) -> None:
        t_now = self.clock.t()
        if t_now is None or t_now < 0.0:
            return
        moved = True
        while moved:       # catch up: until no vehicle can publish or step any more
            moved = False
            for vehicle in self.vehicles.values():
                moved |= self._advance(vehicle, t_now)

    def _advance(self, vehicle: SimulatedVehicle, t_now: float) -> bool:
        """
        Publish and step ``vehicle`` as far as the clock and its command allow.

        ``y_k`` goes out once the clock reaches ``t_k`` (not before: the agent runs tick
        k when it arrives); the step ``k -> k+1`` follows as soon as the command for
        ``t_k`` is there, or with the held one from ``t_k+1 + hold_after`` on. Returns
        True if anything was done.
        """
        core, dt, done = vehicle.core, self.scenario.dt, False
        while True:
            k = core.tick
            if vehicle.published < k:
                if k * dt > t_now:
                    return done
                self._publish(vehicle)
                done = True
            if k >= self._n_steps:
                return done
            if any(self.vehicles[j].published < k for j in self._coupled[vehicle.agent_id]):
                return done
            if k not in vehicle.commands and t_now < (k + 1) * dt + self.hold_after:
                return done
            u, bypass = vehicle.take(k, t_now, self.command_timeout, self.fail_safe)
            vehicle.previous = core.actuate(u, bypass)
            done = True

    def _publish(self, vehicle: SimulatedVehicle) -> None:
        core = vehicle.core
        k = core.tick
        stamp = self.clock.start_time + k * self.scenario.dt
        msg = self._msgs[vehicle.agent_id]
        seconds_to_stamp(stamp, msg.header.stamp)
        prev = vehicle.previous
        if prev is None:
            step = np.zeros(2 * core.q + core.n)
        else:
            step = np.concatenate([prev.u_cmd, prev.u, prev.xi])
        msg.position = np.concatenate([core.output(), core.x, step]).tolist()
        self._pubs[vehicle.agent_id].publish(msg)
        vehicle.published = k
        # Physics: the vehicles coupled to this one get x(t_k) as it reaches tick k.
        for i in self._dependents[vehicle.agent_id]:
            self.vehicles[i].core.offer_state(vehicle.agent_id - 1, k * self.scenario.dt,
                                              core.x)
        if self.odom_pos:
            self._publish_odometry(vehicle, stamp)

    def _publish_odometry(self, vehicle: SimulatedVehicle, stamp: float) -> None:
        odom = self._odom_type()
        seconds_to_stamp(stamp, odom.header.stamp)
        odom.header.frame_id = 'world'
        odom.child_frame_id = f'agent_{vehicle.agent_id}'
        x = vehicle.core.x
        pos = [float(x[k]) for k in self.odom_pos] + [0.0] * (3 - len(self.odom_pos))
        vel = [float(x[k]) for k in self.odom_vel] + [0.0] * (3 - len(self.odom_vel))
        p, v = odom.pose.pose.position, odom.twist.twist.linear
        p.x, p.y, p.z = pos
        v.x, v.y, v.z = vel
        odom.pose.pose.orientation.w = 1.0
        self._odom_pubs[vehicle.agent_id].publish(odom)

    def _values(self) -> dict:
        values = {}
        for i, vehicle in self.vehicles.items():
            values[f'vehicle.{i}.tick'] = vehicle.core.tick
            for key, count in vehicle.counts.items():
                values[f'vehicle.{i}.command.{key}'] = count
        return values

    def close(self) -> None:
        """Publish the final counters before the node goes away."""
        self.diagnostics.publish_last()


def main(args=None) -> int:
    """Entry point of ``ros2 run ft_formation vehicles``."""
    return run_node(VehiclesNode, args, executor='events')


if __name__ == '__main__':
    raise SystemExit(main())
