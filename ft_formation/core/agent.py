"""
One agent's control period, shared by the ROS agent node and the offline engine.

The order of one period follows DESIGN.md: inbox (link model), measurement, observer
update, controller (seed 000, Eq. (7) with the feed-forward of Eq. (14) and the observer's
fault compensation; or one of seed 004's laws, ``core/ftc.py``), actuator fault, plant
step (with seed 004's physical interaction term from the coupled agents' true states,
``core/interaction.py``), and the sample neighbours need.

What neighbours get (the ``out`` payload of ``msg_schemas/agent_output.yaml``): seed
000's ``xi_i = x_hat_i - h_i`` (``n`` entries); for seed 004 the measured output
``y_i = C x_i`` (``p`` entries: seed 004 exchanges relative OUTPUTS of the true plant,
Sec. IV). Either way the receiver pairs a neighbour's sample stamped ``s`` with its own
payload at the same stamp ``s`` (its own history).
"""

from __future__ import annotations

from dataclasses import dataclass

from ft_formation import schemas
from ft_formation.core.controller import FormationController
from ft_formation.core.faults import ActuatorFaults, fault_from_spec
from ft_formation.core.ftc import Seed004Controller
from ft_formation.core.interaction import PhysicsInbox
from ft_formation.core.observer import make_observer
from ft_formation.core.plant import LinearPlant
import numpy as np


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
        What neighbours need at ``t``: ``xi_i = x_hat_i - h_i`` for seed 000's Eq. (7),
        ``y_i = C x_i`` for seed 004.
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


