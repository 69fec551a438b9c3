"""
What a loaded scenario is: the validated, frozen records the section readers return.

Nothing here reads YAML. :class:`Scenario` is the whole experiment; :class:`LinkConfig`
(``links``), :class:`ObserverConfig` (``observer``) and :class:`AllocatorConfig`
(``allocator``) are the sections that keep a record of their own, ``LinkConfig`` also
building the run-time link objects of ``ft_formation.core.channel`` from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ft_formation.core import fields
from ft_formation.core.channel import (BernoulliLoss, ConstantDelay, FunctionDelay,
                                       GilbertElliottLoss, Link, NoDelay, NoLoss,
                                       UniformDelay)
from ft_formation.core.controllers.base import ControllerConfig
from ft_formation.core.expr import TimeFunction, VectorFunction
from ft_formation.core.vehicles.linear import AgentModel
import numpy as np

__all__ = ['AllocatorConfig', 'LinkConfig', 'ObserverConfig', 'Scenario']


@dataclass(frozen=True, eq=False)
class LinkConfig:
    """
    Delay and loss model applied to every directed link.

    Attributes
    ----------
    delay : dict
        Normalised delay spec: ``{'type': 'none'}``, ``{'type': 'constant', 'value'}``,
        ``{'type': 'uniform', 'max'}`` or ``{'type': 'function', 'expr', 'max',
        'mu_bar'}``.
    loss : dict
        Normalised loss spec: ``{'type': 'none'}``, ``{'type': 'bernoulli', 'p'}`` or
        ``{'type': 'gilbert_elliott', 'p_gb', 'p_bg', 'loss_good', 'loss_bad'}``.
    max_age : float or None
        Samples older than this (s) expire; None for no limit.

    """

    delay: dict
    loss: dict
    max_age: float | None

    def delay_model(self):
        """Build a fresh delay model object (``ft_formation.core.channel``)."""
        kind = self.delay['type']
        if kind == 'none':
            return NoDelay()
        if kind == 'constant':
            return ConstantDelay(self.delay['value'])
        if kind == 'uniform':
            return UniformDelay(self.delay['max'])
        return FunctionDelay(TimeFunction(self.delay['expr']), self.delay['max'])

    def loss_model(self):
        """Build a fresh loss model object (``ft_formation.core.channel``)."""
        kind = self.loss['type']
        if kind == 'none':
            return NoLoss()
        if kind == 'bernoulli':
            return BernoulliLoss(self.loss['p'])
        return GilbertElliottLoss(self.loss['p_gb'], self.loss['p_bg'],
                                  self.loss['loss_good'], self.loss['loss_bad'])

    def make_link(self, sender0: int, receiver0: int, seed: int) -> Link:
        """
        Build the link ``sender0 -> receiver0`` (0-based agents) with its own models.

        Parameters
        ----------
        sender0, receiver0 : int
            0-based agent indices.
        seed : int
            Run seed (keys the per-sample random numbers).

        Returns
        -------
        ft_formation.core.channel.Link
            A new link; each call builds new delay and loss objects.

        """
        return Link(sender0, receiver0, self.delay_model(), self.loss_model(),
                    self.max_age, seed)

    def max_delay(self) -> float:
        """Return the largest delay (s) the delay model can produce."""
        kind = self.delay['type']
        if kind == 'none':
            return 0.0
        if kind == 'constant':
            return float(self.delay['value'])
        return float(self.delay['max'])


@dataclass(frozen=True, eq=False)
class ObserverConfig:
    """
    Observer choice.

    Attributes
    ----------
    kind : str
        A kind accepted by ``ft_formation.core.observer.make_observer`` (``'eso'``,
        ``'none'``, ...).
    params : dict
        Keyword parameters for ``make_observer`` (e.g. ``fault_noise``); with
        ``observer.file`` they hold the file's ``H`` and ``J1`` and ``design: given``.
    compensate : bool
        Subtract the fault estimate ``f_hat`` from the command.
    gains_file : dict or None
        For ``observer.file``: ``file`` (the resolved path) and the file's ``meta``.

    """

    kind: str
    params: dict
    compensate: bool
    gains_file: dict | None = None


@dataclass(frozen=True, eq=False)
class AllocatorConfig:
    """The allocator method (``kind``, a registered name) and its validated settings."""

    kind: str
    settings: Any


@dataclass(frozen=True, eq=False)
class Scenario:
    """
    A validated scenario; see ``params/README.md`` for the file format.

    Indices are 0-based here (``initial_mode``, list positions); fault specs keep the
    user's 1-based ``agent`` and ``channel``.

    ``uncertainty_report`` is the result of
    :func:`~ft_formation.core.vehicles.linear.uncertainty_report` (whether the simulated
    ``Delta A(t)`` stays within the design bound ``E F G_a``, ``||F|| <= 1``, on the run
    grid), None when the scenario has neither ``agents.model.delta_A`` nor
    ``agents.model.uncertainty``. A violation is reported, not an error (seed 000's own
    Example 3 violates its bound). ``design`` is the top-level ``design`` mapping, the
    parameters of ``ft-formation design`` (validated by that tool), ``{}`` when absent.

    ``interaction`` is seed 004's physical interaction term (``core/interaction.py``,
    e.g. :class:`~ft_formation.core.interaction.SinCoupling`: ``terms(X)`` gives every
    ``xi_i`` from the ``(N, n)`` true states, ``ete()`` the bound ``E^T E`` of
    Assumption 2.2), None without one; ``interaction_report`` is the numerical check of
    that bound (:func:`ft_formation.core.interaction.bound_report`), reported, not an
    error.
    """

    name: str
    file: str
    description: str
    duration: float
    rate: float
    dt: float
    seed: int
    n_agents: int
    model: AgentModel
    x0: np.ndarray
    offsets: list
    reference: VectorFunction
    disturbance: list | None
    graphs: list
    switching: Any
    initial_mode: int
    link: LinkConfig
    faults: list
    observer: ObserverConfig
    controller: ControllerConfig
    raw: dict = field(repr=False)
    allocator: AllocatorConfig | None = None
    uncertainty_report: dict | None = None
    design: dict = field(default_factory=dict)
    interaction: Any = None
    interaction_report: dict | None = None

    def laplacians(self) -> list[np.ndarray]:
        """Return the Laplacian of every mode, in mode order."""
        return [g.laplacian() for g in self.graphs]

    def time_grid(self, step: float | None = None) -> np.ndarray:
        """Return ``0, step, ..., duration`` (default step ``dt``)."""
        return fields.time_grid(self.duration, self.dt if step is None else step)
