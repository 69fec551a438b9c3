"""
Receiver-side model of one directed communication link (artificial delay and loss).

A :class:`Link` sits at the receiver of the directed link ``sender -> receiver``. The
sender stamps every sample with its own scenario time ``stamp`` and a sequence number
``seq``; the receiver offers each sample to the link as it arrives and asks for the
newest usable one with :meth:`Link.latest`. Both clocks are scenario time (seconds since
the run's start), so the artificial delay is measured from the sender's stamp::

    release = stamp + delay(stamp, u_delay)

seed 000, Sec. 2.4 uses one time-varying delay ``0 <= tau(t) <= tau_bar`` on all neighbour
information and no packet loss; :class:`FunctionDelay` reproduces it (e.g.
``tau(t) = 0.2 - 0.2 cos t``, notes_000 Sec. 4). Random delays and packet loss
(:class:`UniformDelay`, :class:`BernoulliLoss`, :class:`GilbertElliottLoss`) are
extensions beyond the paper.

Random numbers
--------------
Every sample gets two uniforms on ``[0, 1)``, one for the loss decision and one for the
delay, from a counter-based generator keyed by ``(seed, sender, receiver, seq)`` (see
:func:`counter_uniforms`). A decision therefore depends neither on arrival order nor on
which process evaluates it: the ROS nodes and the offline engine agree sample by sample.
The generator is :class:`numpy.random.SeedSequence` hashing the key; measured cost is
about 10 us per sample (pure Python, numpy 2.x), i.e. about 15 ms of CPU per second for
50 Hz x 30 links, which is acceptable.

"""

from __future__ import annotations

import bisect
from collections import deque
import copy
import math
from typing import Callable, NamedTuple

import numpy as np

__all__ = [
    'BernoulliLoss', 'ConstantDelay', 'FunctionDelay', 'GilbertElliottLoss', 'Link',
    'LinkStats', 'NoDelay', 'NoLoss', 'Sample', 'UniformDelay', 'counter_uniforms',
]

#: Domain tag of the link streams in :func:`counter_uniforms` (faults use another tag).
DOMAIN_LINK = 0x4C494E4B
#: Longest run of unseen sequence numbers a stateful loss chain is advanced through.
MAX_GAP = 4096
#: Hard bound on the number of samples waiting for release on one link.
MAX_PENDING = 10000
#: Experienced delays a link keeps for inspection (``LinkStats.delays``).
KEPT_DELAYS = 10000

_TWO_M53 = 1.0 / 9007199254740992.0
#: What a link passes to models that read no uniform (``draws = False``).
_NO_DRAW = (0.0, 0.0)


def counter_uniforms(key, n: int = 2) -> list[float]:
    """
    Return ``n`` uniforms on ``[0, 1)`` determined by an integer key alone.

    Parameters
    ----------
    key : sequence of int
        Non-negative integers, e.g. ``(DOMAIN_LINK, seed, sender, receiver, seq)``.
    n : int
        Number of uniforms.

    Returns
    -------
    list of float
        ``n`` numbers with 53 random bits each. The same key gives the same numbers in
        every process and on every platform (``numpy.random.SeedSequence`` hashing).

    """
    words = np.random.SeedSequence([int(k) for k in key]).generate_state(n, np.uint64)
    return [(w >> 11) * _TWO_M53 for w in words.tolist()]


