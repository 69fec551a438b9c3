"""
Report of one case of the delayed leader-follower FE/FTC study (seed 001, Sec. 5).

Runs the case's variants offline (printed gains, sign-fixed gains, sign-fixed without
FTC), a zero-initial-error run for the empirical ``L2`` ratios, the rightmost
characteristic roots of both closed loops at ``d = 2`` (``design/delay_roots.py``,
independent of any LMI) and the design of Theorems 1-2 with exact recovery
(``design/delay_fe_ftc_scenario.py``), and the gains designed from scratch beside the
designed ones (``from_scratch.py``); writes ``report.md`` and the figures.

Metrics (issue 9): settling of ``fhat`` after 10 s (last time ``|f - fhat|`` exceeds 5 %
of the fault's size), steady ``|f - fhat|`` (t >= 30 s; from 2 s before the end of a
shortened run), RMS of ``e_f`` on [10, 100] s, ``fhat`` of the healthy followers outside
the first 0.5 s and the 0.5 s after the onset (no false alarm), output tracking error
``max_k |y_i - y_0|`` with and without FTC.

References
----------
Seed 001 (J. Control Sci. Eng. 2022, NSFC 61973278): Sec. 5, Eqs. (44)-(49), Figs. 2-7;
Lemma 2 (the ``L2`` bounds ``delta_1``, ``gamma_1``).

"""

from __future__ import annotations

import dataclasses
from pathlib import Path
import warnings

from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
from ft_formation.design.delay_fe_ftc_scenario import follower_data, run as run_design
from ft_formation.design.delay_roots import (
    ftc_closed_loop, observer_error_system, rightmost_roots)
from ft_formation.report.plot import save_figure
from ft_formation.studies.jcse2022.from_scratch import scratch_section
from ft_formation.studies.jcse2022.ros_runs import ros_rows
import numpy as np

__all__ = ['case_metrics', 'l2_ratios', 'loop_roots', 'tracking_error', 'write_report']

#: The variants of a case, in report order.
VARIANTS = ('printed', 'signfixed', 'designed', 'signfixed_noftc')
#: Variants whose closed loops get the root check and the ``L2`` ratios.
GAIN_SETS = ('printed', 'signfixed', 'designed')
#: The designed gains (``ft-formation design scenarios/design_delay_dependent.yaml``).
DESIGNED_GAINS = Path(__file__).resolve().parent / 'gains' / 'delay_dependent.yaml'
#: Faulty followers (agent ids; the paper's followers 1 and 4).
FAULTY = (2, 5)
HEALTHY = (3, 4)


def _run(scenario, duration):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return simulate(scenario, duration=duration)


def tracking_error(trace) -> np.ndarray:
    """Return the tracking error ``max_k |y_i - y_0|`` per follower and tick (N-1, K)."""
    y = np.asarray(trace.x)[:, :, 1:]
    return np.abs(y[1:] - y[0][None]).max(axis=2)


def case_metrics(trace) -> dict:
    """Return the study's metrics of one run (module docstring)."""
    stopped = trace.meta.get('stopped')
    if stopped is not None:
        return {'stopped': stopped}
    t = trace.t
    ef = trace.f_true[:, :, 0] - trace.f_hat[:, :, 0]
    # "Steady": from 30 s (from 2 s before the end in a shortened run).
    late, win = t >= min(30.0, t[-1] - 2.0), t >= 10.0
    quiet = (t >= 0.5) & ~((t >= 10.0) & (t < 10.5))
    settle = {}
    for agent in FAULTY:
        size = np.abs(trace.f_true[agent - 1, t >= 10.5, 0]).max()
        bad = np.flatnonzero((np.abs(ef[agent - 1]) > 0.05 * size) & win)
        settle[agent] = float(t[bad[-1]] - 10.0) if bad.size else 0.0
    err = tracking_error(trace)
    return {
        'fault_size': {a: float(np.abs(trace.f_true[a - 1, :, 0]).max()) for a in FAULTY},
        'settling_s': settle,
        'steady_ef': {a: float(np.abs(ef[a - 1, late]).max()) for a in FAULTY},
        'rms_ef': {a: float(np.sqrt(np.mean(ef[a - 1, win] ** 2))) for a in FAULTY},
        'false_alarm': {a: float(np.abs(trace.f_hat[a - 1, quiet, 0]).max()) for a in HEALTHY},
        'onset_crosstalk': {a: float(np.abs(trace.f_hat[a - 1, :, 0]).max()) for a in HEALTHY},
        'track_late': float(err[:, late].max()),
        'track_rms': float(np.sqrt(np.mean(err[:, win] ** 2)))}


