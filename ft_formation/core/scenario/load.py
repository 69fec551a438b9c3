"""
Load and validate a scenario file: one experiment for the ROS run and the offline engine.

A scenario (YAML, format documented key by key in ``params/README.md``) describes the
agents and their model, the formation offsets ``h_i(t)`` and centre ``r(t)``, the
communication graphs and their switching law, the link delay and loss, the actuator
faults, the observer and the controller with its gains. :func:`load_scenario` parses it
with a safe YAML loader, validates every key and returns a :class:`Scenario`.

Every problem raises :class:`ft_formation.core.errors.ConfigError` whose ``str()`` is one
line ``FILE: KEY: MESSAGE``. ``KEY`` is a dotted path into the file; list positions in
it count from 1 like agents and modes (``agents.initial_states[3]`` is agent 3's row,
``graphs.modes[2]`` is mode 2), following the 1-based user convention of CONTRACT.md.
Unknown keys are errors everywhere, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
import math
import numbers
from pathlib import Path
from typing import Any, Mapping
import warnings

from ft_formation.core import switching
from ft_formation.core.channel import (BernoulliLoss, ConstantDelay, FunctionDelay,
                                       GilbertElliottLoss, Link, NoDelay, NoLoss,
                                       UniformDelay)
from ft_formation.core.controllers.base import ControllerConfig, LoadContext
from ft_formation.core.errors import ConfigError, GainError
from ft_formation.core.expr import compile_expr, ExprError, TimeFunction, VectorFunction
from ft_formation.core.faults import fault_from_spec
# The field toolkit under the short private names this loader has always used.
from ft_formation.core.fields import (
    boolean as _bool,
    check_finite_on as _check_finite_on, expr_error as _expr_error, frozen as _frozen,
    integer as _int, join_key as _key, mapping as _mapping, matrix as _matrix,
    per_agent_vectors as _per_agent_vectors, read_yaml as _read_yaml, real as _float,
    sequence as _list, string as _str, time_grid as _grid,
    time_vector as _time_vector, type_name as _type_name)
from ft_formation.core.graph import Graph
from ft_formation.core.interaction import bound_report, SinCoupling
from ft_formation.core.observer import make_observer
from ft_formation.core.registry import DEFAULTS, lookup
from ft_formation.core.vehicles import VehicleLoadContext
from ft_formation.core.vehicles.linear import AgentModel, TimeMatrix, uncertainty_report
import numpy as np

__all__ = ['AgentModel', 'ControllerConfig', 'LinkConfig', 'ObserverConfig', 'Scenario',
           'TimeMatrix', 'load_scenario', 'scenario_from_dict', 'uncertainty_report']

#: Spacing (s) of the time grid on which formation feasibility, disturbance and fault
#: expressions are checked at load time.
CHECK_STEP = 0.1
#: Default allowed residual of seed 000, Eq. (15).
DEFAULT_FEASIBILITY_TOL = 1e-6
#: Slack allowed on the delay bound ``0 <= tau(t) <= max`` (floating-point noise).
DELAY_BOUND_SLACK = 1e-9

_TOP_KEYS = ('name', 'description', 'duration', 'rate', 'seed', 'agents', 'formation',
             'graphs', 'switching', 'links', 'faults', 'observer', 'controller', 'allocator',
             'design', 'interaction')
#: Random samples per amplitude of the Assumption 2.2 check (``interaction.bound``).
INTERACTION_CHECK_SAMPLES = 500
_RESERVED = ('t', 'i', 'N', 'pi', 'e')


# ------------------------------------------------------------------------ dataclasses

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

    ``uncertainty_report`` is the result of :func:`uncertainty_report` (whether the
    simulated ``Delta A(t)`` stays within the design bound ``E F G_a``, ``||F|| <= 1``, on
    the run grid), None when the scenario has neither ``agents.model.delta_A`` nor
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
        return _grid(self.duration, self.dt if step is None else step)


# ------------------------------------------------------------------------ sections
def _read_agents(data: Any, key: str, run_grid: np.ndarray) -> tuple[int, Any, np.ndarray, Any]:
    """
    Read ``agents``: the count, the vehicle model (through its method), initial states.

    The model's ``type`` names the vehicle method (default ``linear``); what a model must
    satisfy for a controller (e.g. ``B`` of full column rank) is the controller's check.
    """
    sec = _mapping(data, key, ('count', 'model', 'initial_states', 'disturbance'),
                   ('count', 'model', 'initial_states'))
    n_agents = _int(sec['count'], _key(key, 'count'), lo=1)
    mkey = _key(key, 'model')
    section = sec['model']
    if not isinstance(section, Mapping):
        raise ConfigError(mkey, f'expected a mapping, got {_type_name(section)}')
    method = lookup('vehicle', section.get('type', DEFAULTS['vehicle']), _key(mkey, 'type'))
    model = method.read(section, mkey, VehicleLoadContext(run_grid))
    n = model.n
    x0 = _matrix(sec['initial_states'], _key(key, 'initial_states'), rows=n_agents, cols=n,
                 symbol=f'(N={n_agents} agents x n={n} states)')
    return n_agents, model, _frozen(x0), sec.get('disturbance')


def _agent_constants(variables: Any, key: str, n_agents: int) -> list[dict[str, float]]:
    """Evaluate ``formation.variables`` for each agent (in order; may use earlier ones)."""
    if variables is None:
        variables = {}
    if not isinstance(variables, Mapping):
        raise ConfigError(key, f'expected a mapping name: expression, got '
                          f'{_type_name(variables)}')
    out = []
    for i in range(1, n_agents + 1):
        consts: dict[str, float] = {'i': float(i), 'N': float(n_agents)}
        for name, src in variables.items():
            vkey = _key(key, str(name))
            if not isinstance(name, str) or not name.isidentifier():
                raise ConfigError(vkey, 'variable names must be identifiers')
            if name in _RESERVED:
                raise ConfigError(vkey, f'{name!r} is reserved ({", ".join(_RESERVED)})')
            if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
                raise ConfigError(vkey, f'expected an expression, got {_type_name(src)}')
            try:
                consts[name] = compile_expr(src, (), consts)()
            except ExprError as exc:
                raise ConfigError(vkey, f'for agent {i}: {exc}') from None
        out.append(consts)
    return out


def _read_formation(data: Any, key: str, model: Any, n_agents: int, grid: np.ndarray
                    ) -> tuple[list[VectorFunction], VectorFunction, float]:
    """
    Read ``formation``: offsets ``h_i(t)``, reference ``r(t)``, feasibility tolerance.

    Only finiteness is checked here; whether the formation suits the control law (e.g.
    feasibility, or zero offsets for a regulator) is the controller's check.
    """
    sec = _mapping(data, key, ('variables', 'offsets', 'reference', 'feasibility_tolerance'),
                   ('offsets', 'reference'))
    consts = _agent_constants(sec.get('variables'), _key(key, 'variables'), n_agents)
    okey = _key(key, 'offsets')
    offsets = _per_agent_vectors(sec['offsets'], okey, n_agents, model.n, consts)
    rkey = _key(key, 'reference')
    reference = _time_vector(sec['reference'], rkey, model.n, {'N': float(n_agents)})
    tol = _float(sec.get('feasibility_tolerance', DEFAULT_FEASIBILITY_TOL),
                 _key(key, 'feasibility_tolerance'), lo=0.0)
    _check_finite_on(reference, grid, rkey, 'reference')
    for i, h in enumerate(offsets):
        _check_finite_on(h, grid, okey, f'offset of agent {i + 1}')
    return offsets, reference, tol


def _read_graphs(data: Any, key: str, n_agents: int) -> list[Graph]:
    sec = _mapping(data, key, ('modes',), ('modes',))
    mkey = _key(key, 'modes')
    modes = _list(sec['modes'], mkey)
    if not modes:
        raise ConfigError(mkey, 'at least one mode is required')
    graphs = []
    for m, entry in enumerate(modes):
        ekey = _key(mkey, m)
        spec = _mapping(entry, ekey, ('name', 'edges', 'laplacian', 'adjacency'))
        given = [k for k in ('edges', 'laplacian', 'adjacency') if k in spec]
        if len(given) != 1:
            raise ConfigError(ekey, 'give exactly one of edges, laplacian, adjacency; got '
                              f'{", ".join(given) or "none"}')
        kind = given[0]
        gkey = _key(ekey, kind)
        name = _str(spec.get('name', f'mode{m + 1}'), _key(ekey, 'name'))
        try:
            if kind == 'edges':
                graph = Graph.from_edges(n_agents, _edges(spec['edges'], gkey, n_agents), name)
            else:
                mat = _matrix(spec[kind], gkey, rows=n_agents, cols=n_agents,
                              symbol=f'(N={n_agents} agents)')
                graph = (Graph.from_laplacian(mat, name) if kind == 'laplacian'
                         else Graph(mat, name))
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(gkey, str(exc)) from None
        if not graph.has_spanning_tree():
            raise ConfigError(ekey, f'mode {m + 1} ({name}) has no directed spanning tree '
                              '(seed 000, Assumption A1)')
        graphs.append(graph)
    return graphs


def _edges(value: Any, key: str, n_agents: int) -> list[tuple[int, int, float]]:
    items = _list(value, key)
    out = []
    seen = set()
    for k, edge in enumerate(items):
        ekey = _key(key, k)
        if not isinstance(edge, (list, tuple)) or len(edge) not in (2, 3):
            raise ConfigError(ekey, 'expected [receiver, sender] or [receiver, sender, '
                              f'weight] (agents 1..{n_agents}), got {edge!r}')
        i = _int(edge[0], ekey + '[1]', lo=1, hi=n_agents)
        j = _int(edge[1], ekey + '[2]', lo=1, hi=n_agents)
        w = _float(edge[2], ekey + '[3]', lo=0.0, lo_open=True) if len(edge) == 3 else 1.0
        if i == j:
            raise ConfigError(ekey, f'self-loop at agent {i}')
        if (i, j) in seen:
            raise ConfigError(ekey, f'duplicate edge {i} <- {j}')
        seen.add((i, j))
        out.append((i - 1, j - 1, w))
    return out


_SWITCHING_KEYS = {
    'sojourn_rates': ('rates_low', 'rates_high', 'h_ref', 'interpolation'),
    'semi_markov': ('jump', 'sojourn'),
    'markov': ('generator',),
    'fixed': ('schedule',),
}
_SOJOURN_LAWS = {
    'exponential': (switching.Exponential, ('rate',)),
    'weibull': (switching.Weibull, ('shape', 'scale')),
    'uniform': (switching.Uniform, ('low', 'high')),
    'deterministic': (switching.Deterministic, ('value',)),
}


def _read_switching(data: Any, key: str, s: int) -> tuple[Any, int]:
    if data is None:
        data = {'law': 'fixed'}
    if not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {_type_name(data)}')
    if 'law' not in data:
        raise ConfigError(_key(key, 'law'), 'missing required key')
    kind = _str(data['law'], _key(key, 'law'), tuple(_SWITCHING_KEYS))
    sec = _mapping(data, key, ('law', 'initial_mode') + _SWITCHING_KEYS[kind])
    ikey = _key(key, 'initial_mode')
    initial = _int(sec.get('initial_mode', 1), ikey, lo=1, hi=s) - 1

    def square(name: str) -> np.ndarray:
        if name not in sec:
            raise ConfigError(_key(key, name), f'missing required key for law {kind!r}')
        return _matrix(sec[name], _key(key, name), rows=s, cols=s,
                       symbol=f'(s={s} modes, one row and column per graph mode)')

    try:
        if kind == 'sojourn_rates':
            low, high = square('rates_low'), square('rates_high')
            h_ref = _float(sec.get('h_ref', 1.0), _key(key, 'h_ref'), lo=0.0, lo_open=True)
            interp = _str(sec.get('interpolation', 'ramp'), _key(key, 'interpolation'),
                          switching.SojournRates.INTERPOLATIONS)
            vkey = key
            law_obj = switching.SojournRates(low, high, h_ref, interp)
        elif kind == 'semi_markov':
            jump = square('jump')
            vkey = _key(key, 'jump')
            laws = _sojourn_laws(sec.get('sojourn'), _key(key, 'sojourn'), s)
            law_obj = switching.SemiMarkov(jump, laws)
        elif kind == 'markov':
            vkey = _key(key, 'generator')
            law_obj = switching.Markov(square('generator'))
        else:
            skey = _key(key, 'schedule')
            sched = sec.get('schedule', [[0.0, initial + 1]])
            rows = _list(sched, skey)
            if not rows:
                raise ConfigError(skey, 'at least one [time, mode] entry is required')
            times, modes = [], []
            for k, row in enumerate(rows):
                rkey = _key(skey, k)
                if not isinstance(row, (list, tuple)) or len(row) != 2:
                    raise ConfigError(rkey, f'expected [time, mode], got {row!r}')
                times.append(_float(row[0], rkey + '[1]', lo=0.0))
                modes.append(_int(row[1], rkey + '[2]', lo=1, hi=s) - 1)
            if times[0] != 0.0:
                raise ConfigError(_key(skey, 0), 'the schedule must start at time 0.0')
            if any(b <= a for a, b in zip(times, times[1:])):
                raise ConfigError(skey, 'times must be strictly increasing')
            if 'initial_mode' in sec and modes[0] != initial:
                raise ConfigError(ikey, f'initial_mode {initial + 1} differs from the '
                                  f"schedule's first mode {modes[0] + 1}")
            initial = modes[0]
            vkey = skey
            law_obj = switching.FixedSchedule(times, modes, n_modes=s)
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(vkey, str(exc)) from None
    return law_obj, initial


def _sojourn_laws(value: Any, key: str, s: int) -> list:
    if value is None:
        raise ConfigError(key, "missing required key for law 'semi_markov'")
    items = _list(value, key, s, 'sojourn laws (one per mode)')
    laws = []
    for a, item in enumerate(items):
        lkey = _key(key, a)
        if not isinstance(item, Mapping) or 'law' not in item:
            raise ConfigError(lkey, 'expected {law: exponential|weibull|uniform|'
                              'deterministic, ...}')
        name = _str(item['law'], _key(lkey, 'law'), tuple(_SOJOURN_LAWS))
        cls, params = _SOJOURN_LAWS[name]
        spec = _mapping(item, lkey, ('law',) + params, ('law',) + params)
        args = [_float(spec[p], _key(lkey, p)) for p in params]
        try:
            laws.append(cls(*args))
        except ValueError as exc:
            raise ConfigError(lkey, str(exc)) from None
    return laws


_DELAY_KEYS = {'none': (), 'constant': ('value',), 'uniform': ('max',),
               'function': ('expr', 'max', 'mu_bar')}
_LOSS_KEYS = {'none': (), 'bernoulli': ('p',),
              'gilbert_elliott': ('p_gb', 'p_bg', 'loss_good', 'loss_bad')}


def _read_links(data: Any, key: str, duration: float, dt: float) -> LinkConfig:
    sec = _mapping(data if data is not None else {}, key, ('delay', 'loss', 'max_age'))
    dkey = _key(key, 'delay')
    dspec = sec.get('delay', {'type': 'none'})
    if not isinstance(dspec, Mapping) or 'type' not in dspec:
        raise ConfigError(dkey, 'expected {type: none|constant|uniform|function, ...}')
    dkind = _str(dspec['type'], _key(dkey, 'type'), tuple(_DELAY_KEYS))
    dspec = _mapping(dspec, dkey, ('type',) + _DELAY_KEYS[dkind])
    delay: dict[str, Any] = {'type': dkind}
    if dkind == 'constant':
        delay['value'] = _float(dspec.get('value'), _key(dkey, 'value'), lo=0.0)
    elif dkind == 'uniform':
        delay['max'] = _float(dspec.get('max'), _key(dkey, 'max'), lo=0.0)
    elif dkind == 'function':
        delay.update(_function_delay(dspec, dkey, duration, dt))
    lkey = _key(key, 'loss')
    lspec = sec.get('loss', {'type': 'none'})
    if not isinstance(lspec, Mapping) or 'type' not in lspec:
        raise ConfigError(lkey, 'expected {type: none|bernoulli|gilbert_elliott, ...}')
    lkind = _str(lspec['type'], _key(lkey, 'type'), tuple(_LOSS_KEYS))
    required = ('type', 'p') if lkind == 'bernoulli' else (
        ('type', 'p_gb', 'p_bg') if lkind == 'gilbert_elliott' else ('type',))
    lspec = _mapping(lspec, lkey, ('type',) + _LOSS_KEYS[lkind], required)
    loss: dict[str, Any] = {'type': lkind}
    defaults = {'loss_good': 0.0, 'loss_bad': 1.0}
    for name in _LOSS_KEYS[lkind]:
        loss[name] = _float(lspec.get(name, defaults.get(name)), _key(lkey, name),
                            lo=0.0, hi=1.0)
    if lkind == 'gilbert_elliott' and loss['p_gb'] + loss['p_bg'] <= 0.0:
        raise ConfigError(lkey, 'p_gb and p_bg must not both be zero')
    max_age = sec.get('max_age')
    if max_age is not None:
        max_age = _float(max_age, _key(key, 'max_age'), lo=0.0, lo_open=True)
    config = LinkConfig(delay, loss, max_age)
    if max_age is not None and max_age <= config.max_delay():
        raise ConfigError(_key(key, 'max_age'), f'must exceed the largest delay '
                          f'{config.max_delay():g} s, else every sample expires')
    try:
        config.make_link(0, 1, 0)
    except ValueError as exc:
        raise ConfigError(key, str(exc)) from None
    return config


def _function_delay(spec: Mapping, key: str, duration: float, dt: float) -> dict:
    """Validate ``tau(t)`` against seed 000, Sec. 2.4: ``0 <= tau <= max``, ``|tau'| < 1``."""
    ekey = _key(key, 'expr')
    if 'expr' not in spec:
        raise ConfigError(ekey, "missing required key for type 'function'")
    src = spec['expr']
    if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
        raise ConfigError(ekey, f'expected an expression, got {_type_name(src)}')
    try:
        fn = TimeFunction(src)
    except ExprError as exc:
        raise _expr_error(ekey, exc) from None
    grid = _grid(duration, dt)
    try:
        values = np.array([fn(float(t)) for t in grid])
        slopes = np.abs(np.array([fn.derivative(float(t)) for t in grid]))
    except ExprError as exc:
        raise _expr_error(ekey, exc) from None
    if not np.all(np.isfinite(values)) or not np.all(np.isfinite(slopes)):
        k = int(np.flatnonzero(~(np.isfinite(values) & np.isfinite(slopes)))[0])
        raise ConfigError(ekey, f'delay is not finite at t={grid[k]:.2f} s')
    if 'max' in spec:
        tau_max = _float(spec['max'], _key(key, 'max'), lo=0.0)
    else:
        tau_max = max(0.0, float(values.max()))
    low = int(np.argmin(values))
    if values[low] < -DELAY_BOUND_SLACK:
        raise ConfigError(ekey, f'delay tau(t) = {values[low]:.4g} < 0 at t={grid[low]:.2f} s')
    high = int(np.argmax(values))
    if values[high] > tau_max + DELAY_BOUND_SLACK:
        raise ConfigError(ekey, f'delay tau(t) = {values[high]:.4g} exceeds max {tau_max:g} '
                          f'at t={grid[high]:.2f} s')
    steep = int(np.argmax(slopes))
    if slopes[steep] >= 1.0:
        raise ConfigError(ekey, f"delay slope |tau'(t)| = {slopes[steep]:.3g} at "
                          f't={grid[steep]:.2f} s is not < 1 (seed 000, Sec. 2.4 needs '
                          "|tau'| <= mu_bar < 1)")
    observed = float(slopes.max())
    if 'mu_bar' in spec:
        mu_bar = _float(spec['mu_bar'], _key(key, 'mu_bar'), lo=0.0)
        if mu_bar >= 1.0:
            raise ConfigError(_key(key, 'mu_bar'), f'must be < 1, got {mu_bar:g}')
        if observed > mu_bar + 1e-6:
            raise ConfigError(ekey, f"delay slope |tau'(t)| reaches {observed:.3g} > mu_bar "
                              f'{mu_bar:g} at t={grid[steep]:.2f} s')
    else:
        mu_bar = observed
    return {'expr': fn.source, 'max': tau_max, 'mu_bar': mu_bar}


