"""
Monte Carlo runs of one scenario: K seeds, one run each, the headline numbers of every run.

Run ``k`` is the scenario with seed ``s_k`` (:func:`ft_formation.core.engine.with_seed`),
so ``ft-formation simulate SCENARIO --seed s_k`` reproduces it alone. Every random stream
of a run (switching path, link loss and delay, measurement noise, plant error,
stochastic faults) is keyed by that one seed; the runs are therefore independent sample
paths of the same scenario.

This module holds the seed list, the per-run record (:func:`run_record`, read from the
run's :class:`~ft_formation.core.run_trace.Trace` with the same metrics as
``summary.json``), the batch path (:func:`run_batch`, the vectorised engine
:mod:`ft_formation.core.batch_engine` in chunks of runs), the loop over single runs
(:func:`run_pool`, for scenarios the batch path does not take), the choice between them
(:func:`run_all`) and the mapper that spreads the work over this machine's processes
(:class:`PoolMapper`; :mod:`ft_formation.cluster` has the one for Dask). The
aggregate, bands and files are in :mod:`ft_formation.report.montecarlo`.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import multiprocessing
import os
import warnings

from ft_formation.core import metrics
from ft_formation.core.errors import ConfigError
import numpy as np

#: Most runs per chunk of the batch path (memory: about 3 MB per run of the default
#: scenario, so a chunk holds ~200 MB).
BATCH_CHUNK = 64
#: Most runs one command accepts (a typo guard: 10^6 runs of 40 s is weeks of CPU).
MAX_RUNS = 100_000


@dataclass
class RunResult:
    """
    What one Monte Carlo run keeps.

    Attributes
    ----------
    record : dict
        Headline numbers of the run (JSON-ready), see :func:`run_record`.
    error_norm : ndarray, shape (K,)
        Team formation error norm ``||e(t)|| = sqrt(sum_i ||x_i - h_i - r||^2)`` per
        tick (NaN after a stopped run's last tick).

    """

    record: dict
    error_norm: np.ndarray


def parse_seed(text, key: str = '--seed') -> int:
    """
    Return the seed written as ``text`` (a decimal integer >= 0).

    Raises
    ------
    ConfigError
        One line naming ``key`` when ``text`` is not such an integer.

    """
    value = str(text).strip()
    if not value.isdigit() or not value.isascii():
        raise ConfigError(key, f'a seed is an integer >= 0, got {str(text)!r}')
    return int(value)


def seed_list(runs, seeds: str | None = None, seed_start=None, default: int = 0) -> list:
    """
    Return the K seeds of a batch: ``--seeds S1,S2,...`` or ``S, S+1, ...``.

    Parameters
    ----------
    runs : int
        K, the number of runs (1 .. :data:`MAX_RUNS`).
    seeds : str, optional
        Comma-separated seeds; there must be exactly ``runs`` of them, all distinct.
    seed_start : str or int, optional
        First seed of ``seed_start, seed_start + 1, ...``; default ``default`` (the
        scenario's seed).
    default : int
        The scenario's seed.

    Raises
    ------
    ConfigError
        One line on a bad count, a malformed or repeated seed, or both options given.

    """
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)):
        raise ConfigError('--runs', f'expected an integer, got {runs!r}')
    if not 1 <= runs <= MAX_RUNS:
        raise ConfigError('--runs', f'must be in 1..{MAX_RUNS:,}, got {runs}')
    if seeds is not None and seed_start is not None:
        raise ConfigError('--seeds', 'give --seeds or --seed-start, not both')
    if seeds is not None:
        out = [parse_seed(item, '--seeds') for item in str(seeds).split(',')]
        if len(out) != runs:
            raise ConfigError('--seeds', f'{len(out)} seeds for --runs {runs}')
        if len(set(out)) != len(out):
            raise ConfigError('--seeds', 'a seed is repeated (the runs would be the same)')
        return out
    start = default if seed_start is None else parse_seed(seed_start, '--seed-start')
    return list(range(start, start + runs))


def team_error_norm(trace) -> np.ndarray:
    """
    Return ``||e(t)||`` of the whole team per tick, shape (K,).

    ``e`` stacks every agent's formation error ``x_i - h_i - r`` (seed 000, Def. 1), the
    quantity whose mean square seed 000's Theorem 1 bounds.

    References
    ----------
    Yu et al., Drones 2024 (seed 000), Definition 1 and Theorem 1 (mean-square stability of
    the stacked error).

    """
    norms = metrics.error_norms(trace)
    out = np.sqrt(np.sum(norms ** 2, axis=0))
    return np.where(np.all(np.isfinite(norms), axis=0), out, np.nan)


def run_record(trace, scenario, seed: int) -> RunResult:
    """
    Return the headline numbers of one run and its team error norm.

    The numbers are those of ``summary.json`` of ``simulate --seed`` (the same functions
    of :mod:`ft_formation.core.metrics` that ``summarize`` calls, only the ones needed:
    half a batch's time went to the others): formation RMS (last 25 % of the run), the
    final error, lost / superseded / expired samples, switches, the worst fault
    estimation RMS; ``fault_rms`` is the mean over faulty agents of their RMS.
    ``test/test_montecarlo.py`` checks them against ``summarize``.
    """
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')        # per-run warnings would flood a batch
        rms = metrics.rms_error(trace, metrics.default_window(trace))
        faults = metrics.fault_estimation_error(trace)
        links = metrics.link_statistics(trace)
        switches = metrics.topology_statistics(trace)['switches']
    norm = team_error_norm(trace)
    finite = np.flatnonzero(np.isfinite(norm))
    per_agent = [entry['rms'] for entry in faults['per_agent']
                 if entry.get('rms') is not None and np.isfinite(entry['rms'])]
    record = {
        'seed': int(seed),
        'formation_rms': rms['team'],
        'final_error': float(norm[finite[-1]]) if finite.size else None,
        'lost': int(links['dropped']), 'superseded': int(links['discarded']),
        'expired': int(links['expired']), 'sent': int(links['sent']),
        'loss_rate': links['loss_rate'],
        'switches': int(switches),
        'fault_rms_max': faults['max_rms'],
        'fault_rms': float(np.mean(per_agent)) if per_agent else None,
        'stopped': trace.meta.get('stopped', {}).get('message'),
    }
    return RunResult(metrics.jsonable(record), norm)


def run_seed(seed: int, scenario, duration=None) -> RunResult:
    """
    Run ``scenario`` with ``seed`` through the single-run engine; return its record.

    A pure function of its arguments (no worker state), so any mapper (this machine's
    process pool, a Dask cluster) can call it.
    """
    from ft_formation.core.engine import simulate, with_duration, with_seed
    scenario = with_seed(with_duration(scenario, duration), seed)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        trace = simulate(scenario)
    return run_record(trace, scenario, seed)


def batch_chunk(part, scenario, plan, ticks=None) -> list:
    """
    Run one chunk of seeds on the batch path; return their results in order.

    ``plan`` is the scenario's :class:`~ft_formation.core.batch_engine.BatchPlan` (built
    once, shared by every chunk); ``ticks(k, total)`` is the optional per-tick progress.
    A run that left the state bound is rerun alone by the single-run engine (its trace
    stops there, as ``simulate``'s does).
    """
    from ft_formation.core.batch_engine import simulate_batch
    from ft_formation.core.engine import with_seed
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        traces = simulate_batch(scenario, part, ticks, plan)
    out = []
    for seed, trace in zip(part, traces):
        if trace is None:
            out.append(run_seed(seed, scenario))
        else:
            out.append(run_record(trace, with_seed(scenario, seed), seed))
    return out


def default_workers() -> int:
    """Return the worker count of the pool: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:       # not on Linux
        return max(1, os.cpu_count() or 1)


# Worker state of the process pool: the task function and its shared arguments, set
# once per worker (inherited through fork, not pickled per task).
_WORKER: dict = {}


def _init_shared(fn, shared: tuple) -> None:
    _WORKER['fn'], _WORKER['shared'] = fn, shared


def _call_shared(item):
    return _WORKER['fn'](item, *_WORKER['shared'])


class PoolMapper:
    """
    Map a task over items in a pool of this machine's processes.

    A *mapper* is what the Monte Carlo runs and the design sweeps are distributed by:
    ``workers`` (how many tasks run at once, which sets the chunking) and
    ``in_order(fn, items, shared)``, yielding ``fn(item, *shared)`` in the order of
    ``items``. This one forks (spawns off POSIX) at most ``workers`` processes;
    :class:`ft_formation.cluster.DaskMapper` is the same on a Dask cluster.

    Parameters
    ----------
    workers : int, optional
        Processes (default :func:`default_workers`).

    """

    def __init__(self, workers: int | None = None):
        self.workers = default_workers() if workers is None else max(1, int(workers))
        self.name = f'process pool of {self.workers}'

    def in_order(self, fn, items, shared: tuple = ()):
        """Yield ``fn(item, *shared)`` for every item, in order."""
        items = list(items)
        if self.workers <= 1 or len(items) <= 1:
            for item in items:
                yield fn(item, *shared)
            return
        context = multiprocessing.get_context('fork' if os.name == 'posix' else 'spawn')
        with ProcessPoolExecutor(min(self.workers, len(items)), mp_context=context,
                                 initializer=_init_shared, initargs=(fn, shared)) as pool:
            yield from pool.map(_call_shared, items)


def run_pool(scenario, seeds, duration=None, workers: int | None = None, progress=None,
             mapper=None):
    """
    Run ``scenario`` once per seed with the single-run engine, over a mapper.

    Parameters
    ----------
    scenario : ft_formation.core.scenario.Scenario
        The loaded scenario.
    seeds : sequence of int
        One run per seed.
    duration : float, optional
        Override of the scenario's duration (s).
    workers : int, optional
        Processes of the default mapper, a :class:`PoolMapper` (default
        :func:`default_workers`); 1 runs in this process.
    progress : callable, optional
        Called as ``progress(done, total)`` after every run.
    mapper : optional
        Where the runs go (:class:`PoolMapper` or
        :class:`ft_formation.cluster.DaskMapper`); overrides ``workers``.

    Returns
    -------
    list of RunResult
        In the order of ``seeds``.

    """
    seeds = [int(s) for s in seeds]
    mapper = mapper or PoolMapper(workers)
    results = []
    for result in mapper.in_order(run_seed, seeds, (scenario, duration)):
        results.append(result)
        if progress is not None:
            progress(len(results), len(seeds))
    return results


def chunk_parts(seeds: list, chunk: int, workers: int) -> list:
    """
    Return the chunks of ``seeds`` the batch path runs, in order.

    At most ``chunk`` runs each, evenly sized, and a multiple of ``workers`` chunks when
    there are enough runs, so that no worker gets a short last one while another idles.
    The split depends only on its three arguments: the same split, hence the same
    arithmetic, on any mapper with the same ``workers``.
    """
    size = max(1, int(chunk))
    count = max(1, -(-len(seeds) // size))
    if workers > 1:
        count = max(count, min(workers, len(seeds)))
        count = -(-count // workers) * workers if len(seeds) >= workers * 2 else count
    bounds = np.linspace(0, len(seeds), count + 1).round().astype(int)
    return [seeds[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def run_batch(scenario, seeds, duration=None, workers: int | None = None,
              chunk: int = BATCH_CHUNK, progress=None, mapper=None):
    """
    Run ``scenario`` once per seed on the batch path, ``chunk`` runs at a time.

    With several workers the chunks are shared by the mapper (each worker runs whole
    chunks, vectorised; the split is :func:`chunk_parts`). Arguments and result as
    :func:`run_pool`.
    """
    from ft_formation.core.batch_engine import BatchPlan
    from ft_formation.core.engine import with_duration
    scenario = with_duration(scenario, duration)
    seeds = [int(s) for s in seeds]
    workers = mapper.workers if mapper is not None else (
        default_workers() if workers is None else int(workers))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        plan = BatchPlan(scenario)
    parts = chunk_parts(seeds, chunk, workers)
    results = []
    if mapper is None and (workers <= 1 or len(parts) == 1):
        for part in parts:
            done = len(results)

            def ticks(k, total, done=done, n=len(part)):
                if progress is not None:      # the chunk's share, as its ticks go by
                    progress(done + 0.9 * n * k / total, len(seeds))
            results.extend(batch_chunk(part, scenario, plan, ticks))
            if progress is not None:
                progress(len(results), len(seeds))
        return results
    mapper = mapper or PoolMapper(workers)
    for chunk_results in mapper.in_order(batch_chunk, parts, (scenario, plan)):
        results.extend(chunk_results)
        if progress is not None:
            progress(len(results), len(seeds))
    return results


def run_all(scenario, seeds, duration=None, workers=None, progress=None, mapper=None):
    """
    Run every seed on the batch path when the scenario allows it, else in the pool.

    ``mapper`` (optional) distributes the work instead of this machine's pool, e.g. a
    :class:`ft_formation.cluster.DaskMapper`.

    Returns
    -------
    tuple
        ``(results, how)``: the :class:`RunResult` list in seed order and one line
        saying which path ran, where, and, for the single runs, why the batch path could
        not.

    """
    from ft_formation.core.batch_engine import batch_support
    from ft_formation.core.engine import with_duration
    reason = batch_support(with_duration(scenario, duration))
    where = f' on a {mapper.name}' if mapper is not None else ''
    if reason is None and max(int(s) for s in seeds) < 2 ** 32:
        return (run_batch(scenario, seeds, duration, workers, progress=progress,
                          mapper=mapper),
                f'vectorised batch (core/batch_engine.py){where}')
    reason = reason or 'a seed of more than 32 bits'
    return (run_pool(scenario, seeds, duration, workers, progress, mapper),
            f'single runs{where or " in a process pool"}: no batch path for {reason}')
