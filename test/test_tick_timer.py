"""The agent's timer aligned to the tick grid (``ft_formation/ros/tick_timer.py``), offline."""

from ft_formation.ros.tick_timer import (
    AlignedTickTimer, LEAD, next_period, phase_in_period)
from hypothesis import given, strategies as st
import pytest

DT = 0.02


class FakeTimer:
    """An rcl timer on an absolute grid: it fires at ``reset time + n period``."""

    def __init__(self, period_s, callback, now):
        self.timer_period_ns = int(round(period_s * 1e9))
        self.callback = callback
        self._now = now
        self.next = now() + period_s

    def reset(self):
        self.next = self._now() + self.timer_period_ns * 1e-9


class FakeNode:
    """Owns one FakeTimer and a clock the test moves."""

    def __init__(self):
        self.now = 0.0
        self.timer = None

    def create_timer(self, period_s, callback):
        self.timer = FakeTimer(period_s, callback, lambda: self.now)
        return self.timer

    def run(self, until, latency=0.0):
        """Fire the timer until ``until``; each call starts ``latency`` s after it is due."""
        while self.timer.next <= until:
            due = self.timer.next
            self.now = due + latency
            self.timer.next = due + self.timer.timer_period_ns * 1e-9
            self.timer.callback()


def _team(origin=0.3137, latency=0.0):
    """Return (node, ticker, ticks run as (k, time run)) with the run's t = 0 at ``origin``."""
    node = FakeNode()
    ran = []

    def clock_t():
        return node.now - origin

    def step():                    # the agent: every due tick, once
        t = clock_t()
        while t >= 0 and len(ran) * DT <= t:
            ran.append((len(ran), t))
    ticker = AlignedTickTimer(node, DT, clock_t, step)
    node.run(origin + 2.0, latency)
    return node, ticker, ran


def test_after_alignment_each_tick_runs_lead_after_it_is_due_one_call_each():
    node, ticker, ran = _team()
    assert ticker.aligned_at is not None and ticker.aligned_at < DT
    assert node.timer.timer_period_ns == int(round(DT * 1e9))
    late = [t - k * DT for k, t in ran if k * DT > ticker.aligned_at]
    assert max(late) == pytest.approx(LEAD * DT, abs=1e-9)
    assert min(late) == pytest.approx(LEAD * DT, abs=1e-9)
    assert ticker.aims == 1
    assert len(ran) - 2 <= ticker.calls <= len(ran) + 1       # polling made 4 per tick


@pytest.mark.parametrize('step_s, latency', [(0.1 * DT, 0.0), (0.0, 0.1 * DT)])
def test_neither_the_step_nor_one_late_call_shifts_the_grid(step_s, latency):
    """
    Ticks start LEAD (+ that call's latency) after they are due, whatever the aimed call.

    The timer used to restart with the period dt at the call it had aimed, after the
    step: that call's wake-up latency and the step's time went into every later tick
    (tick lateness p50 2.6 ms at 50 Hz, LEAD 0.4 ms). Here the aimed call is late (or
    its step slow) by 0.1 periods, the later calls are on time.
    """
    node = FakeNode()
    ran = []
    origin = 0.3137

    def clock_t():
        return node.now - origin

    def step():
        t = clock_t()
        while t >= 0 and len(ran) * DT <= t:
            ran.append((len(ran), t))
        if ticker.aims == 1 and len(ran) < 3:     # only around the aimed call
            node.now += step_s
    ticker = AlignedTickTimer(node, DT, clock_t, step)
    while node.timer.next <= origin + 2.0:
        due = node.timer.next
        aimed = ticker.aims == 0 and due + latency >= origin     # the call that aims
        node.now = due + (latency if aimed else 0.0)
        node.timer.next = due + node.timer.timer_period_ns * 1e-9
        node.timer.callback()
    late = [t - k * DT for k, t in ran if k >= 3]
    assert len(late) > 90
    assert max(late) == pytest.approx(LEAD * DT, abs=1e-9)
    assert min(late) == pytest.approx(LEAD * DT, abs=1e-9)


def test_calls_that_are_always_late_aim_again_and_every_tick_still_runs():
    # Every call starts 0.2 periods after it was due, beyond ALIGN_WITHIN: each call
    # aims the timer again; every tick still runs, under a period late.
    _, ticker, ran = _team(latency=0.2 * DT)
    assert ticker.aligned_at is not None and ticker.aims > 90
    assert [k for k, _ in ran] == list(range(len(ran))) and len(ran) >= 99
    assert max(t - k * DT for k, t in ran) < DT


def test_before_the_origin_it_polls_and_counts_no_call():
    node = FakeNode()
    ticker = AlignedTickTimer(node, DT, lambda: None, lambda: None)
    node.run(1.0)
    assert ticker.calls == 0 and ticker.aligned_at is None
    assert node.timer.timer_period_ns == int(round(DT / 4 * 1e9))


@given(t=st.floats(0.0, 1e4))
def test_the_aimed_call_lands_lead_after_a_due_time(t):
    """Invariant: the period set ends LEAD periods after a due time, within a period."""
    period = next_period(t, DT)
    assert 0.0 < period <= (1.0 + LEAD) * DT
    landing = phase_in_period(t + period, DT)
    assert min(abs(landing - LEAD), abs(landing - LEAD - 1.0)) < 1e-6
