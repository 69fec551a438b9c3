"""
ROS 2 node of one agent: ``ros2 run ft_formation agent --ros-args -p agent_id:=3 ...``.

Several agents in one process (issue 12): ``-p agent_ids:=[1,2,3]`` makes one node per
agent, each in its own namespace ``/agent_<i>`` with its own topics, parameters and
diagnostics, exactly the names a process per agent has (do not remap ``__ns`` then);
the scenario is loaded once and one timer steps the agents in turn.

The node is a thin shell: it turns messages into calls of
:class:`ft_formation.core.agent.AgentCore` (the object the offline engine steps too) and
its results into messages. Every received message is validated against
``msg_schemas/agent_output.yaml`` (and ``physics_state.yaml``) by
:class:`ft_formation.ros.inputs.AgentInputs` (ROS-free, fuzzed offline); whatever fails
is dropped and counted on ``/diagnostics``, and the node keeps running.

With a scenario ``interaction`` (seed 004, Eq. (1)) the node also publishes its TRUE
plant state after every step on ``/agent_<i>/physics_state`` and subscribes to the
agents it is physically coupled to: the simulated physics between processes
(``core/interaction.py``, :class:`~ft_formation.core.interaction.PhysicsInbox`). Tick k
never waits: it uses the newest state stamped <= t_k that has arrived (normally
``x_j(t_k)``, published by j after its step k-1) and counts an older one as late
(``physics.<j>.late`` on ``/diagnostics``). Waiting for the exact state (a lockstep)
was tried and rejected: on a loaded machine every tick then needs one DDS hop between
processes, the run falls behind real time until the wait limit, and it ends up both
late and less close to the offline engine than without waiting.
"""

from __future__ import annotations

from ft_formation import schemas
from ft_formation.core.agent import AgentCore
from ft_formation.core.errors import ConfigError
from ft_formation.report.lag_window import LagWindow
from ft_formation.ros.common import (
    Diagnostics, float_param, int_list_param, int_param, load_scenario_param, run_node,
    RunClock, seconds_to_stamp, str_param)
from ft_formation.ros.inputs import AgentInputs
from ft_formation.ros.qos import message_class, qos_for
from ft_formation.ros.remote_vehicle import RemoteVehicle
from ft_formation.ros.tick_timer import AlignedTickTimer
from rclpy.node import Node

#: Where an agent's vehicle is: simulated in the agent node, or reached over topics.
VEHICLE_MODES = ('internal', 'topic')
#: Timer period (s) of an agent whose vehicle is reached over topics (event-driven ticks).
REMOTE_TIMER = 0.1


class TickTiming:
    """
    How late this agent ran its ticks (issue 12): what ``/diagnostics`` reports.

    A tick is *late* when it runs more than one period after its due time (scenario time
    ``k dt`` on the run clock); a callback that runs several ticks in a row catches up.
    """

    def __init__(self, dt: float):
        """Start counting for a period ``dt`` (s)."""
        self.dt = float(dt)
        self.ticks = self.late = self.caught_up = self.burst_max = 0
        self.worst = 0.0
        # Percentiles of the lateness: the part of the exchange lag that is this agent's.
        self.lateness = LagWindow(self.dt)

    def tick(self, lateness: float, burst: int) -> None:
        """Count one tick run ``lateness`` s after it was due, ``burst``-th in its callback."""
        self.ticks += 1
        self.late += int(lateness > self.dt)
        self.worst = max(self.worst, float(lateness))
        self.caught_up += int(burst > 0)
        self.burst_max = max(self.burst_max, burst + 1)
        self.lateness.add(float(lateness))

    def values(self) -> dict:
        """Return the counters as ``timing.*`` diagnostic values."""
        values = {'timing.ticks': self.ticks, 'timing.late': self.late,
                  'timing.worst_lateness_s': round(self.worst, 6),
                  'timing.caught_up': self.caught_up, 'timing.burst_max': self.burst_max}
        if self.lateness.count:
            stats = self.lateness.stats()
            values['timing.lateness_p50_s'] = round(stats['p50_s'], 6)
            values['timing.lateness_p99_s'] = round(stats['p99_s'], 6)
        return values


