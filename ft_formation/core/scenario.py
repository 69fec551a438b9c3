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
from typing import Any, Mapping, Sequence
import warnings

from ft_formation.core import switching
from ft_formation.core.channel import (BernoulliLoss, ConstantDelay, FunctionDelay,
                                       GilbertElliottLoss, Link, NoDelay, NoLoss,
                                       UniformDelay)
from ft_formation.core.controller import feasibility_residual
from ft_formation.core.errors import ConfigError, GainError
from ft_formation.core.expr import compile_expr, ExprError, TimeFunction, VectorFunction
from ft_formation.core.faults import fault_from_spec
from ft_formation.core.ftc import closed_loop_report, SEED004_KINDS
from ft_formation.core.gains import check_gains, design_default_gains
from ft_formation.core.gains_file import read_gains, read_seed004_gains
from ft_formation.core.graph import Graph
from ft_formation.core.interaction import bound_report, SinCoupling
from ft_formation.core.observer import make_observer
import numpy as np
import yaml

__all__ = ['AgentModel', 'ControllerConfig', 'LinkConfig', 'ObserverConfig', 'Scenario',
           'TimeMatrix', 'load_scenario', 'scenario_from_dict', 'uncertainty_report']

#: Spacing (s) of the time grid on which formation feasibility, disturbance and fault
#: expressions are checked at load time.
CHECK_STEP = 0.1
#: Default allowed residual of seed 000, Eq. (15).
DEFAULT_FEASIBILITY_TOL = 1e-6
#: Slack allowed on the delay bound ``0 <= tau(t) <= max`` (floating-point noise).
DELAY_BOUND_SLACK = 1e-9
#: Slack on ``||F||_2 <= 1`` and on the range condition of the uncertainty check.
UNCERTAINTY_SLACK = 1e-9

_TOP_KEYS = ('name', 'description', 'duration', 'rate', 'seed', 'agents', 'formation',
             'graphs', 'switching', 'links', 'faults', 'observer', 'controller', 'design',
             'interaction')
#: Controller kinds (``controller.type``): seed 000's Eq. (7) and seed 004's laws.
CONTROLLER_KINDS = ('seed000',) + SEED004_KINDS
#: Random samples per amplitude of the Assumption 2.2 check (``interaction.bound``).
INTERACTION_CHECK_SAMPLES = 500
_RESERVED = ('t', 'i', 'N', 'pi', 'e')


# ------------------------------------------------------------------------ dataclasses
def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


class TimeMatrix:
    """
    A matrix of scenario expressions in ``t``: ``t -> (rows, cols)`` array.

    Used for the simulated uncertainty ``Delta A(t)`` of seed 000, Eq. (2). Constant
    entries are evaluated once; a call evaluates only the time-varying ones.

    Parameters
    ----------
    sources : sequence of sequences of str or float
        One row of expressions (or numbers) per matrix row, all rows of equal length.

    Raises
    ------
    ExprError
        If an entry does not compile; the message starts with ``[row][col]: `` (1-based).

    """

    __slots__ = ('shape', 'functions', 'is_constant', '_base', '_varying')

    def __init__(self, sources: Sequence[Sequence[str | float]]):
        """Compile every entry (see the class docstring)."""
        rows = [list(row) for row in sources]
        if not rows or not rows[0] or any(len(row) != len(rows[0]) for row in rows):
            raise ExprError('a time matrix needs equal, non-empty rows')
        self.shape = (len(rows), len(rows[0]))
        funcs = []
        for i, row in enumerate(rows):
            out = []
            for j, src in enumerate(row):
                try:
                    out.append(TimeFunction(src))
                except ExprError as exc:
                    raise ExprError(f'[{i + 1}][{j + 1}]: {exc}') from None
            funcs.append(tuple(out))
        self.functions = tuple(funcs)
        self._base = np.array([[f(0.0) if f.is_constant else 0.0 for f in row]
                               for row in funcs], dtype=float)
        self._varying = tuple((i, j, f) for i, row in enumerate(funcs)
                              for j, f in enumerate(row) if not f.is_constant)
        self.is_constant = not self._varying

    @property
    def sources(self) -> list[list[str]]:
        """Return the entries as expression text, row by row."""
        return [[f.source for f in row] for row in self.functions]

    def __call__(self, t: float) -> np.ndarray:
        """Evaluate the matrix at time ``t`` (s); return a new float array."""
        out = self._base.copy()
        for i, j, f in self._varying:
            out[i, j] = f(t)
        return out

    def __reduce__(self):
        """Pickle by source text (closures do not pickle)."""
        return (TimeMatrix, (self.sources,))

    def __repr__(self) -> str:
        """Return the constructor form with the entry sources."""
        return f'TimeMatrix({self.sources!r})'