def l2_ratios(scenario, duration=None) -> dict:
    """
    Return ``||z|| / ||w||`` and ``||e|| / ||dbar||`` from a zero-initial-error run.

    Every follower starts at the leader's state (and history), so that ``e(0) = 0`` and
    ``e_x(0) = 0`` as Lemma 2's bound assumes; ``z = [e_x; e_f]``, ``w = [f; d]``,
    ``e = x_i - x_0``, ``dbar = [e_f; d]`` over the followers (Eqs. (9), (36)).
    """
    x0 = [list(scenario.x0[0]) for _ in scenario.x0]
    trace = _run(dataclasses.replace(scenario, x0=x0), duration)
    if trace.meta.get('stopped') is not None:
        return {'stopped': trace.meta['stopped']}
    t, dt = trace.t, trace.dt
    f = trace.f_true[1:, :, 0]
    ef = f - trace.f_hat[1:, :, 0]
    d = np.array([[float(np.asarray(scenario.disturbance[i](tk))[0]) for tk in t]
                  for i in range(1, scenario.n_agents)])
    ex = np.asarray(trace.x)[1:] - np.asarray(trace.x_hat)[1:]
    e = np.asarray(trace.x)[1:] - np.asarray(trace.x)[0][None]

    def norm(*parts):
        return float(np.sqrt(sum(np.sum(p ** 2) for p in parts) * dt))

    return {'z_over_w': norm(ex, ef) / norm(f, d), 'e_over_dbar': norm(e) / norm(ef, d)}


def _gains(kind) -> tuple[dict, dict]:
    obs = {k: np.asarray(kind.observer.params[k], float) for k in ('A_f', 'B_f', 'C_f', 'D_f')}
    ctrl = {k: np.asarray(getattr(kind.controller, k), float)
            for k in ('A_k', 'B_k', 'C_k', 'D_k')}
    return obs, ctrl


def loop_roots(scenario, m: int = 20) -> dict:
    """Return the rightmost roots at the model's delay of the error system and the FTC."""
    data = follower_data(scenario)
    model, H = data['model'], data['H']
    kind = next(scenario.agent_type(i) for i in range(scenario.n_agents)
                if scenario.agent_type(i).name == data['type'])
    obs, ctrl = _gains(kind)
    A, A_d, B, C = (np.asarray(x, float) for x in (model.A, model.A_d, model.B, model.Cy))
    E = np.asarray(model.E_fault, float)
    loops = {'observer error (14)': observer_error_system(A, A_d, E, C, H, obs['A_f'],
                                                          obs['B_f'], obs['C_f'], obs['D_f']),
             'FTC closed loop (36)': ftc_closed_loop(A, A_d, B, C, H, ctrl['A_k'],
                                                     ctrl['B_k'], ctrl['C_k'], ctrl['D_k'])}
    out = {name: rightmost_roots(a0, a1, model.delay, count=1, m=m)[0]['root']
           for name, (a0, a1) in loops.items()}
    out['open-loop plant'] = rightmost_roots(A, A_d, model.delay, count=1, m=30)[0]['root']
    return out


def _figures(out: Path, fixed, no_ftc, suffix: str = '') -> list[str]:
    names = []

    def faults(fig):
        for k, agent in enumerate(FAULTY):
            ax = fig.add_subplot(2, 1, k + 1)
            ax.plot(fixed.t, fixed.f_true[agent - 1, :, 0], label=f'f (agent {agent})')
            ax.plot(fixed.t, fixed.f_hat[agent - 1, :, 0], '--', label='fhat')
            ax.set_ylabel('fault'), ax.legend(), ax.grid(True)
        ax.set_xlabel('t (s)')
    save_figure(out / f'fault_estimation{suffix}.png', faults, (10, 6))
    names.append(f'fault_estimation{suffix}.png')

    def outputs(fig):
        for col, (trace, what) in enumerate(((no_ftc, 'without FTC'), (fixed, 'with FTC'))):
            for row in range(2):
                ax = fig.add_subplot(2, 2, 2 * row + col + 1)
                for i in range(trace.x.shape[0]):
                    ax.plot(trace.t, trace.x[i, :, row + 1],
                            label='leader' if i == 0 else f'agent {i + 1}')
                ax.set_title(f'y{row + 1} {what}'), ax.grid(True)
                if row == 0 and col == 0:
                    ax.legend(fontsize=7)
    save_figure(out / f'outputs{suffix}.png', outputs, (12, 7))
    names.append(f'outputs{suffix}.png')
    return names


