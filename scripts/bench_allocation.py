#!/usr/bin/env python3
"""
Benchmark the fault-weighted QP allocator: OSQP solve time per tick and per agent.

``python scripts/bench_allocation.py [--scenario FILE] [--ticks K] [--rate HZ]
[--per-process K]`` runs the scenario offline for ``K`` ticks (default 500), timing every
``allocate`` call of every agent whose allocator is ``fault_weighted_qp`` (the QP solves,
both stages). It prints p50 / p99 / max per agent and over all agents, the share of ticks
that needed the slack stage, and the fraction of the control period (default the
scenario's rate, or ``--rate``) one agent's allocation takes at p50 and p99; then, per
process of the split ``scripts/run_formation.sh`` makes (``--per-process K`` to choose),
the allocations of its agents in one tick summed: the figure to set against the period
when several agents share a process.

The figures depend on the machine and its load; run it on an idle machine (it is a
timing benchmark).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import time
import warnings

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / 'ft_formation/studies/li2025/scenarios/redundant_s1_proposed.yaml'


def run(path: Path, ticks: int):
    """Return ``{agent id: [seconds per allocate call]}`` and the scenario."""
    from ft_formation.core.agent import AgentCore
    from ft_formation.core.scenario import load_scenario
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        scenario = load_scenario(path)
    agents = [AgentCore(scenario, i) for i in range(scenario.n_agents)]
    times: dict[int, list] = {}
    stages: dict[int, list] = {}
    for agent in agents:
        alloc = agent.allocator
        if not hasattr(alloc, 'last'):
            continue
        record, stage = times.setdefault(agent.agent_id, []), stages.setdefault(
            agent.agent_id, [])
        inner = alloc.allocate

        def timed(v, t, inner=inner, record=record, stage=stage, alloc=alloc):
            start = time.perf_counter()
            out = inner(v, t)
            record.append(time.perf_counter() - start)
            stage.append(alloc.last['stage'])
            return out

        alloc.allocate = timed
    for _ in range(ticks):
        outputs = [(a.index, a.step()) for a in agents]
        for sender, result in outputs:
            for receiver in agents:
                if receiver.index != sender:
                    receiver.receive(sender, result.t, result.tick, result.output)
    return times, stages, scenario


def main() -> int:
    """Parse the arguments, run, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', type=Path, default=DEFAULT)
    parser.add_argument('--ticks', type=int, default=500)
    parser.add_argument('--rate', type=float, default=None, help='control rate (Hz)')
    parser.add_argument('--per-process', type=int, default=None,
                        help="agents per process (default: run_formation.sh's split)")
    args = parser.parse_args()
    times, stages, scenario = run(args.scenario, args.ticks)
    if not times:
        print(f'{args.scenario}: no agent uses fault_weighted_qp')
        return 1
    rate = args.rate or 1.0 / scenario.dt
    period_us = 1e6 / rate
    print(f'{scenario.name}: {args.ticks} ticks, {len(times)} agents with fault_weighted_qp, '
          f'period {period_us:.0f} us ({rate:g} Hz)')
    print(f'{"agent":>6} {"p50 us":>9} {"p99 us":>9} {"max us":>9} {"slack %":>8}')
    for agent_id, values in times.items():
        us = np.array(values) * 1e6
        print(f'{agent_id:>6} {np.percentile(us, 50):9.1f} {np.percentile(us, 99):9.1f} '
              f'{us.max():9.1f} {100 * np.mean(stages[agent_id]):8.1f}')
    every = np.concatenate([np.array(v) for v in times.values()]) * 1e6
    p50, p99 = np.percentile(every, 50), np.percentile(every, 99)
    print(f'{"all":>6} {p50:9.1f} {p99:9.1f} {every.max():9.1f}')
    print(f"one agent's allocation per tick: p50 {100 * p50 / period_us:.2f} %, "
          f'p99 {100 * p99 / period_us:.2f} % of the {rate:g} Hz period')
    k = args.per_process or run_script_split(scenario.n_agents, os.cpu_count() or 2)
    print(f'per process of {k} agents (the split of scripts/run_formation.sh on '
          f'{os.cpu_count()} cores unless --per-process): the allocations of its agents '
          'in one tick, summed')
    for first in range(1, scenario.n_agents + 1, k):
        group = [a for a in range(first, first + k) if a in times]
        if not group:
            continue
        n = min(len(times[a]) for a in group)
        per_tick = np.sum([np.array(times[a][:n]) for a in group], axis=0) * 1e6
        t50, t99 = np.percentile(per_tick, 50), np.percentile(per_tick, 99)
        print(f'  agents {first}-{min(first + k - 1, scenario.n_agents)} '
              f'({len(group)} with the QP): p50 {t50:.1f} us, p99 {t99:.1f} us per tick, '
              f'{100 * t99 / period_us:.2f} % of the period at p99')
    return 0


def run_script_split(n_agents: int, cores: int) -> int:
    """Return ``run_formation.sh``'s automatic agents per process (its rule, restated)."""
    if n_agents <= 4 * cores:
        return 1
    return -(-n_agents // (2 * cores))


if __name__ == '__main__':
    raise SystemExit(main())