@dataclass(frozen=True, eq=False)
class AgentModel:
    """
    Agent model of seed 000, Eq. (2).

    ``x' = (A + Delta A(t)) x + B u^F + C omega``, ``y = Cy x``.

    Attributes
    ----------
    A, B, C, Cy : numpy.ndarray
        ``(n, n)`` nominal state matrix, ``(n, q)``, ``(n, nw)`` (disturbance input),
        ``(p, n)``; read-only. Controllers, observers and gain checks use the nominal
        ``A``.
    delta_A : TimeMatrix or None
        The SIMULATED uncertainty ``Delta A(t)``, ``t -> (n, n)`` array (key
        ``agents.model.delta_A``), applied by the plant only; None for ``Delta A = 0``.
    E, G_a : numpy.ndarray or None
        The DESIGN description ``Delta A = E F(t) G_a``, ``F^T F <= I`` (seed 000, Sec.
        2; key ``agents.model.uncertainty``): ``(n, k)`` and ``(l, n)``, read-only; None
        when not given (the design then assumes ``Delta A = 0``).

    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Cy: np.ndarray
    delta_A: Any = None
    E: np.ndarray | None = None
    G_a: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Return the state dimension."""
        return int(self.A.shape[0])

    @property
    def q(self) -> int:
        """Return the number of actuator channels."""
        return int(self.B.shape[1])

    @property
    def nw(self) -> int:
        """Return the disturbance dimension."""
        return int(self.C.shape[1])

    @property
    def p(self) -> int:
        """Return the measurement dimension."""
        return int(self.Cy.shape[0])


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
class ControllerConfig:
    """
    Controller of seed 000, Eq. (7), or of seed 004, Eqs. (12) / (21)-(22), checked gains.

    Attributes
    ----------
    kind : str
        ``'seed000'`` or one of ``ft_formation.core.ftc.SEED004_KINDS``.
    K1, K2 : list of numpy.ndarray
        One ``(q, n)`` tracking and consensus gain per mode (read-only); empty for seed
        004.
    gains_source : str
        ``'scenario'`` (given in the file), ``'file'`` (``controller.gains.file``) or
        ``'default_design'``.
    check : dict
        Seed 000: report of ``ft_formation.core.gains.check_gains`` (plus the vertices
        used under ``'effectiveness_vertices'``). Seed 004: the closed-loop eigenvalues
        per mode, ``ft_formation.core.ftc.closed_loop_report`` (a loop that is not
        Hurwitz is warned about, not an error: the paper's printed gains must run).
    fault_on_feedforward : bool
        True: the actuator fault also scales ``psi``; False: seed 000, Eq. (7) literally
        (``psi`` bypasses the fault).
    gains_file : dict or None
        For ``gains_source == 'file'``: ``file`` (the resolved path) and the file's
        ``scenario``, ``method`` and ``design`` records (seed 004: its ``meta``); None
        otherwise.
    Kx, Kc, Xi : numpy.ndarray or None
        Seed 004: ``(m, n)`` state feedback, ``(m, p)`` coupling gain (``K_g`` of Eq. (12)
        or ``L_d`` of Eq. (21); None for the decentralised baseline) and ``(p, p)``
        ``Xi_d`` of Eq. (22) (adaptive only).
    g : float
        Seed 004, Eq. (12): the coupling weight (constant law only; 0 otherwise).
    tau, d0 : tuple of float
        Seed 004, Eq. (22): per agent ``tau_i`` and ``d_i(0)`` (adaptive only; empty
        otherwise).

    """

    kind: str
    K1: list
    K2: list
    gains_source: str
    check: dict
    fault_on_feedforward: bool
    gains_file: dict | None = None
    Kx: np.ndarray | None = None
    Kc: np.ndarray | None = None
    Xi: np.ndarray | None = None
    g: float = 0.0
    tau: tuple = ()
    d0: tuple = ()

    @property
    def is_seed004(self) -> bool:
        """Return whether this is one of seed 004's controllers."""
        return self.kind in SEED004_KINDS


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


# ------------------------------------------------------------------------ YAML reading
class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects duplicate mapping keys."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            duplicate = key in seen
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, 'unhashable mapping key', key_node.start_mark) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(
                None, None, f'duplicate key {key!r}', key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                              _construct_mapping)


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError('<file>', f'cannot read: {exc}') from None
    try:
        # Same construction rules as yaml.safe_load (SafeLoader), plus duplicate-key errors.
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (safe loader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
        where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc)
        context = getattr(exc, 'context', None)
        text = f'{where}{problem}' + (f' ({context})' if context else '')
        raise ConfigError('<yaml>', f'invalid YAML: {text}') from None


# ------------------------------------------------------------------------ primitives
def _key(parent: str, child: str | int) -> str:
    """Join a dotted key; ints are 0-based positions shown 1-based."""
    if isinstance(child, int):
        return f'{parent}[{child + 1}]'
    return f'{parent}.{child}' if parent else child


def _mapping(value: Any, key: str, allowed: Sequence[str],
             required: Sequence[str] = ()) -> dict:
    if not isinstance(value, Mapping):
        raise ConfigError(key or '<root>',
                          f'expected a mapping, got {_type_name(value)}')
    for name in value:
        if not isinstance(name, str):
            raise ConfigError(_key(key, str(name)), 'keys must be strings')
        if name not in allowed:
            raise ConfigError(_key(key, name),
                              f'unknown key; expected one of {", ".join(allowed)}')
    for name in required:
        if name not in value:
            raise ConfigError(_key(key, name), 'missing required key')
    return dict(value)


def _type_name(value: Any) -> str:
    if value is None:
        return 'nothing (null)'
    if isinstance(value, bool):
        return f'a boolean ({value})'
    if isinstance(value, str):
        return f'a string ({value!r})'
    if isinstance(value, Mapping):
        return 'a mapping'
    if isinstance(value, (list, tuple)):
        return f'a list of {len(value)}'
    return type(value).__name__


