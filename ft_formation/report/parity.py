"""
The ROS-vs-offline parity rule, in one place (integration tests, benchmarks, reports).

A run over ROS and the offline engine's run of the same scenario agree when each
agent's RMS over a window of ``|e_i(t)|`` (the formation error, or another per-agent
vector) is within 10 % + ``tol`` of the offline one. Over ROS a neighbour's sample may
arrive a period later or earlier than offline (real delivery times), so the two runs
differ by a little, never by a different behaviour.
"""

from __future__ import annotations

import numpy as np

__all__ = ['RELATIVE', 'TOLERANCE', 'per_agent_rms', 'rule_words', 'within_rule']

#: The rule's relative part (of the offline RMS) and its default absolute part.
RELATIVE = 0.10
TOLERANCE = 0.02


def per_agent_rms(values: np.ndarray, window: np.ndarray) -> np.ndarray:
    """Return, per agent, the RMS over ``window`` of the norm of ``values[agent, tick, :]``."""
    norm = np.linalg.norm(np.asarray(values, dtype=float)[:, window], axis=2)
    return np.sqrt(np.nanmean(norm ** 2, axis=1))


def rule_words(unit: str = '') -> str:
    """Return how a report states the rule: 'within 10% + 0.02<unit> of the offline one'."""
    return (f'within {RELATIVE:.0%} + {TOLERANCE:g}{unit} of the offline one '
            '(`report/parity.py`)')


def within_rule(ros, off, tol: float = TOLERANCE) -> bool:
    """
    Return True when every per-agent RMS of ``ros`` is within the rule of ``off``'s.

    Missing (None) or non-finite values, or no agents at all, fail the rule.
    """
    ros, off = list(ros), list(off)
    if not ros or len(ros) != len(off):
        return False
    for r, o in zip(ros, off):
        if r is None or o is None or not (np.isfinite(r) and np.isfinite(o)):
            return False
        if abs(r - o) > RELATIVE * o + tol:
            return False
    return True
