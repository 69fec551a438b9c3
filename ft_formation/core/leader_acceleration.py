"""
The leader's acceleration ``P_0d''`` in a follower's feed-forward: declared or received.

A leader-follower law that cancels the leader's motion needs ``P_0d''(t)`` in every
follower (Eq. (19) of seed 003). The paper assumes it known to all (Assumption A1): the
declared form is that reading, expressions of ``t``. The received form is our departure,
for a leader whose trajectory the followers do not know (a real or a remote-controlled
one): the follower differences the velocities it receives, at their stamps::

    a_j = (v_j(s) - v_j(s')) / (s - s')      (s > s' the two latest stamps from j)

and uses the leader's ``a_0`` when the leader is among the samples in use; otherwise the
weighted mean ``sum_j a_ij a_j / sum_j a_ij`` over its neighbours (a follower that is not
pinned: in formation each ``P_j - D_j`` moves with the leader, so its second derivative
tends to ``P_0d''``; during transients it carries the neighbours' own accelerations, which
is the price of not receiving the leader). With no rate yet (fewer than two stamps from
any sender) the estimate is 0; between new stamps it holds. An optional first-order
filter of time constant ``T`` (exact discretisation, ``1 - exp(-dt / T)``) smooths a
noisy velocity. The estimate lags the truth by the link delay plus half the stamp gap.

References
----------
Zhang et al., Drones 2025, 9(9), 630 (seed 003): Eq. (19) (the feed-forward ``P_0d''``),
Assumption A1 (``P_0d''`` bounded and known).

"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['DeclaredAcceleration', 'ReceivedAcceleration']


class DeclaredAcceleration:
    """``P_0d''(t)`` known to the follower (Assumption A1): a function of time."""

    source = 'declared'

    def __init__(self, fn):
        """Keep the declared ``VectorFunction``."""
        self.fn = fn
        self.estimate = None

    def __call__(self, t: float, consensus) -> np.ndarray:
        """Return ``P_0d''(t)`` (``consensus`` unused)."""
        self.estimate = self.fn(t)
        return self.estimate


class ReceivedAcceleration:
    """
    ``P_0d''`` from received velocities (module docstring).

    Parameters
    ----------
    leader : int
        The leader's 0-based agent index.
    velocity : sequence of int
        Payload entries of the velocity (the same in every sender's payload).
    dt : float
        Control period (s), for the filter.
    time_constant : float
        First-order filter time constant ``T`` (s); 0 for none.

    Attributes
    ----------
    estimate : numpy.ndarray
        The estimate of the last call.
    source : str
        ``'leader'``, ``'neighbours'`` or ``'none'`` (holding) for the last call.

    """

    def __init__(self, leader: int, velocity, dt: float, time_constant: float = 0.0):
        """Start with no samples and a zero estimate."""
        self.leader = int(leader)
        self.vel = np.asarray(velocity, dtype=int)
        self.alpha = 1.0 if time_constant <= 0.0 else -math.expm1(-dt / time_constant)
        self._last: dict[int, tuple[float, np.ndarray]] = {}
        self._rate: dict[int, np.ndarray] = {}
        self._raw = np.zeros(self.vel.size)
        self.estimate = np.zeros(self.vel.size)
        self.source = 'none'

    def _take(self, sample) -> None:
        """Update the sender's rate when its sample carries a newer stamp."""
        j, stamp = sample.sender, sample.stamp
        v = np.asarray(sample[2], dtype=float)[self.vel]
        last = self._last.get(j)
        if last is not None and stamp <= last[0]:
            return          # the held sample again (or an older one): nothing new
        if last is not None:
            self._rate[j] = (v - last[1]) / (stamp - last[0])
        self._last[j] = (stamp, v)

    def __call__(self, t: float, consensus) -> np.ndarray:
        """Return the estimate of ``P_0d''`` from this period's samples in use."""
        senders = []
        for sample in consensus:
            self._take(sample)
            senders.append((sample.sender, float(sample[0])))
        if any(j == self.leader for j, _ in senders) and self.leader in self._rate:
            self._raw, self.source = self._rate[self.leader], 'leader'
        else:
            rated = [(j, w) for j, w in senders if j in self._rate and w > 0.0]
            total = sum(w for _, w in rated)
            if total > 0.0:
                self._raw = sum(w * self._rate[j] for j, w in rated) / total
                self.source = 'neighbours'
            else:
                self.source = 'none'
        self.estimate = self.estimate + self.alpha * (self._raw - self.estimate)
        return self.estimate