def _float(value: Any, key: str, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False) -> float:
    """Return a finite float in the given range (numeric strings such as '1e-6' accepted)."""
    if isinstance(value, bool) or value is None:
        raise ConfigError(key, f'expected a number, got {_type_name(value)}')
    if isinstance(value, str):
        # PyYAML (YAML 1.1) reads '1e-6' (no dot) as a string; accept it as a number.
        try:
            number = float(value)
        except ValueError:
            raise ConfigError(key, f'expected a number, got {_type_name(value)}') from None
    elif isinstance(value, numbers.Real):
        number = float(value)
    else:
        raise ConfigError(key, f'expected a number, got {_type_name(value)}')
    if not math.isfinite(number):
        raise ConfigError(key, f'not a finite number ({number})')
    if lo is not None and (number <= lo if lo_open else number < lo):
        raise ConfigError(key, f'must be {">" if lo_open else ">="} {lo:g}, got {number:g}')
    if hi is not None and number > hi:
        raise ConfigError(key, f'must be <= {hi:g}, got {number:g}')
    return number


def _int(value: Any, key: str, *, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(key, f'expected an integer, got {_type_name(value)}')
    value = int(value)
    if lo is not None and value < lo:
        raise ConfigError(key, f'must be >= {lo}, got {value}')
    if hi is not None and value > hi:
        raise ConfigError(key, f'must be <= {hi}, got {value}')
    return value


def _bool(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(key, f'expected true or false, got {_type_name(value)}')
    return value


def _str(value: Any, key: str, choices: Sequence[str] | None = None) -> str:
    if not isinstance(value, str):
        raise ConfigError(key, f'expected a string, got {_type_name(value)}')
    if choices is not None and value not in choices:
        raise ConfigError(key, f'unknown value {value!r}; expected one of {", ".join(choices)}')
    return value


def _list(value: Any, key: str, length: int | None = None, what: str = 'entries') -> list:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(key, f'expected a list, got {_type_name(value)}')
    if length is not None and len(value) != length:
        raise ConfigError(key, f'expected {length} {what}, got {len(value)}')
    return list(value)


def _vector(value: Any, key: str, length: int | None = None) -> np.ndarray:
    items = _list(value, key, length, 'numbers')
    return np.array([_float(v, _key(key, k)) for k, v in enumerate(items)], dtype=float)


def _matrix(value: Any, key: str, rows: int | None = None, cols: int | None = None,
            symbol: str = '') -> np.ndarray:
    """Read a list of rows; shape errors name the expected shape."""
    r = '?' if rows is None else str(rows)
    c = '?' if cols is None else str(cols)
    label = f' {symbol}' if symbol else ''
    want = f'expected a {r}x{c} matrix{label} (a list of {r} rows of {c} numbers)'
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(key, f'{want}, got {_type_name(value)}')
    if rows is not None and len(value) != rows:
        raise ConfigError(key, f'{want}, got {len(value)} rows')
    out = []
    width = cols
    for i, row in enumerate(value):
        if not isinstance(row, (list, tuple)):
            raise ConfigError(_key(key, i), f'{want}; row is {_type_name(row)}')
        if width is None:
            width = len(row)
            c = str(width)
            want = f'expected a {r}x{c} matrix{label} (a list of {r} rows of {c} numbers)'
        if len(row) != width or width == 0:
            raise ConfigError(_key(key, i), f'{want}; row has {len(row)} numbers')
        out.append([_float(v, f'{_key(key, i)}[{j + 1}]') for j, v in enumerate(row)])
    return np.array(out, dtype=float)


def _grid(duration: float, step: float) -> np.ndarray:
    count = int(math.floor(duration / step + 1e-9))
    grid = np.arange(count + 1, dtype=float) * step
    if duration - grid[-1] > 1e-9:
        grid = np.append(grid, duration)
    return grid


def _expr_error(key: str, exc: Exception) -> ConfigError:
    return ConfigError(key, str(exc))


def _time_vector(sources: Any, key: str, size: int,
                 constants: Mapping[str, float]) -> VectorFunction:
    items = _list(sources, key, size, 'expressions')
    for k, src in enumerate(items):
        if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
            raise ConfigError(_key(key, k),
                              f'expected an expression or a number, got {_type_name(src)}')
    try:
        return VectorFunction(items, constants)
    except ExprError as exc:
        # VectorFunction prefixes 'component k: '; point the key at the component.
        text = str(exc)
        if text.startswith('component '):
            num, _, rest = text[len('component '):].partition(': ')
            if num.isdigit():
                raise ConfigError(f'{key}[{num}]', rest) from None
        raise _expr_error(key, exc) from None


def _per_agent_vectors(value: Any, key: str, n_agents: int, size: int,
                       constants: Sequence[Mapping[str, float]]) -> list[VectorFunction]:
    """Read one shared list of ``size`` expressions or one list per agent."""
    items = _list(value, key)
    if items and all(isinstance(v, (list, tuple)) for v in items):
        _list(value, key, n_agents, 'per-agent lists (one per agent)')
        return [_time_vector(items[i], _key(key, i), size, constants[i])
                for i in range(n_agents)]
    return [_time_vector(items, key, size, constants[i]) for i in range(n_agents)]


def _check_finite_on(fn: VectorFunction, grid: np.ndarray, key: str, what: str) -> None:
    for t in grid:
        try:
            val = fn(float(t))
        except ExprError as exc:
            raise ConfigError(key, f'{what}: {exc}') from None
        if not np.all(np.isfinite(val)):
            raise ConfigError(key, f'{what} is not finite at t={t:.2f} s: {val.tolist()}')


def _check_finite_matrix(fn: TimeMatrix, grid: np.ndarray, key: str) -> None:
    for t in grid:
        try:
            val = fn(float(t))
        except ExprError as exc:
            raise ConfigError(key, str(exc)) from None
        if not np.all(np.isfinite(val)):
            i, j = np.argwhere(~np.isfinite(val))[0]
            raise ConfigError(f'{key}[{i + 1}][{j + 1}]', f'not finite at t={t:.2f} s')
        if fn.is_constant:
            return


# ------------------------------------------------------------------------ sections
def _read_agents(data: Any, key: str, full_rank_B: bool = True
                 ) -> tuple[int, AgentModel, np.ndarray, Any]:
    """
    Read ``agents``; ``full_rank_B`` requires seed 000's Assumption A2.

    Seed 004 needs only its matching condition rank(B, F) = rank(B) (Assumption 2.1(2),
    checked by the UIO): its Case 1 has rank B = 3 < m = 4 (notes 5.1.6).
    """
    sec = _mapping(data, key, ('count', 'model', 'initial_states', 'disturbance'),
                   ('count', 'model', 'initial_states'))
    n_agents = _int(sec['count'], _key(key, 'count'), lo=1)
    mkey = _key(key, 'model')
    model = _mapping(sec['model'], mkey, ('A', 'B', 'C', 'Cy', 'delta_A', 'uncertainty'),
                     ('A', 'B'))
    A = _matrix(model['A'], _key(mkey, 'A'), symbol='A')
    n = A.shape[0]
    if A.shape != (n, n):
        raise ConfigError(_key(mkey, 'A'), f'A must be square, got {A.shape[0]}x{A.shape[1]}')
    B = _matrix(model['B'], _key(mkey, 'B'), rows=n, symbol='B (n x q, n from A)')
    if full_rank_B and np.linalg.matrix_rank(B) < B.shape[1]:
        raise ConfigError(_key(mkey, 'B'), 'B must have full column rank (seed 000, '
                          'Assumption A2)')
    C = (_matrix(model['C'], _key(mkey, 'C'), rows=n, symbol='C (n x nw)')
         if 'C' in model else np.eye(n))
    Cy = (_matrix(model['Cy'], _key(mkey, 'Cy'), cols=n, symbol='Cy (p x n)')
          if 'Cy' in model else np.eye(n))
    x0 = _matrix(sec['initial_states'], _key(key, 'initial_states'), rows=n_agents, cols=n,
                 symbol=f'(N={n_agents} agents x n={n} states)')
    delta_A = (_time_matrix(model['delta_A'], _key(mkey, 'delta_A'), n)
               if model.get('delta_A') is not None else None)
    E = G_a = None
    if model.get('uncertainty') is not None:
        ukey = _key(mkey, 'uncertainty')
        unc = _mapping(model['uncertainty'], ukey, ('E', 'G_a'), ('E', 'G_a'))
        E = _frozen(_matrix(unc['E'], _key(ukey, 'E'), rows=n, symbol='E (n x k)'))
        G_a = _frozen(_matrix(unc['G_a'], _key(ukey, 'G_a'), cols=n, symbol='G_a (l x n)'))
    return n_agents, AgentModel(_frozen(A), _frozen(B), _frozen(C), _frozen(Cy), delta_A,
                                E, G_a), _frozen(x0), sec.get('disturbance')


def _time_matrix(value: Any, key: str, n: int) -> TimeMatrix:
    """Read an ``n x n`` matrix of expressions in ``t`` (or numbers)."""
    want = f'expected a {n}x{n} matrix of expressions in t or numbers (a list of {n} rows)'
    rows = _list(value, key)
    if len(rows) != n:
        raise ConfigError(key, f'{want}, got {len(rows)} rows')
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)) or len(row) != n:
            got = f'{len(row)} entries' if isinstance(row, (list, tuple)) else _type_name(row)
            raise ConfigError(_key(key, i), f'{want}; row has {got}')
        for j, src in enumerate(row):
            if isinstance(src, bool) or not isinstance(src, (str, numbers.Real)):
                raise ConfigError(f'{_key(key, i)}[{j + 1}]', 'expected an expression in t '
                                  f'or a number, got {_type_name(src)}')
    try:
        return TimeMatrix(rows)
    except ExprError as exc:
        text = str(exc)
        if text.startswith('['):
            where, _, rest = text.partition(': ')
            raise ConfigError(f'{key}{where}', rest) from None
        raise _expr_error(key, exc) from None


