"""
Reports of seed 002: the three schemes under the two fault scenarios, literal and redundant.

Each case runs its variants offline (and takes their ROS bags when given), measures every
follower's error against the leader on the components they share by the written rules
below, sets the paper's stated peaks against ours, shows the errata numerically, and for
the redundant variant draws each actuator's command against its ``rho``.

Rules (ours; the paper states none):

* error: ``x_i - x_0`` on the components agent ``i`` has, UUV ``z``/``vz`` left out (the
  UUVs are held at the surface, Eq. (15) asks for a gap ``h`` there, not 0);
* peak after the fault: ``max |e|`` over the followers and ``t >= onset`` (5 s), signed
  as the extreme value;
* fluctuations: peaks of the team's ``max |e(t)|`` after the onset with a prominence of
  at least 10 % of the window's largest (``scipy.signal.find_peaks``);
* fault-induced deviation: ``max |x_i(t) - x_i^0(t)|`` over the followers, the shared
  components and ``t >= onset``, against the same scheme's FAULT-FREE run ``x^0`` (the
  team's slow nominal transient, not the faults, dominates the raw errors of this
  reading, so the raw peaks cannot tell the schemes apart);
* settling: the first time after which the team's position error stays below 1 m;
* IAE: ``int sum_i |e_i,pos| dt``; effort: ``int sum_i |u_cmd,i|^2 dt``;
* realised cost: each scheme's own objective of Eqs. (21)-(22) on the run
  (:func:`realised_cost`).

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Sec. 4, Figs.
4-19 (the claims; notes_002 Sec. 6.7), Theorem 1 and Lemmas 1-2 (the errata, Sec. 3).

"""

from __future__ import annotations

from pathlib import Path

from ft_formation.core.allocators.fault_weighted_qp import weighted_pseudo_inverse
from ft_formation.core.controllers.lqr_consensus import (
    equivalent_input_weight, printed_input_weight)
from ft_formation.core.engine import simulate
from ft_formation.report.plot import save_figure
from ft_formation.studies.li2025.claims import claim_rows, FACTOR, outages
import numpy as np
from scipy.signal import find_peaks

ONSET = 5.0
#: How much slower than the homogeneous check the team's slowest pole must be (1/s) for
#: the report to say the check misses the coupling between types.
SPECTRUM_GAP = 0.05
SETTLE_THRESHOLD = 1.0
#: The paper's stated values (notes_002 Sec. 6.7): (a) proposed, (b) traditional.
PAPER_PEAKS = {
    'scenario1': {'x': (3.0, 8.0), 'y': (-2.0, 5.0), 'vx': (2.0, 5.0), 'vy': (1.5, 4.0)},
    'scenario2': {'x': (-1.2, None), 'y': (-0.8, None), 'vx': (1.5, None),
                  'vy': (0.9, None)},
}
PAPER_COUNTS = {'x': (1, 4), 'y': (1, 3), 'vx': (1, 4), 'vy': (1, 3)}
NO_FTC_VX_PEAK = 15.0


def errors(scenario, trace) -> dict:
    """Return ``{component: (N, K) error}`` against the leader, NaN where not measured."""
    space = list(scenario.space.components)
    err = np.array(trace.error, dtype=float)            # (N, K, m), leader NaN
    out = {}
    for name in ('x', 'y', 'z', 'vx', 'vy', 'vz'):
        e = err[:, :, space.index(name)].copy()
        for a in range(scenario.n_agents):
            kind = scenario.agent_type(a)
            if name not in kind.components:
                e[a] = np.nan
            elif kind.model.state_bounds and name in ('z', 'vz'):
                e[a] = np.nan                          # the UUV surface: a gap, not 0
        out[name] = e
    return out


def _signed_peak(e: np.ndarray, mask: np.ndarray) -> float:
    window = e[:, mask]
    if not np.isfinite(window).any():
        return float('nan')
    k = np.nanargmax(np.abs(window))
    return float(window.flat[k])


