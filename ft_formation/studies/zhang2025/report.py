"""
Report of the zhang2025 study: metrics of every variant, the gain condition, the claims.

The paper reports no numbers (``../shared/papers/notes_003.md``, Sec. 7.5), so the metrics
here are ours and cannot be compared with it: per follower the RMSE of ``P_i - P_id`` on
``[0, 40]`` and ``(10, 40]``, the recovery time after the 10 s fault, and the final
``|a_hat_i - a_i|``. The claims of the paper's figures are judged by the written rules of
:data:`CLAIMS`.

Definitions (each used by the tables and the claims):

* position error ``P_i - P_id = (P_i - D_i) - P_0d`` (``Trace.error``, position entries);
* recovery time: with the fault at ``t_f``, the band ``max(0.1, 1.5 max_{[t_f - 1, t_f)}
  |v_i - v_0|)`` (m/s); the recovery time is the first ``t - t_f >= 0`` after which the
  velocity error stays in the band to the end of the run (0 when it never leaves, None
  when it never comes back; the table shows the peak after the fault beside the band, so
  that a 0 reads as "the fault did not push the error out of its pre-fault level"); the
  paper's claim is about the velocity ("re-tracks the upper leader speed within 2 s",
  Fig. 6);
* disturbance estimate error: ``K_1d x_hat_4 - d`` with ``d = 0.1 sin t`` per axis (Fig. 8).

References
----------
Zhang et al., Drones 2025, 9(9), 630 (seed 003), Sec. 5, Figs. 3-12, Table 2, Eq. (46).

"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ['CLAIMS', 'FAULT_TIME', 'TRUE_A', 'recovery_band', 'recovery_time', 'rmse',
           'ros_parity', 'variant_metrics', 'write_report']

#: Onset of the loss of effectiveness (s) and the true ``a_i = 1 / rho_i`` after it.
FAULT_TIME = 10.0
TRUE_A = (2.0, 1.25, 2.5)
GRAVITY = 9.8
POS, VEL = (0, 2, 4), (1, 3, 5)


def rmse(t, err, lo: float, hi: float, open_left: bool = False) -> float:
    """Return the RMS of the row norms of ``err`` over ``[lo, hi]`` (``(lo, hi]``)."""
    keep = ((t > lo) if open_left else (t >= lo)) & (t <= hi)
    return float(np.sqrt(np.mean(np.sum(err[keep] ** 2, axis=1))))


def recovery_band(t, norm, onset: float, floor: float = 0.1) -> float:
    """Return ``max(floor, 1.5 max norm on [onset - 1, onset))`` (module docstring)."""
    before = (t >= onset - 1.0) & (t < onset)
    return max(floor, 1.5 * float(np.max(norm[before])) if before.any() else floor)


def recovery_time(t, norm, onset: float, floor: float = 0.1) -> float | None:
    """Return the recovery time after ``onset`` (module docstring), None if never."""
    band = recovery_band(t, norm, onset, floor)
    after = t >= onset
    outside = np.flatnonzero(after & (norm > band))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == t.size - 1:
        return None
    return float(t[last + 1] - onset)


def variant_metrics(scenario, trace) -> list[dict]:
    """Return one dict of metrics per follower (every agent but the leader)."""
    t = trace.t
    err = trace.error
    leader = scenario.space.leader
    rows = []
    for k, a in enumerate(i for i in range(trace.n_agents) if i != leader):
        e_pos, e_vel = err[a][:, POS], err[a][:, VEL]
        v_norm = np.linalg.norm(e_vel, axis=1)
        d_true = 0.1 * np.sin(t)[:, None] * np.ones(3)
        late = t >= 20.0
        a_hat = trace.coupling[a]
        u_late = trace.u_cmd[a][t >= 30.0][:, 2]
        rows.append({
            'agent': trace.agent_ids[a], 'follower': k + 1,
            'rmse_all': rmse(t, e_pos, 0.0, t[-1]),
            'rmse_post': rmse(t, e_pos, FAULT_TIME, t[-1], open_left=True),
            'rmse_0_15': rmse(t, e_pos, 0.0, min(15.0, t[-1])),
            'final_error': float(np.linalg.norm(e_pos[-1])),
            'final_ez': float(e_pos[-1, 2]),
            'recovery': recovery_time(t, v_norm, FAULT_TIME),
            'band': recovery_band(t, v_norm, FAULT_TIME),
            'fault_peak': float(np.max(v_norm[(t > FAULT_TIME) & (t <= FAULT_TIME + 2.0)]))
            if t[-1] > FAULT_TIME else float('nan'),
            'a_hat_final': float(a_hat[-1]),
            'a_error': abs(float(a_hat[-1]) - TRUE_A[k]),
            'd_rms': float(np.sqrt(np.mean((trace.f_hat[a][late] - d_true[late]) ** 2)))
            if late.any() else float('nan'),
            'uz_ratio': (float(np.mean(u_late)) / (GRAVITY * TRUE_A[k])
                         if u_late.size else float('nan')),
            'v_range': (float(np.min(trace.x[a][:, VEL])), float(np.max(trace.x[a][:, VEL]))),
        })
    return rows


def _all(rows, test) -> bool:
    return all(test(r) for r in rows)


#: ``(claim, where, rule, test on the follower rows of a variant, variants)``.
CLAIMS = (
    ('Followers track P_id in X, Y, Z and keep the formation', 'Figs. 3-5, 10',
     'final norm of P_i - P_id < 0.1 m for every follower',
     lambda m: _all(m, lambda r: r['final_error'] < 0.1)),
    ('After the fault the velocity re-tracks the leader within 2 s', 'Fig. 6',
     'recovery time (module docstring) <= 2 s for every follower',
     lambda m: _all(m, lambda r: r['recovery'] is not None and r['recovery'] <= 2.0)),
    ('Starting velocities within [-3, 7] m/s', 'Fig. 6',
     'every follower velocity component within [-3, 7] m/s over the run',
     lambda m: _all(m, lambda r: r['v_range'][0] >= -3.0 and r['v_range'][1] <= 7.0)),
    ('a_hat_i tracks a_i = 2, 1.25, 2.5 after the fault', 'Fig. 7',
     'abs(a_hat_i(40) - a_i) <= 0.1 for every follower',
     lambda m: _all(m, lambda r: r['a_error'] <= 0.1)),
    ('The NNESO estimates the disturbance accurately', 'Fig. 8',
     'RMS of K_1d x_hat_4 - d over [20, 40] s <= 0.02 (20 % of the amplitude)',
     lambda m: _all(m, lambda r: r['d_rms'] <= 0.02)),
    ('u_z settles at g / rho_i after the fault', 'Fig. 9',
     'mean u_z over [30, 40] s within 5 % of g a_i',
     lambda m: _all(m, lambda r: abs(r['uz_ratio'] - 1.0) <= 0.05)),
)


def _fmt(value, digits=3) -> str:
    if value is None:
        return 'never'
    if isinstance(value, tuple):
        return '[' + ', '.join(_fmt(v, 2) for v in value) + ']'
    return f'{value:.{digits}f}'


def _metrics_table(metrics: dict) -> list[str]:
    lines = ['| variant | follower | RMSE [0, 40] (m) | RMSE (10, 40] (m) | recovery (s) | '
             'peak velocity error in (10, 12] / band (m/s) | final e_z (m) | a_hat(40) | '
             'abs(a_hat - a) | velocity range (m/s) |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for variant, rows in metrics.items():
        for r in rows:
            lines.append(f"| {variant} | {r['follower']} (agent {r['agent']}) | "
                         f"{_fmt(r['rmse_all'])} | {_fmt(r['rmse_post'])} | "
                         f"{_fmt(r['recovery'], 2)} | {_fmt(r['fault_peak'], 2)} / "
                         f"{_fmt(r['band'], 2)} | {_fmt(r['final_ez'])} | "
                         f"{_fmt(r['a_hat_final'])} | {_fmt(r['a_error'])} | "
                         f"{_fmt(r['v_range'])} |")
    return lines


def _coupling_section(metrics: dict) -> list[str]:
    """Compare the printed term A^-1 O e' with its distributed variant."""
    pairs = [(a, b) for a, b in (('fixed', 'distributed_fixed'),
                                 ('printed', 'distributed_printed'))
             if a in metrics and b in metrics]
    if not pairs:
        return []
    lines = ["## The term A^-1 O e': printed over the topics against the distributed variant",
             '', 'Printed: every follower receives the leader and both other followers and '
             'knows (L + B)^-1 and every O_k; distributed: each uses its own links only '
             "(O_i e_i' / sum_j a_ij).", '',
             '| law | largest RMSE [0, 40] printed / distributed (m) | largest RMSE (10, 40] '
             'printed / distributed (m) |', '|---|---|---|']
    for a, b in pairs:
        def worst(v, key):
            return max(r[key] for r in metrics[v])
        lines.append(f"| {a} | {worst(a, 'rmse_all'):.3f} / {worst(b, 'rmse_all'):.3f} | "
                     f"{worst(a, 'rmse_post'):.3f} / {worst(b, 'rmse_post'):.3f} |")
    return lines + ['']


