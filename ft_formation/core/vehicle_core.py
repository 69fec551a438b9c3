"""
One agent's simulated vehicle: the plant, where the actuator faults act, and its physics.

The vehicle half of a control period (DESIGN.md): the measurement ``y_k`` it gives, and
the step ``x_k -> x_k+1`` under the command the controller sent for ``t_k``, with the
actuator faults, the disturbance ``w_i(t_k)`` and the interaction term ``xi_i`` from the
physically coupled agents' true states (``core/interaction.py``). The offline engine and
the ROS agent node with its own plant run it inside
:class:`~ft_formation.core.agent.AgentCore`; the ROS ``vehicles`` node runs it apart,
so the vehicle outlives its controller (issue 13, item 8): the controller's process
may die and restart while the vehicle goes on under its last command.

What the vehicle is told of its faults (``set_faults``) is the fault injector's state;
what the controller is told (the allocator's known loss) is its own copy of the same
specs, so the two halves stay separate objects when they run apart.
"""

from __future__ import annotations

from ft_formation.core.faults import ActuatorFaults, fault_from_spec
from ft_formation.core.interaction import PhysicsInbox
from ft_formation.core.registry import lookup
from ft_formation.core.vehicles import VehicleContext
import numpy as np

__all__ = ['VehicleCore', 'Actuation', 'replace_faults']


class Actuation:
    """
    What one vehicle step applied: the command, the applied input and the physics.

    Attributes
    ----------
    u_cmd : ndarray
        The command as sent (the actuators' part plus any bypass part).
    u : ndarray
        The input the plant got: the actuators' part after the faults, plus the bypass.
    xi : ndarray
        The interaction term used in the step (zeros without an interaction).

    """

    __slots__ = ('u_cmd', 'u', 'xi')

    def __init__(self, u_cmd: np.ndarray, u: np.ndarray, xi: np.ndarray):
        """Keep the three vectors."""
        self.u_cmd, self.u, self.xi = u_cmd, u, xi


def replace_faults(faults: ActuatorFaults, specs, q: int, seed: int) -> None:
    """Fill ``faults`` with the faults of ``specs`` (fault specs, ``fault_from_spec``)."""
    built = []
    for spec in specs:
        _, channel, fault = fault_from_spec(spec, q, seed=seed)
        built.append((channel, fault))
    faults.replace(built)


class VehicleCore:
    """
    The simulated vehicle of agent ``index`` (0-based) of a scenario.

    Parameters
    ----------
    scenario : ft_formation.core.scenario.Scenario
        The loaded, validated scenario.
    index : int
        0-based agent index.
    faults : ActuatorFaults, optional
        The fault object to apply (the agent's own when both halves run in one
        object, so that one fault state feeds both); a new one from the scenario's
        fault specs of this agent when None.

    """

    def __init__(self, scenario, index: int, faults: ActuatorFaults | None = None):
        self.scenario = scenario
        self.index = int(index)
        self.dt = scenario.dt
        model = scenario.agent_type(self.index).model
        self.n, self.q = model.n, model.q
        self.interaction = getattr(scenario, 'interaction', None)
        self.plant = lookup('vehicle', model.kind, 'agents.model.type').build(
            model, VehicleContext(scenario.x0[self.index], self.dt,
                                  self.interaction is not None, int(scenario.seed),
                                  self.index))
        self.physics = None
        if self.interaction is not None:
            sources = self.interaction.coupled(self.index)
            self.physics = PhysicsInbox(sources, {j: scenario.x0[j] for j in sources},
                                        self.dt)
        self.faults = ActuatorFaults(self.q) if faults is None else faults
        if faults is None:
            self.set_faults([s for s in scenario.faults
                             if int(s['agent']) == self.index + 1])
        self.disturbance = (scenario.disturbance[self.index]
                            if scenario.disturbance is not None else None)
        self.tick = 0

    @property
    def x(self) -> np.ndarray:
        """Return the true plant state ``x_k`` (the plant's own array)."""
        return self.plant.x

    def output(self) -> np.ndarray:
        """Return the measurement ``y_k`` (with the model's noise, when it has some)."""
        return self.plant.output()

    def set_faults(self, specs) -> None:
        """Replace the actuator faults by ``specs`` (validated fault specs)."""
        replace_faults(self.faults, specs, self.q, self.scenario.seed)

    def offer_state(self, sender: int, stamp: float, x) -> bool:
        """Offer the true state of a coupled agent (``PhysicsInbox.offer``); False if none."""
        if self.physics is None:
            return False
        return self.physics.offer(int(sender), float(stamp), np.asarray(x, dtype=float))

    def interaction_term(self, k: int, x: np.ndarray) -> np.ndarray:
        """Return the interaction term ``xi_i`` at tick ``k`` with own state ``x``."""
        if self.physics is None:
            return np.zeros(self.n)
        return self.interaction.term(self.index, x, self.physics.states_at(k))

    def actuate(self, u_cmd: np.ndarray, bypass: np.ndarray | None) -> Actuation:
        """
        Step the plant from ``x_k`` to ``x_k+1`` under the command for ``t_k``.

        Parameters
        ----------
        u_cmd : ndarray
            The actuators' command (after allocation), ``q`` entries.
        bypass : ndarray or None
            A part of the command that passes beside the actuator faults (allocated too).

        Returns
        -------
        Actuation
            The command as sent, the applied input and the interaction term.

        """
        k = self.tick
        t = k * self.dt
        x = self.plant.x.copy()
        xi = self.interaction_term(k, x)
        u = self.faults.apply(u_cmd, t)
        if bypass is not None:
            u_cmd = u_cmd + bypass
            u = u + bypass
        w = self.disturbance(t) if self.disturbance is not None else None
        self.plant.step(u, w, xi=xi if self.physics is not None else None)
        self.tick = k + 1
        return Actuation(u_cmd, u, xi)
