"""
Switching laws for the communication topology ``sigma(t)``.

Seed 000 (Eq. (1)) models the topology index ``sigma(t)`` in ``S = {1, ..., s}`` as a
semi-Markov process: with ``h`` the time spent in the current mode (the sojourn time),

    Pr{sigma(t+h) = b | sigma(t) = a} = lambda_ab(h) h + o(h),      a != b,
    Pr{sigma(t+h) = a | sigma(t) = a} = 1 + lambda_aa(h) h + o(h),

with ``lambda_ab(h) >= 0`` and ``lambda_aa(h) = -sum_{b != a} lambda_ab(h)``. The paper
only bounds the rates, ``lambda_ab^- <= lambda_ab(h) <= lambda_ab^+``, and writes them
as a convex combination of polytope vertices (seed 000, Eqs. (28)-(29)).

This module provides:

* sojourn-time laws :class:`Exponential`, :class:`Weibull`, :class:`Uniform` and
  :class:`Deterministic`;
* switching laws :class:`SemiMarkov` (embedded jump chain + per-mode sojourn law),
  :class:`SojournRates` (seed 000 Eq. (1) with rates between the bounds, sampled exactly
  by thinning), :class:`Markov` (constant generator) and :class:`FixedSchedule`;
* :class:`SwitchingPath`, one realisation of ``sigma(t)``.

Modes are 0-based here (mode ``a`` is the paper's mode ``a + 1``); error messages number
modes from 1. Every law draws its random numbers only from the
:class:`numpy.random.Generator` it is given, in a fixed order, so a path is a
deterministic function of the generator's seed.
"""

from __future__ import annotations

from collections.abc import Sequence
import functools
import math
import operator

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    'Deterministic', 'Exponential', 'FixedSchedule', 'Markov', 'SemiMarkov',
    'SojournRates', 'SwitchingPath', 'Uniform', 'Weibull',
]

#: Tolerance on the unit row sums of a jump matrix.
ROW_SUM_TOL = 1e-9


# ----------------------------------------------------------------------------- helpers
def _positive(value, what: str) -> float:
    """Return ``value`` as a finite float ``> 0`` or raise ValueError."""
    x = _real(value, what)
    if x <= 0:
        raise ValueError(f'{what} must be > 0, got {x:g}')
    return x