def uncertainty_report(model: AgentModel, grid: np.ndarray) -> dict | None:
    """
    Check the simulated ``Delta A(t)`` against the design bound of seed 000, Sec. 2.

    The design describes the uncertainty as ``Delta A(t) = E F(t) G_a`` with
    ``F^T(t) F(t) <= I``, i.e. ``||F(t)||_2 <= 1``. At every grid time the check asks
    whether such an ``F`` exists. General case (any shapes, ``E`` or ``G_a`` singular):
    ``E F G_a = Delta A`` is solvable iff ``Delta A`` lies in the ranges,
    ``E E^+ Delta A G_a^+ G_a = Delta A`` (``^+``: Moore-Penrose pseudo-inverse), and
    then the smallest spectral norm of a solution is ``||E^+ Delta A G_a^+||_2`` (in
    bases adapted to the row space of ``E`` and the column space of ``G_a`` only one
    block of ``F`` is determined; the others are free and best set to zero, Parrott).
    For invertible ``E`` and ``G_a`` this is ``||E^-1 Delta A G_a^-1||_2 <= 1``.

    Parameters
    ----------
    model : AgentModel
        The model with ``delta_A`` and/or ``E``, ``G_a``.
    grid : numpy.ndarray
        Times (s) at which ``Delta A`` is checked (the run grid ``0, dt, ..., duration``).

    Returns
    -------
    dict or None
        None if the model has neither ``delta_A`` nor ``E``/``G_a``. Otherwise
        ``within_bound`` (bool), ``test`` (the condition checked), ``grid_points``,
        ``grid_step``, ``max_F_norm`` (largest minimal ``||F||_2``) and
        ``max_F_norm_t``, ``violations`` (grid points outside the bound),
        ``first_violation_t``, ``max_range_residual``, ``max_delta_A_norm``
        (``max ||Delta A(t)||_2``), ``design_bound_norm`` (``||E||_2 ||G_a||_2``, the
        largest ``||Delta A||_2`` the description can produce) and ``note``.

    """
    if model.delta_A is None and model.E is None:
        return None
    grid = np.asarray(grid, dtype=float)
    step = float(grid[1] - grid[0]) if grid.size > 1 else 0.0
    n = model.n
    if model.delta_A is None or model.delta_A.is_constant:
        values = np.zeros((1, n, n)) if model.delta_A is None else model.delta_A(0.0)[None]
        times = grid[:1]
    else:
        values = np.array([model.delta_A(float(t)) for t in grid])
        times = grid
    norms = np.linalg.norm(values, 2, axis=(1, 2)) if values.size else np.zeros(1)
    report: dict[str, Any] = {
        'grid_points': int(grid.size), 'grid_step': step,
        'max_delta_A_norm': float(norms.max()),
    }
    if model.E is None:
        # No design description: the design assumes Delta A = 0 (E = 0, seed 000 Ex. 1-2).
        bad = norms > UNCERTAINTY_SLACK
        report.update({
            'test': 'no agents.model.uncertainty: the design assumes Delta A = 0',
            'within_bound': not bool(bad.any()), 'max_F_norm': None, 'max_F_norm_t': None,
            'violations': int(bad.sum()) if times.size > 1 else int(bad.any()) * grid.size,
            'first_violation_t': float(times[np.argmax(bad)]) if bad.any() else None,
            'max_range_residual': None, 'design_bound_norm': 0.0,
            'note': 'simulated Delta A(t) without a design description'})
        return report
    E, G = model.E, model.G_a
    invertible = (E.shape[0] == E.shape[1] and G.shape[0] == G.shape[1]
                  and np.linalg.matrix_rank(E) == E.shape[0]
                  and np.linalg.matrix_rank(G) == G.shape[0])
    E_pinv, G_pinv = np.linalg.pinv(E), np.linalg.pinv(G)
    F = E_pinv @ values @ G_pinv
    f_norms = np.linalg.norm(F, 2, axis=(1, 2))
    residual = np.abs(E @ F @ G - values).max(axis=(1, 2))
    scale = np.maximum(1.0, np.abs(values).max(axis=(1, 2)))
    bad = (f_norms > 1.0 + UNCERTAINTY_SLACK) | (residual > UNCERTAINTY_SLACK * scale)
    worst = int(np.argmax(f_norms))
    count = int(bad.sum()) if times.size > 1 else int(bad.any()) * grid.size
    report.update({
        'test': ('||E^-1 Delta A(t) G_a^-1||_2 <= 1' if invertible else
                 'E E^+ Delta A G_a^+ G_a = Delta A and ||E^+ Delta A(t) G_a^+||_2 <= 1'),
        'within_bound': not bool(bad.any()),
        'max_F_norm': float(f_norms[worst]),
        'max_F_norm_t': float(times[worst]),
        'violations': count,
        'first_violation_t': float(times[np.argmax(bad)]) if bad.any() else None,
        'max_range_residual': float(residual.max()),
        'design_bound_norm': float(np.linalg.norm(E, 2) * np.linalg.norm(G, 2)),
        'note': ('simulated Delta A = 0' if model.delta_A is None else
                 'reported, not an error: the simulated Delta A(t) may exceed the design '
                 'bound (seed 000, Example 3 does)'),
    })
    return report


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


