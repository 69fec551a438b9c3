#!/usr/bin/env python3
"""
Compare the ESO (params/default.yaml) and seed 004's UIO (params/default_uio.yaml) offline.

Both scenarios are run with the offline engine (``ft_formation.core.engine.simulate``)
and measured with ``ft_formation.core.metrics``:

* fault-estimation RMS of ``||f_hat - f||`` per faulted agent, over the ticks at which
  the fault has been present for at least 2 s (``fault_estimation_error``, ``rms_after``);
* formation-error RMS (team, full state) from each fault onset + 2 s to the next onset
  (the last window runs to the end; ``rms_error``);
* settling time of the team's max formation error (``settling``, default band).

Writes ``compare_observers.md`` and ``compare_observers.png`` (f vs f_hat for both
observers) to ``--out`` (default ``runs/compare_observers``) and prints the table.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import warnings

from ft_formation.core import metrics
from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SETTLE = metrics.FAULT_SETTLE_DELAY


def _run(path: Path, duration: float | None):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)
        scenario = load_scenario(path)
        return simulate(scenario, duration=duration)


def _measure(trace) -> dict:
    fe = metrics.fault_estimation_error(trace, settle_delay=SETTLE)
    onsets = sorted({t for row in metrics.fault_onsets(trace) for t in row})
    t_last = float(trace.t[-1])
    windows = []
    for k, t0 in enumerate(onsets):
        t1 = onsets[k + 1] if k + 1 < len(onsets) else t_last
        if t0 + SETTLE < t1:
            rms = metrics.rms_error(trace, (t0 + SETTLE, t1))['team']
            windows.append((t0, t1, rms))
    settle = metrics.settling(np.asarray(trace.t), metrics.team_max_error(
        metrics.error_norms(trace)))
    faulted = [(trace.agent_ids[a], p['rms_after'], p['onsets'])
               for a, p in enumerate(fe['per_agent']) if p['onsets']]
    return {'faults': faulted, 'windows': windows, 'settling': settle['time'],
            'formation_rms': metrics.rms_error(trace)['team']}


def _plot(traces: dict, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    first = next(iter(traces.values()))
    f_true = np.asarray(first.f_true)
    pairs = [(a, c) for a in range(f_true.shape[0]) for c in range(f_true.shape[2])
             if np.nanmax(np.abs(f_true[a, :, c])) > metrics.FAULT_EPS]
    fig = Figure(figsize=(9, 2.6 * max(1, len(pairs))))
    FigureCanvasAgg(fig)
    styles = {'eso': ('tab:blue', '-'), 'uio': ('tab:red', '--')}
    for k, (a, c) in enumerate(pairs):
        ax = fig.add_subplot(len(pairs), 1, k + 1)
        ax.plot(first.t, f_true[a, :, c], color='k', lw=1.5, label='f (applied)')
        for label, trace in traces.items():
            colour, ls = styles.get(label, ('tab:green', ':'))
            ax.plot(trace.t, np.asarray(trace.f_hat)[a, :, c], color=colour, ls=ls, lw=1.0,
                    label=f'f_hat ({label})')
        ax.set_ylabel(f'agent {first.agent_ids[a]} ch {c + 1}')
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(loc='upper left', fontsize=8)
    fig.axes[-1].set_xlabel('t (s)')
    fig.suptitle('Actuator fault f and its estimate: ESO (default.yaml) vs UIO '
                 '(default_uio.yaml, seed 004)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _table(results: dict) -> list[str]:
    lines = ['| measure | ' + ' | '.join(results) + ' |',
             '|---|' + '---|' * len(results)]
    first = next(iter(results.values()))
    for i, (agent, _, onsets) in enumerate(first['faults']):
        vals = [f'{r["faults"][i][1]:.4g}' for r in results.values()]
        lines.append(f'| fault-estimation RMS, agent {agent} (onset {onsets[0]:g} s, '
                     f'after +{SETTLE:g} s) | ' + ' | '.join(vals) + ' |')
    for i, (t0, t1, _) in enumerate(first['windows']):
        vals = [f'{r["windows"][i][2]:.4g}' for r in results.values()]
        lines.append(f'| formation-error RMS, [{t0 + SETTLE:g}, {t1:g}] s | '
                     + ' | '.join(vals) + ' |')
    lines.append('| settling time (s) | ' + ' | '.join(
        f'{r["settling"]:.3g}' for r in results.values()) + ' |')
    lines.append('| formation-error RMS, last 25 % | ' + ' | '.join(
        f'{r["formation_rms"]:.4g}' for r in results.values()) + ' |')
    return lines


def main(argv=None) -> int:
    """Run both scenarios, print and write the comparison; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', default=str(ROOT / 'runs' / 'compare_observers'))
    parser.add_argument('--duration', type=float, default=None)
    parser.add_argument('--eso', default=str(ROOT / 'params' / 'default.yaml'))
    parser.add_argument('--uio', default=str(ROOT / 'params' / 'default_uio.yaml'))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    traces = {'eso': _run(Path(args.eso), args.duration),
              'uio': _run(Path(args.uio), args.duration)}
    results = {k: _measure(tr) for k, tr in traces.items()}
    lines = _table(results)
    text = '\n'.join(lines)
    print(text)
    md = ['# Observer comparison: ESO vs seed 004 UIO', '',
          f'Scenarios: `{args.eso}` (eso) and `{args.uio}` (uio), offline engine, '
          f'duration {float(traces["eso"].t[-1]):g} s. Fault RMS is of ||f_hat - f|| '
          f'(input units, m/s^2) over the ticks where the fault has been present for '
          f'>= {SETTLE:g} s; formation RMS is the team RMS of ||x_i - h_i - r|| between '
          f'each fault onset + {SETTLE:g} s and the next onset.', '', text, '',
          '![f vs f_hat](compare_observers.png)', '']
    (out / 'compare_observers.md').write_text('\n'.join(md))
    _plot(traces, out / 'compare_observers.png')
    print(f'wrote {out / "compare_observers.md"} and {out / "compare_observers.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