def _read_faults(data: Any, key: str, n_agents: int, q: int, seed: int,
                 grid: np.ndarray) -> tuple[list[dict], list]:
    """Validate the fault list; return (specs, [(agent0, channel0, fault)])."""
    if data is None:
        return [], []
    items = _list(data, key)
    specs, built = [], []
    for k, spec in enumerate(items):
        fkey = _key(key, k)
        try:
            agent0, channel0, fault = fault_from_spec(spec, q, seed)
        except ValueError as exc:
            raise ConfigError(fkey, str(exc)) from None
        if agent0 >= n_agents:
            raise ConfigError(fkey, f'agent: must be in 1..{n_agents}, got {agent0 + 1}')
        if fault.kind in ('loe', 'bias') and isinstance(spec.get('value'), str):
            try:
                for t in grid:
                    if not math.isfinite(fault.apply(1.0, float(t))):
                        raise ConfigError(fkey, f'value is not finite at t={t:.2f} s')
            except (ExprError, ValueError) as exc:
                if isinstance(exc, ConfigError):
                    raise
                raise ConfigError(fkey, f'value: {exc}') from None
        specs.append(dict(spec))
        built.append((agent0, channel0, fault))
    return specs, built


def _effectiveness_vertices(built: list, n_agents: int, q: int, grid: np.ndarray) -> list:
    """
    Return the actuator-effectiveness vertices the gains must be checked at.

    ``1.0`` (healthy), the scalar ``rho_min`` (every channel at the smallest
    effectiveness that any fault can reach: constant or time-varying loss of
    effectiveness over the run grid, ``rho_min`` of a failure distribution, seed 000,
    Eq. (4)), and the scenario's own worst configuration (each faulted channel at its
    own minimum, the others at 1) as an ``N q`` vector. A zero effectiveness (total loss,
    like ``float``/``lock`` faults) cannot be compensated by any gain and is left out;
    bias faults do not change the effectiveness.
    """
    worst = np.ones(n_agents * q)
    for agent0, channel0, fault in built:
        if fault.kind == 'loe':
            active = [float(t) for t in grid if fault.active(float(t))]
            rho = min((min(max(fault.effectiveness(t), 0.0), 1.0) for t in active),
                      default=1.0)
        elif fault.kind == 'failure_distribution':
            rho = float(fault.rho_min)
        else:
            continue
        if rho <= 0.0:
            continue
        idx = agent0 * q + channel0
        worst[idx] = min(worst[idx], rho)
    rho_min = float(worst.min())
    if rho_min >= 1.0:
        return [1.0]
    return [1.0, rho_min, worst]