def _read_formation(data: Any, key: str, model: AgentModel, n_agents: int,
                    grid: np.ndarray, regulate: bool = False
                    ) -> tuple[list[VectorFunction], VectorFunction]:
    """
    Read ``formation``; ``regulate`` (seed 004) requires zero offsets and reference.

    Seed 004's controllers regulate every agent to the origin (no formation, no leader):
    a nonzero ``h_i`` or ``r`` would be silently ignored, so it is an error instead.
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
    # Seed 000, Eq. (15): B~ (h' + r' - A (h + r)) = 0 for every agent, checked on a grid.
    _check_finite_on(reference, grid, rkey, 'reference')
    for i, h in enumerate(offsets):
        _check_finite_on(h, grid, okey, f'offset of agent {i + 1}')
    if regulate:
        for t in grid:
            if np.any(reference(float(t)) != 0.0):
                raise ConfigError(rkey, f'must be 0 for seed 004 controllers (they regulate '
                                  f'to the origin); nonzero at t={t:.2f} s')
            for i, h in enumerate(offsets):
                if np.any(h(float(t)) != 0.0):
                    raise ConfigError(okey, f'must be 0 for seed 004 controllers (they '
                                      f'regulate to the origin); agent {i + 1} nonzero at '
                                      f't={t:.2f} s')
        return offsets, reference
    for t in grid:
        t = float(t)
        r, rd = reference(t), reference.derivative(t)
        hs = np.array([h(t) for h in offsets])
        hds = np.array([h.derivative(t) for h in offsets])
        if feasibility_residual(model.A, model.B, hs, hds, r, rd) <= tol:
            continue
        for i in range(n_agents):
            res = feasibility_residual(model.A, model.B, hs[i], hds[i], r, rd)
            if res > tol:
                raise ConfigError(
                    okey, f'infeasible formation for agent {i + 1} at t={t:.2f} s: '
                    f'Eq. (15) residual {res:.3g} > {tol:g} '
                    "(h and r must satisfy B~(h'+r'-A(h+r)) = 0)")
    return offsets, reference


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


def _param_value(value: Any, key: str) -> Any:
    """Return numbers (and numeric strings) as checked floats, anything else unchanged."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, str)):
        return value
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return value
    return _float(value, key)


