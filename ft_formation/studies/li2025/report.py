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

from ft_formation.core.engine import simulate
from ft_formation.studies.li2025 import integral_gain
from ft_formation.studies.li2025.claims import claim_rows, FACTOR, outages
from ft_formation.studies.li2025.errata import errata_rows
from ft_formation.studies.li2025.figures import (
    figure_actuators, figure_errors, figure_space, figure_states)
from ft_formation.studies.li2025.metrics import (  # noqa: F401 (their names, re-exported)
    deviation, errors, fault_free, metrics_of, ONSET, realised_cost, SETTLE_THRESHOLD)
import numpy as np

#: How much slower than the homogeneous check the team's slowest pole must be (1/s) for
#: the report to say the check misses the coupling between types.
SPECTRUM_GAP = 0.05
#: The paper's stated values (notes_002 Sec. 6.7): (a) proposed, (b) traditional.
PAPER_PEAKS = {
    'scenario1': {'x': (3.0, 8.0), 'y': (-2.0, 5.0), 'vx': (2.0, 5.0), 'vy': (1.5, 4.0)},
    'scenario2': {'x': (-1.2, None), 'y': (-0.8, None), 'vx': (1.5, None),
                  'vy': (0.9, None)},
}
PAPER_COUNTS = {'x': (1, 4), 'y': (1, 3), 'vx': (1, 4), 'vy': (1, 3)}
NO_FTC_VX_PEAK = 15.0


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


def _spectrum_lines(scenario, trace) -> list[str]:
    """
    Return the team's slowest closed-loop poles beside the homogeneous gain check.

    With them, how long the slowest mode takes to shrink Table 1's largest initial
    position error ``e_0`` into the settling band: ``ln(e_0 / band) / |Re lambda|`` (an
    estimate: it ignores the other modes and any transient growth), against the paper's
    "agreement at 5-7 s" (notes_002 Sec. 7.2).
    """
    from ft_formation.studies.li2025.team_spectrum import slowest_poles
    poles = slowest_poles(scenario)
    checks = {scenario.agent_type(a).name: scenario.agent_type(a).controller.check
              for a in range(scenario.n_agents) if a != scenario.space.leader}
    homogeneous = max(c['max_real_eig'] for c in checks.values())
    slow = poles[0]
    text = ', '.join(f'{p.real:.3f} {"+-" if p.imag > 1e-9 else ""}'
                     f'{abs(p.imag):.3f}j' if p.imag > 1e-9 else f'{p.real:.3f}' for p in poles)
    errs = errors(scenario, trace)
    e0 = float(np.nanmax(np.sqrt(np.nansum(
        np.stack([errs[c][:, 0] ** 2 for c in ('x', 'y', 'z')]), axis=0))))

    def decay(rate):
        return np.log(e0 / SETTLE_THRESHOLD) / abs(rate) if rate < 0 else float('inf')
    estimate = (f' From the largest initial position error of Table 1 ({e0:.3g} m), the '
                f'slowest mode alone needs about {decay(slow.real):.1f} s to reach the '
                f'{SETTLE_THRESHOLD:g} m band ({decay(homogeneous):.1f} s at the homogeneous '
                'rate); the paper shows agreement at 5-7 s.')
    return ['## The team closed loop (fault-free, linear, continuous time)', '',
            "The slowest eigenvalues of the followers' errors against the leader, the whole "
            'heterogeneous team with its own cross-type pairing '
            '(`studies/li2025/team_spectrum.py`): ' + text + f'; time constant '
            f'{-1.0 / slow.real:.1f} s. The homogeneous gain check of `lqr_consensus` '
            f'(each type alone against its Laplacian) gives {homogeneous:.3f}'
            + (': it does not see the coupling between types (the USV neighbour read at zero '
               'attitude drags the team; the case weak1 weighs those edges 0.1).'
               if slow.real > homogeneous + SPECTRUM_GAP else '.') + estimate, '']


def _ros_lines(traces: dict, bags: dict, timing: dict) -> list[str]:
    """Return the lines comparing the ROS runs with the offline ones (timing, parity)."""
    from ft_formation.report.bag import timing_verdict
    from ft_formation.report.parity import (
        per_agent_rms, rule_words, same_samples_share, within_rule)
    lines = ['## ROS against offline', '',
             "Real time from the agents' tick timing; parity: each follower's RMS of its "
             f'position error after {ONSET:g} s {rule_words()}. Samples alike: the share '
             "of the offline run's neighbour-sample uses at which the ROS agent used the "
             'same sample (a sample that came too late for its tick is not).', '',
             '| variant | real time | parity | worst follower RMS, ROS / offline (m) | '
             'max abs of x_ros - x_offline | samples alike |', '|---|---|---|---|---|---|']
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
                     f'{ours[worst]:.3g} / {theirs[worst]:.3g} | {diff:.3g} | '
                     f'{_share(same_samples_share(ros, off))} |')
    return lines + ['']


def _share(value) -> str:
    return 'n/a' if value is None else f'{value:.2%}'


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
    first = next(iter(variants))
    lines += _spectrum_lines(*traces[first])
    proposed = variants[first]
    lines += integral_gain.section_lines(proposed.name.removeprefix('li2025_'), proposed,
                                         numbers[first], out, progress)
    lines += ['## Errata, computed', ''] + errata_rows() + ['']
    lines += ['## Figures', '', f'![states]({figure_states(traces, out)})', '',
              f'![errors]({figure_errors(traces, out)})', '']
    lines += [f'![space]({figure_space(*traces[first], out)})', '']
    fig = figure_actuators(*traces[first], out)
    if fig:
        lines += [f'![actuators]({fig})', '']
    if bags:
        lines += _ros_lines(traces, bags, timing or {})
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path
