"""
Actuator faults per channel and the failure-distribution model.

An agent with ``q`` actuator channels applies ``u^F = F(u, t)`` channel by channel. The
faults of one channel are applied in list order, each only on its window
``start <= t < end`` (``end = None``: forever):

* :class:`LossOfEffectiveness` ``u^F = rho(t) u``, ``rho`` a number or an expression in
  ``t`` (seed 000, Sec. 2.3: ``u_i^F = F_i u_i`` with ``F_i = diag{rho_i1..rho_iq}``);
* :class:`Bias` ``u^F = u + b(t)`` (extension);
* :class:`LockInPlace` ``u^F = value`` or the command at onset (extension);
* :class:`Float` ``u^F = 0``, an outage (extension; seed 000 excludes ``rho = 0``);
* :class:`FailureDistribution`, seed 000, Eqs. (4)-(5): ``rho`` redrawn every
  ``redraw_period`` seconds from the serious/minor branches with a Bernoulli selector;
* :class:`FailureMatrixEntry` ``u^F = (1 - rho(t)) u``, ``rho`` the entry of a failure
  matrix ``P = diag(rho)`` (0 healthy, 1 outage; seed 002, Sec. 3.2.1), a number or an
  expression in ``t``, refused when it leaves ``[0, 1]``.

What an agent is told of its faults can also be read as the known loss of effect per
channel (:meth:`ActuatorFaults.known_loss`, ``rho`` of a failure matrix): what a
fault-aware allocator weights by.

User-facing agent and channel numbers are 1-based (:func:`fault_from_spec`, ``to_spec``
and the live commands of ``core/fault_commands.py``); constructors and
:class:`ActuatorFaults` take 0-based indices.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence
import warnings

from ft_formation.core.channel import counter_uniforms
from ft_formation.core.expr import TimeFunction
import numpy as np


__all__ = [
    'ActuatorFaults', 'Bias', 'ChannelFault', 'FailureDistribution', 'FaultSpecError',
    'FailureMatrixEntry', 'Float', 'LockInPlace', 'LossOfEffectiveness', 'fault_from_spec',
]

#: Domain tag of the failure-distribution streams in ``counter_uniforms``.
DOMAIN_FAULT = 0x46415554

FAULT_TYPES = ('loe', 'bias', 'lock', 'float', 'failure_distribution', 'failure')
#: Horizon (s after ``start``) and step on which a ``failure`` expression without ``end``
#: is checked to stay in ``[0, 1]`` when it is built (a scenario checks its whole run).
FAILURE_CHECK_HORIZON = 60.0
FAILURE_CHECK_STEP = 0.05
_COMMON_KEYS = ('agent', 'channel', 'type', 'start', 'end')
_TYPE_KEYS = {
    'loe': ('value',),
    'bias': ('value',),
    'lock': ('value',),
    'float': (),
    'failure_distribution': ('rho_min', 'rho_tilde', 'rho_max', 'serious_prob',
                             'redraw_period', 'seed'),
    'failure': ('value',),
}
_REQUIRED = {
    'loe': ('value',),
    'bias': ('value',),
    'lock': (),
    'float': (),
    'failure_distribution': ('rho_min', 'rho_tilde', 'rho_max', 'serious_prob',
                             'redraw_period'),
    'failure': ('value',),
}


class FaultSpecError(ValueError):
    """
    A fault specification or command that cannot be used.

    Parameters
    ----------
    key : str
        The offending key (or token).
    message : str
        The reason.

    """

    def __init__(self, key: str, message: str):
        """Validate and store the parameters (see the class docstring)."""
        self.key = key
        self.message = message
        # One line whatever the key (a raw command word may hold a quoted newline).
        super().__init__(' '.join(f'{key}: {message}'.split()))


def _number(key: str, value) -> float:
    if isinstance(value, bool):
        raise FaultSpecError(key, f'must be a number, got {value!r}')
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise FaultSpecError(key, f'must be a number, got {value!r}') from None
    if not math.isfinite(out):
        raise FaultSpecError(key, f'must be finite, got {value!r}')
    return out


def _nonneg_int(key: str, value) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise FaultSpecError(key, f'must be a non-negative integer, got {value!r}')
    if value < 0:
        raise FaultSpecError(key, f'must be a non-negative integer, got {value!r}')
    return int(value)


def _signal(key: str, value) -> tuple[float | str, TimeFunction]:
    """Return (spec value, TimeFunction) for a number or an expression string."""
    if isinstance(value, str):
        try:
            fn = TimeFunction(value)
        except ValueError as exc:
            raise FaultSpecError(key, f'bad expression: {exc}') from None
        if fn.is_constant:
            _number(key, fn(0.0))
        return value, fn
    number = _number(key, value)
    return number, TimeFunction(number)


class ChannelFault:
    """
    Base class of a fault on one actuator channel.

    Parameters
    ----------
    start : float
        Onset time in seconds, ``>= 0``.
    end : float or None
        End time (exclusive), ``> start``; None means forever.

    Attributes
    ----------
    kind : str
        The ``type`` key of the spec (``loe``, ``bias``, ``lock``, ``float``,
        ``failure_distribution``).
    agent, channel : int or None
        0-based location when known (set by :func:`fault_from_spec`, by
        :class:`ActuatorFaults` for the channel); written 1-based by :meth:`to_spec`.

    """

    kind = ''

    def __init__(self, start: float = 0.0, end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        self.start = _number('start', start)
        if self.start < 0.0:
            raise FaultSpecError('start', f'must be >= 0, got {start!r}')
        if end is not None:
            end = _number('end', end)
            if end <= self.start:
                raise FaultSpecError('end', f'must be > start ({self.start!r}), got {end!r}')
        self.end = end
        self.agent: int | None = None
        self.channel: int | None = None

    def active(self, t: float) -> bool:
        """Return whether the fault acts at time ``t`` (``start <= t < end``)."""
        return self.start <= t and (self.end is None or t < self.end)

    def apply(self, u: float, t: float) -> float:
        """Return the faulty output for command ``u`` at ``t`` (``u`` when inactive)."""
        if not self.active(t):
            return u
        return self._apply(float(u), float(t))

    def _apply(self, u: float, t: float) -> float:
        raise NotImplementedError

    def known_loss(self, t: float) -> float:
        """
        Return the fraction of the command's effect this fault removes at ``t`` (0..1).

        0 for a fault that does not scale the command (bias, lock: no loss of
        effectiveness a weight could express) and outside the window.
        """
        return 0.0

    def _params(self) -> dict:
        return {}

    def to_spec(self) -> dict:
        """
        Return the spec dict that :func:`fault_from_spec` turns back into this fault.

        Returns
        -------
        dict
            ``type``, the type's keys, ``start``, ``end`` and, when known, 1-based
            ``agent`` and ``channel``.

        """
        spec: dict = {}
        if self.agent is not None:
            spec['agent'] = self.agent + 1
        if self.channel is not None:
            spec['channel'] = self.channel + 1
        spec['type'] = self.kind
        spec.update(self._params())
        spec['start'] = self.start
        spec['end'] = self.end
        return spec

    def _window(self) -> str:
        end = 'inf' if self.end is None else repr(self.end)
        return f'[{self.start!r}, {end})'

    def __repr__(self) -> str:
        """Return a readable description."""
        params = ', '.join(f'{k}={v!r}' for k, v in self._params().items())
        sep = ', ' if params else ''
        return f'{type(self).__name__}({params}{sep}window={self._window()})'


class LossOfEffectiveness(ChannelFault):
    """
    Scale the command by the effectiveness ``rho(t)`` (seed 000, Sec. 2.3).

    Parameters
    ----------
    rho : float or str
        Effectiveness in ``[0, 1]`` (1 = healthy), or an expression in ``t``. A constant
        outside ``[0, 1]`` raises ValueError. A time function that leaves ``[0, 1]`` at
        run time is clipped into it, with one RuntimeWarning per fault.
    start, end : float
        Window, see :class:`ChannelFault`.

    """

    kind = 'loe'

    def __init__(self, rho: float | str, start: float = 0.0, end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        super().__init__(start, end)
        self.value, self.rho = _signal('value', rho)
        if self.rho.is_constant:
            r = self.rho(0.0)
            if not 0.0 <= r <= 1.0:
                raise FaultSpecError('value', f'loe effectiveness must be in [0, 1], got {rho!r}')
        self._warned = False

    def effectiveness(self, t: float) -> float:
        """
        Return ``rho(t)`` clipped into ``[0, 1]`` (warn once per fault when clipping).

        Raises
        ------
        ValueError
            If the expression is not finite at ``t``.

        """
        r = float(self.rho(t))
        if not math.isfinite(r):
            raise ValueError(f'loe rho {self.value!r} is {r!r} at t={t!r}')
        if 0.0 <= r <= 1.0:
            return r
        if not self._warned:
            self._warned = True
            warnings.warn(f'loe rho {self.value!r} = {r!r} at t={t!r} leaves [0, 1]; '
                          f'clipped (agent={self.agent}, channel={self.channel}, warned once)',
                          RuntimeWarning, stacklevel=3)
        return min(max(r, 0.0), 1.0)

    def _apply(self, u: float, t: float) -> float:
        return self.effectiveness(t) * u

    def known_loss(self, t: float) -> float:
        """Return ``1 - rho(t)`` in the window, else 0."""
        return 1.0 - self.effectiveness(t) if self.active(t) else 0.0

    def _params(self) -> dict:
        return {'value': self.value}


class Bias(ChannelFault):
    """
    Add a bias ``b(t)`` to the command (extension).

    Parameters
    ----------
    value : float or str
        The bias, a number or an expression in ``t``.
    start, end : float
        Window, see :class:`ChannelFault`.

    """

    kind = 'bias'

    def __init__(self, value: float | str, start: float = 0.0, end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        super().__init__(start, end)
        self.value, self.bias = _signal('value', value)

    def _apply(self, u: float, t: float) -> float:
        b = float(self.bias(t))
        if not math.isfinite(b):
            raise ValueError(f'bias {self.value!r} is {b!r} at t={t!r}')
        return u + b

    def _params(self) -> dict:
        return {'value': self.value}


class LockInPlace(ChannelFault):
    """
    Freeze the actuator output (extension).

    Parameters
    ----------
    value : float or None
        The frozen output. None holds the command seen by the first :meth:`apply` call
        at which the fault is active (``t >= start``); :attr:`held` keeps it.
    start, end : float
        Window, see :class:`ChannelFault`.

    """

    kind = 'lock'

    def __init__(self, value: float | None = None, start: float = 0.0,
                 end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        super().__init__(start, end)
        if value is not None:
            if isinstance(value, str):
                spec, fn = _signal('value', value)
                if not fn.is_constant:
                    raise FaultSpecError('value', f'lock value must be constant, got {value!r}')
                value = spec
                self.held: float | None = fn(0.0)
            else:
                value = _number('value', value)
                self.held = value
        else:
            self.held = None
        self.value = value

    def _apply(self, u: float, t: float) -> float:
        if self.held is None:
            self.held = u
        return self.held

    def _params(self) -> dict:
        return {'value': self.value}


class Float(ChannelFault):
    """Outage: the actuator produces nothing, ``u^F = 0`` (extension; rho = 0)."""

    kind = 'float'

    def _apply(self, u: float, t: float) -> float:
        return 0.0

    def known_loss(self, t: float) -> float:
        """Return 1 (outage) in the window, else 0."""
        return 1.0 if self.active(t) else 0.0


class FailureDistribution(ChannelFault):
    """
    Random effectiveness with serious/minor branches, seed 000, Eqs. (4)-(5).

    At redraw index ``k = floor((t - start) / redraw_period)`` the selector
    ``xi(k) ~ Bernoulli(serious_prob)`` picks the branch and
    ``rho ~ U[rho_min, rho_tilde)`` if ``xi = 1`` (serious), else
    ``rho ~ U[rho_tilde, rho_max)`` (minor); the output is ``rho u`` (Eq. (6)). The paper
    never defines the index ``k`` (notes_000 Sec. 2); the redraw period is our choice.
    The two uniforms of draw ``k`` come from ``counter_uniforms`` keyed by
    ``(seed, agent, channel, k)``, so every process reproduces the same sequence.

    Parameters
    ----------
    rho_min, rho_tilde, rho_max : float
        ``0 < rho_min <= rho_tilde <= rho_max <= 1``.
    serious_prob : float
        ``xi~ = Prob{xi = 1}`` in ``[0, 1]``.
    redraw_period : float
        Seconds between redraws, ``> 0``.
    seed : int
        Non-negative run seed.
    agent, channel : int
        0-based location (part of the random key).
    start, end : float
        Window, see :class:`ChannelFault`.

    """

    kind = 'failure_distribution'

    def __init__(self, rho_min: float, rho_tilde: float, rho_max: float, serious_prob: float,
                 redraw_period: float, seed: int, agent: int, channel: int,
                 start: float = 0.0, end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        super().__init__(start, end)
        self.rho_min = _number('rho_min', rho_min)
        self.rho_tilde = _number('rho_tilde', rho_tilde)
        self.rho_max = _number('rho_max', rho_max)
        if not 0.0 < self.rho_min <= self.rho_tilde <= self.rho_max <= 1.0:
            raise FaultSpecError(
                'rho_min', 'need 0 < rho_min <= rho_tilde <= rho_max <= 1, got '
                f'{self.rho_min!r}, {self.rho_tilde!r}, {self.rho_max!r}')
        self.serious_prob = _number('serious_prob', serious_prob)
        if not 0.0 <= self.serious_prob <= 1.0:
            raise FaultSpecError('serious_prob', f'must be in [0, 1], got {serious_prob!r}')
        self.redraw_period = _number('redraw_period', redraw_period)
        if self.redraw_period <= 0.0:
            raise FaultSpecError('redraw_period', f'must be > 0, got {redraw_period!r}')
        self.seed = _nonneg_int('seed', seed)
        self.agent = _nonneg_int('agent', agent)
        self.channel = _nonneg_int('channel', channel)
        self._cache: tuple[int, bool, float] | None = None

    def index(self, t: float) -> int:
        """Return the redraw index ``k = floor((t - start) / redraw_period)``."""
        return math.floor((t - self.start) / self.redraw_period)

    def draw(self, k: int) -> tuple[bool, float]:
        """Return ``(xi, rho)`` of redraw ``k``; ``xi`` True is the serious branch."""
        k = int(k)
        if self._cache is not None and self._cache[0] == k:
            return self._cache[1], self._cache[2]
        if k < 0:
            raise ValueError(f'redraw index must be >= 0, got {k}')
        u_xi, u_rho = counter_uniforms(
            (DOMAIN_FAULT, self.seed, self.agent, self.channel, k), 2)
        xi = u_xi < self.serious_prob
        if xi:
            rho = self.rho_min + u_rho * (self.rho_tilde - self.rho_min)
        else:
            rho = self.rho_tilde + u_rho * (self.rho_max - self.rho_tilde)
        self._cache = (k, xi, rho)
        return xi, rho

    def effectiveness(self, t: float) -> float:
        """Return the drawn ``rho`` in force at ``t`` (``t >= start``)."""
        return self.draw(self.index(t))[1]

    def expected(self) -> float:
        """
        Return the expected effectiveness, seed 000 Eq. (5).

        ``E[rho] = serious_prob (rho_min + rho_tilde)/2 + (1 - serious_prob)
        (rho_tilde + rho_max)/2``. This equals Eq. (5), ``Y~ X + (I - Y~) X_bar``, with
        ``X`` and ``X_bar`` at the Remark 5 midpoints ``rho_0 = (rho_min + rho_tilde)/2``
        and ``rho_bar_0 = (rho_tilde + rho_max)/2``, Eq. (33): these midpoints are exactly
        the means of the two uniform branches, so the paper's nominal matrix
        ``Y~ X0 + (I - Y~) X_bar0`` (Eq. (39)) is the mean of this model. For seed 000,
        Ex. 2 (0.65, 0.8, 0.9, 0.3) it is 0.8125.
        """
        p = self.serious_prob
        return (p * (self.rho_min + self.rho_tilde) / 2.0
                + (1.0 - p) * (self.rho_tilde + self.rho_max) / 2.0)

    def _apply(self, u: float, t: float) -> float:
        return self.effectiveness(t) * u

    def known_loss(self, t: float) -> float:
        """Return ``1 - rho`` of the draw in force in the window, else 0."""
        return 1.0 - self.effectiveness(t) if self.active(t) else 0.0

    def _params(self) -> dict:
        return {'rho_min': self.rho_min, 'rho_tilde': self.rho_tilde, 'rho_max': self.rho_max,
                'serious_prob': self.serious_prob, 'redraw_period': self.redraw_period,
                'seed': self.seed}


class FailureMatrixEntry(ChannelFault):
    """
    One diagonal entry ``rho(t)`` of a failure matrix: ``u^F = (1 - rho(t)) u``.

    Seed 002, Sec. 3.2.1: ``P_i(t) = diag(rho_i1, ..., rho_im)``, ``rho = 0`` healthy,
    ``0 < rho < 1`` partial loss, ``rho = 1`` outage. The paper never writes how ``P``
    enters the plant (notes_002 Sec. 2.2); ``u_applied = (I - P) u`` is OUR reading.

    Parameters
    ----------
    rho : float or str
        A number or an expression in ``t`` (scenario time). It must lie in ``[0, 1]``:
        a constant is checked at once, an expression on ``start + k * 0.05 s`` up to
        ``end`` (or ``start + 60 s`` without one); a value outside (or not finite)
        raises :class:`FaultSpecError` with the time. A scenario checks its whole run
        (``core/scenario/faults.py``). Should an expression leave ``[0, 1]`` later than
        that it is clipped into it, with one RuntimeWarning per fault.
    start, end : float
        Window, see :class:`ChannelFault`.

    """

    kind = 'failure'

    def __init__(self, rho: float | str, start: float = 0.0, end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        super().__init__(start, end)
        self.value, self.rho = _signal('value', rho)
        stop = self.end if self.end is not None else self.start + FAILURE_CHECK_HORIZON
        times = ([self.start] if self.rho.is_constant else
                 np.arange(self.start, stop, FAILURE_CHECK_STEP))
        self.check(times)
        self._warned = False

    def check(self, times) -> None:
        """Raise :class:`FaultSpecError` unless ``rho`` is finite and in [0, 1] at ``times``."""
        for t in times:
            try:
                r = float(self.rho(float(t)))
            except (ValueError, ArithmeticError) as exc:
                raise FaultSpecError('value', f'failure rho {self.value!r} cannot be '
                                     f'evaluated at t={float(t):.4g}: {exc}') from None
            if not (math.isfinite(r) and 0.0 <= r <= 1.0):
                raise FaultSpecError(
                    'value', f'failure rho must be in [0, 1] (0 healthy, 1 outage); '
                    f'{self.value!r} is {r:.4g} at t={float(t):.4g}')

    def loss(self, t: float) -> float:
        """Return ``rho(t)``, clipped into ``[0, 1]`` (warned once) beyond the checked times."""
        r = float(self.rho(t))
        if not math.isfinite(r):
            raise ValueError(f'failure rho {self.value!r} is {r!r} at t={t!r}')
        if 0.0 <= r <= 1.0:
            return r
        if not self._warned:
            self._warned = True
            warnings.warn(f'failure rho {self.value!r} = {r!r} at t={t!r} leaves [0, 1]; '
                          f'clipped (agent={self.agent}, channel={self.channel}, warned once)',
                          RuntimeWarning, stacklevel=3)
        return min(max(r, 0.0), 1.0)

    def _apply(self, u: float, t: float) -> float:
        return (1.0 - self.loss(t)) * u

    def known_loss(self, t: float) -> float:
        """Return ``rho(t)`` in the window, else 0."""
        return self.loss(t) if self.active(t) else 0.0

    def _params(self) -> dict:
        return {'value': self.value}


class ActuatorFaults:
    """
    All actuator faults of one agent.

    Parameters
    ----------
    q : int
        Number of actuator channels, ``>= 1``.
    faults : sequence of (int, ChannelFault)
        ``(channel, fault)`` pairs with 0-based ``channel``; the faults of a channel are
        applied in this order.
    agent : int, optional
        0-based agent index, written (1-based) by :meth:`to_spec` when given.

    """

    def __init__(self, q: int, faults: Sequence[tuple[int, ChannelFault]] = (),
                 agent: int | None = None):
        """Validate and store the parameters (see the class docstring)."""
        q = _nonneg_int('q', q)
        if q < 1:
            raise FaultSpecError('q', 'must be >= 1')
        self.q = q
        self.agent = None if agent is None else _nonneg_int('agent', agent)
        self._faults: list[list[ChannelFault]] = [[] for _ in range(q)]
        self.replace(faults)

    def _check(self, channel, fault) -> int:
        channel = _nonneg_int('channel', channel)
        if channel >= self.q:
            raise FaultSpecError('channel', f'0-based channel {channel} >= q = {self.q}')
        if not isinstance(fault, ChannelFault):
            raise ValueError(f'not a ChannelFault: {fault!r}')
        if fault.channel is not None and fault.channel != channel:
            raise FaultSpecError('channel', f'fault is for channel {fault.channel}, '
                                 f'added to channel {channel} (0-based)')
        if (self.agent is not None and fault.agent is not None
                and fault.agent != self.agent):
            raise FaultSpecError('agent', f'fault is for agent {fault.agent}, '
                                 f'not {self.agent} (0-based)')
        return channel

    def add(self, channel: int, fault: ChannelFault) -> None:
        """Append ``fault`` to 0-based ``channel`` (applied after the existing ones)."""
        channel = self._check(channel, fault)
        fault.channel = channel
        if self.agent is not None:
            fault.agent = self.agent
        self._faults[channel].append(fault)

    def replace(self, faults: Sequence[tuple[int, ChannelFault]]) -> None:
        """Replace every fault by ``faults``, ``(channel, fault)`` pairs (0-based)."""
        pairs = [(self._check(c, f), f) for c, f in faults]
        self._faults = [[] for _ in range(self.q)]
        for channel, fault in pairs:
            self.add(channel, fault)

    def faults(self, channel: int) -> list[ChannelFault]:
        """Return a copy of the fault list of 0-based ``channel``."""
        return list(self._faults[channel])

    def apply(self, u: np.ndarray, t: float) -> np.ndarray:
        """
        Return the faulty outputs for the command vector ``u`` at time ``t``.

        Parameters
        ----------
        u : array_like, shape (q,)
            Commanded inputs.
        t : float
            Scenario time.

        Returns
        -------
        numpy.ndarray, shape (q,)
            A new array; ``u`` is not modified.

        """
        out = np.array(u, dtype=float, copy=True).reshape(-1)
        if out.shape[0] != self.q:
            raise ValueError(f'command has {out.shape[0]} entries, expected q = {self.q}')
        t = float(t)
        for channel, chain in enumerate(self._faults):
            if chain:
                value = float(out[channel])
                for fault in chain:
                    value = fault.apply(value, t)
                out[channel] = value
        return out

    def known_loss(self, t: float) -> np.ndarray:
        """
        Return, per channel, the known fraction of the command's effect lost at ``t``.

        The diagonal of the failure matrix ``P(t)`` (seed 002, Sec. 3.2.1) implied by the
        faults in force: a channel with several faults loses ``1 - prod(1 - loss_f)``.
        Only faults that scale the command count (``ChannelFault.known_loss``).
        """
        t = float(t)
        out = np.zeros(self.q)
        for channel, chain in enumerate(self._faults):
            keep = 1.0
            for fault in chain:
                keep *= 1.0 - fault.known_loss(t)
            out[channel] = 1.0 - keep
        return out

    def to_spec(self) -> list[dict]:
        """Return the specs of all faults, channel by channel in application order."""
        return [f.to_spec() for chain in self._faults for f in chain]

    def __repr__(self) -> str:
        """Return a readable description."""
        return f'ActuatorFaults(q={self.q}, agent={self.agent}, faults={self.to_spec()!r})'


def _one_based(key: str, value, upper: int | None = None) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise FaultSpecError(key, f'must be a 1-based integer, got {value!r}')
    if value < 1:
        raise FaultSpecError(key, f'must be >= 1 (1-based), got {value!r}')
    if upper is not None and value > upper:
        raise FaultSpecError(key, f'must be <= {upper}, got {value!r}')
    return int(value)


def fault_from_spec(spec: Mapping, q: int, seed: int = 0) -> tuple[int, int, ChannelFault]:
    """
    Validate a fault spec (scenario entry or live command) and build the fault.

    Parameters
    ----------
    spec : mapping
        Keys ``agent`` (1-based int, required), ``channel`` (1-based int ``<= q``,
        required), ``type`` (one of ``loe, bias, lock, float, failure_distribution,
        failure``), ``start`` (default 0, ``>= 0``), ``end`` (default None, ``> start``),
        and by type: ``value`` (``loe``/``bias``/``failure`` required, ``lock`` optional;
        a number or an expression string in ``t``; a constant ``loe`` value must lie in
        ``[0, 1]``, a ``failure`` value everywhere it is checked,
        :class:`FailureMatrixEntry`);
        ``rho_min, rho_tilde, rho_max, serious_prob, redraw_period`` (required) and
        ``seed`` (optional, defaults to the ``seed`` argument) for
        ``failure_distribution``.
    q : int
        Number of actuator channels of the agent.
    seed : int
        Run seed used by ``failure_distribution`` unless the spec gives one.

    Returns
    -------
    tuple of (int, int, ChannelFault)
        ``(agent_index0, channel_index0, fault)``.

    Raises
    ------
    FaultSpecError
        A ValueError naming the key: unknown or missing key, wrong type, non-finite or
        out-of-range value.

    """
    if not isinstance(spec, Mapping):
        raise FaultSpecError('spec', f'must be a mapping, got {type(spec).__name__}')
    for key in spec:
        if not isinstance(key, str):
            raise FaultSpecError(str(key), 'keys must be strings')
    for key in ('agent', 'channel', 'type'):
        if key not in spec:
            raise FaultSpecError(key, 'missing')
    kind = spec['type']
    if kind not in FAULT_TYPES:
        raise FaultSpecError('type', f'unknown fault type {kind!r}; expected one of '
                             f'{", ".join(FAULT_TYPES)}')
    allowed = _COMMON_KEYS + _TYPE_KEYS[kind]
    for key in spec:
        if key not in allowed:
            raise FaultSpecError(key, f'unknown key for type {kind!r}; allowed: '
                                 f'{", ".join(allowed)}')
    for key in _REQUIRED[kind]:
        if key not in spec:
            raise FaultSpecError(key, f'required for type {kind!r}')
    agent = _one_based('agent', spec['agent']) - 1
    q = _nonneg_int('q', q)
    channel = _one_based('channel', spec['channel'], q) - 1
    start = spec.get('start', 0.0)
    end = spec.get('end', None)
    value = spec.get('value', None)
    if kind == 'loe':
        fault: ChannelFault = LossOfEffectiveness(value, start, end)
    elif kind == 'bias':
        fault = Bias(value, start, end)
    elif kind == 'lock':
        fault = LockInPlace(value, start, end)
    elif kind == 'float':
        fault = Float(start, end)
    elif kind == 'failure':
        fault = FailureMatrixEntry(value, start, end)
    else:
        fault = FailureDistribution(
            spec['rho_min'], spec['rho_tilde'], spec['rho_max'], spec['serious_prob'],
            spec['redraw_period'], spec.get('seed', seed), agent, channel, start, end)
    fault.agent = agent
    fault.channel = channel
    return agent, channel, fault
