"""
How far behind the recorder is, and whether every agent's last tick has arrived.

The recorder writes messages raw; of an agent's ``output`` and ``telemetry`` it reads
only the header stamp (the first eight bytes after the CDR encapsulation: ``int32 sec``,
``uint32 nanosec``), which is the run's start time plus the tick's scenario time. Two
uses (issue 12, the recorder must keep up and say so):

* the **lag**, receive time minus stamp, per topic kind (``report/lag_window.py``: p50,
  p99 over the last ``LAG_WINDOW`` messages, max, and the count above one control
  period), on ``/diagnostics`` and in the summary;
* the **end**: the recorder stops once every agent's output of its last tick has been
  recorded (plus ``SETTLE`` s for the telemetry sent with it), or ``STRAGGLER_WAIT`` s
  of scenario time after the end at the latest, and says which agents it waited for in
  vain. Before, it stopped at ``duration + 1 s`` whatever was still on its way, and a run
  that fell behind lost its last seconds from the bag.
"""

from __future__ import annotations

import math
import struct

from ft_formation.report.lag_window import LAG_WINDOW, LagWindow

__all__ = ['LAG_WINDOW', 'RecordingProgress', 'SETTLE', 'STRAGGLER_WAIT', 'header_stamp']
#: Seconds after the last agent's final output for the telemetry of the same tick.
SETTLE = 0.5
#: Seconds of scenario time past ``duration`` after which the recorder stops anyway.
STRAGGLER_WAIT = 10.0


def header_stamp(data: bytes) -> float | None:
    """Return the header stamp (s) of a serialized CDR message, None if unreadable."""
    if len(data) < 12 or data[0] != 0:
        return None
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    if nanosec >= 1_000_000_000:
        return None
    return sec + nanosec * 1e-9


class RecordingProgress:
    """
    Lag statistics and the last stamp recorded per agent.

    Parameters
    ----------
    n_agents : int
        Team size.
    duration, dt : float
        The run's length and control period (s).

    """

    def __init__(self, n_agents: int, duration: float, dt: float):
        """Start with nothing recorded."""
        self.n_agents = int(n_agents)
        self.duration, self.dt = float(duration), float(dt)
        self.last_output = {i: -math.inf for i in range(1, self.n_agents + 1)}
        self._lags = {kind: LagWindow(self.dt) for kind in ('output', 'telemetry')}
        self.all_final_at: float | None = None

    def record(self, kind: str, agent: int, data: bytes, now: float,
               start_time: float | None) -> None:
        """Count one ``output`` / ``telemetry`` message of ``agent`` received at ``now``."""
        stamp = header_stamp(data)
        if stamp is None or start_time is None or kind not in self._lags:
            return
        self._lags[kind].add(now - stamp)
        if kind == 'output' and agent in self.last_output:
            self.last_output[agent] = max(self.last_output[agent], stamp - start_time)
            if self.all_final_at is None and not self.missing():
                self.all_final_at = now

    def missing(self) -> list[int]:
        """Return the agents whose last tick's output has not been recorded."""
        last_tick = self.duration - 0.5 * self.dt
        return [i for i, t in self.last_output.items() if t < last_tick]

    def finished(self, t: float, now: float) -> bool:
        """Return whether to stop at scenario time ``t`` (wall time ``now``)."""
        if t <= self.duration + 1.0:
            return False
        if self.all_final_at is not None and now - self.all_final_at >= SETTLE:
            return True
        return t > self.duration + STRAGGLER_WAIT

    def lag(self) -> dict:
        """Return ``{kind: {messages, p50_s, p99_s, max_s, above_dt}}`` (None when empty)."""
        return {kind: window.stats() for kind, window in self._lags.items()}

    def diagnostic_values(self) -> dict:
        """Return the lag as flat ``/diagnostics`` key-values (``lag.<kind>.<stat>``)."""
        values = {}
        for kind, window in self._lags.items():
            values.update(window.diagnostic_values(f'lag.{kind}'))
        return values