def _received_section(runs: dict, metrics: dict) -> list[str]:
    """Compare P_0d'' declared (Assumption A1) with P_0d'' received, distributed law."""
    a, b = 'distributed_fixed', 'distributed_fixed_received'
    if a not in metrics or b not in metrics:
        return []
    tc = runs[b][0].agent_type(1).controller.acceleration['time_constant']
    lines = ["## P_0d'': declared (Assumption A1) against received", '',
             'Distributed law, fixed NNESO. Received: followers 1 and 3 difference the '
             "leader's received velocity; follower 2, not pinned, the mean of its two "
             f"neighbours' (`core/leader_acceleration.py`), filtered with T = {tc:g} s.", '',
             '| follower | RMSE [0, 40] declared / received (m) | RMSE (10, 40] declared / '
             'received (m) | final error declared / received (m) |', '|---|---|---|---|']
    for r, s in zip(metrics[a], metrics[b]):
        lines.append(f"| {r['follower']} | {r['rmse_all']:.3f} / {s['rmse_all']:.3f} | "
                     f"{r['rmse_post']:.3f} / {s['rmse_post']:.3f} | "
                     f"{r['final_error']:.3f} / {s['final_error']:.3f} |")
    return lines + ['']


def _gain_section(runs) -> list[str]:
    scenario = runs['printed'][0] if 'printed' in runs else next(iter(runs.values()))[0]
    check = scenario.agent_type(1).controller.check
    lines = ["## The proof's gain condition for Table 2", '',
             f"Condition {check['condition']}, with eta = 0.2 (our reading): bound "
             f"{check['bound']:g}. Holds: **{check['holds']}**.", '']
    for who, gains in check['failing'].items():
        lines.append(f'* {who}: K_i1 = diag{tuple(gains)}, smallest entry '
                     f"{check['bound'] / min(gains):.0f} times below the bound")
    lines += ['', 'Even the largest eta that keeps a_3 = 2.5 admissible (eta = 0.4) needs '
              'K_i1 > 3.125 I, which no follower meets. The runs use the printed gains.', '']
    return lines


