"""
Report comparing two observers on the same scenario: ESO against seed 004's UIO.

The two runs are :class:`~ft_formation.core.run_trace.Trace` objects from any source: the
offline engine (``ft_formation.core.engine.simulate``) or a ROS run's bag
(:func:`trace_of_bag`, i.e. ``ft_formation.report.bag.trace_from_bag``). Every number is
computed by ``ft_formation.core.metrics`` from the traces only:

* fault-estimation RMS of ``||f_hat - f||`` per faulted agent, over the ticks at which
  the fault has been present for at least ``settle_delay`` (``fault_estimation_error``,
  ``rms_after``), and over the whole fault (``rms``, the transient included);
* formation-error RMS (team, full state, ``rms_error``) per fault window, from a fault's
  onset + ``settle_delay`` to the next fault's onset (the last to the end of the run);
* the settling time of the team's max formation error (``settling``, default band) and
  the formation-error RMS over the whole run and over its last 25 %.

Lower is better for every measure; the report names the better observer of each row and
sums up per group from these numbers. The observers' design facts (:func:`observer_facts`)
come from rebuilding each scenario's observer: the UIO's ``DesignReport`` (eigenvalues of
``M``, the design used, paper LMI or pole-placement fallback) and the ESO's error dynamics
``(I - K H) Phi`` (its ``check()`` report).

ROS-free: matplotlib draws on an Agg canvas, rosbags reads bags.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence
import warnings

from ft_formation.core import metrics
from ft_formation.report.plot import save_figure
import numpy as np

__all__ = [
    'REPORT_FILE', 'FAULT_FIGURE', 'ERROR_FIGURE', 'observer_facts', 'trace_of_bag',
    'fault_onsets', 'fault_windows', 'team_error', 'measure', 'compare', 'summary_lines',
    'draw_faults', 'draw_formation_error', 'write_observer_report', 'build_report',
]

REPORT_FILE = 'observers.md'
FAULT_FIGURE = 'observers_faults.png'
ERROR_FIGURE = 'observers_formation_error.png'
#: Two values within this relative difference are a tie.
TIE_RTOL = 0.01
#: ... or within this absolute difference (both numerically exact, e.g. a bias estimated
#: to rounding error by both observers).
TIE_ATOL = 1e-6
#: First fault onsets of the two runs may differ by this much (s), e.g. a ROS run's
#: fault injector against the offline schedule.
ONSET_TOLERANCE = 0.5

_STYLES = {0: ('tab:blue', 'k'), 1: ('tab:red', '0.55')}


# ------------------------------------------------------------------ design facts
def _complex_text(values) -> str:
    """Return eigenvalues as a short comma-separated list (conjugates kept)."""
    out = []
    for lam in sorted(np.asarray(values, dtype=complex), key=lambda v: (v.real, v.imag)):
        if abs(lam.imag) > 1e-6 * max(1.0, abs(lam)):
            out.append(f'{lam.real:.4g}{lam.imag:+.4g}j')
        else:
            out.append(f'{lam.real:.4g}')
    return ', '.join(out)


def observer_facts(scenario) -> dict:
    """
    Rebuild a scenario's observer and return the facts of its design.

    Parameters
    ----------
    scenario : Scenario
        Loaded scenario; its ``observer`` section is rebuilt with ``make_observer`` on the
        agent model (every agent has the same observer).

    Returns
    -------
    dict
        ``kind``, ``params`` (the scenario's observer keys), ``compensate``, ``design``
        (one line: which design was used), ``fallback`` (True when the UIO's paper LMI
        was asked for and pole placement was used instead, None for non-UIO),
        ``spectral_radius`` (of the discrete error dynamics), ``slowest_rate`` (1/s: the
        largest real part of the continuous error dynamics' eigenvalues, for the ESO the
        continuous equivalent ``ln|z| / dt`` of its slowest discrete eigenvalue z),
        ``time_constant`` (s, ``-1 / slowest_rate``), ``eigenvalues`` (text; of ``M`` for
        the UIO, of ``(I - K H) Phi`` for the ESO), ``extra`` (a dict of other facts)
        and ``warnings`` (messages raised while building).

    """
    from ft_formation.core.observer import make_observer
    obs, model, dt = scenario.observer, scenario.model, float(scenario.dt)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        observer = make_observer(obs.kind, model.A, model.B, model.Cy, dt, **obs.params)
    facts = {'kind': obs.kind, 'params': dict(obs.params), 'compensate': bool(obs.compensate),
             'design': obs.kind, 'fallback': None, 'spectral_radius': math.nan,
             'slowest_rate': math.nan, 'time_constant': math.nan, 'eigenvalues': '',
             'extra': {}, 'warnings': [' '.join(str(w.message).split()) for w in caught]}
    report = getattr(observer, 'report', None)
    if obs.kind == 'uio' and report is not None and hasattr(report, 'eig_M'):
        eig = np.asarray(report.eig_M, dtype=complex)
        facts['fallback'] = bool(report.requested == 'paper' and report.design != 'paper')
        meta = (obs.gains_file or {}).get('meta') or {}
        if report.design == 'paper' or meta.get('method') == 'uio_lmi':
            # The paper's LMI is solved offline (design/uio_lmi.py); its gains come in a file.
            facts['design'] = "seed 004's LMI (15), observer block (Theorem 4.1)" + (
                f', offline, from {Path(obs.gains_file["file"]).name}' if meta else '')
        elif report.design == 'placement':
            facts['design'] = 'pole placement' + (
                f' (fallback from the paper LMI: {report.cause})' if facts['fallback'] else '')
        else:
            facts['design'] = 'given H, J1'
        facts['spectral_radius'] = float(report.spectral_radius)
        facts['slowest_rate'] = float(np.max(eig.real)) if eig.size else math.nan
        facts['eigenvalues'] = _complex_text(eig)
        solve = report.solve
        if solve is not None:
            facts['extra']['LMI solver'] = (f'{solve.solver} {solve.status}, '
                                            f'{solve.time_s:.2f} s')
        if math.isfinite(report.discretisation_defect):
            facts['extra']['sampled-data defect of the discretised Eq. (4)'] = (
                f'{report.discretisation_defect:.3g}')
    elif isinstance(report, dict):
        rho = report.get('spectral_radius')
        facts['spectral_radius'] = math.nan if rho is None else float(rho)
        eig = report.get('error_eigenvalues')
        if obs.kind == 'eso':
            facts['design'] = 'steady-state Kalman gain (discrete Riccati equation)'
        if eig is not None and np.size(eig):
            eig = np.asarray(eig, dtype=complex)
            facts['eigenvalues'] = _complex_text(eig) + ' (discrete)'
            z = float(np.max(np.abs(eig)))
            facts['slowest_rate'] = math.log(z) / dt if z > 0 else -math.inf
        if 'observable' in report:
            facts['extra']['augmented pair observable'] = 'yes' if report['observable'] else 'no'
    rate = facts['slowest_rate']
    if math.isfinite(rate) and rate < 0:
        facts['time_constant'] = -1.0 / rate
    return facts


# ------------------------------------------------------------------------- input
def trace_of_bag(bag_dir, scenario, duration: float | None = None):
    """
    Rebuild the trace of a ROS run of ``scenario`` from its bag.

    Parameters
    ----------
    bag_dir : str or Path
        ``runs/<name>/bag`` as written by ``scripts/run_formation.sh``.
    scenario : Scenario
        The scenario that ran (sizes, period, agent count).
    duration : float, optional
        The run's duration if it was overridden (``run_formation.sh --duration``).

    Returns
    -------
    Trace
        See :func:`ft_formation.report.bag.trace_from_bag`.

    """
    from ft_formation.report.bag import trace_from_bag
    duration = scenario.duration if duration is None else float(duration)
    n_ticks = int(round(duration / scenario.dt)) + 1
    return trace_from_bag(bag_dir, scenario.name, range(1, scenario.n_agents + 1),
                          scenario.model.n, scenario.model.q, scenario.dt, n_ticks)


def fault_onsets(trace) -> dict[int, float]:
    """
    Return the first fault onset of every faulted agent.

    Returns
    -------
    dict
        Agent id to the time (s) at which a fault first became present on any of its
        channels (``metrics.fault_onsets``); agents never faulted are left out.

    """
    return {int(trace.agent_ids[a]): times[0]
            for a, times in enumerate(metrics.fault_onsets(trace)) if times}


def fault_windows(onsets: Mapping[int, float], t_end: float,
                  settle_delay: float = metrics.FAULT_SETTLE_DELAY) -> list[dict]:
    """
    Return the fault windows: from each onset + ``settle_delay`` to the next onset.

    Parameters
    ----------
    onsets : mapping
        Agent id to its first fault onset (:func:`fault_onsets`).
    t_end : float
        End of the run (the last window ends here).
    settle_delay : float
        Time after an onset before its window starts (s).

    Returns
    -------
    list of dict
        In time order, ``agent``, ``onset``, ``window`` (``(t0, t1)``); a window that would
        be empty is left out. Simultaneous onsets share one window (the first agent's).

    """
    order = sorted(onsets.items(), key=lambda item: (item[1], item[0]))
    out = []
    for k, (agent, onset) in enumerate(order):
        later = [t for _, t in order[k + 1:] if t > onset]
        if k and order[k - 1][1] == onset:
            continue
        t0, t1 = onset + settle_delay, later[0] if later else float(t_end)
        if t0 < t1:
            out.append({'agent': agent, 'onset': onset, 'window': (t0, t1)})
    return out


def team_error(trace) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the team formation error per tick: RMS and max over the agents.

    Returns
    -------
    rms, peak : ndarray, shape (K,)
        ``sqrt(mean_i ||e_i||^2)`` over the agents with a finite error at the tick, and
        the largest ``||e_i||`` (``metrics.team_max_error``); NaN where no agent has one.

    """
    norms = metrics.error_norms(trace)
    present = np.isfinite(norms)
    count = np.sum(present, axis=0)
    total = np.sum(np.where(present, norms, 0.0) ** 2, axis=0)
    with np.errstate(invalid='ignore', divide='ignore'):
        rms = np.where(count > 0, np.sqrt(total / np.maximum(count, 1)), np.nan)
    return rms, metrics.team_max_error(norms)


# ----------------------------------------------------------------------- measures
def measure(trace, onsets: Mapping[int, float], windows: Sequence[dict],
            settle_delay: float = metrics.FAULT_SETTLE_DELAY) -> dict:
    """
    Return the measures of one run.

    Parameters
    ----------
    trace : Trace
        The run.
    onsets : mapping
        Faulted agent ids (their order is the report's) to their first onsets.
    windows : sequence of dict
        Fault windows (:func:`fault_windows`).
    settle_delay : float
        Delay of ``rms_after`` (s).

    Returns
    -------
    dict
        ``fault_rms_after`` and ``fault_rms`` (agent id to RMS of ``||f_hat - f||``),
        ``window_rms`` (one team RMS per window), ``settling``, ``formation_rms_run``
        (whole run span) and ``formation_rms_last`` (last 25 %).

    """
    fe = metrics.fault_estimation_error(trace, settle_delay=settle_delay)
    row = {int(a): k for k, a in enumerate(trace.agent_ids)}
    t = np.asarray(trace.t, dtype=float)
    return {
        'fault_rms_after': {a: fe['per_agent'][row[a]]['rms_after'] for a in onsets},
        'fault_rms': {a: fe['per_agent'][row[a]]['rms'] for a in onsets},
        'window_rms': [metrics.rms_error(trace, w['window'])['team'] for w in windows],
        'settling': metrics.settling(t, team_error(trace)[1])['time'],
        'formation_rms_run': metrics.rms_error(trace, metrics.run_span(trace))['team'],
        'formation_rms_last': metrics.rms_error(trace)['team'],
    }


def _check_pair(traces: Mapping[str, object], onset_tolerance: float) -> None:
    """Raise ValueError unless the two traces are runs of comparable scenarios."""
    if len(traces) != 2:
        raise ValueError(f'the observer report compares exactly two runs, got {len(traces)}')
    (la, ta), (lb, tb) = traces.items()
    ids_a, ids_b = [int(a) for a in ta.agent_ids], [int(a) for a in tb.agent_ids]
    if ids_a != ids_b:
        raise ValueError(f'the two runs have different agent sets: {la} has agents {ids_a}, '
                         f'{lb} has {ids_b}; compare two runs of the same scenario')
    for name in ('f_true', 'x'):
        sa, sb = np.shape(getattr(ta, name))[-1], np.shape(getattr(tb, name))[-1]
        if sa != sb:
            raise ValueError(f'the two runs have different {name} sizes: {la} {sa}, {lb} {sb}')
    for label, trace in traces.items():
        if not math.isfinite(metrics.run_span(trace)[0]):
            raise ValueError(f'run {label} ({trace.name}) holds no state at all')
    oa, ob = fault_onsets(ta), fault_onsets(tb)
    if set(oa) != set(ob):
        raise ValueError(f'the two runs have different faulted agents: {la} {sorted(oa)}, '
                         f'{lb} {sorted(ob)}; compare two runs of the same fault schedule')
    for agent in oa:
        if abs(oa[agent] - ob[agent]) > onset_tolerance:
            raise ValueError(f'the fault of agent {agent} starts at {oa[agent]:g} s in {la} '
                             f'but at {ob[agent]:g} s in {lb} (tolerance {onset_tolerance:g} s)')


def _better(values: Mapping[str, float], nan_is_worst: bool = False,
            rtol: float = TIE_RTOL, atol: float = TIE_ATOL) -> str | None:
    """Return the label with the lower value, ``'tie'``, or None if not comparable."""
    (la, va), (lb, vb) = values.items()
    if nan_is_worst:
        va = math.inf if va is None or not math.isfinite(va) else va
        vb = math.inf if vb is None or not math.isfinite(vb) else vb
        if math.isinf(va) and math.isinf(vb):
            return None
        if math.isinf(va) or math.isinf(vb):
            return la if vb > va else lb
    elif not (math.isfinite(va) and math.isfinite(vb)):
        return None
    if va == vb or abs(va - vb) <= max(rtol * max(abs(va), abs(vb)), atol):
        return 'tie'
    return la if va < vb else lb


def compare(traces: Mapping[str, object], settle_delay: float = metrics.FAULT_SETTLE_DELAY,
            onset_tolerance: float = ONSET_TOLERANCE) -> dict:
    """
    Measure two runs on the same fault windows and name the better one per measure.

    Parameters
    ----------
    traces : mapping
        Exactly two runs, label (e.g. ``'eso'``) to Trace; the first one's fault onsets
        define the windows.
    settle_delay : float
        Time after an onset before the fault estimate counts as converged (s).
    onset_tolerance : float
        Largest allowed difference of a fault's first onset between the runs (s).

    Returns
    -------
    dict
        ``labels``, ``onsets`` (agent id to first onset in the first run, in time order),
        ``windows``, ``measures`` (label to :func:`measure`), ``rows`` (list of dicts
        ``group``, ``measure`` (the table's text), ``short`` (the summary's), ``values``
        (label to number), ``better`` (label, ``'tie'`` or None)) and ``settle_delay``.

    Raises
    ------
    ValueError
        Not two runs, different agent sets, sizes or faulted agents, fault onsets further
        apart than ``onset_tolerance``, or a run without any state.

    """
    _check_pair(traces, onset_tolerance)
    labels = list(traces)
    first = traces[labels[0]]
    onsets = dict(sorted(fault_onsets(first).items(), key=lambda item: (item[1], item[0])))
    t_end = max(metrics.run_span(tr)[1] for tr in traces.values())
    windows = fault_windows(onsets, t_end, settle_delay)
    measures = {label: measure(tr, onsets, windows, settle_delay)
                for label, tr in traces.items()}
    rows = []

    def add(group, name, short, values, nan_is_worst=False):
        rows.append({'group': group, 'measure': name, 'short': short, 'values': values,
                     'better': _better(values, nan_is_worst)})

    for agent, onset in onsets.items():
        add(f'fault estimation, converged (from onset + {settle_delay:g} s)',
            f'fault-estimation RMS, agent {agent} (from onset {onset:g} s + {settle_delay:g} s)',
            f'agent {agent}', {lb: measures[lb]['fault_rms_after'][agent] for lb in labels})
    for agent, onset in onsets.items():
        add('fault estimation, whole fault (transient included)',
            f'fault-estimation RMS, agent {agent}, whole fault (from {onset:g} s)',
            f'agent {agent}', {lb: measures[lb]['fault_rms'][agent] for lb in labels})
    for k, win in enumerate(windows):
        t0, t1 = win['window']
        add('formation error after a fault',
            f'formation-error RMS, [{t0:g}, {t1:g}] s (fault of agent {win["agent"]} at '
            f'{win["onset"]:g} s)', f'[{t0:g}, {t1:g}] s',
            {lb: measures[lb]['window_rms'][k] for lb in labels})
    add('settling', 'settling time of the team max error (s)', 'settling time (s)',
        {lb: measures[lb]['settling'] for lb in labels}, nan_is_worst=True)
    add('overall formation error', 'formation-error RMS, whole run', 'whole run',
        {lb: measures[lb]['formation_rms_run'] for lb in labels})
    add('overall formation error', 'formation-error RMS, last 25 %', 'last 25 %',
        {lb: measures[lb]['formation_rms_last'] for lb in labels})
    return {'labels': labels, 'onsets': onsets, 'windows': windows, 'measures': measures,
            'rows': rows, 'settle_delay': float(settle_delay)}


# ------------------------------------------------------------------------ text
def _fmt(value, spec: str = '.4g') -> str:
    """Format a number of the table (None / NaN as 'n/a')."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    return format(value, spec)


def _upper(label: str) -> str:
    """Return the display name of a run label (``'eso'`` -> ``'ESO'``)."""
    return label.upper() if len(label) <= 4 else label


def _ratio_text(values: Mapping[str, float], winner: str) -> str:
    """Return e.g. ``'3.5x lower'`` for the winner against the other value."""
    other = next(v for k, v in values.items() if k != winner)
    mine = values[winner]
    if not (math.isfinite(mine) and math.isfinite(other)):
        return 'the other never settled' if not math.isfinite(other) else ''
    if mine > 0:
        return f'{other / mine:.3g}x lower'
    return 'zero against {}'.format(_fmt(other, '.3g'))


def summary_lines(result: dict) -> list[str]:
    """
    Return the Markdown bullets that say which run is better on which measure.

    Every statement is computed from ``result['rows']`` (:func:`compare`): per group,
    which run has the lower value on how many rows, with the values.
    """
    labels = result['labels']
    lines = []
    groups: dict[str, list[dict]] = {}
    for row in result['rows']:
        groups.setdefault(row['group'], []).append(row)
    totals = dict.fromkeys(labels + ['tie', None], 0)
    for group, rows in groups.items():
        parts = []
        for lb in labels:
            won = [r for r in rows if r['better'] == lb]
            if won:
                items = '; '.join(
                    f'{r["short"]}: {_fmt(r["values"][lb], ".3g")} vs '
                    f'{_fmt(next(v for k, v in r["values"].items() if k != lb), ".3g")}'
                    + (f', {_ratio_text(r["values"], lb)}' if _ratio_text(r['values'], lb)
                       else '') for r in won)
                parts.append(f'**{_upper(lb)}** better on {len(won)} of {len(rows)} ({items})')
        ties = [r for r in rows if r['better'] == 'tie']
        if ties:
            parts.append(f'tie on {len(ties)} ('
                         + '; '.join(f'{r["short"]}: ' + ' vs '.join(
                             _fmt(v, '.3g') for v in r['values'].values()) for r in ties)
                         + ')')
        missing = [r for r in rows if r['better'] is None]
        if missing:
            parts.append(f'not comparable (n/a) on {len(missing)}')
        for r in rows:
            totals[r['better']] += 1
        lines.append(f'- {group}: ' + '; '.join(parts) + '.')
    counted = ', '.join(f'{_upper(lb)} {totals[lb]}' for lb in labels)
    lead = max(labels, key=lambda lb: totals[lb])
    others = [lb for lb in labels if lb != lead]
    if all(totals[lead] == totals[o] for o in others):
        verdict = 'neither run is better on more measures'
    else:
        verdict = f'{_upper(lead)} is better on more measures'
    lines.append(f'- Overall: lower value on {counted} of {len(result["rows"])} measures '
                 f'(ties {totals["tie"]}, n/a {totals[None]}): {verdict}.')
    return lines


def _table(result: dict) -> list[str]:
    """Return the Markdown table of :func:`compare`'s rows."""
    labels = result['labels']
    lines = ['| measure | ' + ' | '.join(_upper(lb) for lb in labels) + ' | lower |',
             '|---|' + '---|' * len(labels) + '---|']
    for row in result['rows']:
        better = row['better']
        mark = 'n/a' if better is None else (better if better == 'tie' else _upper(better))
        lines.append(f'| {row["measure"]} | '
                     + ' | '.join(_fmt(row['values'][lb]) for lb in labels)
                     + f' | {mark} |')
    return lines


def _facts_lines(facts: Mapping[str, dict], labels: Sequence[str]) -> list[str]:
    """Return the design-facts table and a computed sentence on the faster observer."""
    have = [lb for lb in labels if lb in facts]
    if not have:
        return []
    head = '| fact | ' + ' | '.join(_upper(lb) for lb in have) + ' |'
    lines = ['## Observer design', '', head, '|---|' + '---|' * len(have)]

    def row(name, values):
        lines.append(f'| {name} | ' + ' | '.join(values) + ' |')

    row('kind', [facts[lb]['kind'] for lb in have])
    row('design used', [facts[lb]['design'] for lb in have])
    row('paper LMI fell back to pole placement', [
        'n/a' if facts[lb]['fallback'] is None else ('**yes**' if facts[lb]['fallback']
                                                     else 'no') for lb in have])
    row('scenario parameters', [
        ', '.join(f'{k} = {v}' for k, v in facts[lb]['params'].items()) or '-' for lb in have])
    row('estimate subtracted from the command', [
        'yes' if facts[lb]['compensate'] else 'no' for lb in have])
    row('spectral radius of the discrete error dynamics',
        [_fmt(facts[lb]['spectral_radius']) for lb in have])
    row('slowest error mode (1/s, continuous)', [_fmt(facts[lb]['slowest_rate']) for lb in have])
    row('its time constant (s)', [_fmt(facts[lb]['time_constant']) for lb in have])
    row('error-dynamics eigenvalues (UIO: of M; ESO: of (I - K H) Phi)',
        [facts[lb]['eigenvalues'] or '-' for lb in have])
    keys = []
    for lb in have:
        keys += [k for k in facts[lb]['extra'] if k not in keys]
    for key in keys:
        row(key, [str(facts[lb]['extra'].get(key, '-')) for lb in have])
    if any(facts[lb]['warnings'] for lb in have):
        row('warnings while building', ['; '.join(facts[lb]['warnings']) or '-' for lb in have])
    rates = {lb: facts[lb]['slowest_rate'] for lb in have}
    if len(have) == 2 and all(math.isfinite(r) for r in rates.values()):
        fast, slow = sorted(have, key=lambda lb: rates[lb])
        if rates[fast] == rates[slow]:
            lines += ['', 'Both observers have the same slowest error mode.']
        else:
            lines += ['', f'{_upper(fast)} has the faster error dynamics: its slowest mode '
                      f'decays at {_fmt(-rates[fast], ".3g")} 1/s against '
                      f'{_fmt(-rates[slow], ".3g")} 1/s for {_upper(slow)} (time constants '
                      f'{_fmt(facts[fast]["time_constant"], ".3g")} s and '
                      f'{_fmt(facts[slow]["time_constant"], ".3g")} s).']
    return lines + ['']


# ----------------------------------------------------------------------- figures
def _figure(path: Path, draw, size) -> None:
    save_figure(path, draw, size, dpi=110, constrained=True)


def _faulty_pairs(traces) -> list[tuple[int, int]]:
    """Return the (agent row, channel) pairs with a fault in any of the runs."""
    pairs = set()
    for trace in traces.values():
        f_true = np.nan_to_num(np.asarray(trace.f_true, dtype=float), nan=0.0)
        hit = np.any(np.abs(f_true) > metrics.FAULT_EPS, axis=1)
        pairs |= {(int(a), int(c)) for a, c in zip(*np.nonzero(hit))}
    return sorted(pairs)


def _mark_onsets(ax, onsets, settle_delay, agent=None) -> None:
    """Draw the fault onsets (dotted) and the settle delay after them (shaded)."""
    for who, onset in onsets.items():
        if agent is not None and who != agent:
            continue
        ax.axvline(onset, color='0.3', ls=':', lw=1.2)
        ax.axvspan(onset, onset + settle_delay, color='0.85', alpha=0.5, lw=0)
        ax.annotate(f'fault {who}', (onset, 0.0), xycoords=('data', 'axes fraction'),
                    xytext=(2, 4), textcoords='offset points', fontsize=7, color='0.3')


def draw_faults(traces, onsets, path, settle_delay=metrics.FAULT_SETTLE_DELAY) -> Path:
    """
    Draw f and both estimates f_hat per faulted agent and channel, and the errors.

    Left: ``f_true`` of each run (solid; a loss of effectiveness makes ``f`` depend on the
    run's own command) and its ``f_hat`` (dashed). Right: ``|f_hat - f|`` (log). The fault
    onsets are dotted, the settle delay after them shaded.
    """
    path = Path(path)
    pairs = _faulty_pairs(traces)
    first = next(iter(traces.values()))
    eps = 1e-12

    def draw(fig):
        if not pairs:
            ax = fig.add_subplot(1, 1, 1)
            ax.text(0.5, 0.5, 'no fault in these runs', ha='center', va='center',
                    transform=ax.transAxes)
            return
        axes = fig.subplots(len(pairs), 2, squeeze=False, sharex=True)
        for k, (a, c) in enumerate(pairs):
            agent = int(first.agent_ids[a])
            left, right = axes[k]
            for i, (label, trace) in enumerate(traces.items()):
                colour, true_colour = _STYLES.get(i, ('tab:green', '0.3'))
                t = np.asarray(trace.t, dtype=float)
                f_true = np.asarray(trace.f_true, dtype=float)[a, :, c]
                f_hat = np.asarray(trace.f_hat, dtype=float)[a, :, c]
                left.plot(t, f_true, color=true_colour, lw=1.6 - 0.5 * i,
                          label=f'f ({_upper(label)} run)')
                left.plot(t, f_hat, color=colour, ls='--', lw=1.0,
                          label=f'f_hat ({_upper(label)})')
                right.semilogy(t, np.abs(f_hat - f_true) + eps, color=colour, lw=0.9,
                               label=_upper(label))
            for ax in (left, right):
                _mark_onsets(ax, onsets, settle_delay, agent)
                ax.grid(True, alpha=0.3)
            left.set_ylabel(f'agent {agent} ch {c + 1}\n(input units)')
            right.set_ylabel('|f_hat - f|')
            if k == 0:
                left.legend(fontsize=7, loc='best', ncol=2)
                right.legend(fontsize=7, loc='best')
                left.set_title('lumped actuator fault f and its estimates')
                right.set_title('fault-estimation error')
        axes[-1][0].set_xlabel('t (s)')
        axes[-1][1].set_xlabel('t (s)')

    _figure(path, draw, (13, 2.7 * max(1, len(pairs)) + 0.6))
    return path


def draw_formation_error(traces, onsets, windows, path,
                         settle_delay=metrics.FAULT_SETTLE_DELAY) -> Path:
    """
    Draw the team formation error norm over time for both runs.

    Solid: the team RMS ``sqrt(mean_i ||e_i||^2)``; thin dotted: the team max. Fault onsets
    dotted, the fault windows of the table shaded.
    """
    path = Path(path)

    def draw(fig):
        ax = fig.add_subplot(1, 1, 1)
        for i, (label, trace) in enumerate(traces.items()):
            colour = _STYLES.get(i, ('tab:green', '0.3'))[0]
            rms, peak = team_error(trace)
            t = np.asarray(trace.t, dtype=float)
            ax.semilogy(t, rms, color=colour, lw=1.3, label=f'{_upper(label)}: team RMS')
            ax.semilogy(t, peak, color=colour, lw=0.8, ls=':', label=f'{_upper(label)}: max')
        for who, onset in onsets.items():
            ax.axvline(onset, color='0.3', ls=':', lw=1.2)
            ax.annotate(f'fault {who}', (onset, 1.0), xycoords=('data', 'axes fraction'),
                        xytext=(2, -10), textcoords='offset points', fontsize=8, color='0.3')
        for k, win in enumerate(windows):
            ax.axvspan(*win['window'], color='tab:olive', alpha=0.08, lw=0,
                       label='fault windows (table)' if k == 0 else None)
        ax.set_xlabel('t (s)')
        ax.set_ylabel('||x_i - h_i - r||')
        ax.set_title('team formation error')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8, loc='best')

    _figure(path, draw, (12, 4.5))
    return path


# ------------------------------------------------------------------------ report
def write_observer_report(traces: Mapping[str, object], out_dir,
                          facts: Mapping[str, dict] | None = None,
                          sources: Mapping[str, str] | None = None,
                          settle_delay: float = metrics.FAULT_SETTLE_DELAY,
                          onset_tolerance: float = ONSET_TOLERANCE,
                          title: str = 'Observer comparison: ESO vs seed 004 UIO') -> dict:
    """
    Write ``observers.md`` and its two figures comparing two runs.

    Parameters
    ----------
    traces : mapping
        Exactly two runs of the same scenario with different observers, label to Trace
        (e.g. ``{'eso': ..., 'uio': ...}``), from :func:`~ft_formation.core.engine.simulate`
        or :func:`trace_of_bag`.
    out_dir : str or Path
        Output directory (created if missing).
    facts : mapping, optional
        Label to :func:`observer_facts`; adds the observer-design section.
    sources : mapping, optional
        Label to one line saying where the run comes from (scenario file, bag).
    settle_delay : float
        See :func:`compare`.
    onset_tolerance : float
        See :func:`compare`.
    title : str
        Heading of the report.

    Returns
    -------
    dict
        :func:`compare`'s result plus ``files`` (``report``, ``faults``, ``formation``).

    Raises
    ------
    ValueError
        See :func:`compare`.

    """
    result = compare(traces, settle_delay, onset_tolerance)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    labels = result['labels']
    lines = [f'# {title}', '']
    for lb in labels:
        trace = traces[lb]
        span = metrics.run_span(trace)
        src = (sources or {}).get(lb) or f'{trace.meta.get("source", "?")} run'
        lines.append(f'- **{_upper(lb)}**: `{trace.name}`, {src}, t in [{span[0]:g}, '
                     f'{span[1]:g}] s, {len(trace.agent_ids)} agents.')
    onsets = ', '.join(f'agent {a} at {t:g} s' for a, t in result['onsets'].items())
    lines += ['', f'Faults (first onset per agent, from f_true): {onsets or "none"}.', '',
              '## Which observer is better', '',
              f'Lower is better on every measure; a difference within {100 * TIE_RTOL:g} % '
              f'(or below {TIE_ATOL:g}) is a tie. Values are {_upper(labels[0])} vs '
              f'{_upper(labels[1])}.', '']
    lines += summary_lines(result)
    lines += ['', '## Measures', '',
              f'Fault-estimation RMS is of ||f_hat - f|| (input units, m/s^2), per faulted '
              f'agent, over the ticks at which its fault has been present for at least '
              f'{settle_delay:g} s (converged) or over the whole fault (transient included); '
              f'formation-error RMS is the team RMS of ||x_i - h_i - r|| (full state) from '
              f'each fault onset + {settle_delay:g} s to the next onset (the last to the end '
              'of the run), over the whole run, and over its last 25 %; the settling time is '
              "that of the team's max error (band max(5 % of the initial, 0.05)); "
              '`ft_formation.core.metrics`.', '']
    lines += _table(result) + ['']
    if facts:
        lines += _facts_lines(facts, labels)
    faults = draw_faults(traces, result['onsets'], out / FAULT_FIGURE, settle_delay)
    formation = draw_formation_error(traces, result['onsets'], result['windows'],
                                     out / ERROR_FIGURE, settle_delay)
    lines += ['## Figures', '',
              f'![f and f_hat per faulted agent and channel]({FAULT_FIGURE})', '',
              f'![team formation error]({ERROR_FIGURE})', '']
    report = out / REPORT_FILE
    report.write_text('\n'.join(lines), encoding='utf-8')
    result['files'] = {'report': report, 'faults': faults, 'formation': formation}
    return result


def build_report(eso_scenario, uio_scenario, out_dir, duration: float | None = None,
                 bags: Sequence | None = None, progress=None) -> dict:
    """
    Run (or read) both scenarios and write the observer report.

    Parameters
    ----------
    eso_scenario, uio_scenario : str or Path
        Scenario files (e.g. ``params/default.yaml`` and ``params/default_uio.yaml``).
    out_dir : str or Path
        Output directory.
    duration : float, optional
        Offline: override of the scenarios' duration. Bags: the duration the runs had
        (``run_formation.sh --duration``), default the scenario's.
    bags : sequence of two paths, optional
        ESO and UIO bags (``runs/<name>/bag`` of ``scripts/run_formation.sh``); without
        them both scenarios are simulated offline.
    progress : callable, optional
        Called with a line of text per step.

    Returns
    -------
    dict
        See :func:`write_observer_report`.

    """
    from ft_formation.core.scenario import load_scenario
    say = progress or (lambda line: None)
    paths = {'eso': Path(eso_scenario), 'uio': Path(uio_scenario)}
    if bags is not None and len(bags) != 2:
        raise ValueError(f'bags: expected an ESO and a UIO bag, got {len(bags)}')
    scenarios = {lb: load_scenario(p) for lb, p in paths.items()}
    traces, sources = {}, {}
    for k, (label, scenario) in enumerate(scenarios.items()):
        if bags is None:
            from ft_formation.core.engine import simulate
            say(f'{label}: offline run of {paths[label]}')
            traces[label] = simulate(scenario, duration=duration)
            sources[label] = f'offline engine, `{paths[label]}`'
        else:
            say(f'{label}: reading {bags[k]}')
            traces[label] = trace_of_bag(bags[k], scenario, duration)
            sources[label] = f'ROS run, bag `{bags[k]}` of `{paths[label]}`'
    facts = {label: observer_facts(sc) for label, sc in scenarios.items()}
    return write_observer_report(traces, out_dir, facts=facts, sources=sources)
