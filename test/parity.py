"""
The parity rule of the integration tests (``ft_formation/report/parity.py``), asserted.

A run over ROS and the offline engine's run of the same scenario agree when each
agent's RMS over a window of ``|e_i(t)|`` is within 10 % + ``tol`` of the offline one.
"""

from ft_formation.report.parity import per_agent_rms, TOLERANCE, within_rule
import numpy as np


def assert_rms_parity(ros: np.ndarray, off: np.ndarray, window: np.ndarray,
                      tol: float = TOLERANCE) -> None:
    """Assert the parity rule on per-agent arrays ``(agents, ticks, dim)`` of both runs."""
    a, b = per_agent_rms(ros, window), per_agent_rms(off, window)
    assert within_rule(a, b, tol), (a, b)


def require_real_time(run_dir, agents: int, ticks: int) -> dict:
    """
    Return the run's agent timing; skip, with the figures, when it fell behind real time.

    Parity presupposes real time: an agent that runs its ticks late uses neighbour
    samples that expired, which the offline engine never does (issue 12). What must
    hold on any machine is asserted first: every one of ``agents`` agents reported its
    timing (at most ``ticks`` ticks: its last report may precede its last tick by up to
    the one-second diagnostics period) and the recorder has every agent's last tick
    (``summary.json``). ``run_dir`` is the run script's ``--out``.
    """
    import json
    from pathlib import Path
    from ft_formation.report.bag import agent_timing, LATE_SHARE_LIMIT
    import pytest
    run_dir = Path(run_dir)
    timing = agent_timing(run_dir / 'bag')
    assert len(timing['per_agent']) == agents, timing
    assert all(0 < e.get('ticks', 0) <= ticks for e in timing['per_agent'].values()), timing
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['recorder']['last_tick_missing'] == [], summary['recorder']
    if timing['fell_behind']:
        pytest.skip(f"the machine did not keep real time: {timing['late_fraction']:.1%} of "
                    f'the ticks ran late (limit {LATE_SHARE_LIMIT:.0%}), worst '
                    f"{timing['worst_lateness_s']:.3f} s, bursts of up to "
                    f"{timing['burst_max']:.0f} ticks (issue 12)")
    return timing
