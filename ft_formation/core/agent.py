"""
One agent's control period, shared by the ROS agent node and the offline engine.

The order of one period follows DESIGN.md: inbox (link model), measurement, observer
update, controller, allocation, actuator fault, plant step (with the physical
interaction term from the coupled agents' true states, ``core/interaction.py``), and the
sample neighbours need. The allocator is told the agent's fault state
(``AllocatorContext.known_loss``) and may add its own telemetry (group ``alloc``).
Observer, controller, allocator and vehicle are the methods the scenario names, built
through their slots (``core/registry.py``); this module names none of them.

What neighbours get (the ``out`` payload of ``msg_schemas/agent_output.yaml``) is the
controller's :meth:`~ft_formation.core.controllers.base.Controller.payload`, followed by
the observer's own part when the observer uses neighbour data (``payload_size > 0``,
``core/observer.py``); the receiver pairs a neighbour's controller part stamped ``s``
with its own controller payload at the same stamp ``s`` (its own history), and hands the
observer parts, as stamped, to the observer update. The inbox is read before the
observer update so that the observer sees the same samples the controller uses.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from ft_formation import schemas
from ft_formation.core.allocators import AllocatorContext
from ft_formation.core.controllers.base import AgentContext, ControlInput, NeighbourSample
from ft_formation.core.faults import ActuatorFaults
from ft_formation.core.observer import make_observer
from ft_formation.core.registry import lookup
from ft_formation.core.scenario.agent_types import to_state
from ft_formation.core.vehicle_core import replace_faults, VehicleCore
import numpy as np

#: Most neighbour samples an agent holds for ticks it has not run yet (``receive``):
#: beyond it the agent is stalled and the oldest are offered at once.
EARLY_HOLD_LIMIT = 256


@dataclass
class StepResult:
    """
    What one control period produced.

    Attributes
    ----------
    tick : int
        Control period index k; the period starts at ``t = k * dt``.
    t : float
        Scenario time of the measurement (the stamp of ``output``).
    output : ndarray
        What neighbours need at ``t``: the controller's payload.
    telemetry_names, telemetry_values : list of str, ndarray
        The labelled telemetry vector of ``msg_schemas/agent_telemetry.yaml``.
    state_after : ndarray
        The true plant state at ``t + dt`` after the step (``msg_schemas/physics_state``:
        what physically coupled agents need at their next tick).

    """

    tick: int
    t: float
    output: np.ndarray
    telemetry_names: list
    telemetry_values: np.ndarray
    state_after: np.ndarray | None = None


@dataclass
class Decision:
    """
    The controller's half of tick k (:meth:`AgentCore.decide`): the command and its context.

    ``u_cmd`` is the actuators' command and ``bypass`` the part beside the faults (or
    None); the rest is what the tick's telemetry reports besides the vehicle's values.
    """

    tick: int
    t: float
    mode: int
    payload: np.ndarray
    u_cmd: np.ndarray
    bypass: np.ndarray | None
    x_hat: np.ndarray
    f_hat: np.ndarray
    h: np.ndarray
    r: np.ndarray
    coupling: float
    used: dict
    alloc: tuple


class AgentCore:
    """
    Agent ``index`` (0-based) of a scenario: plant, observer, controller, faults, inbox.

    Parameters
    ----------
    scenario : ft_formation.core.scenario.Scenario
        The loaded, validated scenario.
    index : int
        0-based agent index (agent id ``index + 1``).
    own_vehicle : bool
        Simulate the vehicle here (the offline engine, the agent node with its own
        plant); False when a vehicles node simulates it and :meth:`decide` is given
        the measurements (issue 13, item 8).

    """

    def __init__(self, scenario, index: int, own_vehicle: bool = True):
        self.scenario = scenario
        self.index = int(index)
        self.agent_id = self.index + 1
        kind = scenario.agent_type(self.index)
        self.kind = kind
        model = kind.model
        self.dt = scenario.dt
        self.n, self.q = model.n, model.q
        self.interaction = getattr(scenario, 'interaction', None)
        # The vehicle half (core/vehicle_core.py): here, or apart in the ROS vehicles
        # node (``own_vehicle`` False), where the agent gets measurements and sends
        # commands over topics.
        self.faults = ActuatorFaults(self.q)
        self.vehicle = VehicleCore(scenario, self.index, self.faults) if own_vehicle else None
        self.plant = self.vehicle.plant if own_vehicle else None
        self.physics = self.vehicle.physics if own_vehicle else None
        obs = kind.observer
        self.observer = make_observer(obs.kind, model.A, model.B, model.Cy, self.dt,
                                      model=model, **obs.params)
        self.observer.reset(np.array(scenario.x0[self.index], dtype=float))
        # Read once here: an observer may make its filter on first use (the ESO's
        # filterpy import, ~1 s of CPU), which belongs to start-up, not the first tick.
        _ = self.observer.x_hat
        # Offsets and reference live in the formation space; the methods see them on
        # this agent's own state entries (the same functions for a team of one type).
        self.offset = to_state(scenario.offsets[self.index], scenario.space, kind.components)
        self.reference = to_state(scenario.reference, scenario.space, kind.components)
        ctrl = kind.controller
        self.controller = lookup('controller', ctrl.kind, 'controller.type').build(
            ctrl, AgentContext(self.index, scenario.n_agents, self.dt, model, self.observer,
                               obs.params, obs.compensate, self.offset, self.reference))
        # What neighbours get: the controller's payload, then the observer's own part
        # when the observer uses neighbour data (``core/observer.py``, payload_size).
        self.ctrl_size = int(self.controller.payload_size)
        self.obs_size = int(getattr(self.observer, 'payload_size', 0) or 0)
        self.out_size = self.ctrl_size + self.obs_size
        # Own payload entries a neighbour of another type is read as 0 on when it lacks
        # them (Controller.unshared_zero); by default it takes the own value there.
        zero = set(getattr(self.controller, 'unshared_zero', ()) or ())
        names = list(kind.payload or ())
        if zero - set(names):
            raise ValueError(f'controller.unshared_zero: {sorted(zero - set(names))} are '
                             f'not payload entries of type {kind.name!r}')
        self._unshared_zero = np.array([k for k, name in enumerate(names) if name in zero],
                                       dtype=int)
        self.set_faults([s for s in scenario.faults if int(s['agent']) == self.agent_id])
        # The allocator is told the fault state the agent is told (the same object,
        # refilled by set_faults): the known loss of each actuator, P(t) of seed 002.
        alloc = kind.allocator
        self.allocator = lookup('allocator', alloc.kind, 'allocator.type').build(
            alloc.settings, AllocatorContext(self.dt, self.faults.known_loss))
        self._alloc_names = tuple(getattr(self.allocator, 'telemetry_names', ()))
        # The receiver owns the link model of every possible in-neighbour (DESIGN.md:
        # delay measured from the sender's stamp, loss, hold-last): the agents that send to
        # it in some mode; no other agent's samples can ever be used.
        self.links = {j: scenario.link.make_link(j, self.index, scenario.seed)
                      for j in self.possible_in_neighbours()}
        self._maps = self._payload_maps()
        self._obs_parts = self._observer_parts() if self.obs_size else {}
        # Own payload history by tick (the controller's payload): the neighbour
        # term pairs the neighbour's sample at stamp s with the own value at s.
        max_age = scenario.link.max_age or (scenario.link.max_delay() + 1.0)
        self._history_len = int(np.ceil((max_age + scenario.link.max_delay()) / self.dt)) + 4
        self._history = np.full((self._history_len, self.ctrl_size), np.nan)
        self.set_mode(scenario.initial_mode)
        self._u_prev = np.zeros(self.q)
        self._labels: dict[tuple, list] = {}
        self.tick = 0
        self._fresh = False     # the next tick re-initialises the observer (rejoin)
        # Samples of ticks this agent has not run yet, held until it has (receive()).
        self._early: deque = deque()

    # ----------------------------------------------------------------- inputs
    def set_mode(self, mode: int) -> None:
        """Switch to topology mode ``mode`` (0-based)."""
        self.mode = int(mode)
        self.graph = self.scenario.graphs[self.mode]
        self._active = self.graph.in_neighbours(self.index)
        # Links the topology leaves unused in this mode: they still carry their samples.
        used = {j for j, _ in self._active}
        self._idle = [j for j in self.links if j not in used]

    def set_faults(self, specs) -> None:
        """Replace this agent's actuator faults by ``specs`` (validated fault specs)."""
        replace_faults(self.faults, specs, self.q, self.scenario.seed)

    def _payload_maps(self) -> dict:
        """
        Per in-neighbour of another type: ``(own entries, sender entries)`` of equal name.

        A neighbour of another agent type sends its own payload (e.g. a planar vehicle's
        four states to a 3-D one); the receiver reads it on the entries both name alike
        and takes its own value on the others, so the neighbour term acts on the shared
        components only (checked at load: ``core/scenario/agent_types.py``).
        """
        maps = {}
        own = self.kind.payload
        for j in self.links:
            sender = self.scenario.agent_type(j)
            if sender.name == self.kind.name or tuple(sender.payload) == tuple(own):
                continue    # the same entries in the same order: nothing to map
            where = {name: k for k, name in enumerate(sender.payload)}
            pairs = [(k, where[name]) for k, name in enumerate(own) if name in where]
            maps[j] = (np.array([a for a, _ in pairs], dtype=int),
                       np.array([b for _, b in pairs], dtype=int))
        return maps

    def sender_payload_size(self, sender: int) -> int:
        """
        Return the payload size agent ``sender`` (0-based) sends.

        Its type's controller payload, plus the observer part when it runs this agent's
        observer kind (an observer part of another kind cannot be sized here: such a
        sender's samples are refused as of the wrong length).
        """
        kind = self.scenario.agent_type(sender)
        if kind.name == self.kind.name or kind.payload is None:
            return self.out_size
        same = kind.observer.kind == self.kind.observer.kind
        return len(kind.payload) + (self.obs_size if same else 0)

    def _observer_parts(self) -> dict:
        """
        Per in-neighbour: where its observer part starts in its sample, or None.

        A neighbour's observer part is read only from a sender that runs the same
        observer kind with a part of the same size; it follows the sender's controller
        payload (its own type's, whose entries the type declares when it differs).
        """
        parts = {}
        mine = self.kind.observer.kind
        for j in self.links:
            sender = self.scenario.agent_type(j)
            start = self.ctrl_size if sender.name == self.kind.name else (
                len(sender.payload) if sender.payload is not None else None)
            same = sender.observer.kind == mine
            parts[j] = start if same and start is not None else None
        return parts

    def possible_in_neighbours(self) -> list:
        """Return the 0-based agents that are in-neighbours in at least one mode, sorted."""
        return sorted({j for graph in self.scenario.graphs
                       for j, _ in graph.in_neighbours(self.index)})

    def in_neighbours(self) -> list:
        """Return ``[(j, a_ij)]`` (0-based) of the mode in force."""
        return self._active

    def receive(self, sender: int, stamp: float, seq: int, payload) -> bool:
        """
        Offer a neighbour sample to its link; False if ``sender`` never sends to this agent.

        A link carries samples in every mode, whether or not the topology in force uses it
        (issue 13, item 1): the topology decides which neighbours the control law uses,
        and a link that becomes active again holds ``x_j(t - tau)`` at once, as in seed
        000's model (every neighbour value in use is ``x_j(t - tau(t))``, ``tau <=
        tau_bar``), instead of the last sample it got before it went inactive.

        A sample of a tick this agent has not run yet (``seq >= tick``) is held and
        offered when that tick has run: a sample stamped ``t`` is usable from ``t + dt``
        on, whatever the order in which the agents ran (as in ``core/engine.py``).
        """
        if sender == self.index or sender not in self.links:
            return False
        sample = (sender, float(stamp), int(seq), np.asarray(payload, dtype=float))
        if sample[2] >= self.tick:
            # A sample of tick k used at tick k would make the result depend on which
            # agent ran first; the offline engine delivers it after every agent has run
            # tick k (core/engine.py), so it waits for the next decide() here too. Over
            # ROS it happens whenever a neighbour's tick-k sample arrives before this
            # agent's own tick-k timer call (13 % of the uses in a li2025 run).
            self._early.append(sample)
            while len(self._early) > EARLY_HOLD_LIMIT:       # a stalled agent: no hold
                self._offer(*self._early.popleft())
            return True
        self._offer(*sample)
        return True

    def _offer(self, sender: int, stamp: float, seq: int, payload: np.ndarray) -> None:
        self.links[sender].offer(stamp, seq, payload)

    def _release_early(self, tick: int) -> None:
        """Offer the held samples of the ticks before ``tick`` to their links."""
        if not self._early:
            return
        keep = deque()
        for sample in self._early:
            if sample[2] < tick:
                self._offer(*sample)
            else:
                keep.append(sample)
        self._early = keep

    def offer_state(self, sender: int, stamp: float, x) -> bool:
        """
        Offer the TRUE state ``x`` of agent ``sender`` (0-based) at ``stamp`` (physics).

        Only agents physically coupled to this one (``w_ij != 0``) are kept; returns False
        for any other sender or without an interaction. No link model applies: this is
        the physics, not the communication network (``msg_schemas/physics_state.yaml``).
        """
        if self.vehicle is None:
            return False
        return self.vehicle.offer_state(sender, stamp, x)

    # ------------------------------------------------------------------- step
    def step(self) -> StepResult:
        """Run one control period and advance the own vehicle by ``dt``."""
        y = self.vehicle.output()
        x = self.vehicle.x.copy()
        decision = self.decide(y)
        act = self.vehicle.actuate(decision.u_cmd, decision.bypass)
        names, values = self.telemetry(decision, x, act.u_cmd, act.u, act.xi)
        return StepResult(decision.tick, decision.t, decision.payload, names, values,
                          self.plant.x.copy())

    def rejoin(self, tick: int) -> None:
        """
        Start at ``tick`` of a run in progress: a restarted agent (issue 13, item 8).

        The next :meth:`decide` re-initialises the observer from its measurement (the
        least-squares state of ``y = C_y x``, fault estimate 0) instead of updating it;
        the own payload history starts empty, so the neighbour terms resume once a
        neighbour's sample is stamped after the rejoin (at most the link's delay bound).
        """
        self.tick = int(tick)
        self._history[:] = np.nan
        self._u_prev = np.zeros(self.q)
        self._fresh = True

    def decide(self, y: np.ndarray, u_applied: np.ndarray | None = None) -> Decision:
        """
        Run the controller's half of tick k on measurement ``y_k``: the command for t_k.

        Inbox, observer update, controller, allocation (the vehicle half is
        :meth:`VehicleCore.actuate <ft_formation.core.vehicle_core.VehicleCore.actuate>`).
        ``u_applied`` is the command the vehicle reports it used over the last period
        (a vehicle apart that held an old command because this one came late); the
        observer's update takes it instead of the command this agent sent, so that a
        hold is not read as an actuator fault.
        """
        if u_applied is not None:
            self._u_prev = np.asarray(u_applied, dtype=float)
        k = self.tick
        t = k * self.dt
        self._release_early(k)             # after a rejoin that moved the tick on
        for j in self._idle:
            self.links[j].advance(t)
        samples = [(j, a_ij, self.links[j].latest(t)) for j, a_ij in self._active]
        if self._fresh:
            self._fresh = False
            x0, *_ = np.linalg.lstsq(np.asarray(self.kind.model.Cy, dtype=float),
                                     np.asarray(y, dtype=float), rcond=None)
            self.observer.reset(x0)
        elif k > 0:
            if self.obs_size:
                self.observer.update(self._u_prev, y, neighbours=self._observer_inbox(samples))
            else:
                self.observer.update(self._u_prev, y)
        x_hat = np.asarray(self.observer.x_hat, dtype=float)
        f_hat = np.asarray(self.observer.f_hat, dtype=float)
        inp = ControlInput(t, self.mode, y, x_hat, f_hat, self.offset(t), self.reference(t))
        payload = self.controller.payload(inp)
        self._history[k % self._history_len] = payload
        if self.obs_size:
            payload = np.concatenate([payload, self.observer.payload()])
        consensus, used = [], {}
        for j, a_ij, sample in samples:
            if sample is None:
                continue
            own = self._own_xi(sample.stamp)
            if own is None:
                continue
            theirs = sample.payload
            if theirs.size != own.size and j not in self._maps:
                theirs = theirs[:own.size]     # the controller's part of the sample
            if j in self._maps:
                dst, src = self._maps[j]
                theirs = own.copy()
                theirs[self._unshared_zero] = 0.0
                theirs[dst] = sample.payload[src]
            consensus.append(NeighbourSample(a_ij, own, theirs, j, sample.stamp))
            used[j + 1] = sample.stamp
        coupling = self.controller.coupling
        v, bypass = self.controller.command(inp, consensus)
        u_cmd = self.allocator.allocate(v, t)
        if bypass is not None:
            # A part of the command that passes beside the actuator faults (the tracker's
            # literal reading of Eq. (7) for psi_i).
            bypass = self.allocator.allocate(bypass, t)
        self.controller.advance(inp, consensus)
        self._u_prev = u_cmd if bypass is None else u_cmd + bypass
        self.tick = k + 1
        self._release_early(self.tick)     # tick k has run: its samples may be used
        alloc = self.allocator.telemetry() if self._alloc_names else ()
        return Decision(k, t, self.mode, payload, u_cmd, bypass, x_hat, f_hat, inp.h, inp.r,
                        coupling, used, alloc)

    def _observer_inbox(self, samples) -> list:
        """Return ``(a_ij, stamp, observer part or None)`` per neighbour sample in use."""
        out = []
        for j, a_ij, sample in samples:
            if sample is None:
                continue
            start = self._obs_parts.get(j)
            part = None
            if start is not None and sample.payload.size == start + self.obs_size:
                part = sample.payload[start:]
            out.append((a_ij, sample.stamp, part))
        return out

    def _own_xi(self, stamp: float):
        """Return this agent's own payload at a neighbour's stamp (tick-aligned), or None."""
        k = int(round(stamp / self.dt))
        if k > self.tick or self.tick - k >= self._history_len or k < 0:
            return None
        value = self._history[k % self._history_len]
        return None if np.isnan(value[0]) else value

    def telemetry(self, d: Decision, x, u_cmd, u, xi) -> tuple[list, np.ndarray]:
        """
        Return the labelled telemetry of tick ``d.tick`` (``msg_schemas/agent_telemetry``).

        ``x`` (the true state before the step), ``u`` (the applied input) and ``xi`` (the
        interaction term) are the vehicle's; None for one that does not report them
        (a real vehicle): they are NaN then.
        """
        neighbours = tuple(d.used)
        names = self._labels.get(neighbours)
        if names is None:  # one label list per neighbour set, not one per period
            names = self._labels[neighbours] = schemas.labels(
                'agent_telemetry', {'n': self.n, 'q': self.q, 'allocator': self._alloc_names},
                neighbours)
        nan_n, nan_q = np.full(self.n, np.nan), np.full(self.q, np.nan)
        x = nan_n if x is None else x
        u = nan_q if u is None else u
        xi = nan_n if xi is None else xi
        values = np.concatenate([
            [d.tick, d.mode + 1], x, d.x_hat, d.h, d.r, u_cmd, u, u - u_cmd, d.f_hat,
            [d.coupling], xi, d.alloc, list(d.used.values())])
        return names, values