def metrics_of(scenario, trace) -> dict:
    """Return the written-rule numbers of one run."""
    t = np.asarray(trace.t)
    after = t >= ONSET
    errs = errors(scenario, trace)
    out = {'peak': {}, 'count': {}}
    for name, e in errs.items():
        out['peak'][name] = _signed_peak(e, after)
        team = np.nanmax(np.abs(e[:, after]), axis=0)
        if team.size and np.isfinite(team).any():
            peaks, _ = find_peaks(team, prominence=0.1 * np.nanmax(team))
            out['count'][name] = int(len(peaks))
        else:
            out['count'][name] = 0
    pos = np.sqrt(np.nansum(np.stack([errs[c] ** 2 for c in ('x', 'y', 'z')]), axis=0))
    team_pos = np.nanmax(pos, axis=0)
    above = np.flatnonzero(team_pos >= SETTLE_THRESHOLD)
    out['settling'] = (None if above.size and above[-1] == len(t) - 1
                       else float(t[above[-1] + 1]) if above.size else 0.0)
    out['final_pos'] = float(team_pos[-1])
    out['iae'] = float(np.nansum(pos) * trace.dt)
    u = np.nan_to_num(np.asarray(trace.u_cmd, dtype=float))
    out['effort'] = float(np.sum(u[1:] ** 2) * trace.dt)
    out['cost'] = realised_cost(scenario, trace)
    slack = trace.extra.get('alloc.slack')
    stage = trace.extra.get('alloc.stage')
    out['slack_max'] = float(np.nanmax(slack)) if slack is not None else None
    out['slack_share'] = (float(np.nanmean(stage[np.isfinite(stage)]))
                          if stage is not None and np.isfinite(stage).any() else None)
    status = trace.extra.get('alloc.status')
    out['not_solved'] = (int(np.sum(np.isfinite(status) & (status != 1.0)))
                         if status is not None else None)
    return out


def realised_cost(scenario, trace) -> float:
    """
    Return ``sum_i int (e_i^T Q_i e_i + v_i^T R_i v_i) dt`` over the followers (Eqs. (21)-(22)).

    Each scheme's own objective as run: ``Q_i``, ``R_i`` of the agent's type, ``e_i`` its
    error against the leader on its own components (the UUV's ``z``/``vz`` gap counted
    as 0, as in :func:`errors`), ``v_i = C u_i`` with the type's ``input_map`` (the
    allocated schemes' virtual input) or ``u_i`` itself (the traditional scheme, whose
    ``R`` is then Sec. 4's ``R_u``). Rectangle rule at the control period.
    """
    space = list(scenario.space.components)
    errs = np.asarray(trace.error, dtype=float)
    u_all = np.asarray(trace.u_cmd, dtype=float)
    total = 0.0
    for a in range(scenario.n_agents):
        if a == scenario.space.leader:
            continue
        kind = scenario.agent_type(a)
        sec = scenario.raw['agents']['types'][kind.name]['controller']
        cols = [space.index(c) for c in kind.components]
        e = np.nan_to_num(errs[a][:, cols])
        if kind.model.state_bounds:
            e[:, [kind.components.index(c) for c in ('z', 'vz')]] = 0.0
        n = e.shape[1]
        u = np.nan_to_num(u_all[a][:, :kind.model.q])
        v = u @ np.asarray(sec['input_map'], float).T if 'input_map' in sec else u
        Q, R = (np.asarray(sec[w], float) if isinstance(sec[w], list)
                else float(sec[w]) * np.eye(size) for w, size in (('Q', n), ('R', v.shape[1])))
        total += float(np.sum(np.einsum('ki,ij,kj->k', e, Q, e)
                              + np.einsum('ki,ij,kj->k', v, R, v)) * trace.dt)
    return total


def deviation(scenario, trace, reference) -> dict:
    """Return ``{component: max |x - x^0|}`` after the onset (the fault-induced part)."""
    t = np.asarray(trace.t)
    after = t >= ONSET
    space = list(scenario.space.components)
    fx, rx = np.asarray(trace.formation_x), np.asarray(reference.formation_x)
    out = {}
    for name in ('x', 'y', 'z', 'vx', 'vy', 'vz'):
        d = np.abs(fx[1:, :, space.index(name)] - rx[1:, :, space.index(name)])[:, after]
        out[name] = float(np.nanmax(d)) if np.isfinite(d).any() else float('nan')
    return out


def fault_free(scenario):
    """Return ``scenario`` without its faults (the reference of :func:`deviation`)."""
    import dataclasses
    return dataclasses.replace(scenario, faults=[], name=scenario.name + '_fault_free')


