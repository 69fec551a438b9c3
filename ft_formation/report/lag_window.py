"""
Lag statistics over the last messages: receive time minus header stamp.

One idea, used at two hops (issue 12): the recorder's lag of what it records
(``report/recording_progress.py``) and each agent's lag of its neighbours' outputs, the
exchange the controller depends on (``ros/inputs.py``). Both report the same figures, so
a benchmark can put either beside a bare-rclpy baseline measured at the same hop.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['LAG_WINDOW', 'LagWindow']

#: Messages over which the lag percentiles are taken.
LAG_WINDOW = 5000


class LagWindow:
    """
    The last ``size`` lags, their count, maximum and how many exceeded one period.

    Parameters
    ----------
    dt : float
        The control period (s): a lag above it is counted in ``above_dt``.
    size : int, optional
        How many of the latest lags the percentiles are taken over.

    """

    def __init__(self, dt: float, size: int = LAG_WINDOW):
        """Start with no message seen."""
        self.dt = float(dt)
        self._values = np.full(int(size), np.nan)
        self.count = self.above_dt = 0
        self.max = -math.inf

    def add(self, lag: float) -> None:
        """Count one message received ``lag`` s after its stamp (non-finite ignored)."""
        if not math.isfinite(lag):
            return
        self._values[self.count % self._values.size] = lag
        self.count += 1
        self.above_dt += int(lag > self.dt)
        self.max = max(self.max, lag)

    def stats(self) -> dict:
        """Return ``{messages, p50_s, p99_s, max_s, above_dt}`` (None where nothing came)."""
        seen = self._values[:min(self.count, self._values.size)]
        p50, p99 = (float(p) for p in np.percentile(seen, (50, 99))) if seen.size else (None,) * 2
        return {'messages': self.count, 'p50_s': p50, 'p99_s': p99,
                'max_s': self.max if self.count else None, 'above_dt': self.above_dt}

    def diagnostic_values(self, prefix: str) -> dict:
        """Return :meth:`stats` as flat ``/diagnostics`` values ``<prefix>.<stat>``."""
        return {f'{prefix}.{key}': 'nan' if value is None else value
                for key, value in self.stats().items()}