class AgentCore:
    """
    Agent ``index`` (0-based) of a scenario: plant, observer, controller, faults, inbox.

    Parameters
    ----------
    scenario : ft_formation.core.scenario.Scenario
        The loaded, validated scenario.
    index : int
        0-based agent index (agent id ``index + 1``).

    """

    def __init__(self, scenario, index: int):
        self.scenario = scenario
        self.index = int(index)
        self.agent_id = self.index + 1
        model = scenario.model
        self.dt = scenario.dt
        self.n, self.q = model.n, model.q
        self.interaction = getattr(scenario, 'interaction', None)
        self.plant = LinearPlant(model.A, model.B, model.C, model.Cy,
                                 x0=scenario.x0[self.index], dt=self.dt,
                                 delta_A=model.delta_A,
                                 interaction=self.interaction is not None)
        obs = scenario.observer
        self.observer = make_observer(obs.kind, model.A, model.B, model.Cy, self.dt,
                                      **obs.params)
        self.observer.reset(np.array(scenario.x0[self.index], dtype=float))
        ctrl = scenario.controller
        self.seed004 = ctrl.kind != 'seed000'
        if self.seed004:
            # Seed 004, Eqs. (12) / (21)-(22): K_f = B^+ F with the UIO's fault matrix F.
            fault_matrix = obs.params.get('F', model.B)
            self.controller = Seed004Controller(
                ctrl.kind, model.B, fault_matrix, ctrl.Kx,
                Kg=ctrl.Kc if ctrl.kind == 'seed004_constant' else None,
                Ld=ctrl.Kc if ctrl.kind == 'seed004_adaptive' else None, Xi=ctrl.Xi,
                g=ctrl.g if ctrl.g > 0 else 1.0,
                tau=ctrl.tau[self.index] if ctrl.tau else 1.0,
                d0=ctrl.d0[self.index] if ctrl.d0 else 1.0, dt=self.dt,
                compensate=obs.compensate)
        else:
            self.controller = FormationController(model.A, model.B, ctrl.K1, ctrl.K2,
                                                  compensate=obs.compensate)
        self.fault_on_feedforward = bool(ctrl.fault_on_feedforward)
        self.out_size = model.p if self.seed004 else self.n
        # Physics (seed 004, Eq. (1)): the true states of the physically coupled agents.
        self.physics = None
        if self.interaction is not None:
            sources = self.interaction.coupled(self.index)
            self.physics = PhysicsInbox(sources, {j: scenario.x0[j] for j in sources},
                                        self.dt)
        self.faults = ActuatorFaults(self.q)
        self.set_faults([s for s in scenario.faults if int(s['agent']) == self.agent_id])
        self.offset = scenario.offsets[self.index]
        self.reference = scenario.reference
        self.disturbance = (scenario.disturbance[self.index]
                            if scenario.disturbance is not None else None)
        # The receiver owns the link model of every possible in-neighbour (DESIGN.md:
        # delay measured from the sender's stamp, loss, hold-last).
        self.links = {j: scenario.link.make_link(j, self.index, scenario.seed)
                      for j in range(scenario.n_agents) if j != self.index}
        # Own payload history by tick (xi for seed 000, y for seed 004): the neighbour
        # term pairs the neighbour's sample at stamp s with the own value at s.
        max_age = scenario.link.max_age or (scenario.link.max_delay() + 1.0)
        self._history_len = int(np.ceil((max_age + scenario.link.max_delay()) / self.dt)) + 4
        self._history = np.full((self._history_len, self.out_size), np.nan)
        self.mode = scenario.initial_mode
        self.graph = scenario.graphs[self.mode]
        self._u_prev = np.zeros(self.q)
        self._labels: dict[tuple, list] = {}
        self.tick = 0

    # ----------------------------------------------------------------- inputs
    def set_mode(self, mode: int) -> None:
        """Switch to topology mode ``mode`` (0-based)."""
        self.mode = int(mode)
        self.graph = self.scenario.graphs[self.mode]

    def set_faults(self, specs) -> None:
        """Replace this agent's actuator faults by ``specs`` (validated fault specs)."""
        faults = []
        for spec in specs:
            _, channel, fault = fault_from_spec(spec, self.q, seed=self.scenario.seed)
            faults.append((channel, fault))
        self.faults.replace(faults)

    def in_neighbours(self) -> list:
        """Return ``[(j, a_ij)]`` (0-based) of the mode in force."""
        return self.graph.in_neighbours(self.index)

    def receive(self, sender: int, stamp: float, seq: int, payload) -> bool:
        """
        Offer a neighbour sample to its link; False if the link is not active now.

        Links follow the topology: a sample from an agent that is not an in-neighbour in
        the current mode is not transmitted (and not counted).
        """
        if sender == self.index or sender not in self.links:
            return False
        if self.graph.adjacency[self.index, sender] <= 0.0:
            return False
        self.links[sender].offer(float(stamp), int(seq), np.asarray(payload, dtype=float))
        return True

    def offer_state(self, sender: int, stamp: float, x) -> bool:
        """
        Offer the TRUE state ``x`` of agent ``sender`` (0-based) at ``stamp`` (physics).

        Only agents physically coupled to this one (``w_ij != 0``) are kept; returns False
        for any other sender or without an interaction. No link model applies: this is
        the physics, not the communication network (``msg_schemas/physics_state.yaml``).
        """
        if self.physics is None:
            return False
        return self.physics.offer(int(sender), float(stamp), np.asarray(x, dtype=float))

    # ------------------------------------------------------------------- step
    def step(self) -> StepResult:
        """Run one control period and advance the plant by ``dt``."""
        k = self.tick
        t = k * self.dt
        y = self.plant.output()
        if k > 0:
            self.observer.update(self._u_prev, y)
        x_hat = np.asarray(self.observer.x_hat, dtype=float)
        f_hat = np.asarray(self.observer.f_hat, dtype=float)
        h = self.offset(t)
        r = self.reference(t)
        payload = y if self.seed004 else x_hat - h
        self._history[k % self._history_len] = payload
        consensus, used = [], {}
        for j, a_ij in self.in_neighbours():
            sample = self.links[j].latest(t)
            if sample is None:
                continue
            own = self._own_xi(sample.stamp)
            if own is None:
                continue
            consensus.append((a_ij, own, sample.payload))
            used[j + 1] = sample.stamp
        x = self.plant.x.copy()
        xi_phys = self._interaction_term(k, x)
        if self.seed004:
            coupling = self.controller.coupling
            u_cmd = self.controller.command(x_hat, self._f_hat_paper(), consensus)
            u = self.faults.apply(u_cmd, t)
            self.controller.advance(consensus)
        else:
            coupling = 1.0
            u_cmd, u = self._seed000_command(t, x_hat, h, r, consensus, f_hat)
        w = self.disturbance(t) if self.disturbance is not None else None
        self.plant.step(u, w, xi=xi_phys if self.physics is not None else None)
        self._u_prev = u_cmd
        self.tick = k + 1
        names, values = self._telemetry(k, x, x_hat, h, r, u_cmd, u, f_hat, coupling, xi_phys,
                                        used)
        return StepResult(k, t, payload, names, values, self.plant.x.copy())

    def _f_hat_paper(self):
        """Return the UIO's estimate of the paper's fault ``f`` (coordinates of ``F``)."""
        return getattr(self.observer, 'f_hat_paper', None)

    def _interaction_term(self, k: int, x: np.ndarray) -> np.ndarray:
        """Return ``xi_i`` of seed 004, Eq. (1), from the true states in use at tick k."""
        if self.physics is None:
            return np.zeros(self.n)
        return self.interaction.term(self.index, x, self.physics.states_at(k))

    def _seed000_command(self, t, x_hat, h, r, consensus, f_hat):
        """Return ``(u_cmd, u)`` of seed 000, Eq. (7), before and after the faults."""
        psi = self.controller.psi(h, self.offset.derivative(t), r, self.reference.derivative(t))
        if self.fault_on_feedforward:
            u_cmd = self.controller.command(self.mode, x_hat - h - r, consensus, psi, f_hat)
            u = self.faults.apply(u_cmd, t)
        else:
            # Seed 000, Eq. (7) literally: psi_i bypasses the actuator fault.
            u_fb = self.controller.command(self.mode, x_hat - h - r, consensus,
                                           np.zeros(self.q), f_hat)
            u_cmd = u_fb + psi
            u = self.faults.apply(u_fb, t) + psi
        return u_cmd, u

    def _own_xi(self, stamp: float):
        """Return this agent's own payload at a neighbour's stamp (tick-aligned), or None."""
        k = int(round(stamp / self.dt))
        if k > self.tick or self.tick - k >= self._history_len or k < 0:
            return None
        value = self._history[k % self._history_len]
        return None if np.isnan(value[0]) else value

    def _telemetry(self, k, x, x_hat, h, r, u_cmd, u, f_hat, coupling, xi_phys, used):
        neighbours = tuple(used)
        names = self._labels.get(neighbours)
        if names is None:  # one label list per neighbour set, not one per period
            names = self._labels[neighbours] = schemas.labels(
                'agent_telemetry', {'n': self.n, 'q': self.q}, neighbours)
        values = np.concatenate([
            [k, self.mode + 1], x, x_hat, h, r, u_cmd, u, u - u_cmd, f_hat, [coupling],
            xi_phys, list(used.values())])
        return names, values