def errata_rows() -> list[str]:
    """Return the errata, computed: the printed C collapses, the printed weight fails."""
    C = np.vstack([np.eye(3), np.zeros((3, 3))])
    w = np.array([1.001, 0.501, 0.001])
    W = np.diag(w)
    alloc = W @ C.T @ np.linalg.pinv(C @ W @ C.T) @ C
    R_u = equivalent_input_weight(C, w, 40.0 * np.eye(6), pinv=True)
    C2 = np.hstack([np.eye(3), np.eye(3)])
    w2 = np.r_[w, np.full(3, 1.001)]
    R_v = 40.0 * np.eye(3)
    good = np.linalg.inv(equivalent_input_weight(C2, w2, R_v))
    bad = np.linalg.inv(printed_input_weight(C2, w2, R_v))
    lemma = np.linalg.inv(R_v)
    return [
        '| check | value |', '|---|---|',
        f'| printed C = [I; 0], rho = (0, 0.5, 1): max abs of W C^T (C W C^T)^+ C - I | '
        f'{np.abs(alloc - np.eye(3)).max():.2e} (the allocation is the identity) |',
        f'| same: R_u = W^-1 + C^T (R_v - (C W C^T)^+) C | diag {np.diag(R_u).round(6)} = '
        '[R_v]_11, whatever the fault |',
        f'| C = [I I]: max abs of C R_u^-1 C^T - R_v^-1, corrected R_u | '
        f'{np.abs(C2 @ good @ C2.T - lemma).max():.2e} |',
        f'| C = [I I]: max abs of C R_u^-1 C^T - R_v^-1, R_u as printed | '
        f'{np.abs(C2 @ bad @ C2.T - lemma).max():.2e} (Lemma 1 fails) |',
        f'| C = [I I], rho_2 = 0.5: share of actuator 2 in W C^T (C W C^T)^-1 | '
        f'{weighted_pseudo_inverse(C2, w2)[1, 1]:.4f} (0.5 when healthy) |',
        f'| C = [I I], rho_3 = 1 (outage): share of actuator 3 | '
        f'{weighted_pseudo_inverse(C2, w2)[2, 2]:.2e} |',
    ]


def _figure_actuators(scenario, trace, out: Path) -> str | None:
    """Per-actuator command of a redundant agent against its rho (bank 1 faulted)."""
    from ft_formation.core.faults import ActuatorFaults, fault_from_spec
    agent = 2      # 0-based row: UAV2 (agent 3), rho_1 = sin^2 t, rho_3 = 1/(2t)
    q = scenario.agent_type(agent).model.q
    if q < 6:
        return None
    faults = ActuatorFaults(q, [fault_from_spec(s, q)[1:] for s in scenario.faults
                                if int(s['agent']) == agent + 1])
    t = np.asarray(trace.t)
    rho = np.array([faults.known_loss(tk) for tk in t])
    u = np.asarray(trace.u_cmd[agent], dtype=float)
    eps = 1e-3
    window = t >= ONSET - 1.0
    total = u[:, 0] + u[:, 3]
    usable = (t >= ONSET) & (np.abs(total) > 1e-6)
    share = np.where(usable, u[:, 0] / np.where(usable, total, 1.0), np.nan)

    def draw(fig):
        left, right = fig.subplots(1, 2)
        left.plot(t[window], u[window, 0], label='actuator 1 (bank 1, rho_1 = sin^2 t)')
        left.plot(t[window], u[window, 3], label='actuator 4 (bank 2, healthy)')
        left.axvline(ONSET, color='k', ls=':', lw=0.8)
        left.set_xlabel('t (s)')
        left.set_ylabel('command, x axis')
        left.legend(fontsize=8)
        grid = np.linspace(0.0, 1.0, 101)
        right.plot(rho[usable, 0], share[usable], '.', ms=3, label='ours: u_1 / (u_1 + u_4)')
        right.plot(grid, (1 + eps - grid) / (2 + 2 * eps - grid), 'k-', lw=0.8,
                   label='(1 + eps - rho) / (2 + 2 eps - rho)')
        right.set_xlabel('rho_1')
        right.set_ylabel('share of the x command on actuator 1')
        right.legend(fontsize=8)
        fig.suptitle('UAV2 (agent 3), two actuators per axis: the allocation moves effort '
                     'off the failing one')

    path = out / 'actuators.png'
    save_figure(path, draw, size=(12, 5))
    return path.name