class AgentNode(Node):
    """One agent: subscribes to its neighbours and steps its own vehicle at the rate."""

    def __init__(self, agent_id: int | None = None, scenario=None, own_timer: bool = True):
        """
        Make the node of agent ``agent_id`` (the ``agent_id`` parameter when None).

        ``scenario`` is the loaded scenario (else the ``scenario`` parameter is read) and
        ``own_timer`` False leaves stepping to a group driver (:func:`make_agents`).
        """
        if agent_id is None:
            super().__init__('agent')
            self.agent_id = int_param(self, 'agent_id', 0)
        else:
            super().__init__('agent', namespace=f'/agent_{int(agent_id)}')
            self.agent_id = int(agent_id)
        if scenario is None:
            self.scenario = load_scenario_param(self)
        else:
            # Loaded once for the process; the node still shows its parameters.
            str_param(self, 'scenario', '')
            float_param(self, 'duration', 0.0)
            self.scenario = scenario
        if not 1 <= self.agent_id <= self.scenario.n_agents:
            raise ConfigError('agent_id', f'must be in 1..{self.scenario.n_agents}, got '
                              f'{self.agent_id}', file='--ros-args')
        # Where the vehicle is (issue 13, item 8): simulated here ('internal'), or apart
        # ('topic': a vehicles node, a simulator or a real vehicle's driver), reached
        # through /agent_<i>/vehicle/state and /agent_<i>/vehicle/command.
        self.vehicle_mode = str_param(self, 'vehicle', 'internal')
        if self.vehicle_mode not in VEHICLE_MODES:
            raise ConfigError('vehicle', f'must be one of {VEHICLE_MODES}, got '
                              f'{self.vehicle_mode!r}', file='--ros-args')
        self.core = AgentCore(self.scenario, self.agent_id - 1,
                              own_vehicle=self.vehicle_mode == 'internal')
        # Telemetry every K-th tick (issue 12): the recording's rate, not the control's.
        self.telemetry_every = int_param(self, 'telemetry_every', 1)
        if self.telemetry_every < 1:
            raise ConfigError('telemetry_every', f'must be >= 1, got {self.telemetry_every}',
                              file='--ros-args')
        self._n_ticks = int(round(self.scenario.duration / self.scenario.dt)) + 1
        self.timing = TickTiming(self.scenario.dt)
        self.diagnostics = Diagnostics(self, f'agent_{self.agent_id}', self._link_values)
        self.clock = RunClock(self, lambda data: self.inputs.on_topology(data))
        # What the callbacks do with a message (ROS-free, fuzzed offline).
        self.inputs = AgentInputs(self.core, self.scenario, self.agent_id, self.clock,
                                  self.diagnostics.drop, self.get_logger().info)
        self._out_type = message_class('agent_output')
        self._pub_out = self.create_publisher(
            self._out_type, schemas.topic('agent_output', self.agent_id),
            qos_for('agent_output'))
        self._tel_type = message_class('agent_telemetry')
        self._pub_tel = self.create_publisher(
            self._tel_type, schemas.topic('agent_telemetry', self.agent_id),
            qos_for('agent_telemetry'))
        # Only the agents that send to this one in some mode (issue 12): with N agents on
        # a sparse graph an agent no longer receives, deserialises and drops N - 1 streams.
        self.sources = [j + 1 for j in self.core.possible_in_neighbours()]
        for j in self.sources:
            self.create_subscription(
                self._out_type, schemas.topic('agent_output', j),
                lambda msg, j=j: self.inputs.on_output(j, msg), qos_for('agent_output'))
        self._phys_type = message_class('physics_state')
        self._pub_phys = None
        if self.core.physics is not None:
            self._pub_phys = self.create_publisher(
                self._phys_type, schemas.topic('physics_state', self.agent_id),
                qos_for('physics_state'))
            for j in self.core.physics.sources:
                self.create_subscription(
                    self._phys_type, schemas.topic('physics_state', j + 1),
                    lambda msg, j=j + 1: self.inputs.on_physics(j, msg),
                    qos_for('physics_state'))
        self._messages()
        self.remote = None
        if self.vehicle_mode == 'topic':
            self.remote = RemoteVehicle(self)
        self.create_subscription(message_class('fault_state'),
                                 schemas.topic('fault_state', self.agent_id),
                                 self.inputs.on_fault_state, qos_for('fault_state'))
        # One timer call per tick, just after it is due (ros/tick_timer.py: it polls at
        # dt / 4 until it can align itself to the tick grid); a late call catches up on
        # the run clock, so the plant's time stays locked to the shared clock.
        # With the vehicle over topics the ticks run as measurements arrive; the timer
        # only catches up what a burst left (RemoteVehicle), so it can be slow.
        self.ticker = None
        if own_timer:
            if self.remote is None:
                self.ticker = AlignedTickTimer(self, self.scenario.dt, self.clock.t,
                                               self._on_timer)
            else:
                self.create_timer(max(REMOTE_TIMER, self.scenario.dt / 4.0), self._on_timer)
        self.get_logger().info(
            f'agent {self.agent_id}/{self.scenario.n_agents} of {self.scenario.name!r} ready: '
            f'type {self.core.kind.name}, observer {self.core.kind.observer.kind}, '
            f'controller {self.core.kind.controller.kind}, {len(self.scenario.graphs)} modes, '
            f'in-neighbours {self.sources}')

    # ----------------------------------------------------------------- step
    def _on_timer(self) -> None:
        t_now = self.clock.t()
        if t_now is None or t_now < 0.0:
            return
        if self.remote is not None:
            self.remote.run_ticks(t_now)
            return
        burst = 0
        while self.core.tick < self._n_ticks and self.core.tick * self.scenario.dt <= t_now:
            t = self.core.tick * self.scenario.dt
            self.timing.tick(self.clock.t() - t, burst)
            burst += 1
            mode = self.inputs.mode_at(t)
            if mode != self.core.mode:
                self.core.set_mode(mode)
            try:
                result = self.core.step()
            except ValueError as err:  # a non-finite command: keep the state, say why
                self.diagnostics.drop('non_finite', f'step at t={t:.2f}: {err}')
                self.core.tick += 1
                continue
            self._publish(result)

    def _publish(self, result) -> None:
        # One message object per topic, filled anew each tick (publish serialises at the
        # call): names and frame are set once, not rebuilt per tick (issue 12: building
        # and converting the messages cost about as much as the core's step).
        stamp = self.clock.start_time + result.t
        if self._pub_phys is not None and result.state_after is not None:
            # First: a coupled agent needs x_i(t_k+1) at its next tick.
            phys = self._msg_phys
            seconds_to_stamp(stamp + self.scenario.dt, phys.header.stamp)
            phys.position = result.state_after.tolist()
            self._pub_phys.publish(phys)
        self.publish_output(result.t, result.output)
        self.publish_telemetry(result.tick, result.t, result.telemetry_names,
                               result.telemetry_values)

    def publish_output(self, t: float, payload) -> None:
        """Publish what neighbours get at scenario time ``t``."""
        out = self._msg_out
        seconds_to_stamp(self.clock.start_time + t, out.header.stamp)
        out.position = payload.tolist()
        self._pub_out.publish(out)

    def publish_telemetry(self, tick: int, t: float, names, values) -> None:
        """Publish tick ``tick``'s telemetry (every ``telemetry_every``-th tick)."""
        if tick % self.telemetry_every:
            return
        tel = self._msg_tel
        seconds_to_stamp(self.clock.start_time + t, tel.header.stamp)
        if names is not self._tel_names:   # a new neighbour set
            self._tel_names = names
            tel.name = list(names)
        tel.position = values.tolist()
        self._pub_tel.publish(tel)

    def _messages(self) -> None:
        """Make the message objects :meth:`_publish` fills each tick."""
        frame = f'agent_{self.agent_id}'
        self._msg_out = self._out_type()
        self._msg_out.header.frame_id = frame
        self._msg_out.name = list(self.inputs.names_out)
        self._msg_tel = self._tel_type()
        self._msg_tel.header.frame_id = frame
        self._tel_names = None
        self._msg_phys = self._phys_type()
        self._msg_phys.header.frame_id = frame
        self._msg_phys.name = list(self.inputs.names_x)

    def _link_values(self) -> dict:
        values = self.timing.values()
        values.update(self.inputs.exchange_lag.diagnostic_values('exchange_lag'))
        if self.ticker is not None:
            values['timing.calls'] = self.ticker.calls
            values['timing.aims'] = self.ticker.aims
        if self.remote is not None:
            values.update(self.remote.values())
        if self.clock.origin_refused:
            values['clock.origin_refused'] = self.clock.origin_refused
        for j, link in self.core.links.items():
            stats = link.stats.as_dict()
            if not stats.get('sent'):
                continue
            for key, value in stats.items():
                if isinstance(value, (int, float)) or value is None:
                    values[f'link.{j + 1}.{key}'] = value
        if self.core.physics is not None:
            for j, stats in self.core.physics.stats.items():
                for key, value in stats.items():
                    values[f'physics.{j + 1}.{key}'] = value
        return values

    def close(self) -> None:
        """Publish the final counters before the node goes away."""
        self.diagnostics.publish_last()


