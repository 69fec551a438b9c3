"""
The ROS-vs-offline parity rule, in one place (integration tests, benchmarks, reports).

A run over ROS and the offline engine's run of the same scenario agree when each
agent's RMS over a window of ``|e_i(t)|`` (the formation error, or another per-agent
vector) is within 10 % + ``tol`` of the offline one. Over ROS a neighbour's sample may
arrive too late for the tick the offline engine uses it at (real delivery times; never
too early: an agent holds a sample of a tick it has not run yet, ``core/agent.py``), so
the two runs may differ by a little, never by a different behaviour.
:func:`same_samples_share` measures how often the two used the same samples.
"""

from __future__ import annotations

import numpy as np

__all__ = ['RELATIVE', 'TOLERANCE', 'per_agent_rms', 'rule_words', 'same_samples_share',
           'within_rule']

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


def same_samples_share(ros, off) -> float | None:
    """
    Return the share of the offline run's neighbour-sample uses that ROS made alike.

    A use is one (agent, neighbour, tick) at which the offline trace used a sample
    (``Trace.used_stamp``); ROS made it alike when it used the sample of the same stamp
    at that tick. None when the offline run used no samples (or the traces have none).
    """
    same = total = 0
    for ours, theirs in zip(ros.used_stamp or (), off.used_stamp or ()):
        for j, stamps in (theirs or {}).items():
            offline = np.asarray(stamps, dtype=float)
            used = np.isfinite(offline)
            mine = np.asarray((ours or {}).get(j, np.full(offline.shape, np.nan)), float)
            n = min(len(mine), len(offline))
            total += int(used.sum())
            same += int(np.sum(used[:n] & (mine[:n] == offline[:n])))
    return same / total if total else None