_AXES = ('x', 'y', 'z', 'vx', 'vy', 'vz')


def _figure_grid(traces: dict, out: Path, name: str, series, title) -> str:
    """One row per variant, one column per component: ``series(scenario, trace, comp)``."""
    names = list(traces)

    def draw(fig):
        axes = fig.subplots(len(names), len(_AXES), sharex=True, squeeze=False)
        for row, variant in enumerate(names):
            sc, trace = traces[variant]
            for col, comp in enumerate(_AXES):
                ax = axes[row][col]
                for values, style in series(sc, trace, comp):
                    ax.plot(trace.t, values, **{'lw': 0.8, **style})
                ax.axvline(ONSET, color='k', ls=':', lw=0.8)
                ax.set_title(title(variant, comp), fontsize=9)
        fig.supxlabel('t (s)')

    path = out / name
    save_figure(path, draw, size=(18, 3 * len(names)))
    return path.name


def _figure_errors(traces: dict, out: Path) -> str:
    """Position and velocity errors of every variant (Figs. 10-15, 18, 19 in one)."""
    def series(sc, trace, comp):
        return [(errors(sc, trace)[comp][1:].T, {})]
    return _figure_grid(traces, out, 'errors.png', series,
                        lambda variant, comp: f'{variant}: e_{comp}')


def _figure_states(traces: dict, out: Path) -> str:
    """Every agent's states and the leader's (dashed) per variant (Figs. 4-9)."""
    def series(sc, trace, comp):
        c = list(sc.space.components).index(comp)
        x = np.asarray(trace.formation_x)[:, :, c]
        lead = sc.space.leader
        rows = [(x[a], {}) for a in range(sc.n_agents) if a != lead]
        return rows + [(x[lead], {'color': 'k', 'ls': '--', 'lw': 1.2})]
    return _figure_grid(traces, out, 'states.png', series,
                        lambda variant, comp: f'{variant}: {comp} (leader dashed)')


def _figure_space(scenario, trace, out: Path) -> str:
    """Draw the team in 3-D (Fig. 17) and the attitude errors of UAVs and UUVs (Fig. 16)."""
    space = list(scenario.space.components)
    x = np.asarray(trace.formation_x)
    kinds = [scenario.agent_type(a).name for a in range(scenario.n_agents)]
    colours = {'leader': 'k', 'uav': 'tab:blue', 'usv': 'tab:green', 'uuv': 'tab:red'}
    err = np.asarray(trace.error)

    def draw(fig):
        ax = fig.add_subplot(1, 2, 1, projection='3d')
        for a, kind in enumerate(kinds):
            z = x[a, :, space.index('z')]
            z = np.zeros_like(z) if not np.isfinite(z).any() else np.nan_to_num(z)
            ax.plot(x[a, :, space.index('x')], x[a, :, space.index('y')], z,
                    color=colours.get(kind, 'grey'), lw=0.8, label=kind if kind not in
                    kinds[:a] else None)
        ax.set_xlabel('x')
        ax.set_ylabel('y')
        ax.set_zlabel('z')
        ax.legend(fontsize=8)
        ax2 = fig.add_subplot(1, 2, 2)
        for a, kind in enumerate(kinds):
            if kind in ('uav', 'uuv'):
                for comp, style in (('ax', '-'), ('ay', '--'), ('az', ':')):
                    ax2.plot(trace.t, err[a, :, space.index(comp)], style, lw=0.7,
                             color=colours[kind])
        ax2.axvline(ONSET, color='k', ls=':', lw=0.8)
        ax2.set_xlabel('t (s)')
        ax2.set_ylabel('attitude error a = g angle (solid x, dashed y, dotted z)')
        fig.suptitle('the team in space (Fig. 17) and the attitude errors (Fig. 16)')

    path = out / 'space.png'
    save_figure(path, draw, size=(14, 6))
    return path.name


def _fmt(value, spec='.3g') -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return 'n/a'
    return format(value, spec)


