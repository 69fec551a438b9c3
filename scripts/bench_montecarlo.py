#!/usr/bin/env python3
"""
Benchmark of ``ft-formation montecarlo`` on ``params/default.yaml`` (40 s, 50 Hz, 6 agents).

Prints, measured in the same run: the single-run loop (``simulate`` seed after seed, in
this process) on a few runs, the same runs through the process pool of single runs,
and the vectorised batch path on ``--runs`` runs (default 1000, the whole batch, timed
as ``ft-formation montecarlo`` runs it: set-up, runs and per-run numbers), in this
machine's process pool and on a local Dask cluster (``--cluster local``: the cluster's
start and stop included; its CPU counts once the workers have exited); per path the
wall time, runs/s, microseconds per agent-step and the time of 1000 runs (measured for
the batch, extrapolated for the others). Target (issue 12, item 3): 1000 runs <= 60 s
on this 2-core machine. The CPU column (this process and its workers) shows how much of
the wall time the machine gave: run it alone.

Usage: ``python scripts/bench_montecarlo.py [--runs K] [--baseline B] [--duration S]
[--workers W]``. It runs with one BLAS thread (as the command does; it re-executes
itself with ``OPENBLAS_NUM_THREADS=1`` when that is not set).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import resource
import sys
import time
import warnings

DEFAULT = Path(__file__).resolve().parents[1] / 'params' / 'default.yaml'
TARGET_S = 60.0


def _cpu() -> float:
    """Return the CPU seconds of this process and its finished children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _timed(call):
    """Return ``(wall s, cpu s)`` of ``call()``."""
    wall, cpu = time.perf_counter(), _cpu()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        call()
    return time.perf_counter() - wall, _cpu() - cpu


def _on_dask(montecarlo, scenario, seeds, workers) -> None:
    """Run the batch on a local Dask cluster, its start and stop included (as the command)."""
    from ft_formation.cluster import open_mapper
    with open_mapper('local', workers) as mapper:
        montecarlo.run_batch(scenario, seeds, mapper=mapper)


def main(argv=None) -> int:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--runs', type=int, default=1000, help='runs of the batch path')
    parser.add_argument('--baseline', type=int, default=3,
                        help='runs of the single-run loop and of the pool (default 3)')
    parser.add_argument('--duration', type=float, help='override the 40 s of the scenario')
    parser.add_argument('--workers', type=int, help='processes (default: the cores)')
    args = parser.parse_args(argv)
    if args.runs < 1 or args.baseline < 1:
        print('error: --runs and --baseline must be >= 1', file=sys.stderr)
        return 2
    from ft_formation.core import montecarlo
    from ft_formation.core.engine import simulate, with_duration
    from ft_formation.core.scenario import load_scenario
    scenario = with_duration(load_scenario(DEFAULT), args.duration)
    workers = args.workers or montecarlo.default_workers()
    ticks = int(round(scenario.duration / scenario.dt)) + 1
    base = list(range(scenario.seed, scenario.seed + args.baseline))
    seeds = list(range(scenario.seed, scenario.seed + args.runs))
    rows = [('single-run loop (1 process)', args.baseline,
             _timed(lambda: [simulate(scenario, seed=s) for s in base])),
            (f'pool of single runs ({workers} proc.)', args.baseline,
             _timed(lambda: montecarlo.run_pool(scenario, base, workers=workers))),
            (f'vectorised batch ({workers} proc.)', args.runs,
             _timed(lambda: montecarlo.run_batch(scenario, seeds, workers=workers))),
            (f'batch on Dask (local, {workers} workers)', args.runs,
             _timed(lambda: _on_dask(montecarlo, scenario, seeds, workers)))]
    print(f'montecarlo benchmark: {scenario.name}, {scenario.n_agents} agents, '
          f'{scenario.duration:g} s at {scenario.rate:g} Hz ({ticks} ticks), '
          f'OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS")}, '
          f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    print(f'{"path":<34} {"runs":>5} {"wall s":>8} {"cpu s":>8} {"runs/s":>8} '
          f'{"us/agent-step":>14} {"1000 runs s":>12} {"target":>7}')
    for name, runs, (wall, cpu) in rows:
        per_1000 = 1000.0 * wall / runs
        steps = runs * scenario.n_agents * ticks
        how = 'measured' if runs == 1000 else 'extrap.'
        print(f'{name:<34} {runs:5d} {wall:8.2f} {cpu:8.2f} {runs / wall:8.3f} '
              f'{1e6 * wall / steps:14.2f} {per_1000:8.0f} {how:<3} '
              f'{"met" if per_1000 <= TARGET_S else "MISSED":>6}')
    return 0


if __name__ == '__main__':
    if os.environ.get('OPENBLAS_NUM_THREADS') is None:
        os.environ['OPENBLAS_NUM_THREADS'] = '1'     # before numpy loads OpenBLAS
        os.execv(sys.executable, [sys.executable] + sys.argv)
    raise SystemExit(main())
