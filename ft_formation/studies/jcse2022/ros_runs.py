"""
The ROS runs of a jcse2022 case against the offline engine (``reproduce --ros``).

For each variant with a bag: whether the run kept real time (``report.bag.agent_timing``;
five agents at 500 Hz are heavy for two cores), each follower's output tracking error
``max_k |y_i - y_0|`` as RMS over t >= 1 s over ROS and offline with the parity rule
(``report/parity.py``, with an absolute part scaled to these errors), and the RMS gap
of the faulty followers' fault estimates after the onset. A variant whose offline run
stopped (the printed gains) is compared by where each run left every bound instead.

References
----------
Seed 001 (J. Control Sci. Eng. 2022, NSFC 61973278): Sec. 5, Eqs. (44)-(49) (the case
run here); the parity rule is the package's own (integration tests, ``bench_scale``).

"""

from __future__ import annotations

from ft_formation.core.engine import STATE_BOUND, with_duration
from ft_formation.report.parity import per_agent_rms, within_rule
import numpy as np

__all__ = ['escape_time', 'ros_rows']

#: Absolute part of the parity rule here: its default 0.02 suits formation errors of
#: order 0.1-1, but these tracking errors are about 0.01 (even 3 times off would pass).
PARITY_TOL = 1e-3
#: Fault onset of both cases (s) and the estimate's settling margin after it.
ONSET, SETTLE = 10.0, 0.5


def escape_time(trace) -> float | None:
    """Return the first time a recorded state is infinite or beyond the engine's bound."""
    x = np.asarray(trace.x, dtype=float)
    with np.errstate(invalid='ignore'):
        bad = np.abs(x) > STATE_BOUND        # inf counts; NaN is a tick the bag lacks
    hit = np.flatnonzero(bad.any(axis=(0, 2)))
    return float(trace.t[hit[0]]) if hit.size else None


def _timing(bag) -> str:
    from ft_formation.report.bag import agent_timing, timing_verdict
    return timing_verdict(agent_timing(bag))


def _fmt(values) -> str:
    return ' '.join(f'{v:.4g}' for v in values)


def ros_rows(bags: dict, scenarios: dict, traces: dict, faulty, duration=None) -> list[str]:
    """
    Return the report's lines comparing every bag of ``bags`` with its offline trace.

    ``bags``: ``{variant: bag directory}``; ``scenarios`` and ``traces``: the variants'
    scenarios and offline traces (same duration as the ROS runs); ``faulty``: agent ids.
    """
    # Read at call time: report.py imports this module, and the tests stand in for bags.
    from ft_formation.report.bag import scenario_trace_from_bag
    from ft_formation.studies.jcse2022.report import tracking_error
    if not bags:
        return []
    lines = ['', '## Over ROS against offline', '',
             'Each variant run through `scripts/run_formation.sh` (every agent a node, the '
             'links over the topics); tracking error max_k abs(y_i - y_0) per follower, RMS '
             f'over t >= 1 s; parity: within 10 % + {PARITY_TOL:g} of the offline RMS.', '',
             '| variant | real time | tracking RMS per follower, ROS / offline | parity | '
             f'fhat gap RMS after {ONSET + SETTLE:g} s (agents {", ".join(map(str, faulty))}) |',
             '|---|---|---|---|---|']
    for variant, bag in bags.items():
        scenario = with_duration(scenarios[variant], duration)
        off = traces[variant]
        ros = scenario_trace_from_bag(bag, scenario)
        timing = _timing(bag)
        stopped = off.meta.get('stopped')
        if stopped is not None:
            left = escape_time(ros)
            over_ros = (f'left the bound at t = {left:.3f} s' if left is not None
                        else f'stayed within {STATE_BOUND:g}')
            lines.append(f'| {variant} | {timing} | offline stopped at t = '
                         f'{stopped.get("t", float("nan")):.3f} s; over ROS {over_ros} | '
                         f'{"yes" if left is not None else "no"} (both unbounded) | - |')
            continue
        window = ros.t >= 1.0
        a = per_agent_rms(tracking_error(ros)[:, :, None], window)
        b = per_agent_rms(tracking_error(off)[:, :, None], window)
        late = ros.t >= ONSET + SETTLE
        gaps = [float(np.sqrt(np.nanmean((ros.f_hat[i - 1, late, 0]
                                          - off.f_hat[i - 1, late, 0]) ** 2)))
                for i in faulty]
        lines.append(f'| {variant} | {timing} | {_fmt(a)} / {_fmt(b)} | '
                     f'{"yes" if within_rule(a, b, PARITY_TOL) else "no"} | {_fmt(gaps)} |')
    return lines