def make_agents():
    """
    Return the agent node(s) this process runs: ``agent_ids`` if given, else ``agent_id``.

    With ``agent_ids`` the ids and the scenario are read and checked once (by a
    short-lived ``agent_setup`` node) before any agent node exists; every node gets the
    loaded scenario, and one timer (on the first node) steps every agent of the process
    in turn, each on its own run clock.
    """
    setup = Node('agent_setup', start_parameter_services=False)
    try:
        ids = int_list_param(setup, 'agent_ids')
        if not ids:
            setup.destroy_node()
            setup = None
            return AgentNode()
        if len(set(ids)) != len(ids):
            raise ConfigError('agent_ids', f'an agent appears twice in {ids}',
                              file='--ros-args')
        scenario = load_scenario_param(setup)
        bad = [i for i in ids if not 1 <= i <= scenario.n_agents]
        if bad:
            raise ConfigError('agent_ids', f'must be in 1..{scenario.n_agents}, got {bad}',
                              file='--ros-args')
    finally:
        if setup is not None:
            setup.destroy_node()
    nodes = [AgentNode(agent_id, scenario, own_timer=False) for agent_id in ids]
    first = nodes[0]

    def step_all():
        for node in nodes:
            node._on_timer()

    # One timer for the process, aligned to the tick grid of the first node's clock
    # (every node hears the same origin); each node reports its calls.
    ticker = AlignedTickTimer(first, first.scenario.dt, first.clock.t, step_all)
    for node in nodes:
        node.ticker = ticker
    return nodes


def main(args=None) -> int:
    """Entry point of ``ros2 run ft_formation agent``."""
    return run_node(make_agents, args, executor='events')


if __name__ == '__main__':
    raise SystemExit(main())