def _claims(metrics: dict) -> list[str]:
    names = [v for v in ('fixed', 'printed', 'distributed_fixed', 'distributed_fixed_received',
                         'without_eso') if v in metrics]
    lines = ['## Claims', '', 'Each verdict applies the written rule to our runs; '
             '"holds" / "fails" say nothing about the paper\'s own simulation, which we cannot '
             'see (figures missing from the text).', '',
             '| claim | where | rule | ' + ' | '.join(names) + ' |',
             '|---|---|---|' + '---|' * len(names)]
    for claim, where, rule, test in CLAIMS:
        verdicts = ['holds' if test(metrics[v]) else 'fails' for v in names]
        lines.append(f'| {claim} | {where} | {rule} | ' + ' | '.join(verdicts) + ' |')
    lines.append('')
    if {'fixed', 'without_eso', 'without_rbfnn'} <= set(metrics):
        def worst(v, key):
            return max(r[key] for r in metrics[v])
        slow_eso = worst('without_eso', 'rmse_0_15') > worst('fixed', 'rmse_0_15')
        big_nn = worst('without_rbfnn', 'rmse_all') > 1.2 * worst('fixed', 'rmse_all')
        lines += [
            '| ablation claim | where | rule | verdict |', '|---|---|---|---|',
            '| Without ESO the response converges slowly (oscillation before 15 s) | Fig. 11 | '
            'largest RMSE on [0, 15] s of without_eso > that of fixed | '
            f"{'holds' if slow_eso else 'fails'} ({worst('without_eso', 'rmse_0_15'):.3f} vs "
            f"{worst('fixed', 'rmse_0_15'):.3f} m) |",
            '| Without RBFNN, slow convergence and large Z errors | Fig. 12 | largest RMSE on '
            '[0, 40] of without_rbfnn > 1.2 x that of fixed | '
            f"{'holds' if big_nn else 'fails'} ({worst('without_rbfnn', 'rmse_all'):.3f} vs "
            f"{worst('fixed', 'rmse_all'):.3f} m) |", '']
    return lines


def ros_parity(scenario, ros, offline) -> tuple[list, list, bool]:
    """
    Return the followers' RMS of ``|P_i - P_id|`` on (10, end], ROS and offline, and parity.

    Parity: every follower within the rule of ``report/parity.py``.
    """
    from ft_formation.report.parity import per_agent_rms, within_rule
    rows = [a for a in range(offline.n_agents) if a != scenario.space.leader]
    window = offline.t > FAULT_TIME
    ours = per_agent_rms(ros.error[rows][:, :, list(POS)], window)
    theirs = per_agent_rms(offline.error[rows][:, :, list(POS)], window)
    return ours.tolist(), theirs.tolist(), within_rule(ours, theirs)