def _resolve(rel: Any, key: str, base_dir: Path) -> Path:
    """Return the path ``rel`` (a non-empty string) relative to ``base_dir``."""
    rel = _str(rel, key)
    if not rel.strip():
        raise ConfigError(key, 'expected a file path, got an empty string')
    path = Path(rel).expanduser()
    return path if path.is_absolute() else base_dir / path


def _read_seed004_file(value: Any, key: str, base_dir: Path) -> tuple[dict, dict]:
    """Read a seed 004 gains file named at ``key``; return (gains, {'file', 'meta'})."""
    path = _resolve(value, key, base_dir)
    try:
        gains, meta = read_seed004_gains(path)
    except OSError as exc:
        raise ConfigError(key, f'cannot read gains file {path}: '
                          f'{exc.strerror or exc}') from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(key, f'gains file {path}: {exc}') from None
    return gains, {'file': str(path), 'meta': meta}


def _read_observer(data: Any, key: str, model: AgentModel, dt: float,
                   base_dir: Path = Path('.')) -> ObserverConfig:
    if data is None:
        data = {'type': 'none'}
    if not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {_type_name(data)}')
    if 'type' not in data:
        raise ConfigError(_key(key, 'type'), 'missing required key')
    kind = _str(data['type'], _key(key, 'type'))
    compensate = _bool(data.get('compensate', kind != 'none'), _key(key, 'compensate'))
    params = {}
    for name, value in data.items():
        if name in ('type', 'compensate', 'file'):
            continue
        if not isinstance(name, str):
            raise ConfigError(_key(key, str(name)), 'keys must be strings')
        params[name] = _param_value(value, _key(key, name))
    gains_file = None
    error_key = key
    if 'file' in data:
        # Seed 004 gains file (core/gains_file.py): the UIO's H and J1, design 'given'.
        fkey = error_key = _key(key, 'file')
        if kind != 'uio':
            raise ConfigError(fkey, f"only for observer type 'uio', not {kind!r}")
        for name in ('H', 'J1'):
            if name in params:
                raise ConfigError(_key(key, name), 'give H and J1 in observer.file or here, '
                                  'not both')
        if params.get('design', 'given') != 'given':
            raise ConfigError(_key(key, 'design'), "must be 'given' (or absent) with "
                              'observer.file')
        gains, gains_file = _read_seed004_file(data['file'], fkey, base_dir)
        missing = [name for name in ('H', 'J1') if name not in gains]
        if missing:
            raise ConfigError(fkey, f'gains file {gains_file["file"]} has no {missing[0]} '
                              '(the UIO needs H and J1)')
        params.update(design='given', H=gains['H'].tolist(), J1=gains['J1'].tolist())
    if kind == 'uio' and params.get('design') == 'paper':
        # Checked before the observer's own keys: an old paper section names the fix.
        from ft_formation.core.uio import PAPER_DESIGN_OFFLINE
        raise ConfigError(_key(key, 'design'), PAPER_DESIGN_OFFLINE)
    try:
        make_observer(kind, model.A, model.B, model.Cy, dt, **params)
    except (GainError, ValueError, TypeError) as exc:
        raise ConfigError(error_key, ' '.join(str(exc).split())) from None
    return ObserverConfig(kind, params, compensate, gains_file)


def _gain_list(value: Any, key: str, q: int, n: int, s: int) -> list[np.ndarray]:
    items = _list(value, key)
    if items and all(isinstance(r, (list, tuple)) and r and
                     all(isinstance(c, (list, tuple)) for c in r) for r in items):
        _list(value, key, s, f'gain matrices (one per mode, s={s})')
        return [_matrix(items[m], _key(key, m), rows=q, cols=n, symbol='(q x n)')
                for m in range(s)]
    mat = _matrix(value, key, rows=q, cols=n, symbol='(q x n)')
    return [mat.copy() for _ in range(s)]


def _read_gains_file(spec: Mapping, key: str, model: AgentModel, s: int,
                     base_dir: Path) -> tuple[list, list, dict]:
    """Read ``controller.gains: {file: PATH}`` (PATH relative to ``base_dir``)."""
    fkey = _key(key, 'file')
    rel = _str(spec['file'], fkey)
    if not rel.strip():
        raise ConfigError(fkey, 'expected a file path, got an empty string')
    path = Path(rel).expanduser()
    if not path.is_absolute():
        path = base_dir / path
    try:
        K1s, K2s, meta = read_gains(path)
    except OSError as exc:
        raise ConfigError(fkey, f'cannot read gains file {path}: '
                          f'{exc.strerror or exc}') from None
    except (ValueError, TypeError, yaml.YAMLError) as exc:
        raise ConfigError(fkey, f'gains file {path}: {exc}') from None
    if len(K1s) != s:
        raise ConfigError(fkey, f'gains file {path} has {len(K1s)} modes, the scenario has '
                          f'{s} graph modes')
    for m, (k1, k2) in enumerate(zip(K1s, K2s)):
        for name, k in (('K1', k1), ('K2', k2)):
            if k.shape != (model.q, model.n):
                raise ConfigError(fkey, f'gains file {path}: modes[{m + 1}].{name} must be '
                                  f'{model.q}x{model.n} (q x n), got {k.shape[0]}x{k.shape[1]}')
    return K1s, K2s, {'file': str(path), **meta}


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