def _outage_lines(case: str, scenario) -> list[str]:
    """Say which actuators are lost, and what that means with the literal C = I."""
    lost = outages(scenario)
    if not lost:
        return []
    where = ', '.join(f'agent {a} channel {c} from {t:g} s' for a, c, t in lost)
    if not case.startswith('scenario'):      # redundant1/2, weak1: two banks per axis
        return [f'Actuators lost (rho = 1): {where}. With two actuators per axis the other '
                'bank takes the axis (the allocation moves the effort; `actuators.png`).', '']
    return [f'Actuators lost (rho = 1): {where}. With the literal C = I (one actuator per '
            'axis) a lost actuator leaves its axis with no input at all: no scheme and no '
            'allocation can steer it, so those followers drift and the raw errors above grow '
            'without bound (they are the drift, not a control result). The redundant cases '
            'are where the schemes can differ.', '']


def _spectrum_lines(scenario) -> list[str]:
    """Return the team's slowest closed-loop poles beside the homogeneous gain check."""
    from ft_formation.studies.li2025.team_spectrum import slowest_poles
    poles = slowest_poles(scenario)
    checks = {scenario.agent_type(a).name: scenario.agent_type(a).controller.check
              for a in range(scenario.n_agents) if a != scenario.space.leader}
    homogeneous = max(c['max_real_eig'] for c in checks.values())
    slow = poles[0]
    text = ', '.join(f'{p.real:.3f} {"+-" if p.imag > 1e-9 else ""}'
                     f'{abs(p.imag):.3f}j' if p.imag > 1e-9 else f'{p.real:.3f}' for p in poles)
    return ['## The team closed loop (fault-free, linear, continuous time)', '',
            "The slowest eigenvalues of the followers' errors against the leader, the whole "
            'heterogeneous team with its own cross-type pairing '
            '(`studies/li2025/team_spectrum.py`): ' + text + f'; time constant '
            f'{-1.0 / slow.real:.1f} s. The homogeneous gain check of `lqr_consensus` '
            f'(each type alone against its Laplacian) gives {homogeneous:.3f}'
            + (': it does not see the coupling between types (the USV neighbour read at zero '
               'attitude drags the team; the case weak1 weighs those edges 0.1).'
               if slow.real > homogeneous + SPECTRUM_GAP else '.'), '']


def _ros_lines(traces: dict, bags: dict, timing: dict) -> list[str]:
    """Return the lines comparing the ROS runs with the offline ones (timing, parity)."""
    from ft_formation.report.bag import timing_verdict
    from ft_formation.report.parity import per_agent_rms, RELATIVE, TOLERANCE, within_rule
    lines = ['## ROS against offline', '',
             "Real time from the agents' tick timing; parity: each follower's RMS of its "
             f'position error after {ONSET:g} s within {RELATIVE:.0%} + {TOLERANCE:g} of the '
             'offline one (`report/parity.py`).', '',
             '| variant | real time | parity | worst follower RMS, ROS / offline (m) | '
             'max abs of x_ros - x_offline |', '|---|---|---|---|---|']
    for variant, ros in bags.items():
        scenario, off = traces[variant]
        after = np.asarray(off.t) >= ONSET
        pos = [np.nan_to_num(np.stack([errors(scenario, tr)[c] for c in ('x', 'y', 'z')],
                                      axis=-1)) for tr in (ros, off)]
        rows = [a for a in range(scenario.n_agents) if a != scenario.space.leader]
        ours, theirs = (per_agent_rms(p[rows], after) for p in pos)
        worst = int(np.argmax(theirs))
        diff = np.nanmax(np.abs(np.asarray(ros.x) - np.asarray(off.x)))
        lines.append(f'| {variant} | {timing_verdict(timing.get(variant))} | '
                     f"{'yes' if within_rule(ours, theirs) else 'no'} | "
                     f'{ours[worst]:.3g} / {theirs[worst]:.3g} | {diff:.3g} |')
    return lines + ['']