def _ros_section(runs, ros, timing) -> list[str]:
    if not ros:
        return ['## Over ROS', '', 'Not run (`ft-formation reproduce zhang2025 --ros` runs '
                'the variants fixed, printed and distributed_fixed_received, one node per '
                "agent, at the scenarios' 200 Hz).", '']
    from ft_formation.report.bag import LATE_SHARE_LIMIT, timing_verdict
    from ft_formation.report.parity import rule_words
    lines = ['## Over ROS: parity with the offline engine', '',
             'Each variant run through `scripts/run_formation.sh`, one node per agent at 200 '
             "Hz (real time: the agents' own tick timing on `/diagnostics`, kept when at "
             f"most {LATE_SHARE_LIMIT:.0%} of ticks ran late). Parity: each follower's RMS of "
             'abs(P_i - P_id) '
             f"on (10, end] over ROS {rule_words(' m')}.", '',
             '| variant | real time | RMS (10, end] per follower, ROS / offline (m) | '
             'parity | max abs(P_ros - P_offline) per follower (m) |', '|---|---|---|---|---|']
    for variant, trace in ros.items():
        scenario, offline = runs[variant]
        ours, theirs, same = ros_parity(scenario, trace, offline)
        rows = [a for a in range(offline.n_agents) if a != scenario.space.leader]
        gaps = [float(np.nanmax(np.abs(trace.x[a][:, POS] - offline.x[a][:, POS])))
                for a in rows]
        lines.append(f'| {variant} | {timing_verdict((timing or {}).get(variant))} | '
                     + ', '.join(f'{a:.3f} / {b:.3f}' for a, b in zip(ours, theirs))
                     + f" | {'yes' if same else 'no'} | "
                     + ', '.join(f'{g:.3g}' for g in gaps) + ' |')
    return lines + ['']


def write_report(runs: dict, out_dir, ros: dict, command: str,
                 timing: dict | None = None) -> Path:
    """
    Write ``report.md`` for the variants ``runs`` (``variant -> (scenario, trace)``).

    Parameters
    ----------
    runs : dict
        Offline runs, in report order.
    out_dir : path
        Output directory.
    ros : dict
        ``variant -> Trace`` of the ROS runs given (may be empty).
    command : str
        The command that reproduces the report.
    timing : dict, optional
        ``variant -> report.bag.agent_timing`` of the ROS runs.

    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = {v: variant_metrics(sc, tr) for v, (sc, tr) in runs.items()}
    duration = next(iter(runs.values()))[0].duration
    lines = [
        '# zhang2025, Sec. 5: quadrotor formation, RBF-NN ESO and adaptive sliding-mode FTC',
        '', 'Zhang, Liu, Si, Ma, Wang, Drones 9(9), 630 (2025), doi:10.3390/drones9090630.',
        f'Reproduce: `{command}`. Offline runs of {duration:g} s at 200 Hz; the scenario '
        'headers (`ft_formation/studies/zhang2025/scenarios/`) list every reading and choice.',
        '', 'The paper gives no metrics: every number below is ours and has nothing in the '
        'paper to be compared with.', '',
        '## Variants', '',
        "* printed: Eq. (19), (24), (38)-(40) as printed (A^-1 O e' over the topics);",
        '* fixed: the same with the nominal input u / a_hat in the NNESO (the erratum fix);',
        "* distributed_*: the term A^-1 O e' replaced by O_i e_i' / sum_j a_ij (departure);",
        "* distributed_fixed_received: also P_0d'' from received velocities, not declared "
        '(departure from Assumption A1);',
        '* without_eso: fixed without -K_1d x_hat_4 in Eq. (19) (our reading of Fig. 11);',
        '* without_rbfnn: fixed without the NN term of Eq. (24) (our reading of Fig. 12).', '',
        '## Metrics', '']
    lines += _metrics_table(metrics) + ['']
    if 'printed' in metrics:
        ez = ', '.join(f"{r['final_ez']:.2f}" for r in metrics['printed'])
        ah = ', '.join(f"{r['a_hat_final']:.2f}" for r in metrics['printed'])
        lines += ['## The erratum', '',
                  f'As printed the followers drift in Z (e_z at the end: {ez} m) and a_hat '
                  f'sticks at 1/eta (a_hat: {ah}): the sigma-modified NN decays while '
                  'x_hat_4 integrates, so K_1d x_hat_4 absorbs rho u + d and Eq. (19) '
                  'subtracts the command from itself. The fix (fixed) tracks; a_hat is '
                  'then not identifiable (the ESO absorbs the mismatch) and does not reach '
                  'a_i, except without the ESO term (without_eso).', '']
    lines += (_coupling_section(metrics) + _received_section(runs, metrics)
              + _gain_section(runs)
              + _claims(metrics))
    lines += _ros_section(runs, ros, timing)
    from ft_formation.studies.zhang2025.figures import draw_figures
    figures = draw_figures(runs, out)
    lines += ['## Figures', ''] + [f'![{name}]({name})' for name in figures] + ['']
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return path