def _float_per_agent(value: Any, key: str, n_agents: int, *, positive: bool
                     ) -> tuple[float, ...]:
    """Read one number or a list of ``n_agents`` numbers (> 0 if ``positive``)."""
    bound = {'lo': 0.0, 'lo_open': True} if positive else {}
    if isinstance(value, (list, tuple)):
        items = _list(value, key, n_agents, 'numbers (one per agent)')
        return tuple(_float(v, _key(key, k), **bound) for k, v in enumerate(items))
    return (_float(value, key, **bound),) * n_agents


_SEED004_GAINS = {'seed004_constant': ('Kx', 'Kg'), 'seed004_adaptive': ('Kx', 'Ld', 'Xi'),
                  'seed004_decentralised': ('Kx',)}
_SEED004_KEYS = {'seed004_constant': ('type', 'g', 'gains'),
                 'seed004_adaptive': ('type', 'tau', 'd0', 'gains'),
                 'seed004_decentralised': ('type', 'gains')}


def _read_seed004_controller(sec: dict, key: str, kind: str, model: AgentModel,
                             graphs: list[Graph], observer: ObserverConfig, n_agents: int,
                             base_dir: Path) -> ControllerConfig:
    """Read a seed 004 controller (Eq. (12), Eqs. (21)-(22) or ref. [15]'s baseline)."""
    _mapping(sec, key, _SEED004_KEYS[kind], ('gains',))
    if observer.kind != 'uio':
        raise ConfigError('observer.type', f'controller {kind} needs the UIO of seed 004 '
                          f'(observer.type: uio), got {observer.kind!r}')
    for m, graph in enumerate(graphs):
        adj = graph.adjacency
        if not np.allclose(adj, adj.T, rtol=0.0, atol=1e-12):
            i, j = np.argwhere(np.abs(adj - adj.T) > 1e-12)[0]
            raise ConfigError(f'graphs.modes[{m + 1}]', f'seed 004 needs an undirected graph '
                              f'(symmetric adjacency, Sec. II): a_{i + 1}{j + 1} = '
                              f'{adj[i, j]:g} but a_{j + 1}{i + 1} = {adj[j, i]:g}')
    gkey = _key(key, 'gains')
    needed = _SEED004_GAINS[kind]
    gains = sec['gains']
    gains_file = None
    if isinstance(gains, Mapping) and 'file' in gains:
        spec = _mapping(gains, gkey, ('file',), ('file',))
        fkey = _key(gkey, 'file')
        values, gains_file = _read_seed004_file(spec['file'], fkey, base_dir)
        for name in needed:
            if name not in values:
                raise ConfigError(fkey, f'gains file {gains_file["file"]} has no {name} '
                                  f'(needed by {kind})')
        raw = {name: values[name].tolist() for name in needed}
        where = {name: fkey for name in needed}
        source = 'file'
    else:
        spec = _mapping(gains, gkey, needed + ('file',), needed)
        raw = {name: spec[name] for name in needed}
        where = {name: _key(gkey, name) for name in needed}
        source = 'scenario'
    m_in, n, p = model.q, model.n, model.p
    shapes = {'Kx': (m_in, n, 'm x n'), 'Kg': (m_in, p, 'm x p'), 'Ld': (m_in, p, 'm x p'),
              'Xi': (p, p, 'p x p')}
    mats = {}
    for name in needed:
        rows, cols, sym = shapes[name]
        try:
            mats[name] = _matrix(raw[name], where[name], rows=rows, cols=cols,
                                 symbol=f'{name} ({sym})')
        except ConfigError as exc:
            if where[name] == _key(gkey, name):
                raise
            raise ConfigError(where[name], f'{name}: {exc.message}') from None
    g, tau, d0 = 0.0, (), ()
    weights: Any = 1.0
    if kind == 'seed004_constant':
        g = _float(sec.get('g', 1.0), _key(key, 'g'), lo=0.0, lo_open=True)
        weights = g
    elif kind == 'seed004_adaptive':
        tau = _float_per_agent(sec.get('tau', 1.0), _key(key, 'tau'), n_agents, positive=True)
        d0 = _float_per_agent(sec.get('d0', 1.0), _key(key, 'd0'), n_agents, positive=False)
        weights = np.array(d0)
    kc = mats.get('Kg', mats.get('Ld'))
    # Gains are never trusted (DESIGN.md): the delay-free closed loop of Eq. (14) / (24)
    # per mode, reported; not Hurwitz is a warning, since the printed gains must run.
    report = closed_loop_report(model.A, model.B, model.Cy, mats['Kx'],
                                [g_.laplacian() for g_ in graphs], kc, weights)
    report['coupling_weights'] = np.broadcast_to(np.asarray(weights, float),
                                                 (n_agents,)).tolist()
    if not report['hurwitz']:
        worst = max(mo['max_real'] for mo in report['modes'])
        warnings.warn(f'{key}: the closed loop of {kind} is not Hurwitz (largest real part '
                      f'{worst:.4g}; delay-free, x_hat = x, no interaction)', stacklevel=2)
    return ControllerConfig(
        kind, [], [], source, report, True, gains_file,
        Kx=_frozen(mats['Kx']), Kc=None if kc is None else _frozen(kc),
        Xi=_frozen(mats['Xi']) if 'Xi' in mats else None, g=g, tau=tau, d0=d0)


