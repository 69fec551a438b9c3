"""
An agent node's vehicle over topics (``-p vehicle:=topic``; issue 13, item 8).

The agent runs the controller's half of each period
(:meth:`~ft_formation.core.agent.AgentCore.decide`) on the measurement its vehicle
publishes for that tick, and sends the command back; the vehicle (the ``vehicles`` node,
a simulator or a real vehicle's driver) steps itself. Tick k runs when ``y_k`` arrives
(and the run clock has reached ``t_k``): event-driven, so the agent needs no fast timer
(a timer call of rclpy costs about as much as a tick); it never runs a tick without
its measurement (it waits; ``vehicle.waiting`` counts the timer calls spent so).

A simulated vehicle's state message for tick k+1 carries what its step k applied: the
observer's update at k+1 takes that command (the vehicle may have held an older one,
when this agent's came late), and tick k's telemetry
(``msg_schemas/agent_telemetry.yaml``, the same layout as with an internal vehicle)
goes out when that message arrives; from a vehicle that sends ``y`` only, the true
state and the applied input are NaN there.

Stale ticks: a vehicle publishes ``y_k+1`` only once it has stepped period k, so when
an agent that fell behind runs tick k while ``y_k+1`` is already here, its command for
t_k can only come late: it is not sent (``vehicle.stale`` counts such ticks; the
observer, the controller and the outputs still run them, in order). An agent catching
up so spends nothing on commands its vehicle would drop.

Rejoin: when the first measurement an agent gets is for a later tick than its own (a
restarted agent; or a gap, which a reliable local transport should not have), it starts
at that tick (:meth:`~ft_formation.core.agent.AgentCore.rejoin`: the observer from the
measurement, an empty own history) and counts it (``vehicle.rejoins``).
"""

from __future__ import annotations

from ft_formation import schemas
from ft_formation.ros.common import seconds_to_stamp
from ft_formation.ros.qos import message_class, qos_for
from ft_formation.ros.vehicle_inputs import StateReader

#: Most measurements kept ahead of the agent's own tick (a burst of the vehicle).
MAX_AHEAD = 256


class RemoteVehicle:
    """
    The topic side of an agent node whose vehicle runs elsewhere.

    Parameters
    ----------
    node : ft_formation.nodes.agent.AgentNode
        The agent node (its core, clock, diagnostics, timing and publishers).

    """

    def __init__(self, node):
        """Create the state subscription and the command publisher of ``node``'s agent."""
        self.node = node
        core = node.core
        self.core = core
        model = core.kind.model
        self.reader = StateReader(node.agent_id, model.p, core.n, core.q, core.dt,
                                  node.diagnostics.drop)
        self.measurements: dict[int, tuple] = {}
        self.pending = None      # (Decision, x_k or None) of the newest tick run
        self.counts = {'received': 0, 'rejoins': 0, 'waiting': 0, 'late_state': 0,
                       'stale': 0}
        self._cmd_type = message_class('vehicle_command')
        self._pub_cmd = node.create_publisher(
            self._cmd_type, schemas.topic('vehicle_command', node.agent_id),
            qos_for('vehicle_command'))
        self._cmd = self._cmd_type()
        self._cmd.header.frame_id = f'agent_{node.agent_id}'
        self._labels = schemas.labels('vehicle_command', {'q': core.q})
        node.create_subscription(
            message_class('vehicle_state'), schemas.topic('vehicle_state', node.agent_id),
            self.on_state, qos_for('vehicle_state'))

    def on_state(self, msg) -> None:
        """Keep a measurement for its tick; close the previous tick's telemetry."""
        start = self.node.clock.start_time
        if start is None:
            return
        got = self.reader.read(msg, start)
        if got is None:
            return
        k, y, truth = got
        self.counts['received'] += 1
        if self.pending is not None and k == self.pending[0].tick + 1:
            self._finish(truth)
        if k < self.core.tick:
            self.counts['late_state'] += 1
            return
        if len(self.measurements) < MAX_AHEAD:
            self.measurements[k] = (y, truth)
        t_now = self.node.clock.t()
        if t_now is not None and t_now >= 0.0:
            self.run_ticks(t_now)      # event-driven: tick k runs when y_k arrives

    def _finish(self, truth) -> None:
        """Publish the pending tick's telemetry with the vehicle's truth (or NaN)."""
        decision, x = self.pending
        self.pending = None
        if truth is None:
            u_cmd = decision.u_cmd if decision.bypass is None else (
                decision.u_cmd + decision.bypass)
            names, values = self.core.telemetry(decision, x, u_cmd, None, None)
        else:
            names, values = self.core.telemetry(decision, x, truth.cmd, truth.u, truth.xi)
        self.node.publish_telemetry(decision.tick, decision.t, names, values)

    def run_ticks(self, t_now: float) -> None:
        """Run every tick that is due and has its measurement."""
        node, core, dt = self.node, self.core, self.core.dt
        burst = 0
        while core.tick < node._n_ticks and core.tick * dt <= t_now:
            k = core.tick
            if k not in self.measurements:
                later = [j for j in self.measurements if j > k]
                if not later:
                    self.counts['waiting'] += 1
                    return
                k = min(later)
                if k * dt > t_now:
                    return
                if self.pending is not None:
                    self._finish(None)
                core.rejoin(k)
                self.counts['rejoins'] += 1
                node.get_logger().info(f'rejoined at tick {k} (t = {k * dt:.2f} s) from '
                                       "the vehicle's measurement")
            for old in [j for j in self.measurements if j < k]:
                del self.measurements[old]
            y, truth = self.measurements.pop(k)
            if self.pending is not None:   # normally closed on arrival (on_state)
                self._finish(truth if self.pending[0].tick == k - 1 else None)
            t = k * dt
            node.timing.tick(node.clock.t() - t, burst)
            burst += 1
            mode = node.inputs.mode_at(t)
            if mode != core.mode:
                core.set_mode(mode)
            try:
                decision = core.decide(y, None if truth is None else truth.cmd)
            except ValueError as err:  # a non-finite command: send none, say why
                node.diagnostics.drop('non_finite', f'step at t={t:.2f}: {err}')
                core.tick = k + 1
                continue
            if k + 1 in self.measurements:   # the vehicle has stepped t_k already
                self.counts['stale'] += 1
            else:
                self._send(decision)
            node.publish_output(decision.t, decision.payload)
            self.pending = (decision, None if truth is None else truth.x)

    def _send(self, decision) -> None:
        msg = self._cmd
        seconds_to_stamp(self.node.clock.start_time + decision.t, msg.header.stamp)
        if decision.bypass is None:
            if len(msg.name) != self.core.q:
                msg.name = self._labels[:self.core.q]
            msg.position = decision.u_cmd.tolist()
        else:
            if len(msg.name) != 2 * self.core.q:
                msg.name = list(self._labels)
            msg.position = decision.u_cmd.tolist() + decision.bypass.tolist()
        self._pub_cmd.publish(msg)

    def values(self) -> dict:
        """Return the ``vehicle.*`` diagnostic counters."""
        return {f'vehicle.{key}': value for key, value in self.counts.items()}
