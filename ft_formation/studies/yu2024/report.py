"""
Reports of seed 000's three examples.

Each report redraws the paper's figures from our data, sets its claims against our
numbers, and verifies the gains independently of any LMI.

The "formation performance function" of Figs. 2, 4 and 9 is never defined in the paper
(notes_000 §7); we draw ``||Y(t)||`` with ``Y = (D (x) H) e``, ``D = I_N - 1 1^T / N``
(seed 000, Sec. 3, after Eq. (11)), H selecting the position components as in all three
examples.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ft_formation.core import metrics
from ft_formation.core.engine import simulate
from ft_formation.core.faults import fault_from_spec
from ft_formation.report.plot import save_figure
import numpy as np


def performance_output(trace, position_index=None) -> np.ndarray:
    """
    Return ``Y(t)``, shape (K, N * p): seed 000's controlled output ``(D (x) H) e``.

    Parameters
    ----------
    trace : Trace
        The run.
    position_index : sequence of int, optional
        Rows of H (components of e that H selects); default every even component.

    """
    e = np.asarray(trace.error, dtype=float)               # (N, K, n)
    index = list(metrics.default_position_index(e.shape[-1])
                 if position_index is None else position_index)
    he = e[:, :, index]                                    # H e_i
    y = he - np.nanmean(he, axis=0, keepdims=True)         # (D (x) I) applied to H e
    return np.transpose(y, (1, 0, 2)).reshape(y.shape[1], -1)


def disturbance_samples(scenario, t: np.ndarray) -> np.ndarray:
    """Return the stacked disturbance ``omega(t)``, shape (K, N * nw) (zeros if none)."""
    if scenario.disturbance is None:
        return np.zeros((len(t), scenario.n_agents))
    return np.array([np.concatenate([w(tk) for w in scenario.disturbance]) for tk in t])


def empirical_attenuation(scenario, duration: float | None = None) -> dict:
    """
    Measure ``||Y||_2 / ||omega||_2`` from a zero-initial-condition run (Def. 2, (18)).

    The initial states are replaced by ``h_i(0) + r(0)`` so that ``e(0) = 0``; the
    disturbance, delay, switching and faults of the scenario stay as they are.
    """
    x0 = np.array([h(0.0) + scenario.reference(0.0) for h in scenario.offsets])
    zero = dataclasses.replace(scenario, x0=x0)
    trace = simulate(zero, duration=duration)
    y = performance_output(trace)
    w = disturbance_samples(scenario, trace.t)
    ok = np.all(np.isfinite(y), axis=1)
    y_l2 = float(np.sqrt(np.sum(y[ok] ** 2) * trace.dt))
    w_l2 = float(np.sqrt(np.sum(w[ok] ** 2) * trace.dt))
    return {'y_l2': y_l2, 'w_l2': w_l2,
            'ratio': y_l2 / w_l2 if w_l2 > 0 else None,
            'gamma': (scenario.design or {}).get('gamma')}


def convergence_time(trace, fraction: float = 0.01, until: float | None = None):
    """Return the time from which every error stays below ``fraction`` of the initial."""
    norms = metrics.error_norms(trace)                     # (N, K)
    t = np.asarray(trace.t)
    stop = len(t) if until is None else int(np.searchsorted(t, until))
    limit = fraction * np.nanmax(norms[:, 0])
    above = np.flatnonzero(np.nanmax(norms[:, :stop], axis=0) >= limit)
    if above.size == 0:
        return 0.0
    if above[-1] + 1 >= stop:
        return None
    return float(t[above[-1] + 1])


def centre_error(trace) -> np.ndarray:
    """Return ``||mean_i (x_i - h_i) - r||`` per tick (the formation centre's error)."""
    centre = np.nanmean(np.asarray(trace.x) - np.asarray(trace.h), axis=0)
    return np.linalg.norm(centre - np.asarray(trace.r), axis=1)


def effectiveness_series(scenario, t: np.ndarray) -> dict:
    """Return ``{(agent, channel): rho(t)}`` of every loss-of-effectiveness-like fault."""
    out = {}
    for spec in scenario.faults:
        agent, channel, fault = fault_from_spec(spec, scenario.model.q, seed=scenario.seed)
        if hasattr(fault, 'effectiveness'):
            out[(agent + 1, channel + 1)] = np.array([
                fault.effectiveness(tk) if fault.active(tk) else 1.0 for tk in t])
    return out


def _figure(path, draw, size=(12, 7)):
    save_figure(path, draw, size)


def draw_figures(scenario, trace, out: Path) -> list[str]:
    """Redraw the paper's figures of an example from ``trace``; return the file names."""
    names = []
    t = trace.t
    e = trace.error
    n = e.shape[-1]

    def errors(fig):                                       # Figs. 1 and 3
        cols = 2
        rows = int(np.ceil(n / cols))
        for c in range(n):
            ax = fig.add_subplot(rows, cols, c + 1)
            for a, agent in enumerate(trace.agent_ids):
                ax.plot(t, e[a, :, c], lw=1.0, label=f'agent {agent}')
            ax.set_title(f'tracking error of x.{c}')
            ax.grid(alpha=0.3)
            if c == 0:
                ax.legend(fontsize=7)
    _figure(out / 'errors.png', errors)
    names.append('errors.png')

    def performance(fig):                                  # Figs. 2, 4, 9
        ax = fig.add_subplot(1, 1, 1)
        ax.plot(t, np.linalg.norm(performance_output(trace), axis=1), 'k', lw=1.2)
        ax.set_xlabel('t (s)')
        ax.set_ylabel('||Y(t)||')
        ax.set_yscale('log')
        ax.grid(alpha=0.3)
        ax.set_title('formation performance ||(D (x) H) e(t)||')
    _figure(out / 'performance.png', performance, size=(10, 4))
    names.append('performance.png')

    def trajectories(fig):                                 # Figs. 7 and 8
        x, r = trace.x, trace.r
        if n >= 6:
            ax = fig.add_subplot(1, 2, 1, projection='3d')
            for a, agent in enumerate(trace.agent_ids):
                ax.plot(x[a, :, 0], x[a, :, 2], x[a, :, 4], lw=1.0, label=f'agent {agent}')
            ax.plot(r[:, 0], r[:, 2], r[:, 4], 'k--', lw=1.0, label='r(t)')
            ax.set_xlabel('E')
            ax.set_ylabel('N')
            ax.set_zlabel('V')
        else:
            ax = fig.add_subplot(1, 2, 1)
            for a, agent in enumerate(trace.agent_ids):
                ax.plot(x[a, :, 0], x[a, :, 2], lw=1.0, label=f'agent {agent}')
            ax.plot(r[:, 0], r[:, 2], 'k--', lw=1.0, label='r(t)')
            ax.set_xlabel('E')
            ax.set_ylabel('N')
        ax.legend(fontsize=7)
        ax = fig.add_subplot(1, 2, 2)
        ax.plot(t, centre_error(trace), 'k', lw=1.2)
        ax.set_yscale('log')
        ax.set_xlabel('t (s)')
        ax.set_title('||centre - r(t)||')
        ax.grid(alpha=0.3)
    _figure(out / 'trajectories.png', trajectories)
    names.append('trajectories.png')

    rho = effectiveness_series(scenario, t)
    if len(scenario.graphs) > 1 or rho:
        def switching(fig):                                # Fig. 6 and the fault factors
            ax = fig.add_subplot(2, 1, 1)
            ax.step(t, np.max(trace.mode, axis=0), where='post', color='tab:purple')
            ax.set_ylabel('sigma(t)')
            ax.set_yticks(range(1, len(scenario.graphs) + 1))
            ax.grid(alpha=0.3)
            ax = fig.add_subplot(2, 1, 2)
            for (agent, channel), series in sorted(rho.items()):
                ax.plot(t, series, lw=0.8, label=f'agent {agent} ch {channel}')
            ax.set_ylabel('actuator effectiveness rho(t)')
            ax.set_xlabel('t (s)')
            ax.grid(alpha=0.3)
            if len(rho) <= 12:
                ax.legend(fontsize=6, ncol=3)
        _figure(out / 'switching_faults.png', switching)
        names.append('switching_faults.png')
    return names


def worst_delay_run(scenario, duration: float | None = None) -> dict:
    """
    Simulate with the constant worst admissible delay ``tau_bar`` on every link.

    ``tau_bar`` is the design's (``design.tau_bar``) or else the link model's maximum. The
    run is compared with the scenario's own delay: with a persistent excitation (Delta
    A(t) acting on h + r, Example 3) the error cannot decay to 0, so the test is that the
    worst-delay run ends no worse than twice the nominal run and below its start.
    """
    tau_bar = float((scenario.design or {}).get('tau_bar') or scenario.link.max_delay())
    link = dataclasses.replace(scenario.link, delay={'type': 'constant', 'value': tau_bar})

    def final_and_initial(sc):
        norms = np.nanmax(metrics.error_norms(simulate(sc, duration=duration)), axis=0)
        return float(np.nanmax(norms[-max(1, len(norms) // 10):])), float(norms[0])

    worst, initial = final_and_initial(dataclasses.replace(scenario, link=link))
    nominal, _ = final_and_initial(scenario)
    return {'tau_bar': tau_bar, 'initial': initial, 'final_worst': worst,
            'final_nominal': nominal,
            'stable': bool(worst < initial and worst <= 2.0 * nominal + 1e-6)}


def within_bound_variant(scenario):
    """
    Return the scenario with its simulated Delta A(t) scaled into the design bound.

    Seed 000's Example 3 simulates Delta entries of amplitude 1 while its design bound
    E F G_a with E = G_a = 0.5 I allows 0.25 (notes_000 §7); scaling Delta A(t) by
    1 / max ||F(t)|| gives the largest uncertainty of the same shape that the design covers.
    None when the scenario has no uncertainty or already respects its bound.
    """
    report = getattr(scenario, 'uncertainty_report', None)
    if not report or report.get('within_bound') or not report.get('max_F_norm'):
        return None
    scale = 1.0 / float(report['max_F_norm'])
    original = scenario.model.delta_A

    def scaled(t):
        return scale * np.asarray(original(t))
    model = dataclasses.replace(scenario.model, delta_A=scaled)
    return dataclasses.replace(scenario, model=model), scale


def verification_rows(scenario) -> list[str]:
    """Return the table rows of the gain checks that need no LMI (attenuation, worst delay)."""
    rows = []
    if scenario.disturbance is not None:
        att = empirical_attenuation(scenario)
        rows.append(f'| empirical attenuation ||Y||_2 / ||w||_2, zero initial state '
                    f'| {_fmt(att["ratio"], ".4g")} (gamma = {att["gamma"]}) |')
    worst = worst_delay_run(scenario)
    rows.append(f'| constant worst delay tau_bar = {worst["tau_bar"]:.3g} s on every link: '
                f'final error (nominal delay: {worst["final_nominal"]:.3g}) '
                f'| {worst["final_worst"]:.3g} '
                f'({"stable" if worst["stable"] else "**not stable**"}) |')
    return rows


def _row(claim, paper, ours, holds, command):
    mark = {True: 'yes', False: '**no**', None: 'n/a'}[holds]
    return f'| {claim} | {paper} | {ours} | {mark} | `{command}` |'


def _fmt(value, spec='.3g'):
    return 'none' if value is None else format(value, spec)


def claims(scenario, trace, command: str) -> list[str]:
    """Return the Markdown table rows: the paper's claims of this example and our numbers."""
    rows = []
    name = scenario.name
    if name.endswith('example1'):
        t2 = convergence_time(trace, 0.01, until=10.0)
        rows.append(_row('tracking errors converge to 0 (Fig. 1)', 'by t = 2 s',
                         f'below 1 % of the initial error from t = {_fmt(t2)} s', t2 is not None
                         and t2 <= 2.0, command))
        window = (trace.t >= 10.0) & (trace.t <= 12.5)
        ours = 'not reached: the run ends before 10 s'
        if window.any():
            peak = float(np.nanmax(metrics.error_norms(trace)[:, window]))
            ours = f'peak error {peak:.3g} during 10-12.5 s'
        rows.append(_row('pulse disturbance 10-12 s suppressed quickly', 'small fluctuation',
                         ours, None, command))
    elif name.endswith('example2'):
        t8 = convergence_time(trace, 0.01)
        rows.append(_row('errors converge under faults + switching (Fig. 3)',
                         'faster than [29], [44] (not reproducible: methods not given)',
                         f'below 1 % of the initial error from t = {_fmt(t8)} s', None, command))
    elif name.endswith('example3'):
        err = centre_error(trace)
        # Between convergence (8 s) and the disturbance (10 s): the claim's window.
        quiet = (trace.t >= 8.0) & (trace.t < 10.0)
        if not quiet.any():
            rows.append(_row('formation centre converges to r(t) (Fig. 8)', 'within 8 s',
                             'not reached: the run ends before 8 s', None, command))
            return rows
        worst = float(np.nanmax(err[quiet]))
        ok = worst <= 0.02 * float(err[0])
        rows.append(_row('formation centre converges to r(t) (Fig. 8)', 'within 8 s',
                         f'centre error on 8-10 s <= {worst:.3g} m, '
                         f'{100 * worst / err[0]:.2g} % of its initial {err[0]:.3g} m '
                         '(converged: <= 2 %)', ok, command))
    return rows


def write_report(scenario, out_dir, trace, command: str, ros_trace=None,
                 ros_command: str | None = None, verify: bool = True,
                 design: bool = False, search: bool = False, progress=None) -> Path:
    """
    Write ``report.md`` and the figures of one example into ``out_dir``.

    Parameters
    ----------
    scenario : Scenario
        The example.
    out_dir : path
        Output directory.
    trace : Trace
        The offline run; its figures are drawn.
    command : str
        The command that reproduces ``trace``.
    ros_trace : Trace, optional
        The same scenario over ROS (one node per agent), compared with ``trace``.
    ros_command : str, optional
        The command of the ROS run.
    verify : bool
        Run the gain verification (zero-initial-condition attenuation, worst delay).
    design, search : bool
        Add the LMI design section (:func:`design_section`), with the searches.
    progress : callable, optional
        Called with a line of text while the design runs.

    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = draw_figures(scenario, trace, out)
    lines = [f'# {scenario.name}', '', scenario.description, '',
             '## Claims of the paper against our numbers', '',
             '| claim | paper | ours | holds | command |', '|---|---|---|---|---|']
    lines += claims(scenario, trace, command)
    variant = within_bound_variant(scenario)
    if variant is not None:
        bounded, scale = variant
        lines += claims(bounded, simulate(bounded),
                        f'{command}  # Delta A(t) x {scale:.3g}: inside the design bound')
    if ros_trace is not None:
        lines += claims(scenario, ros_trace, ros_command or 'scripts/run_formation.sh')
        off = metrics.rms_error(trace, (0.5, float(trace.t[-1])))['per_agent']
        ros = metrics.rms_error(ros_trace, (0.5, float(trace.t[-1])))['per_agent']
        lines += ['', '## ROS run (one process per agent) against the offline engine', '',
                  '| agent | RMS error offline | RMS error ROS |', '|---|---|---|']
        lines += [f'| {a} | {o:.4g} | {r:.4g} |'
                  for a, o, r in zip(trace.agent_ids, off, ros)]
    ctrl = scenario.controller
    lines += ['', '## Gains and their verification', '',
              f'Gains: {ctrl.gains_source}'
              + (f' ({ctrl.gains_file["file"]})' if getattr(ctrl, 'gains_file', None) else ''),
              '',
              '| check | result |', '|---|---|',
              f'| delay-free closed loop per mode, worst max Re(eig) (Eq. (16)) '
              f'| {ctrl.check["worst"]:.4g} (mode {ctrl.check["worst_mode"]}) |']
    if verify:
        lines += verification_rows(scenario)
    if design and scenario.design:
        lines += [''] + design_section(scenario, search=search, progress=progress)
    report = getattr(scenario, 'uncertainty_report', None)
    if report:
        lines += ['', '## Model uncertainty', '', '```', str(report), '```']
    lines += ['', '## Figures', ''] + [f'![{f}]({f})' for f in figures]
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


def with_gains(scenario, K1s, K2s, source: str):
    """Return the scenario with other gains, checked as every gain is (Eq. (16) per mode)."""
    from ft_formation.core.gains import check_gains
    ctrl = scenario.controller
    vertices = ctrl.check.get('effectiveness_vertices', [1.0])
    check = check_gains(scenario.model.A, scenario.model.B, K1s, K2s,
                        scenario.laplacians(), vertices)
    check['effectiveness_vertices'] = vertices
    controller = dataclasses.replace(ctrl, K1=list(K1s), K2=list(K2s), gains_source=source,
                                     check=check)
    return dataclasses.replace(scenario, controller=controller)


def design_section(scenario, search: bool = False, progress=None) -> list[str]:
    """
    Return the Markdown of the LMI design of an example (seed 000, Theorems 1-3).

    At the paper's parameters: feasibility (and, if the paper's fixed deltas make it
    infeasible, with the deltas free), the certificate of the paper's printed gains, and,
    with ``search``, the largest certified ``tau_bar`` and the smallest ``gamma``. The
    designed gains then go through the same verification as the scenario's.
    """
    from ft_formation.design import delayed_consensus_hinf as lmi
    problem = lmi.DelayedConsensusProblem.from_scenario(scenario)
    theorem = lmi.theorem_of(scenario.design.get('method'))
    rows = ['## LMI design (seed 000, Theorem %d)' % theorem, '',
            '| question | paper | ours |', '|---|---|---|']
    at = (f'gamma = {problem.gamma}, tau_bar = {problem.tau_bar}, mu_bar = {problem.mu_bar}, '
          f'delta = {list(problem.deltas)}')
    res = lmi.design(problem, theorem, progress=progress)
    verdict = (f'yes, worst re-checked margin {res.worst_margin:.3g}' if res.feasible
               else f'**no**: {res.reason}')
    rows.append(f"| feasible at the paper's parameters ({at}) | yes (gains printed) "
                f'| {verdict}, {res.report.solver} {res.report.time_s:.1f} s |')
    if not res.feasible and any(d is not None for d in problem.deltas):
        problem = problem.with_(deltas=tuple(None for _ in problem.deltas))
        res = lmi.design(problem, theorem, progress=progress)
        rows.append(f'| feasible with the deltas as decision variables | - '
                    f'| {"yes" if res.feasible else "no: " + str(res.reason)} |')
    if scenario.controller.gains_source == 'scenario':
        cert = lmi.certify_gains(problem, theorem, scenario.controller.K1,
                                 scenario.controller.K2, progress=progress)
        verdict = 'yes' if cert.feasible else f'**no**: {cert.reason}'
        rows.append("| the paper's printed gains admit a certificate of this theorem "
                    f'| yes (implied) | {verdict} |')
    if search:
        tau, _ = lmi.max_tau(problem, theorem, lo=0.05, hi=5.0, tol=0.05, progress=progress)
        rows.append(f'| largest certified tau_bar (bisection on [0.05, 5] s) '
                    f'| {problem.tau_bar} s used | {_fmt(tau)} s |')
        gamma, _ = lmi.min_gamma(problem, theorem, progress=progress)
        rows.append(f'| smallest certified gamma | {scenario.design.get("gamma")} given '
                    f'| {_fmt(gamma)} |')
    if res.feasible:
        designed = with_gains(scenario, res.K1s, res.K2s, 'lmi_design')
        rows += ['', f'Designed gains (first mode): K1 = `{np.round(res.K1s[0], 4).tolist()}`, '
                 f'K2 = `{np.round(res.K2s[0], 4).tolist()}`',
                 '', '| check of the designed gains | result |', '|---|---|',
                 f'| delay-free closed loop per mode, worst max Re(eig) '
                 f'| {designed.controller.check["worst"]:.4g} |']
        rows += verification_rows(designed)
    return rows
