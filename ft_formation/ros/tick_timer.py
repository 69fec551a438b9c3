"""
An agent process's timer, aligned to the run's tick grid (issue 12: cost per agent).

An agent runs tick k once the run clock has reached ``t_k = k dt``. A timer of period
``dt`` started at an arbitrary moment would run each tick up to a whole period after it
was due; the agents therefore polled at ``dt / 4``, four timer callbacks per tick, each
costing about as much as rclpy's share of a tick. This timer polls at ``dt / 4`` only
until the run's origin is known and t >= 0. It then sets its period to the time left
until the next tick is due plus ``LEAD`` periods and restarts (``Timer.reset``: the next
call one period from now); that call, if it came within ``ALIGN_WITHIN`` periods after
the tick's due time, sets the period to ``dt`` and restarts again, so the timer fires
once per tick, ``LEAD`` periods after each is due (else it aims again). rcl schedules a
timer's calls on an absolute grid of its clock, the same ROS clock the run clock reads,
so the phase does not drift; a late callback still runs every tick that is due (the
agent's catch-up), and the grid does not move.

References
----------
rclpy ``Timer.timer_period_ns`` and ``Timer.reset`` (rclpy.timer, Jazzy).

"""

from __future__ import annotations

import math

__all__ = ['ALIGN_WITHIN', 'AlignedTickTimer', 'LEAD', 'next_period', 'phase_in_period']

#: Aim this many periods after a tick's due time (well below a period, above jitter).
LEAD = 0.02
#: A call this many periods (or less) after a tick's due time ends the alignment.
ALIGN_WITHIN = 0.125


def phase_in_period(t: float, dt: float) -> float:
    """Return how far scenario time ``t`` (>= 0) is past the last tick's due time, in periods."""
    return math.fmod(t, dt) / dt


def next_period(t: float, dt: float, aiming: bool) -> tuple[float, bool]:
    """
    Return the timer period to set at scenario time ``t`` and whether it is ``dt``.

    ``aiming`` says the timer was aimed at this call: if it came within ``ALIGN_WITHIN``
    periods after a due time, the period becomes ``dt`` (aligned); else the call is
    aimed at ``LEAD`` periods after the next due time.
    """
    phase = phase_in_period(t, dt)
    if aiming and phase <= ALIGN_WITHIN:
        return dt, True
    return (1.0 - phase + LEAD) * dt, False


class AlignedTickTimer:
    """
    Call ``step()`` once per control period, just after each tick is due.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the timer.
    dt : float
        Control period (s).
    clock_t : callable
        Scenario time now (s), None before the run's origin is known.
    step : callable
        Runs every tick that is due.

    Attributes
    ----------
    calls : int
        Timer callbacks since t = 0 (``timing.calls`` on ``/diagnostics``): one per tick
        once aligned (a few more while aligning), none for ticks a late call caught up.
    aligned_at : float or None
        Scenario time at which the timer took the period ``dt``.

    """

    def __init__(self, node, dt: float, clock_t, step):
        """Start polling at ``dt / 4``."""
        self.dt = float(dt)
        self._clock_t = clock_t
        self._step = step
        self.calls = 0
        self.aligned_at = None
        self._aiming = False
        self._timer = node.create_timer(self.dt / 4.0, self._on_timer)

    def _on_timer(self) -> None:
        t = self._clock_t()
        if t is not None and t >= 0.0:
            self.calls += 1
        self._step()
        if self.aligned_at is not None or t is None or t < 0.0:
            return
        t = self._clock_t()
        period, aligned = next_period(t, self.dt, self._aiming)
        self._timer.timer_period_ns = max(int(round(period * 1e9)), 1)
        self._timer.reset()
        self._aiming = True
        if aligned:
            self.aligned_at = t