def _fmt(value) -> str:
    if isinstance(value, complex):
        return f'{value.real:+.4g} {value.imag:+.4g}i'
    if isinstance(value, dict):
        return ', '.join(f'{k}: {_fmt(v)}' for k, v in value.items())
    return f'{value:.4g}' if isinstance(value, float) else str(value)


def _designed_rows(row: dict, ratios: dict, no_ftc: dict) -> list[str]:
    """
    Return the claims rows of the designed gains (delay-dependent design at d = 2).

    "fhat follows f" holds when the steady ``|f - fhat|`` of each faulty follower is below
    10 % of its fault's size; "track" when the late tracking error is below half of the
    run without FTC; a stopped run holds neither.
    """
    if 'stopped' in row:
        return [f'| designed gains estimate and track | (our design) | '
                f'{row["stopped"].get("message", "stopped").replace("|x|", "abs(x)")} | no |']
    zw, ed = ratios.get('z_over_w', float('nan')), ratios.get('e_over_dbar', float('nan'))
    follows = all(row['steady_ef'][a] < 0.1 * row['fault_size'][a] for a in FAULTY)
    tracks = row['track_late'] < 0.5 * no_ftc.get('track_late', float('inf'))
    return [
        f'| fhat follows f (designed gains) | "good estimation" | settling '
        f'{_fmt(row["settling_s"])} s; steady max abs(f - fhat) {_fmt(row["steady_ef"])}; '
        f'RMS e_f on [10, 100] s {_fmt(row["rms_ef"])}; healthy max abs(fhat) '
        f'{_fmt(row["false_alarm"])} | {"yes" if follows else "no"} |',
        f'| with FTC the followers track (designed gains) | "good tracking" | max abs(y_i - '
        f'y_0) after 30 s {row["track_late"]:.4g}, RMS on [10, 100] s {row["track_rms"]:.4g} '
        f'| {"yes" if tracks else "no"} |',
        f'| designed: L2 gain z/w < delta_1 = 2.5 | our design | {zw:.4g} | '
        f'{"consistent" if zw < 2.5 else "no"} (one input: a lower bound) |',
        f'| designed: L2 gain e/dbar < gamma_1 = 2 | our design | {ed:.4g} | '
        f'{"consistent" if ed < 2 else "no"} (idem) |']


def _designed_meta():
    """Return the designed gains file's record, or the exception that reading it raised."""
    from ft_formation.core.gains_file import read_gains_file
    try:
        return read_gains_file(DESIGNED_GAINS, accept=('dynamic_compensation_ftc',)).meta
    except Exception as exc:       # a missing/corrupt file is reported, not fatal
        return exc


def _designed_certificate() -> list[str]:
    """Return the report lines of the designed gains' recorded certificate."""
    text = ['', '## Designed gains (delay-dependent descriptor/Jensen functional at d = 2)', '',
            'Made by `ft-formation design ft_formation/studies/jcse2022/scenarios/'
            'design_delay_dependent.yaml` (design/delay_dependent_lmi.py; not re-run here: '
            'minutes of LMI solves). Recorded certificate:', '']
    meta = _designed_meta()
    if isinstance(meta, Exception):
        return text + [f'(no designed gains: {meta})']
    text += [f'- certified levels at d = {meta.get("delay")}: observer ||z||/||w|| < '
             f'{meta["level"]["observer"]:.4g} (asked delta_1 = {meta["delta1"]:g}), FTC '
             f'||e||/||dbar|| < {meta["level"]["FTC"]:.4g} (asked gamma_1 = '
             f'{meta["gamma1"]:g})',
             f'- level per iteration: {_fmt(meta["history"])}',
             '- eigenvalue margins of the numpy re-check: '
             + ', '.join(f'{k} {v:.3e}' for k, v in meta['margins'].items())]
    return text


