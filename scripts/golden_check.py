#!/usr/bin/env python3
"""
Golden check: every scenario runs offline to the summary it gave before a refactor.

``python scripts/golden_check.py`` runs each scenario listed in ``test/golden/summaries.json``
through the offline engine, computes its ``summary.json`` numbers (``metrics.summarize``,
no figure) and compares every number with the recorded one: ``|a - b| <= tol * max(1, |b|)``
with ``tol = 1e-9``. Exit 0 when all agree, 1 with one line per difference.

``--record`` runs every scenario under ``params/`` and of every study
(``ft_formation/studies/*/scenarios/``) and writes the file anew: do it only for a change
that is MEANT to change results, and say so in the commit. ``--record NAME ...`` records
only those scenarios (e.g. a new one) and keeps every other record as it is. A scenario
whose file moves keeps its record: the ``path`` of its entry is updated, its numbers are
not.

Keys that are not results are left out: wall-clock times and file paths.

Horizon: a scenario runs for at most ``MAX_AGENT_STEPS`` agent periods (duration x rate x
agents), to whole seconds, and at least ``AFTER_LAST_FAULT`` s past its last fault onset;
a longer one is checked on that first part of its run (a prefix of the same run: the
switching path, noise and faults are drawn in time order).
The record says the horizon it was taken at (``horizon``; none: the scenario's own
duration), and the check runs each scenario to its record's horizon. ``--full`` runs
every scenario to its own duration instead (only a record taken so can match it).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / 'test' / 'golden' / 'summaries.json'
TOLERANCE = 1e-9
IGNORED = {'wall_time_s', 'files', 'scenario'}
#: Longest run the check makes of one scenario, in agent periods (duration x rate x N).
MAX_AGENT_STEPS = 15_000
#: ... but never shorter than this many seconds past the last scheduled fault onset.
AFTER_LAST_FAULT = 2.0


def flatten(value, prefix: str = '') -> dict:
    """Return ``{dotted.key: leaf}`` of the numbers, booleans and nulls of a summary."""
    out = {}
    if isinstance(value, dict):
        for key, item in value.items():
            if key in IGNORED:
                continue
            out.update(flatten(item, f'{prefix}.{key}' if prefix else str(key)))
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            out.update(flatten(item, f'{prefix}[{i}]'))
    elif value is None or isinstance(value, (bool, int, float)):
        out[prefix] = value
    return out


def compare(recorded: dict, current: dict, tol: float = TOLERANCE) -> list:
    """
    Return one line per difference between two flattened summaries (empty: they agree).

    A key present on one side only is a difference; so is ``None`` against a number, and a
    boolean against anything but the same boolean.
    """
    lines = []
    for key in sorted(set(recorded) | set(current)):
        if key not in current:
            lines.append(f'{key}: missing now (was {recorded[key]!r})')
            continue
        if key not in recorded:
            lines.append(f'{key}: new ({current[key]!r})')
            continue
        a, b = current[key], recorded[key]
        if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
            if a != b or type(a) is not type(b):
                lines.append(f'{key}: {a!r} (recorded {b!r})')
            continue
        if math.isnan(a) and math.isnan(b):
            continue
        if not abs(a - b) <= tol * max(1.0, abs(b)):
            lines.append(f'{key}: {a!r} (recorded {b!r}, diff {a - b:.3g})')
    return lines


def horizon_of(scenario) -> float | None:
    """
    Return the horizon (s) the check runs ``scenario`` to; None for its own duration.

    At most ``MAX_AGENT_STEPS`` agent periods, to whole seconds, but never less than
    ``AFTER_LAST_FAULT`` s past the scenario's last scheduled fault onset: the check
    must see every fault act and be estimated.
    """
    steps = scenario.duration / scenario.dt * scenario.n_agents
    if steps <= MAX_AGENT_STEPS:
        return None
    onsets = [float(spec.get('start', 0.0)) for spec in scenario.faults]
    horizon = max(math.floor(MAX_AGENT_STEPS * scenario.dt / scenario.n_agents),
                  math.ceil(max(onsets, default=0.0) + AFTER_LAST_FAULT), 1)
    return None if horizon >= scenario.duration else float(horizon)


def summary_of(path: Path, horizon: float | None = None) -> dict:
    """Run a scenario file offline (to ``horizon`` s if given); return its flat summary."""
    from ft_formation.core import metrics
    from ft_formation.core.engine import simulate, with_duration
    from ft_formation.core.scenario import load_scenario
    scenario = with_duration(load_scenario(path), horizon)
    trace = simulate(scenario)
    summary = metrics.jsonable(metrics.summarize(trace, **metrics.link_bounds(scenario)))
    return flatten(summary)


def scenario_files() -> dict:
    """Return ``{key: path}`` of every scenario: ``params/`` by stem, studies as STUDY_STEM."""
    files = {path.stem: path for path in sorted((REPO / 'params').glob('*.yaml'))}
    for path in sorted((REPO / 'ft_formation' / 'studies').glob('*/scenarios/*.yaml')):
        files[f'{path.parents[1].name}_{path.stem}'] = path
    return files


def record(files: dict, full: bool = False) -> dict:
    """Return the golden record of the given ``{key: scenario file}``."""
    from ft_formation.core.scenario import load_scenario
    jobs = [(str(path), None if full else horizon_of(load_scenario(path)))
            for path in files.values()]
    entries = {}
    for (key, path), (_, horizon), summary in zip(files.items(), jobs, _run_jobs(jobs)):
        print(f'recorded {path.relative_to(REPO)}'
              + (f' to {horizon:g} s' if horizon else ''), flush=True)
        entries[key] = {'path': str(path.relative_to(REPO)), 'summary': summary}
        if horizon is not None:
            entries[key]['horizon'] = horizon
    return entries


def _run_jobs(jobs: list, workers: int | None = None):
    """
    Yield the summary of each ``(scenario file, horizon)`` job, in order.

    In ``workers`` processes (default: the machine's cores); each run is deterministic,
    so the split changes no number. Workers find the job function by its module's name:
    loaded from a file path without a registered name (e.g. by a test), the jobs run in
    this process.
    """
    from concurrent.futures import ProcessPoolExecutor
    import os
    workers = workers or os.cpu_count() or 1
    if getattr(sys.modules.get(__name__), '_summary_job', None) is not _summary_job:
        workers = 1
    if workers == 1:
        yield from map(_summary_job, jobs)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        yield from pool.map(_summary_job, jobs)


def _summary_job(job: tuple) -> dict:
    """Return the summary of one ``(scenario file, horizon)`` (a worker of :func:`check`)."""
    sys.path.insert(0, str(REPO))
    path, horizon = job
    return summary_of(Path(path), horizon)


def check(golden: dict, only=None, jobs: int | None = None, full: bool = False) -> list:
    """
    Return the difference lines of every recorded scenario (or those in ``only``).

    The scenarios run in ``jobs`` worker processes (see :func:`_run_jobs`).
    """
    problems, todo = [], []
    for name, entry in sorted(golden.items()):
        if only and name not in only:
            continue
        path = REPO / entry['path']
        if not path.is_file():
            problems.append(f'{name}: scenario file {entry["path"]} is gone')
            continue
        todo.append((name, entry, path))
    runs = [(str(path), None if full else entry.get('horizon')) for _, entry, path in todo]
    for (name, entry, _), summary in zip(todo, _run_jobs(runs, jobs)):
        diff = compare(entry['summary'], summary)
        print(f'{name}: {"ok" if not diff else f"{len(diff)} differences"}', flush=True)
        problems += [f'{name}: {line}' for line in diff]
    return problems


def main(argv=None) -> int:
    """Run the check (or ``--record``); exit 0 when every number agrees."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--record', action='store_true',
                        help='write the record anew (of the named scenarios only, if any)')
    parser.add_argument('--full', action='store_true',
                        help='run every scenario to its own duration (record or check)')
    parser.add_argument('names', nargs='*', help='check only these scenarios')
    args = parser.parse_args(argv)
    sys.path.insert(0, str(REPO))
    if args.record:
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        files = scenario_files()
        if args.names:
            unknown = sorted(set(args.names) - set(files))
            if unknown:
                print(f'golden check: no scenario named {", ".join(unknown)}')
                return 2
            entries = json.loads(GOLDEN.read_text(encoding='utf-8'))
            entries.update(record({name: files[name] for name in args.names}, args.full))
        else:
            entries = record(files, args.full)
        GOLDEN.write_text(json.dumps(entries, indent=1, sort_keys=True) + '\n',
                          encoding='utf-8')
        print(f'wrote {GOLDEN.relative_to(REPO)} ({len(entries)} scenarios)')
        return 0
    golden = json.loads(GOLDEN.read_text(encoding='utf-8'))
    unrecorded = sorted(set(scenario_files()) - set(golden))
    problems = check(golden, only=set(args.names), full=args.full)
    problems += [f'{key}: a scenario without a record (--record, and say why)'
                 for key in unrecorded if not args.names]
    for line in problems[:200]:
        print(line)
    if problems:
        print(f'golden check: {len(problems)} differences')
        return 1
    print(f'golden check: all numbers agree within {TOLERANCE:g}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