def _controller_kind(data: Any, key: str) -> str:
    """Return ``controller.type`` (validated), read before the rest of the scenario."""
    if data is None:
        return 'seed000'
    if not isinstance(data, Mapping):
        raise ConfigError(key, f'expected a mapping, got {_type_name(data)}')
    return _str(data.get('type', 'seed000'), _key(key, 'type'), CONTROLLER_KINDS)


def _read_controller(data: Any, key: str, model: AgentModel, graphs: list[Graph],
                     vertices: list, base_dir: Path = Path('.'),
                     observer: ObserverConfig | None = None) -> ControllerConfig:
    kind = _controller_kind(data, key)
    if kind in SEED004_KINDS:
        return _read_seed004_controller(dict(data), key, kind, model, graphs, observer,
                                        len(graphs[0].adjacency), base_dir)
    sec = _mapping(data if data is not None else {}, key,
                   ('type', 'fault_on_feedforward', 'gains'))
    kind = _str(sec.get('type', 'seed000'), _key(key, 'type'), ('seed000',))
    ff = _bool(sec.get('fault_on_feedforward', True), _key(key, 'fault_on_feedforward'))
    gkey = _key(key, 'gains')
    gains = sec.get('gains', {'design': 'default'})
    laps = [g.laplacian() for g in graphs]
    s = len(graphs)
    check_key, gains_file = gkey, None
    if isinstance(gains, Mapping) and 'file' in gains:
        spec = _mapping(gains, gkey, ('file',), ('file',))
        K1s, K2s, gains_file = _read_gains_file(spec, gkey, model, s, base_dir)
        source = 'file'
        check_key = _key(gkey, 'file')
    elif isinstance(gains, Mapping) and 'design' in gains:
        spec = _mapping(gains, gkey, ('design', 'q_weight', 'r_weight', 'coupling'))
        _str(spec['design'], _key(gkey, 'design'), ('default',))
        options: dict[str, Any] = {}
        for name in ('q_weight', 'r_weight'):
            if name in spec:
                options[name] = _float(spec[name], _key(gkey, name), lo=0.0, lo_open=True)
        if 'coupling' in spec:
            ckey = _key(gkey, 'coupling')
            options['coupling'] = (_vector(spec['coupling'], ckey, s)
                                   if isinstance(spec['coupling'], (list, tuple))
                                   else _float(spec['coupling'], ckey, lo=0.0))
        source = 'default_design'
        try:
            K1s, K2s = design_default_gains(model.A, model.B, laps, effectiveness=vertices,
                                            **options)
        except ValueError as exc:
            raise ConfigError(gkey, ' '.join(str(exc).split())) from None
    else:
        spec = _mapping(gains, gkey, ('K1', 'K2', 'file'), ('K1', 'K2'))
        K1s = _gain_list(spec['K1'], _key(gkey, 'K1'), model.q, model.n, s)
        K2s = _gain_list(spec['K2'], _key(gkey, 'K2'), model.q, model.n, s)
        source = 'scenario'
    # Gains are never trusted (DESIGN.md): always check, designed or given.
    try:
        report = check_gains(model.A, model.B, K1s, K2s, laps, vertices)
    except ValueError as exc:
        raise ConfigError(check_key, ' '.join(str(exc).split())) from None
    report = dict(report)
    report['effectiveness_vertices'] = [v if np.ndim(v) == 0 else np.asarray(v).tolist()
                                        for v in vertices]
    return ControllerConfig(kind, [_frozen(k) for k in K1s], [_frozen(k) for k in K2s],
                            source, report, ff, gains_file)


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
    seed004 = _controller_kind(top.get('controller'), 'controller') in SEED004_KINDS
    n_agents, model, x0, dist_spec = _read_agents(top['agents'], 'agents',
                                                  full_rank_B=not seed004)
    run_grid = _grid(duration, dt)
    if model.delta_A is not None:
        _check_finite_matrix(model.delta_A, run_grid, 'agents.model.delta_A')
    unc_report = uncertainty_report(model, run_grid)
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
    offsets, reference = _read_formation(top['formation'], 'formation', model, n_agents,
                                         check_grid, regulate=seed004)
    graphs = _read_graphs(top['graphs'], 'graphs', n_agents)
    law, initial_mode = _read_switching(top.get('switching'), 'switching', len(graphs))
    link = _read_links(top.get('links'), 'links', duration, dt)
    faults, built = _read_faults(top.get('faults'), 'faults', n_agents, model.q, seed,
                                 check_grid)
    base_dir = Path(file).parent if file else Path('.')
    observer = _read_observer(top.get('observer'), 'observer', model, dt, base_dir)
    vertices = _effectiveness_vertices(built, n_agents, model.q, check_grid)
    controller = _read_controller(top.get('controller'), 'controller', model, graphs,
                                  vertices, base_dir, observer)
    interaction, interaction_rep = _read_interaction(top.get('interaction'), 'interaction',
                                                     n_agents, model.n, seed)
    return Scenario(
        name=name, file=str(file) if file else '', description=description,
        duration=duration, rate=rate, dt=dt, seed=seed, n_agents=n_agents, model=model,
        x0=x0, offsets=offsets, reference=reference, disturbance=disturbance,
        graphs=graphs, switching=law, initial_mode=initial_mode, link=link, faults=faults,
        observer=observer, controller=controller, raw=dict(data),
        uncertainty_report=unc_report, design=copy.deepcopy(dict(design)),
        interaction=interaction, interaction_report=interaction_rep)