def _real(value, what: str) -> float:
    """Return ``value`` as a finite float or raise ValueError."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f'{what} must be a number, got {value!r}')
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{what} must be a number, got {value!r}') from None
    if not math.isfinite(x):
        raise ValueError(f'{what} must be finite, got {x}')
    return x


def _square(matrix: ArrayLike, what: str) -> np.ndarray:
    """Return ``matrix`` as a finite real square float array (at least 1x1)."""
    try:
        arr = np.array(matrix)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{what} is not a numeric matrix ({exc})') from None
    if np.iscomplexobj(arr) or arr.dtype == object or arr.dtype.kind not in 'biuf':
        raise ValueError(f'{what} must be a real numeric matrix, got dtype {arr.dtype}')
    arr = arr.astype(float)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise ValueError(f'{what} must be a non-empty square matrix, got shape {arr.shape}')
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        a, b = bad[0]
        raise ValueError(f'{what} has a non-finite entry at ({a + 1}, {b + 1})')
    return arr


def _off_diagonal(arr: np.ndarray) -> np.ndarray:
    """Return a copy of ``arr`` with its diagonal set to zero."""
    out = arr.copy()
    np.fill_diagonal(out, 0.0)
    return out


def _check_nonnegative_off_diagonal(arr: np.ndarray, what: str) -> None:
    """Raise ValueError if an off-diagonal entry of ``arr`` is negative."""
    neg = np.argwhere(_off_diagonal(arr) < 0)
    if neg.size:
        a, b = neg[0]
        raise ValueError(
            f'{what} has a negative off-diagonal entry at ({a + 1}, {b + 1}): {arr[a, b]:g}')


def _check_run(t_end, rng, initial, n_modes: int, need_rng: bool = True
               ) -> tuple[float, int]:
    """Validate the common arguments of ``sample_path``; return ``(t_end, initial)``."""
    t = _real(t_end, 't_end')
    if t < 0:
        raise ValueError(f't_end must be >= 0, got {t:g}')
    if need_rng and not isinstance(rng, np.random.Generator):
        raise TypeError(f'rng must be a numpy.random.Generator, got {type(rng).__name__}')
    if isinstance(initial, (bool, np.bool_)):
        raise ValueError(f'initial mode must be an integer, got {initial!r}')
    try:
        a = operator.index(initial)
    except TypeError:
        raise ValueError(f'initial mode must be an integer, got {initial!r}') from None
    if not 0 <= a < n_modes:
        raise ValueError(
            f'initial mode index {a} (mode {a + 1}) is not a mode 1..{n_modes}')
    return t, a


def _pick(weights: np.ndarray, u: float) -> int:
    """Return index ``b`` with probability ``weights[b] / sum(weights)`` given ``u`` in [0, 1)."""
    cum = np.cumsum(weights)
    b = int(np.searchsorted(cum, u * cum[-1], side='right'))
    return min(b, weights.size - 1)


class _PathBuilder:
    """Accumulate switch instants, merging zero-length sojourns."""

    def __init__(self, initial: int):
        """Start a path in mode ``initial`` at ``t = 0``."""
        self.times = [0.0]
        self.modes = [initial]

    def switch(self, t: float, mode: int) -> None:
        """Record that ``mode`` is entered at time ``t``."""
        if t <= self.times[-1]:
            # A zero-length sojourn is invisible: the mode entered last wins.
            self.modes[-1] = mode
            if len(self.modes) > 1 and self.modes[-2] == mode:
                self.times.pop()
                self.modes.pop()
            return
        self.times.append(t)
        self.modes.append(mode)

    def build(self, t_end: float) -> 'SwitchingPath':
        """Return the finished path on ``[0, t_end]``."""
        return SwitchingPath(self.times, self.modes, t_end=t_end)


# ----------------------------------------------------------------------- sojourn laws
class _FrozenLaw:
    """
    A sojourn law's ``cdf`` and ``mean`` through its frozen scipy distribution.

    The distribution is made on first use: ``import scipy.stats`` costs about 1 s of
    CPU (it builds its docstrings, scipy#22510), and every node loads the scenario's
    laws, but only the topology manager and the reports evaluate them (sampling uses
    numpy's generator).
    """

    def _frozen(self, stats):
        """Return the frozen ``scipy.stats`` distribution (``stats`` is the module)."""
        raise NotImplementedError

    @functools.cached_property
    def _dist(self):
        from scipy import stats
        return self._frozen(stats)

    def cdf(self, h: ArrayLike) -> np.ndarray:
        """Return ``Pr{H <= h}``."""
        return np.asarray(self._dist.cdf(h), dtype=float)

    def mean(self) -> float:
        """Return the mean sojourn time."""
        return float(self._dist.mean())


class Exponential(_FrozenLaw):
    """
    Exponential sojourn time with the given rate (mean ``1 / rate``).

    Parameters
    ----------
    rate : float
        Rate ``> 0`` in 1/s.

    """

    def __init__(self, rate: float):
        """Validate and store the parameters (see the class docstring)."""
        self.rate = _positive(rate, 'exponential rate')

    def _frozen(self, stats):
        return stats.expon(scale=1.0 / self.rate)

    def sample(self, rng: np.random.Generator) -> float:
        """Draw one sojourn time from ``rng``."""
        return float(rng.exponential(1.0 / self.rate))

    def __repr__(self) -> str:
        """Return the constructor call."""
        return f'Exponential(rate={self.rate!r})'


class Weibull(_FrozenLaw):
    """
    Weibull sojourn time, ``Pr{H <= h} = 1 - exp(-(h / scale) ** shape)``.

    Parameters
    ----------
    shape : float
        Shape ``k > 0``; ``k > 1`` gives an increasing hazard (wear-out).
    scale : float
        Scale ``> 0`` in seconds.

    """

    def __init__(self, shape: float, scale: float):
        """Validate and store the parameters (see the class docstring)."""
        self.shape = _positive(shape, 'weibull shape')
        self.scale = _positive(scale, 'weibull scale')

    def _frozen(self, stats):
        return stats.weibull_min(self.shape, scale=self.scale)

    def sample(self, rng: np.random.Generator) -> float:
        """Draw one sojourn time from ``rng``."""
        return float(self.scale * rng.weibull(self.shape))

    def __repr__(self) -> str:
        """Return the constructor call."""
        return f'Weibull(shape={self.shape!r}, scale={self.scale!r})'


class Uniform(_FrozenLaw):
    """
    Sojourn time uniform on ``[low, high]``.

    Parameters
    ----------
    low : float
        Lower bound ``>= 0`` in seconds.
    high : float
        Upper bound ``> low`` in seconds.

    """

    def __init__(self, low: float, high: float):
        """Validate and store the parameters (see the class docstring)."""
        self.low = _real(low, 'uniform low')
        self.high = _real(high, 'uniform high')
        if self.low < 0:
            raise ValueError(f'uniform low must be >= 0, got {self.low:g}')
        if self.high <= self.low:
            raise ValueError(
                f'uniform high must be > low, got low={self.low:g}, high={self.high:g}')

    def _frozen(self, stats):
        return stats.uniform(loc=self.low, scale=self.high - self.low)

    def sample(self, rng: np.random.Generator) -> float:
        """Draw one sojourn time from ``rng``."""
        return float(rng.uniform(self.low, self.high))

    def __repr__(self) -> str:
        """Return the constructor call."""
        return f'Uniform(low={self.low!r}, high={self.high!r})'


class Deterministic:
    """
    Sojourn time equal to a fixed value.

    Parameters
    ----------
    value : float
        Duration ``> 0`` in seconds.

    """

    def __init__(self, value: float):
        """Validate and store the parameters (see the class docstring)."""
        self.value = _positive(value, 'deterministic sojourn')

    def sample(self, rng: np.random.Generator) -> float:
        """Return the fixed value; ``rng`` is not used."""
        return self.value

    def cdf(self, h: ArrayLike) -> np.ndarray:
        """Return ``Pr{H <= h}``, a unit step at ``value``."""
        return np.asarray(np.asarray(h, dtype=float) >= self.value, dtype=float)

    def mean(self) -> float:
        """Return the fixed value."""
        return self.value

    def __repr__(self) -> str:
        """Return the constructor call."""
        return f'Deterministic(value={self.value!r})'


# ------------------------------------------------------------------------------ path
class SwitchingPath:
    """
    One realisation of the mode signal ``sigma(t)`` on ``[0, t_end]``.

    Mode ``modes[k]`` holds on ``[times[k], times[k + 1])``; the last mode holds from
    ``times[-1]`` to ``t_end`` and, if asked, beyond.

    Parameters
    ----------
    times : array_like of float
        Switch instants, ``times[0] == 0`` and strictly increasing.
    modes : array_like of int
        0-based mode entered at each instant, same length as ``times``.
    t_end : float, optional
        End of the observation window, ``>= times[-1]``; defaults to ``times[-1]``.

    Attributes
    ----------
    times : numpy.ndarray of float
        Read-only switch instants.
    modes : numpy.ndarray of int
        Read-only 0-based modes.
    t_end : float
        End of the observation window.

    """

    def __init__(self, times: ArrayLike, modes: ArrayLike, t_end: float | None = None):
        """Validate and store the parameters (see the class docstring)."""
        t = np.array(times, dtype=float).reshape(-1)
        m_raw = np.array(modes).reshape(-1)
        if t.size == 0:
            raise ValueError('a switching path needs at least one instant (times[0] = 0)')
        if m_raw.size != t.size:
            raise ValueError(
                f'times and modes must have the same length, got {t.size} and {m_raw.size}')
        if not np.all(np.isfinite(t)):
            raise ValueError('switch times must be finite')
        if t[0] != 0.0:
            raise ValueError(f'times[0] must be 0, got {t[0]:g}')
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.flatnonzero(steps <= 0)[0])
            raise ValueError(
                f'switch times must be strictly increasing, got {t[k]:g} then {t[k + 1]:g}'
                f' at positions {k + 1} and {k + 2}')
        if m_raw.dtype.kind not in 'iu':
            if m_raw.dtype.kind != 'f' or not np.all(m_raw == np.round(m_raw)):
                raise ValueError(f'modes must be integers, got {m_raw.tolist()!r}')
        m = m_raw.astype(np.int64)
        if np.any(m < 0):
            raise ValueError(f'modes must be 0-based indices >= 0, got {int(m.min())}')
        end = float(t[-1]) if t_end is None else _real(t_end, 't_end')
        if end < t[-1]:
            raise ValueError(f't_end {end:g} is before the last switch {t[-1]:g}')
        t.setflags(write=False)
        m.setflags(write=False)
        self.times = t
        self.modes = m
        self.t_end = end

    def mode_at(self, t: float) -> int:
        """
        Return the 0-based mode active at time ``t >= 0``.

        A mode entered at ``times[k]`` is active at ``times[k]`` itself (right
        continuous). Times after ``t_end`` get the last mode.
        """
        x = _real(t, 'time')
        if x < 0:
            raise ValueError(f'time must be >= 0, got {x:g}')
        k = int(np.searchsorted(self.times, x, side='right')) - 1
        return int(self.modes[k])

    def sojourns(self) -> np.ndarray:
        """
        Return the completed sojourn durations ``times[k + 1] - times[k]``.

        The last sojourn, cut off at ``t_end``, is not completed and is not included.
        """
        return np.diff(self.times)

    @property
    def n_switches(self) -> int:
        """Return the number of switches after ``t = 0``."""
        return int(self.times.size - 1)

    def __repr__(self) -> str:
        """Return a short description."""
        return (f'SwitchingPath(t_end={self.t_end:g}, switches={self.n_switches}, '
                f'first_mode={int(self.modes[0])})')


# ------------------------------------------------------------------------ switching laws
class SemiMarkov:
    """
    Semi-Markov switching from an embedded jump chain and per-mode sojourn laws.

    On entering mode ``a`` the process stays for a sojourn ``H ~ sojourn[a]`` and then
    jumps to ``b`` with probability ``jump[a, b]`` (seed 000, Eq. (1) describes the same
    process through its sojourn-dependent rates ``lambda_ab(h)``).

    Parameters
    ----------
    jump : array_like, shape (s, s)
        Embedded jump chain: non-negative, zero diagonal, rows sum to 1; ``s >= 2``.
    sojourn : sequence of sojourn laws, length s
        ``sojourn[a]`` is the law of the time spent in mode ``a`` (any of
        :class:`Exponential`, :class:`Weibull`, :class:`Uniform`, :class:`Deterministic`
        or an object with the same ``sample(rng)`` method).

    Attributes
    ----------
    n_modes : int
        Number of modes ``s``.
    jump : numpy.ndarray
        Read-only jump matrix.
    sojourn : tuple
        The per-mode sojourn laws.

    """

    def __init__(self, jump: ArrayLike, sojourn: Sequence):
        """Validate and store the parameters (see the class docstring)."""
        p = _square(jump, 'jump matrix')
        s = p.shape[0]
        if s < 2:
            raise ValueError(
                'a semi-Markov law needs at least 2 modes; use FixedSchedule([0], [0])'
                ' for a fixed topology')
        neg = np.argwhere(p < 0)
        if neg.size:
            a, b = neg[0]
            raise ValueError(f'jump matrix has a negative entry at ({a + 1}, {b + 1})')
        diag = np.flatnonzero(np.diag(p) != 0)
        if diag.size:
            raise ValueError(
                f'jump matrix diagonal must be zero (mode {diag[0] + 1} jumps to itself)')
        sums = p.sum(axis=1)
        bad = np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOL)
        if bad.size:
            a = bad[0]
            raise ValueError(f'jump matrix row {a + 1} sums to {sums[a]:.6g}, must be 1')
        laws = tuple(sojourn) if not isinstance(sojourn, (str, bytes)) else ()
        if len(laws) != s:
            raise ValueError(
                f'need one sojourn law per mode: {s} modes, got {len(laws)} laws')
        for a, law in enumerate(laws):
            if not callable(getattr(law, 'sample', None)):
                raise ValueError(
                    f'sojourn law of mode {a + 1} has no sample(rng) method: {law!r}')
        p = p + 0.0
        p.setflags(write=False)
        self.jump = p
        self.sojourn = laws
        self.n_modes = s

    def sample_path(self, t_end: float, rng: np.random.Generator,
                    initial: int = 0) -> SwitchingPath:
        """
        Draw one path on ``[0, t_end]`` starting in mode ``initial`` (0-based).

        Per sojourn, one draw from the mode's sojourn law is followed by one uniform
        draw for the next mode; the sojourn in progress at ``t_end`` ends the path.
        """
        t_end, a = _check_run(t_end, rng, initial, self.n_modes)
        path = _PathBuilder(a)
        t = 0.0
        while True:
            h = float(self.sojourn[a].sample(rng))
            if not h >= 0:
                raise ValueError(f'sojourn law of mode {a + 1} returned {h!r}, must be >= 0')
            t += h
            if t > t_end:
                break
            a = _pick(self.jump[a], float(rng.random()))
            path.switch(t, a)
        return path.build(t_end)

    def __repr__(self) -> str:
        """Return a short description."""
        return f'SemiMarkov(n_modes={self.n_modes}, sojourn={list(self.sojourn)!r})'


class SojournRates:
    """
    Semi-Markov switching with sojourn-dependent rates between bounds (seed 000).

    The transition rates of seed 000, Eq. (1), satisfy ``low_ab <= lambda_ab(h) <=
    high_ab`` for ``a != b`` and ``lambda_aa(h) = -sum_{b != a} lambda_ab(h)``. Seed
    000, Eqs. (28)-(29), write them as a convex combination of ``K`` polytope vertices;
    with ``K = 2`` (the two endpoints, the natural reading since the paper never gives
    ``K``) this is

        lambda_ab(h) = (1 - eps(h)) * low_ab + eps(h) * high_ab,   0 <= eps(h) <= 1,

    with one ``eps(h)`` shared by all pairs, as in Eq. (28). The paper never specifies
    ``eps(h)`` (nor any sojourn distribution), so it is a modelling choice here:

    * ``'ramp'`` (default): ``eps(h) = min(h / h_ref, 1)``. The hazard of leaving rises
      linearly from the lower to the upper bound during the first ``h_ref`` seconds of a
      sojourn and then stays at the upper bound. It is chosen because it makes the rates
      genuinely depend on ``h`` (sojourns are not exponential, so the process is
      semi-Markov and not Markov), it sweeps the whole interval ``[low, high]`` that the
      polytope of Eqs. (28)-(29) covers, and an increasing hazard is the usual
      wear-out model of a link that becomes more likely to drop the longer it has been
      up.
    * ``'constant_low'``, ``'constant_high'``, ``'midpoint'``: ``eps = 0, 1, 1/2``;
      constant rates, i.e. the Markov special cases at the vertices and the centre.

    For the ramp, the exit hazard of mode ``a`` is ``Lambda_a(h) = L_a + (U_a - L_a)
    min(h / h_ref, 1)`` with ``L_a = sum_b low_ab`` and ``U_a = sum_b high_ab``, and the
    sojourn survival function is ``S_a(h) = exp(-int_0^h Lambda_a(u) du)``; see
    :meth:`cumulative_hazard` and :meth:`survival`. Under ``'constant_low'`` a mode
    whose lower bounds are all zero is absorbing.

    Paths are sampled exactly by thinning (Lewis-Shedler): in mode ``a``, candidates
    arrive at the constant rate ``Lambda_a^+ = sum_b high_ab``; a candidate at sojourn
    time ``h`` is accepted with probability ``sum_b lambda_ab(h) / Lambda_a^+`` and then
    the next mode ``b`` is drawn with probability proportional to ``lambda_ab(h)``.

    Parameters
    ----------
    low, high : array_like, shape (s, s)
        Lower and upper rate bounds in 1/s; off-diagonal entries must satisfy ``0 <= low
        <= high`` and every row of ``high`` needs a positive entry (each mode can be
        left). Diagonal entries are ignored (the diagonal follows from the row sums).
    h_ref : float, optional
        Duration ``> 0`` (s) of the ramp; used only by ``'ramp'``.
    interpolation : {'ramp', 'constant_low', 'constant_high', 'midpoint'}, optional
        The choice of ``eps(h)`` above.

    Attributes
    ----------
    n_modes : int
        Number of modes ``s``.
    low, high : numpy.ndarray
        Read-only bounds with zero diagonal.
    h_ref : float
        Ramp duration.
    interpolation : str
        The chosen interpolation.

    """

    INTERPOLATIONS = ('ramp', 'constant_low', 'constant_high', 'midpoint')

    def __init__(self, low: ArrayLike, high: ArrayLike, h_ref: float = 1.0,
                 interpolation: str = 'ramp'):
        """Validate and store the parameters (see the class docstring)."""
        lo = _square(low, 'lower rate bounds')
        hi = _square(high, 'upper rate bounds')
        if lo.shape != hi.shape:
            raise ValueError(
                f'rate bounds must have the same shape, got low {lo.shape} and high {hi.shape}')
        lo = _off_diagonal(lo)
        hi = _off_diagonal(hi)
        _check_nonnegative_off_diagonal(lo, 'lower rate bounds')
        above = np.argwhere(lo > hi)
        if above.size:
            a, b = above[0]
            raise ValueError(
                f'lower rate bound exceeds the upper one at ({a + 1}, {b + 1}): '
                f'{lo[a, b]:g} > {hi[a, b]:g}')
        stuck = np.flatnonzero(hi.sum(axis=1) <= 0)
        if stuck.size:
            raise ValueError(
                f'mode {stuck[0] + 1} can never be left: its upper rate bounds are all zero')
        self.h_ref = _positive(h_ref, 'h_ref')
        if interpolation not in self.INTERPOLATIONS:
            raise ValueError(
                f'unknown interpolation {interpolation!r}, expected one of '
                f'{", ".join(self.INTERPOLATIONS)}')
        self.interpolation = interpolation
        lo = lo + 0.0
        hi = hi + 0.0
        lo.setflags(write=False)
        hi.setflags(write=False)
        self.low = lo
        self.high = hi
        self.n_modes = int(lo.shape[0])
        self._exit_low = lo.sum(axis=1)
        self._exit_high = hi.sum(axis=1)

    def eps(self, h: float) -> float:
        """Return the vertex weight in [0, 1] at sojourn time ``h >= 0``."""
        if self.interpolation == 'ramp':
            return min(max(h, 0.0) / self.h_ref, 1.0)
        return {'constant_low': 0.0, 'constant_high': 1.0, 'midpoint': 0.5}[
            self.interpolation]

    def rates(self, h: float) -> np.ndarray:
        """
        Return the generator-style rate matrix at sojourn time ``h``.

        Off-diagonal ``lambda_ab(h) = (1 - eps(h)) low_ab + eps(h) high_ab`` (seed 000,
        Eqs. (28)-(29) with K = 2) and diagonal ``lambda_aa(h) = -sum_{b != a}
        lambda_ab(h)`` (seed 000, Eq. (1)).
        """
        x = _real(h, 'sojourn time')
        if x < 0:
            raise ValueError(f'sojourn time must be >= 0, got {x:g}')
        e = self.eps(x)
        lam = (1.0 - e) * self.low + e * self.high
        np.fill_diagonal(lam, -lam.sum(axis=1))
        return lam

    def cumulative_hazard(self, mode: int, h: ArrayLike) -> np.ndarray:
        """Return ``int_0^h Lambda_a(u) du`` for mode ``a = mode`` (0-based), closed form."""
        a = operator.index(mode)
        if not 0 <= a < self.n_modes:
            raise ValueError(f'mode index {a} (mode {a + 1}) is not a mode 1..{self.n_modes}')
        x = np.maximum(np.asarray(h, dtype=float), 0.0)
        lo, hi = self._exit_low[a], self._exit_high[a]
        if self.interpolation != 'ramp':
            e = self.eps(0.0)
            return ((1.0 - e) * lo + e * hi) * x
        r = self.h_ref
        inside = np.minimum(x, r)
        ramp = lo * inside + (hi - lo) * inside ** 2 / (2.0 * r)
        return ramp + hi * np.maximum(x - r, 0.0)

    def survival(self, mode: int, h: ArrayLike) -> np.ndarray:
        """Return the sojourn survival ``S_a(h) = exp(-int_0^h Lambda_a(u) du)``."""
        return np.exp(-self.cumulative_hazard(mode, h))

    def sample_path(self, t_end: float, rng: np.random.Generator,
                    initial: int = 0) -> SwitchingPath:
        """
        Draw one path on ``[0, t_end]`` by thinning against the upper bounds.

        Per candidate, one exponential draw (gap) and one uniform draw (accept or
        reject) are used, plus one uniform draw for the next mode when accepted.
        """
        t_end, a = _check_run(t_end, rng, initial, self.n_modes)
        path = _PathBuilder(a)
        t0 = 0.0   # start of the current sojourn
        h = 0.0    # time into the current sojourn of the last candidate
        while True:
            if self.interpolation == 'constant_low' and self._exit_low[a] <= 0:
                break  # absorbing: every rate of this mode is identically zero
            bound = self._exit_high[a]
            h += float(rng.exponential(1.0 / bound))
            if t0 + h > t_end:
                break
            e = self.eps(h)
            lam = (1.0 - e) * self.low[a] + e * self.high[a]
            if float(rng.random()) * bound < lam.sum():
                a = _pick(lam, float(rng.random()))
                t0 += h
                h = 0.0
                path.switch(t0, a)
        return path.build(t_end)

    def __repr__(self) -> str:
        """Return a short description."""
        return (f'SojournRates(n_modes={self.n_modes}, h_ref={self.h_ref!r}, '
                f'interpolation={self.interpolation!r})')


class Markov:
    """
    Markov switching with a constant generator ``Q`` (seed 000, Eq. (1), constant rates).

    Mode ``a`` is held for an exponential time with rate ``q_a = sum_{b != a} Q_ab``
    and then left for ``b`` with probability ``Q_ab / q_a``. A mode whose off-diagonal
    row is all zero is absorbing.

    Parameters
    ----------
    generator : array_like, shape (s, s)
        Off-diagonal rates ``Q_ab >= 0`` in 1/s. The diagonal given is ignored and
        recomputed as ``Q_aa = -sum_{b != a} Q_ab``, so a rate matrix may be passed
        with or without its diagonal.

    Attributes
    ----------
    n_modes : int
        Number of modes ``s``.
    generator : numpy.ndarray
        Read-only generator with the recomputed diagonal.

    """

    def __init__(self, generator: ArrayLike):
        """Validate and store the parameters (see the class docstring)."""
        q = _off_diagonal(_square(generator, 'generator'))
        _check_nonnegative_off_diagonal(q, 'generator')
        self._exit = q.sum(axis=1)
        q = q + 0.0
        np.fill_diagonal(q, -self._exit)
        q.setflags(write=False)
        self.generator = q
        self.n_modes = int(q.shape[0])
        self._off = _off_diagonal(q)

    def sample_path(self, t_end: float, rng: np.random.Generator,
                    initial: int = 0) -> SwitchingPath:
        """
        Draw one path on ``[0, t_end]`` starting in mode ``initial`` (0-based).

        Per sojourn, one exponential draw is followed by one uniform draw for the next
        mode; an absorbing mode ends the draws.
        """
        t_end, a = _check_run(t_end, rng, initial, self.n_modes)
        path = _PathBuilder(a)
        t = 0.0
        while self._exit[a] > 0:
            t += float(rng.exponential(1.0 / self._exit[a]))
            if t > t_end:
                break
            a = _pick(self._off[a], float(rng.random()))
            path.switch(t, a)
        return path.build(t_end)

    def __repr__(self) -> str:
        """Return a short description."""
        return f'Markov(n_modes={self.n_modes})'


class FixedSchedule:
    """
    A prescribed, non-random mode schedule.

    Mode ``modes[k]`` is active on ``[times[k], times[k + 1])`` and the last one until
    the end of the run.

    Parameters
    ----------
    times : sequence of float
        Switch instants, starting at 0 and strictly increasing.
    modes : sequence of int
        0-based modes, one per instant.
    n_modes : int, optional
        Number of modes of the scenario (keyword only); every mode must be below it.
        Defaults to ``max(modes) + 1``.

    Attributes
    ----------
    n_modes : int
        Number of modes.
    path : SwitchingPath
        The whole schedule (with ``t_end = times[-1]``).

    """

    def __init__(self, times: Sequence[float], modes: Sequence[int], *,
                 n_modes: int | None = None):
        """Validate and store the parameters (see the class docstring)."""
        self.path = SwitchingPath(times, modes)
        top = int(self.path.modes.max()) + 1
        if n_modes is None:
            self.n_modes = top
        else:
            count = operator.index(n_modes)
            if count < 1:
                raise ValueError(f'n_modes must be at least 1, got {count}')
            if top > count:
                raise ValueError(
                    f'schedule uses mode {top} but the scenario has {count} modes')
            self.n_modes = count

    def sample_path(self, t_end: float, rng: np.random.Generator | None = None,
                    initial: int = 0) -> SwitchingPath:
        """
        Return the schedule cut to ``[0, t_end]``.

        ``rng`` is not used and ``initial`` is ignored (the schedule fixes its first
        mode), so that every law can be called the same way.
        """
        t = _real(t_end, 't_end')
        if t < 0:
            raise ValueError(f't_end must be >= 0, got {t:g}')
        keep = self.path.times <= t
        return SwitchingPath(self.path.times[keep], self.path.modes[keep], t_end=t)

    def __repr__(self) -> str:
        """Return a short description."""
        return f'FixedSchedule(switches={self.path.n_switches}, n_modes={self.n_modes})'