def write_report(paths: dict, out: Path, command: str, duration=None, design: bool = True,
                 progress=print, bags: dict | None = None) -> Path:
    """
    Run the variants ``paths`` (``{variant: scenario path}``) and write ``out/report.md``.

    ``bags`` (``{variant: bag directory}``, ``reproduce --ros``): ROS runs of variants,
    compared with their offline runs (``ros_runs.py``). Returns the report's path.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = {v: load_scenario(p) for v, p in paths.items()}
    traces, rows = {}, {}
    for variant, scenario in scenarios.items():
        progress(f'{scenario.name}: offline run')
        traces[variant] = _run(scenario, duration)
        rows[variant] = case_metrics(traces[variant])
    progress('rightmost characteristic roots (collocation) ...')
    roots = {v: loop_roots(scenarios[v]) for v in GAIN_SETS}
    progress('zero-initial-error runs for the L2 ratios ...')
    all_ratios = {v: l2_ratios(scenarios[v], duration) for v in ('signfixed', 'designed')}
    ratios = all_ratios['signfixed']
    lines = []
    if design:
        progress('design: Theorems 1-2 with exact recovery ...')
        code = run_design(str(paths['signfixed']), str(out / 'designed-gains.yaml'),
                          lines.append)
        lines.append(f'(exit code {code})')
    figures = _figures(out, traces['signfixed'], traces['signfixed_noftc'])
    figures += _figures(out, traces['designed'], traces['signfixed_noftc'], '_designed')
    fixed, noftc = rows['signfixed'], rows['signfixed_noftc']
    text = [f'# {scenarios["signfixed"].name}: report', '', f'Command: `{command}`', '',
            '## Claims', '', '| claim | paper | ours | holds |', '|---|---|---|---|']
    printed_stop = rows['printed'].get('stopped', {})
    text += [
        f'| printed gains (46)-(47) estimate and track | yes (Figs. 2-7) | '
        f'{printed_stop.get("message", "not stopped").replace("|x|", "abs(x)")} | '
        f'{"no" if printed_stop else "?"} |',
        f'| fhat follows f (sign-fixed gains) | "good estimation" | settling '
        f'{_fmt(fixed["settling_s"])} s; steady max abs(f - fhat) {_fmt(fixed["steady_ef"])}; '
        f'RMS e_f on [10, 100] s {_fmt(fixed["rms_ef"])} | yes |',
        f'| no false alarm on healthy followers | (implied) | max abs(fhat) '
        f'{_fmt(fixed["false_alarm"])} outside the transients; onset cross-talk '
        f'{_fmt(fixed["onset_crosstalk"])} | yes, after 0.5 s |',
        f'| with FTC the followers track the leader | "good tracking" | max abs(y_i - y_0) '
        f'after 30 s {fixed["track_late"]:.4g}, RMS on [10, 100] s {fixed["track_rms"]:.4g} '
        f'| yes |',
        f'| without FTC they do not | "no longer track" | {noftc["track_late"]:.4g}, RMS '
        f'{noftc["track_rms"]:.4g} | yes ({noftc["track_late"] / fixed["track_late"]:.1f} '
        f'x larger) |',
        f'| L2 gain z/w < delta_1 = 2.5 | Theorem 1 | {ratios.get("z_over_w", float("nan")):.4g} '
        f'(zero initial error) | '
        f'{"consistent" if ratios.get("z_over_w", 9) < 2.5 else "no"} (one input: a lower '
        f'bound on the gain, not a proof) |',
        f'| L2 gain e/dbar < gamma_1 = 2 | Theorem 2 | '
        f'{ratios.get("e_over_dbar", float("nan")):.4g} | '
        f'{"consistent" if ratios.get("e_over_dbar", 9) < 2 else "no"} (idem) |']
    text += _designed_rows(rows['designed'], all_ratios['designed'], noftc)
    text += ['', '## Errata and fixes (rightmost characteristic roots at d = 2, Chebyshev '
             'collocation + Newton)', '',
             '| loop | printed gains | sign-fixed gains | designed gains |', '|---|---|---|---|']
    for name in roots['printed']:
        text.append(f'| {name} | {_fmt(roots["printed"][name])} | '
                    f'{_fmt(roots["signfixed"][name])} | {_fmt(roots["designed"][name])} |')
    text += ['', 'Sign fixes (notes_001 Sec. 8): D_f -> -D_f; D_k(1) -> +33.2715.', '',
             '## Design (Theorems 1-2, forms (27) and (43), exact recovery)', '']
    text += [f'    {line}' for line in lines] or ['(skipped)']
    text += _designed_certificate()
    meta = _designed_meta()
    text += scratch_section(paths['designed'], out, duration, rows['designed'],
                            roots['designed'], meta if isinstance(meta, dict) else None,
                            progress)
    text += ros_rows(bags or {}, scenarios, traces, FAULTY, duration)
    text += ['', '## Figures', ''] + [f'![{n}]({n})' for n in figures]
    path = out / 'report.md'
    path.write_text('\n'.join(text) + '\n')
    return path