def _finite(name: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(out):
        raise ValueError(f'{name} must be finite, got {value!r}')
    return out


def _index(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f'{name} must be a non-negative integer, got {value!r}')
    if value < 0:
        raise ValueError(f'{name} must be a non-negative integer, got {value!r}')
    return int(value)


def _probability(name: str, value) -> float:
    p = _finite(name, value)
    if not 0.0 <= p <= 1.0:
        raise ValueError(f'{name} must be in [0, 1], got {value!r}')
    return p


class Sample(NamedTuple):
    """One stored sample: sender's stamp, sequence number, payload and release time."""

    stamp: float
    seq: int
    payload: np.ndarray
    release: float


# ----------------------------------------------------------------------------- delays


class NoDelay:
    """Deliver at the stamp (zero artificial delay)."""

    max_delay = 0.0
    draws = False           # reads no uniform: the link need not draw one

    def delay(self, stamp: float, u: float) -> float:
        """Return 0."""
        return 0.0

    def __repr__(self) -> str:
        """Return a readable description."""
        return 'NoDelay()'


class ConstantDelay:
    """
    Delay every sample by the same ``tau >= 0`` seconds.

    Parameters
    ----------
    tau : float
        The delay in seconds.

    """

    def __init__(self, tau: float):
        """Validate and store the parameters (see the class docstring)."""
        self.tau = _finite('tau', tau)
        if self.tau < 0.0:
            raise ValueError(f'tau must be >= 0, got {tau!r}')
        self.max_delay = self.tau
        self.draws = False

    def delay(self, stamp: float, u: float) -> float:
        """Return ``tau``."""
        return self.tau

    def __repr__(self) -> str:
        """Return a readable description."""
        return f'ConstantDelay({self.tau!r})'


class FunctionDelay:
    """
    Delay a sample stamped ``t`` by ``fn(t)``, clipped into ``[0, tau_max]``.

    This is the time-varying delay ``tau(t)`` of seed 000, Sec. 2.4
    (``0 <= tau(t) <= tau_bar``). The value of ``fn`` is clipped silently into
    ``[0, tau_max]`` so the delay never exceeds the bound the gains were checked for;
    the rate bound ``|tau'(t)| <= mu_bar < 1`` is the caller's business (not checked).

    Parameters
    ----------
    fn : callable
        Any callable of the stamp ``t`` returning a float, e.g. a
        ``ft_formation.core.expr.TimeFunction``.
    tau_max : float
        Upper bound ``tau_bar >= 0`` in seconds.

    """

    def __init__(self, fn: Callable[[float], float], tau_max: float):
        """Validate and store the parameters (see the class docstring)."""
        if not callable(fn):
            raise ValueError(f'fn must be callable, got {fn!r}')
        self.fn = fn
        self.tau_max = _finite('tau_max', tau_max)
        if self.tau_max < 0.0:
            raise ValueError(f'tau_max must be >= 0, got {tau_max!r}')
        self.max_delay = self.tau_max
        self.draws = False

    def delay(self, stamp: float, u: float) -> float:
        """
        Return ``fn(stamp)`` clipped into ``[0, tau_max]`` (``u`` is unused).

        Raises
        ------
        ValueError
            If ``fn(stamp)`` is not a finite number.

        """
        value = float(self.fn(stamp))
        if not math.isfinite(value):
            raise ValueError(f'delay function returned {value!r} at t={stamp!r}')
        return min(max(value, 0.0), self.tau_max)

    def __repr__(self) -> str:
        """Return a readable description."""
        return f'FunctionDelay({self.fn!r}, {self.tau_max!r})'


class UniformDelay:
    """
    Delay each sample by ``u * tau_max``, uniform on ``[0, tau_max)`` (extension).

    Parameters
    ----------
    tau_max : float
        Upper bound in seconds, ``>= 0``.

    """

    def __init__(self, tau_max: float):
        """Validate and store the parameters (see the class docstring)."""
        self.tau_max = _finite('tau_max', tau_max)
        if self.tau_max < 0.0:
            raise ValueError(f'tau_max must be >= 0, got {tau_max!r}')
        self.max_delay = self.tau_max

    def delay(self, stamp: float, u: float) -> float:
        """Return ``u * tau_max``."""
        return u * self.tau_max

    def __repr__(self) -> str:
        """Return a readable description."""
        return f'UniformDelay({self.tau_max!r})'


# ------------------------------------------------------------------------------- loss


class NoLoss:
    """Never lose a sample."""

    stateful = False
    mean_loss = 0.0
    draws = False

    def lost(self, u: float) -> bool:
        """Return False."""
        return False

    def reset(self) -> None:
        """Do nothing (no state)."""

    def __repr__(self) -> str:
        """Return a readable description."""
        return 'NoLoss()'


class BernoulliLoss:
    """
    Lose each sample independently with probability ``p`` (extension).

    Parameters
    ----------
    p : float
        Loss probability in ``[0, 1]``.

    """

    stateful = False

    def __init__(self, p: float):
        """Validate and store the parameters (see the class docstring)."""
        self.p = _probability('p', p)
        self.mean_loss = self.p

    def lost(self, u: float) -> bool:
        """Return ``u < p``."""
        return u < self.p

    def reset(self) -> None:
        """Do nothing (no state)."""

    def __repr__(self) -> str:
        """Return a readable description."""
        return f'BernoulliLoss({self.p!r})'


class GilbertElliottLoss:
    """
    Bursty loss from a two-state (good/bad) Markov chain (extension).

    The chain starts in the good state (seed 000, A3: no loss at the initial time) and is
    advanced once per offered sample, in ``seq`` order, before that sample's loss is
    decided: good -> bad with probability ``p_gb``, bad -> good with probability ``p_bg``.
    In the good state a sample is lost with probability ``loss_good``, in the bad state
    with ``loss_bad``. One uniform ``u`` per sample drives both draws: the transition is
    ``u < P(next = bad)``, and the conditional uniform ``u / P`` (or ``(u - P) / (1 - P)``)
    decides the loss, which is exact in distribution.

    The stationary probability of the bad state is ``pi_b = p_gb / (p_gb + p_bg)``, so the
    long-run loss rate is ``mean_loss = pi_b * loss_bad + (1 - pi_b) * loss_good``. Bad
    periods last a geometric number of samples with mean ``1 / p_bg``; with the default
    ``loss_good = 0, loss_bad = 1`` these are the loss bursts.

    Parameters
    ----------
    p_gb, p_bg : float
        Transition probabilities in ``[0, 1]``, not both zero.
    loss_good, loss_bad : float
        Loss probabilities in the good and bad states, in ``[0, 1]``.

    """

    stateful = True

    def __init__(self, p_gb: float, p_bg: float, loss_good: float = 0.0,
                 loss_bad: float = 1.0):
        """Validate and store the parameters (see the class docstring)."""
        self.p_gb = _probability('p_gb', p_gb)
        self.p_bg = _probability('p_bg', p_bg)
        self.loss_good = _probability('loss_good', loss_good)
        self.loss_bad = _probability('loss_bad', loss_bad)
        if self.p_gb + self.p_bg <= 0.0:
            raise ValueError('p_gb and p_bg must not both be zero')
        self.bad = False

    @property
    def pi_bad(self) -> float:
        """Return the stationary probability of the bad state, ``p_gb / (p_gb + p_bg)``."""
        return self.p_gb / (self.p_gb + self.p_bg)

    @property
    def mean_loss(self) -> float:
        """Return the stationary loss rate ``pi_b loss_bad + (1 - pi_b) loss_good``."""
        pi_b = self.pi_bad
        return pi_b * self.loss_bad + (1.0 - pi_b) * self.loss_good

    def lost(self, u: float) -> bool:
        """Advance the chain one step with ``u`` and return whether the sample is lost."""
        p_bad = (1.0 - self.p_bg) if self.bad else self.p_gb
        if u < p_bad:
            self.bad = True
            v = u / p_bad
            return v < self.loss_bad
        self.bad = False
        v = (u - p_bad) / (1.0 - p_bad)
        return v < self.loss_good

    def reset(self) -> None:
        """Return the chain to the good state."""
        self.bad = False

    def __repr__(self) -> str:
        """Return a readable description."""
        return (f'GilbertElliottLoss({self.p_gb!r}, {self.p_bg!r}, '
                f'loss_good={self.loss_good!r}, loss_bad={self.loss_bad!r})')


# ------------------------------------------------------------------------------ stats


class LinkStats:
    """
    Counters of one link.

    Attributes
    ----------
    sent : int
        Samples offered.
    delivered : int
        Samples that became the sample in use (returned by ``latest``), once each.
    dropped : int
        Samples lost by the loss model.
    expired : int
        Samples refused by ``latest`` because they were older than ``max_age`` (once
        each; a sample may have been delivered before it expired).
    discarded : int
        Stored samples removed without ever being returned: superseded by a newer sample
        released no later, stamped no newer than the sample in use, expired before first
        use, or pushed out by the ``MAX_PENDING`` bound.
    delays : list of float
        ``now - stamp`` at the first ``latest`` call that returned each delivered sample:
        the delay the receiver experienced (``>=`` the artificial delay); the last
        ``KEPT_DELAYS`` of them (a long run must not grow without bound: issue 13, item
        11), while mean, max and min in :meth:`as_dict` cover every delivery.

    Notes
    -----
    ``sent == dropped + delivered + discarded + pending`` holds at all times, with
    ``pending`` the number of samples still waiting for release (:attr:`Link.pending`).

    """

    def __init__(self):
        """Validate and store the parameters (see the class docstring)."""
        self.sent = 0
        self.delivered = 0
        self.dropped = 0
        self.expired = 0
        self.discarded = 0
        self._recent: deque = deque(maxlen=KEPT_DELAYS)
        self._delay_sum = 0.0
        self._delay_count = 0
        self._delay_max = -math.inf
        self._delay_min = math.inf

    @property
    def delays(self) -> list[float]:
        """Return the last ``KEPT_DELAYS`` experienced delays, oldest first."""
        return list(self._recent)

    def add_delay(self, delay: float) -> None:
        """Count the delay experienced by one delivered sample."""
        self._recent.append(delay)
        # Summed in delivery order, as sum() over the list was: the same mean.
        self._delay_sum += delay
        self._delay_count += 1
        self._delay_max = max(self._delay_max, delay)
        self._delay_min = min(self._delay_min, delay)

    def as_dict(self) -> dict:
        """
        Return the counts and the mean/max/min of the experienced delays.

        Returns
        -------
        dict
            Keys ``sent, delivered, dropped, expired, discarded, delay_mean, delay_max,
            delay_min`` (delay entries are None before the first delivery).

        """
        some = self._delay_count > 0
        return {
            'sent': self.sent, 'delivered': self.delivered, 'dropped': self.dropped,
            'expired': self.expired, 'discarded': self.discarded,
            'delay_mean': self._delay_sum / self._delay_count if some else None,
            'delay_max': self._delay_max if some else None,
            'delay_min': self._delay_min if some else None,
        }

    def __repr__(self) -> str:
        """Return a readable description."""
        return f'LinkStats({self.as_dict()!r})'


# ------------------------------------------------------------------------------- link


class Link:
    """
    Receiver-side model of the directed link ``sender -> receiver``.

    Parameters
    ----------
    sender, receiver : int
        0-based agent indices (they key the random numbers).
    delay : delay model
        :class:`NoDelay`, :class:`ConstantDelay`, :class:`FunctionDelay` or
        :class:`UniformDelay` (anything with ``delay(stamp, u)`` and ``max_delay``).
    loss : loss model
        :class:`NoLoss`, :class:`BernoulliLoss` or :class:`GilbertElliottLoss`. The link
        works on its own copy, so one model instance may configure several links.
    max_age : float or None
        Oldest usable information in seconds (``now - stamp <= max_age``); None means no
        limit.
    seed : int
        Non-negative run seed.

    Notes
    -----
    * Sequence numbers must be unique per link. A stateful loss chain
      (:class:`GilbertElliottLoss`) is advanced through every sequence number from 0 in
      order, including ones never offered (lost before reaching the link), so its
      decisions do not depend on the offer order either. A jump of more than ``MAX_GAP``
      numbers restarts the chain in its good state at the new number. An offer whose
      ``seq`` is behind the chain and was already decided (a duplicate, or more than
      ``MAX_GAP`` behind) is counted as dropped.
    * Samples that can never be returned are discarded at once: a sample stamped no
      newer than the sample in use, and a sample superseded by a newer one released no
      later. The pending store is therefore a list increasing in both stamp and release;
      it is further bounded by ``MAX_PENDING`` (oldest discarded first).

    """

    def __init__(self, sender: int, receiver: int, delay=None, loss=None,
                 max_age: float | None = None, seed: int = 0):
        """Validate and store the parameters (see the class docstring)."""
        self.sender = _index('sender', sender)
        self.receiver = _index('receiver', receiver)
        self.seed = _index('seed', seed)
        self.delay = NoDelay() if delay is None else delay
        for attr in ('delay', 'max_delay'):
            if not hasattr(self.delay, attr):
                raise ValueError(f'delay model {self.delay!r} has no {attr!r}')
        self.loss = copy.deepcopy(NoLoss() if loss is None else loss)
        if not hasattr(self.loss, 'lost'):
            raise ValueError(f"loss model {self.loss!r} has no 'lost'")
        if hasattr(self.loss, 'reset'):
            self.loss.reset()
        self._stateful = bool(getattr(self.loss, 'stateful', False))
        # The per-sample uniforms (a SeedSequence hash, ~10 us) only where a model reads
        # them; a model that does not say ('draws') is given them. The numbers a link
        # draws depend on the key alone, so skipping them changes no other decision.
        self._draws = bool(getattr(self.loss, 'draws', True)
                           or getattr(self.delay, 'draws', True))
        if max_age is not None:
            max_age = _finite('max_age', max_age)
            if max_age <= 0.0:
                raise ValueError(f'max_age must be > 0 or None, got {max_age!r}')
        self.max_age = max_age
        self.stats = LinkStats()
        self._key = (DOMAIN_LINK, self.seed, self.sender, self.receiver)
        self._pending: list[Sample] = []
        self._keys: list[tuple[float, int]] = []
        self._current: Sample | None = None
        self._current_used = False
        self._current_expired = False
        self._chain_head = 0          # next seq the stateful loss chain will decide
        self._chain_cache: dict[int, bool] = {}

    # -- random decisions
    def _uniforms(self, seq: int) -> list[float]:
        return counter_uniforms(self._key + (seq,), 2)

    def _lost(self, seq: int, u_loss: float) -> bool:
        if not self._stateful:
            return bool(self.loss.lost(u_loss))
        if seq < self._chain_head:
            decision = self._chain_cache.pop(seq, None)
            return True if decision is None else decision
        if seq - self._chain_head > MAX_GAP:
            self.loss.reset()
            self._chain_cache.clear()
            self._chain_head = seq
        for k in range(self._chain_head, seq):
            self._chain_cache[k] = bool(self.loss.lost(self._uniforms(k)[0]))
        self._chain_head = seq + 1
        if len(self._chain_cache) > MAX_GAP:
            low = self._chain_head - MAX_GAP
            for k in [k for k in self._chain_cache if k < low]:
                del self._chain_cache[k]
        return bool(self.loss.lost(u_loss))

    # -- public API
    @property
    def pending(self) -> int:
        """Return the samples not accounted for yet: unreleased, or released but unused."""
        held = int(self._current is not None and not self._current_used
                   and not self._current_expired)
        return len(self._pending) + held

    def advance(self, now: float) -> None:
        """
        Release what is due at ``now`` without using it (a link the topology leaves unused).

        The newest released sample becomes the one :meth:`latest` returns first when the
        link is used again; the others, and a released sample that was never used, count
        as discarded (superseded). Nothing counts as delivered.
        """
        now = float(now)
        pending = self._pending
        n = 0
        while n < len(pending) and pending[n].release <= now:
            n += 1
        if not n:
            return
        if self._current is not None and not self._current_used and not self._current_expired:
            self.stats.discarded += 1
        self.stats.discarded += n - 1
        self._current = pending[n - 1]
        self._current_used = False
        self._current_expired = False
        del pending[:n]
        del self._keys[:n]

    def offer(self, stamp: float, seq: int, payload: np.ndarray) -> bool:
        """
        Offer one sample as it arrives at the receiver.

        Parameters
        ----------
        stamp : float
            Sender's scenario time of the sample.
        seq : int
            Sender's sequence number (non-negative, unique per link).
        payload : array_like
            Data; a read-only copy is stored.

        Returns
        -------
        bool
            False if the loss model dropped the sample, True otherwise (the sample may
            still be superseded before it is used).

        """
        stamp = _finite('stamp', stamp)
        seq = _index('seq', seq)
        self.stats.sent += 1
        u_loss, u_delay = self._uniforms(seq) if self._draws else _NO_DRAW
        if self._lost(seq, u_loss):
            self.stats.dropped += 1
            return False
        release = stamp + float(self.delay.delay(stamp, u_delay))
        data = np.array(payload, copy=True)
        data.setflags(write=False)
        sample = Sample(stamp, seq, data, release)
        key = (stamp, seq)
        cur = self._current
        if cur is not None and key <= (cur.stamp, cur.seq):
            self.stats.discarded += 1
            return True
        pos = bisect.bisect_left(self._keys, key)
        if pos < len(self._pending) and self._pending[pos].release <= release:
            self.stats.discarded += 1          # a newer sample is released no later
            return True
        first = pos
        while first > 0 and self._pending[first - 1].release >= release:
            first -= 1
        self.stats.discarded += pos - first
        self._pending[first:pos] = [sample]
        self._keys[first:pos] = [key]
        if len(self._pending) > MAX_PENDING:
            excess = len(self._pending) - MAX_PENDING
            del self._pending[:excess]
            del self._keys[:excess]
            self.stats.discarded += excess
        return True

    def latest(self, now: float) -> Sample | None:
        """
        Return the newest-by-stamp sample released at or before ``now``.

        The sample in use is held (returned again) until a newer one is released; an older
        sample released after a newer one is never returned.

        Parameters
        ----------
        now : float
            Receiver's scenario time.

        Returns
        -------
        Sample or None
            None before the first release, or when the newest released sample is older
            than ``max_age`` (``now - stamp > max_age``; counted once in
            ``stats.expired``).

        """
        now = float(now)
        n = 0
        pending = self._pending
        while n < len(pending) and pending[n].release <= now:
            n += 1
        if n:
            self.stats.discarded += n - 1      # superseded before anyone looked
            if (self._current is not None and not self._current_used
                    and not self._current_expired):
                self.stats.discarded += 1      # released by advance(), never used
            self._current = pending[n - 1]
            self._current_used = False
            self._current_expired = False
            del pending[:n]
            del self._keys[:n]
        cur = self._current
        if cur is None:
            return None
        if self.max_age is not None and now - cur.stamp > self.max_age:
            if not self._current_expired:
                self._current_expired = True
                self.stats.expired += 1
                if not self._current_used:
                    self.stats.discarded += 1
            return None
        if not self._current_used:
            self._current_used = True
            self.stats.delivered += 1
            self.stats.add_delay(now - cur.stamp)
        return cur

    def __repr__(self) -> str:
        """Return a readable description."""
        return (f'Link({self.sender} -> {self.receiver}, delay={self.delay!r}, '
                f'loss={self.loss!r}, max_age={self.max_age!r}, seed={self.seed})')