def _read_observer(data: Any, key: str, model: Any, dt: float,
                   base_dir: Path = Path('.')) -> ObserverConfig:
    """Read ``observer`` through the method its ``type`` names; check it by building it."""
    if data is None:
        data = {'type': DEFAULTS['observer']}
    if not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {_type_name(data)}')
    if 'type' not in data:
        raise ConfigError(_key(key, 'type'), 'missing required key')
    method = lookup('observer', data['type'], _key(key, 'type'))
    kind = method.name
    compensate = _bool(data.get('compensate', method.traits.get('estimates_fault', True)),
                       _key(key, 'compensate'))
    section = {name: value for name, value in data.items() if name != 'compensate'}
    params, gains_file, error_key = method.read(section, key, base_dir)
    try:
        make_observer(kind, model.A, model.B, model.Cy, dt, **params)
    except (GainError, ValueError, TypeError) as exc:
        raise ConfigError(error_key, ' '.join(str(exc).split())) from None
    return ObserverConfig(kind, params, compensate, gains_file)


def _read_interaction(data: Any, key: str, n_agents: int, n: int, seed: int
                      ) -> tuple[Any, dict | None]:
    """
    Read ``interaction`` (seed 004, Eq. (1) and Assumption 2.2); None when absent.

    Returns the interaction object and its bound report
    (:func:`ft_formation.core.interaction.bound_report`); a violated bound is warned
    about, not an error (the paper's own Case 2 bound is not exact, notes 5.2.4).
    """
    if data is None:
        return None, None
    if not isinstance(data, Mapping) or 'type' not in data:
        raise ConfigError(key, 'expected {type: sin_coupling, state, row, weights, bound}')
    _str(data['type'], _key(key, 'type'), ('sin_coupling',))
    sec = _mapping(data, key, ('type', 'state', 'row', 'weights', 'bound'),
                   ('type', 'state', 'row', 'weights', 'bound'))
    state = _int(sec['state'], _key(key, 'state'), lo=1, hi=n) - 1
    row = _int(sec['row'], _key(key, 'row'), lo=1, hi=n) - 1
    wkey = _key(key, 'weights')
    weights = _matrix(sec['weights'], wkey, rows=n_agents, cols=n_agents,
                      symbol=f'(N={n_agents} agents)')
    if np.any(weights < 0.0):
        i, j = np.argwhere(weights < 0.0)[0]
        raise ConfigError(f'{wkey}[{i + 1}][{j + 1}]', 'line weights must be >= 0')
    if np.any(np.diag(weights) != 0.0):
        i = int(np.flatnonzero(np.diag(weights))[0])
        raise ConfigError(f'{wkey}[{i + 1}][{i + 1}]', 'the diagonal must be 0 (no self-line)')
    bkey = _key(key, 'bound')
    if isinstance(sec['bound'], str):
        # Our departure: the bound that provably holds (core/interaction.py, ete()).
        _str(sec['bound'], bkey, ('cauchy_schwarz',))
        interaction = SinCoupling(n, weights, state, row, bound='cauchy_schwarz')
    else:
        bound = _mapping(sec['bound'], bkey, ('La', 'Ca'), ('La', 'Ca'))
        La = _matrix(bound['La'], _key(bkey, 'La'), rows=n_agents, cols=n_agents,
                     symbol=f'(N={n_agents} agents)')
        Ca = _matrix(bound['Ca'], _key(bkey, 'Ca'), cols=n, symbol='Ca (r x n)')
        interaction = SinCoupling(n, weights, state, row, La, Ca)
    report = bound_report(interaction, seed=seed, samples=INTERACTION_CHECK_SAMPLES)
    if not report['within_bound']:
        warnings.warn(f'{key}: Assumption 2.2 (seed 004) fails numerically: '
                      f'xi^T xi / x^T E^T E x reaches {report["max_ratio"]:.4g} > 1 '
                      f'(reported in Scenario.interaction_report)', stacklevel=2)
    return interaction, report