def write_report(case: str, variants: dict, out: Path, command: str, bags=None,
                 progress=print, timing: dict | None = None) -> Path:
    """
    Run a case's variants and write ``out/report.md`` with its figures.

    Parameters
    ----------
    case : str
        ``scenario1``, ``scenario2`` (literal ``C``), ``redundant1``, ``redundant2`` or
        ``weak1`` (two actuators per axis; ``weak1`` also with weak cross-type edges).
    variants : dict
        ``{variant: loaded scenario}``, the first the proposed scheme.
    out : pathlib.Path
        Output folder.
    command : str
        The command that reproduces the report.
    bags : dict, optional
        ``{variant: trace from a ROS bag}`` to compare with the offline runs.
    progress : callable
        Line printer.
    timing : dict, optional
        ``{variant: report.bag.agent_timing}`` of the ROS runs.

    """
    out.mkdir(parents=True, exist_ok=True)
    traces, numbers = {}, {}
    for variant, scenario in variants.items():
        progress(f'{scenario.name}: offline run ({scenario.duration:g} s), and fault-free')
        trace = simulate(scenario)
        traces[variant] = (scenario, trace)
        numbers[variant] = metrics_of(scenario, trace)
        numbers[variant]['deviation'] = deviation(scenario, trace,
                                                  simulate(fault_free(scenario)))
    lines = [f'# li2025, {case}', '', f'Reproduce: `{command}`', '',
             'Every reading and departure is in the scenario headers '
             '(`ft_formation/studies/li2025/scenarios/`). Numbers by the rules of '
             '`ft_formation/studies/li2025/report.py`.', '']
    paper_case = 'scenario2' if case.endswith('2') else 'scenario1'
    lines += ['## Claims against ours', '',
              '| quantity | paper (a) | paper (b) | ' +
              ' | '.join(f'ours {v}' for v in variants) + ' |',
              '|---|---|---|' + '---|' * len(variants)]
    for comp in ('x', 'y', 'vx', 'vy'):
        pa, pb = PAPER_PEAKS[paper_case][comp]
        lines.append(f'| peak e_{comp} after {ONSET:g} s | {_fmt(pa)} | {_fmt(pb)} | ' +
                     ' | '.join(_fmt(numbers[v]['peak'][comp]) for v in variants) + ' |')
        ca, cb = PAPER_COUNTS[comp]
        cb = cb if paper_case == 'scenario1' else '-'
        lines.append(f'| fluctuations of e_{comp} | {ca} | {cb} | ' + ' | '.join(
            str(numbers[v]['count'][comp]) for v in variants) + ' |')
    for comp in ('x', 'y', 'z', 'vx', 'vy', 'vz'):
        lines.append(f'| fault-induced deviation in {comp} (vs fault-free run) | - | - | ' +
                     ' | '.join(_fmt(numbers[v]['deviation'][comp]) for v in variants) + ' |')
    if 'no_ftc' in variants:
        lines.append(f'| no-FTC peak e_vx (Fig. 18) | {NO_FTC_VX_PEAK:g} | - | ' + ' | '.join(
            _fmt(numbers[v]['peak']['vx']) if v == 'no_ftc' else '' for v in variants) + ' |')
    settle = f'settling (team position error < {SETTLE_THRESHOLD:g} m), s'
    for key, label in (('settling', settle),
                       ('final_pos', 'team position error at the end, m'),
                       ('iae', 'IAE of the position error, m s'),
                       ('effort', 'control effort, integral of the squared command'),
                       ('cost', "realised cost, each scheme's own J (Eqs. (21)-(22))"),
                       ('slack_share', 'share of ticks with the least-squares slack'),
                       ('slack_max', 'largest slack, norm of C u - v'),
                       ('not_solved', 'OSQP solves not "solved"')):
        lines.append(f'| {label} | - | - | ' + ' | '.join(
            _fmt(numbers[v][key]) for v in variants) + ' |')
    lines += ['', '## Verdicts', '', 'Each claim judged on our runs by the rules of '
              '`ft_formation/studies/li2025/claims.py` (ordering: (a) better than (b); '
              f'magnitude: within a factor {FACTOR:g} of the stated value, same sign).', '']
    lines += claim_rows(numbers, PAPER_PEAKS[paper_case], PAPER_COUNTS, NO_FTC_VX_PEAK,
                        paper_case == 'scenario1' and 'traditional' in numbers) + ['']
    lines += _outage_lines(case, next(iter(variants.values())))
    lines += _spectrum_lines(next(iter(variants.values())))
    lines += ['## Errata, computed', ''] + errata_rows() + ['']
    lines += ['## Figures', '', f'![states]({_figure_states(traces, out)})', '',
              f'![errors]({_figure_errors(traces, out)})', '']
    first = next(iter(variants))
    lines += [f'![space]({_figure_space(*traces[first], out)})', '']
    fig = _figure_actuators(*traces[first], out)
    if fig:
        lines += [f'![actuators]({fig})', '']
    if bags:
        lines += _ros_lines(traces, bags, timing or {})
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path
