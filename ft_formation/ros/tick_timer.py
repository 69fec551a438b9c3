"""
An agent process's timer, aligned to the run's tick grid (issue 12: cost per agent).

An agent runs tick k once the run clock has reached ``t_k = k dt``. A timer of period
``dt`` started at an arbitrary moment would run each tick up to a whole period after it
was due; the agents therefore polled at ``dt / 4``, four timer callbacks per tick, each
costing about as much as rclpy's share of a tick. This timer polls at ``dt / 4`` only
until the run's origin is known and t >= 0. Its first call after that *aims*: before
running the due ticks it sets the period to the time left until the next tick is due
plus ``LEAD`` periods, restarts (``Timer.reset``: the next call one period from now) and
sets the period back to ``dt`` without restarting (rcl takes a new period for the calls
after the next one). The timer then fires once per tick, ``LEAD`` periods after each is
due plus the executor's wake-up latency. rcl schedules a timer's calls on an absolute
grid of its clock, the same ROS clock the run clock reads, so the phase does not drift;
a late callback still runs every tick that is due (the agent's catch-up), and the grid
does not move. A call more than ``ALIGN_WITHIN`` periods after a due time aims again.

An earlier version restarted the timer with the period ``dt`` at the aimed call itself:
the grid then started where that call happened to run, so one call's wake-up latency
(and, before that, the step it ran) was added to every later tick (tick lateness p50
2.6 ms at 50 Hz, against LEAD = 0.4 ms, measured with ``scripts/bench_scale.py``).

References
----------
rclpy ``Timer.timer_period_ns`` and ``Timer.reset`` (rclpy.timer, Jazzy).

"""

from __future__ import annotations

import math

__all__ = ['ALIGN_WITHIN', 'AlignedTickTimer', 'LEAD', 'next_period', 'phase_in_period']

#: Aim this many periods after a tick's due time (well below a period, above jitter).
LEAD = 0.02
#: A call more than this many periods after a tick's due time aims the timer again.
ALIGN_WITHIN = 0.125


def phase_in_period(t: float, dt: float) -> float:
    """Return how far scenario time ``t`` (>= 0) is past the last tick's due time, in periods."""
    return math.fmod(t, dt) / dt


def next_period(t: float, dt: float) -> float:
    """Return the time (s) from scenario time ``t`` to ``LEAD`` periods after the next due time."""
    return (1.0 - phase_in_period(t, dt) + LEAD) * dt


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
        once aligned, none for ticks a late call caught up.
    aims : int
        Times the timer was aimed at the grid (``timing.aims``): one, plus one per call
        that came more than ``ALIGN_WITHIN`` periods after a due time.
    aligned_at : float or None
        Scenario time at which the timer was first aimed.

    """

    def __init__(self, node, dt: float, clock_t, step):
        """Start polling at ``dt / 4``."""
        self.dt = float(dt)
        self._clock_t = clock_t
        self._step = step
        self.calls = self.aims = 0
        self.aligned_at = None
        self._timer = node.create_timer(self.dt / 4.0, self._on_timer)

    def _on_timer(self) -> None:
        t = self._clock_t()
        if t is not None and t >= 0.0:
            self.calls += 1
            if self.aligned_at is None or phase_in_period(t, self.dt) > ALIGN_WITHIN:
                self._aim(t)
        self._step()

    def _aim(self, t: float) -> None:
        """Make the next call ``LEAD`` periods after the next due time, then every ``dt``."""
        self._timer.timer_period_ns = max(int(round(next_period(t, self.dt) * 1e9)), 1)
        self._timer.reset()
        self._timer.timer_period_ns = int(round(self.dt * 1e9))
        self.aims += 1
        if self.aligned_at is None:
            self.aligned_at = t