def _read_controller(data: Any, key: str, ctx: LoadContext) -> ControllerConfig:
    """Read ``controller`` through the method its ``type`` names (``core/registry.py``)."""
    if data is not None and not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {_type_name(data)}')
    kind = (data or {}).get('type', DEFAULTS['controller'])
    method = lookup('controller', kind, _key(key, 'type'))
    return method.read(data, key, ctx)


def _read_allocator(data: Any, key: str, model) -> AllocatorConfig:
    """Read ``allocator`` through the method its ``type`` names; returns its settings."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {_type_name(data)}')
    method = lookup('allocator', data.get('type', DEFAULTS['allocator']), _key(key, 'type'))
    return AllocatorConfig(method.name, method.read(data, key, model))


# ------------------------------------------------------------------------ entry points
def scenario_from_dict(data: Any, file: str | None = None) -> Scenario:
    """
    Validate an already-parsed scenario mapping and build the :class:`Scenario`.

    Parameters
    ----------
    data : mapping
        The scenario as parsed from YAML.
    file : str, optional
        Name used in error messages and stored as ``Scenario.file``.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ConfigError
        On the first problem found, with ``file`` and the dotted key.

    """
    try:
        return _build(data, file)
    except ConfigError as exc:
        raise (exc.with_file(file) if file else exc) from None


def load_scenario(path: str | Path) -> Scenario:
    """
    Load, validate and build the scenario in the YAML file ``path``.

    Parameters
    ----------
    path : str or pathlib.Path
        The scenario file (format: ``params/README.md``).

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ConfigError
        ``str(err)`` is ``'FILE: KEY: MESSAGE'`` on one line; malformed YAML has key
        ``'<yaml>'`` and the line number in the message.

    """
    path = Path(path)
    try:
        data = _read_yaml(path)
    except ConfigError as exc:
        raise exc.with_file(str(path)) from None
    return scenario_from_dict(data, str(path))


def _build(data: Any, file: str | None) -> Scenario:
    top = _mapping(data, '', _TOP_KEYS, ('duration', 'rate', 'agents', 'formation',
                                         'graphs'))
    default_name = Path(file).stem if file else 'scenario'
    name = _str(top.get('name', default_name), 'name')
    description = _str(top.get('description', ''), 'description')
    duration = _float(top['duration'], 'duration', lo=0.0, lo_open=True)
    rate = _float(top['rate'], 'rate', lo=0.0, lo_open=True)
    dt = 1.0 / rate
    seed = _int(top.get('seed', 0), 'seed', lo=0)
    run_grid = _grid(duration, dt)
    n_agents, model, x0, dist_spec = _read_agents(top['agents'], 'agents', run_grid)
    unc_report = getattr(model, 'load_report', lambda grid: None)(run_grid)
    design = top.get('design')
    if design is None:
        design = {}
    if not isinstance(design, Mapping):
        raise ConfigError('design', 'expected a mapping (parameters of ft-formation design), '
                          f'got {_type_name(design)}')
    check_grid = _grid(duration, CHECK_STEP)
    disturbance = None
    if dist_spec is not None:
        dkey = 'agents.disturbance'
        consts = [{'i': float(i + 1), 'N': float(n_agents)} for i in range(n_agents)]
        disturbance = _per_agent_vectors(dist_spec, dkey, n_agents, model.nw, consts)
        for i, w in enumerate(disturbance):
            _check_finite_on(w, check_grid, dkey, f'disturbance of agent {i + 1}')
    offsets, reference, tol = _read_formation(top['formation'], 'formation', model, n_agents,
                                              check_grid)
    graphs = _read_graphs(top['graphs'], 'graphs', n_agents)
    law, initial_mode = _read_switching(top.get('switching'), 'switching', len(graphs))
    link = _read_links(top.get('links'), 'links', duration, dt)
    faults, built = _read_faults(top.get('faults'), 'faults', n_agents, model.q, seed,
                                 check_grid)
    base_dir = Path(file).parent if file else Path('.')
    observer = _read_observer(top.get('observer'), 'observer', model, dt, base_dir)
    vertices = _effectiveness_vertices(built, n_agents, model.q, check_grid)
    controller = _read_controller(top.get('controller'), 'controller', LoadContext(
        model=model, n_agents=n_agents, graphs=graphs, observer=observer, vertices=vertices,
        offsets=offsets, reference=reference, formation_tolerance=tol,
        check_grid=check_grid, base_dir=base_dir))
    allocator = _read_allocator(top.get('allocator'), 'allocator', model)
    interaction, interaction_rep = _read_interaction(top.get('interaction'), 'interaction',
                                                     n_agents, model.n, seed)
    return Scenario(
        name=name, file=str(file) if file else '', description=description,
        duration=duration, rate=rate, dt=dt, seed=seed, n_agents=n_agents, model=model,
        x0=x0, offsets=offsets, reference=reference, disturbance=disturbance,
        graphs=graphs, switching=law, initial_mode=initial_mode, link=link, faults=faults,
        observer=observer, controller=controller, allocator=allocator, raw=dict(data),
        uncertainty_report=unc_report, design=copy.deepcopy(dict(design)),
        interaction=interaction, interaction_report=interaction_rep)
