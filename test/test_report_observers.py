"""Tests of the ESO-vs-UIO observer report (ft_formation.report.observers)."""

import dataclasses
import importlib.util
import math
from pathlib import Path

from ft_formation.core import metrics
from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
from ft_formation.report import observers
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / 'params'
#: Faults of the default scenario start at 8 s (agent 2) and 12 s (agent 5): 13 s holds
#: a converged fault window [10, 12] s and a fault too young for its converged RMS.
DURATION = 13.0


@pytest.fixture(scope='module')
def scenarios():
    """Return the ESO and UIO default scenarios."""
    return {'eso': load_scenario(PARAMS / 'default.yaml'),
            'uio': load_scenario(PARAMS / 'default_uio.yaml')}


@pytest.fixture(scope='module')
def traces(scenarios):
    """Return short offline runs of both scenarios."""
    return {label: simulate(sc, duration=DURATION) for label, sc in scenarios.items()}


@pytest.fixture(scope='module')
def report(traces, scenarios, tmp_path_factory):
    """Write the report of the two short runs; return (result, output directory)."""
    out = tmp_path_factory.mktemp('observers')
    facts = {label: observers.observer_facts(sc) for label, sc in scenarios.items()}
    return observers.write_observer_report(traces, out, facts=facts), out


def _table(text: str) -> dict:
    """Return the measures table of the report: measure -> (cells...)."""
    lines = text.splitlines()
    start = lines.index('| measure | ESO | UIO | lower |')
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith('|'):
            break
        cells = [c.strip() for c in line.strip('|').split('|')]
        rows[cells[0]] = cells[1:]
    return rows


def _number(cell: str) -> float:
    return math.nan if cell == 'n/a' else float(cell)


def _same(cell: str, value: float) -> bool:
    """Return whether a table cell (4 significant digits) shows ``value``."""
    if not math.isfinite(value):
        return cell == 'n/a'
    return cell != 'n/a' and math.isclose(_number(cell), value, rel_tol=6e-4, abs_tol=0.0)


def _first_onsets(trace) -> dict:
    """Return the first tick time with |f_true| > FAULT_EPS per faulted agent (by hand)."""
    out = {}
    for a, agent in enumerate(trace.agent_ids):
        hit = np.flatnonzero(np.any(np.abs(np.nan_to_num(trace.f_true[a])) > 1e-6, axis=1))
        if hit.size:
            out[int(agent)] = float(trace.t[hit[0]])
    return out


def test_report_files_exist(report):
    """observers.md and both figures are written."""
    result, out = report
    assert result['files']['report'] == out / 'observers.md'
    assert (out / 'observers.md').read_text().startswith('# Observer comparison')
    for name in ('observers_faults.png', 'observers_formation_error.png'):
        assert (out / name).stat().st_size > 10000
        assert f']({name})' in (out / 'observers.md').read_text()


def test_table_equals_metrics_recomputed_from_the_traces(report, traces):
    """Every number of the table is the metric recomputed here from the two traces."""
    _, out = report
    table = _table((out / 'observers.md').read_text())
    onsets = _first_onsets(traces['eso'])
    assert onsets == {2: pytest.approx(8.0), 5: pytest.approx(12.0)}
    assert onsets == _first_onsets(traces['uio'])
    settle = metrics.FAULT_SETTLE_DELAY
    order = sorted(onsets, key=onsets.get)
    expected = {}
    for col, label in enumerate(('eso', 'uio')):
        trace = traces[label]
        fe = metrics.fault_estimation_error(trace, settle_delay=settle)['per_agent']
        for agent in order:
            row = list(trace.agent_ids).index(agent)
            expected.setdefault(
                f'fault-estimation RMS, agent {agent} (from onset {onsets[agent]:g} s + 2 s)',
                []).append(fe[row]['rms_after'])
            expected.setdefault(
                f'fault-estimation RMS, agent {agent}, whole fault (from {onsets[agent]:g} s)',
                []).append(fe[row]['rms'])
        t0, t1 = onsets[2] + settle, onsets[5]
        expected.setdefault(f'formation-error RMS, [{t0:g}, {t1:g}] s (fault of agent 2 at '
                            '8 s)', []).append(metrics.rms_error(trace, (t0, t1))['team'])
        norms = metrics.error_norms(trace)
        expected.setdefault('settling time of the team max error (s)', []).append(
            metrics.settling(trace.t, metrics.team_max_error(norms))['time'])
        expected.setdefault('formation-error RMS, whole run', []).append(
            metrics.rms_error(trace, (0.0, DURATION))['team'])
        expected.setdefault('formation-error RMS, last 25 %', []).append(
            metrics.rms_error(trace, (0.75 * DURATION, DURATION))['team'])
    assert set(table) == set(expected)
    for measure, values in expected.items():
        cells = table[measure]
        for cell, value in zip(cells[:2], values):
            assert _same(cell, value), (measure, cell, value)
    # Agent 5's fault is 1 s old at the end: no converged ticks yet.
    assert table['fault-estimation RMS, agent 5 (from onset 12 s + 2 s)'][:2] == ['n/a', 'n/a']
    assert all(math.isfinite(v) for v in
               expected['fault-estimation RMS, agent 2 (from onset 8 s + 2 s)'])


def test_lower_column_and_verdict_follow_the_numbers(report):
    """The 'lower' column and the summary's counts are computed from the values."""
    result, out = report
    text = (out / 'observers.md').read_text()
    wins = {'ESO': 0, 'UIO': 0, 'tie': 0, 'n/a': 0}
    for measure, (eso, uio, lower) in _table(text).items():
        a, b = _number(eso), _number(uio)
        wins[lower] += 1
        if 'settling' in measure or not (math.isfinite(a) and math.isfinite(b)):
            continue
        if lower == 'tie':
            assert abs(a - b) <= max(0.01 * max(a, b), 1e-6) * 1.01, measure
        else:
            assert (a < b) == (lower == 'ESO'), measure
    verdict = next(line for line in text.splitlines() if line.startswith('- Overall:'))
    assert f'ESO {wins["ESO"]}, UIO {wins["UIO"]} of {len(result["rows"])}' in verdict
    assert f'(ties {wins["tie"]}, n/a {wins["n/a"]})' in verdict
    if wins['ESO'] != wins['UIO']:
        leader = 'ESO' if wins['ESO'] > wins['UIO'] else 'UIO'
        assert f'{leader} is better on more measures' in verdict


def test_design_facts_come_from_the_observers(report, scenarios):
    """UIO: eigenvalues of M and the design used; ESO: its error dynamics' radius."""
    result, out = report
    text = (out / 'observers.md').read_text()
    facts = {label: observers.observer_facts(sc) for label, sc in scenarios.items()}
    uio, eso = facts['uio'], facts['eso']
    assert uio['fallback'] is False and 'LMI (15)' in uio['design']
    from ft_formation.core.uio import make_uio
    model = scenarios['uio'].model
    ref = make_uio(model.A, model.B, model.Cy, scenarios['uio'].dt,
                   **scenarios['uio'].observer.params).report
    assert uio['slowest_rate'] == pytest.approx(np.max(np.real(ref.eig_M)))
    assert 0.0 < eso['spectral_radius'] < 1.0
    assert eso['slowest_rate'] == pytest.approx(
        math.log(eso['spectral_radius']) / scenarios['eso'].dt)
    assert '| paper LMI fell back to pole placement | n/a | no |' in text
    fast = 'ESO' if eso['slowest_rate'] < uio['slowest_rate'] else 'UIO'
    assert f'{fast} has the faster error dynamics' in text


def test_placement_design_is_reported(scenarios):
    """Position-only measurement (rank(C F) < q, no paper LMI): placement is named as such."""
    sc = scenarios['uio']
    cy = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    blind = dataclasses.replace(
        sc, model=dataclasses.replace(sc.model, Cy=cy),
        observer=dataclasses.replace(sc.observer, params={'design': 'placement'},
                                     gains_file=None))
    facts = observers.observer_facts(blind)
    assert facts['fallback'] is False and facts['design'] == 'pole placement'
    assert not facts['warnings'] and facts['slowest_rate'] < 0


def test_different_agent_sets_raise(traces, tmp_path):
    """Runs of different fleets cannot be compared: a clear ValueError, nothing written."""
    eso = traces['eso']
    keep = slice(0, 5)
    fewer = dataclasses.replace(
        traces['uio'], agent_ids=tuple(traces['uio'].agent_ids[keep]),
        **{name: getattr(traces['uio'], name)[keep]
           for name in ('x', 'x_hat', 'h', 'u_cmd', 'u', 'f_true', 'f_hat', 'mode')},
        used_stamp=traces['uio'].used_stamp[keep])
    with pytest.raises(ValueError, match=r'different agent sets: eso has agents '
                                         r'\[1, 2, 3, 4, 5, 6\], uio has \[1, 2, 3, 4, 5\]'):
        observers.write_observer_report({'eso': eso, 'uio': fewer}, tmp_path / 'bad')
    assert not (tmp_path / 'bad').exists()


def test_different_faults_and_wrong_counts_raise(traces):
    """Different faulted agents, or other than two runs, are rejected."""
    quiet = dataclasses.replace(traces['uio'], f_true=np.zeros_like(traces['uio'].f_true))
    with pytest.raises(ValueError, match='different faulted agents'):
        observers.compare({'eso': traces['eso'], 'uio': quiet})
    with pytest.raises(ValueError, match='exactly two runs'):
        observers.compare({'eso': traces['eso']})


def test_fault_windows():
    """Windows run from onset + delay to the next onset; empty ones are left out."""
    wins = observers.fault_windows({2: 8.0, 5: 12.0, 3: 13.0}, 40.0, 2.0)
    assert [(w['agent'], w['window']) for w in wins] == [(2, (10.0, 12.0)), (3, (15.0, 40.0))]


def test_script_is_a_thin_wrapper(tmp_path, capsys):
    """scripts/compare_observers.py --duration writes the same report offline."""
    spec = importlib.util.spec_from_file_location(
        'compare_observers', REPO / 'scripts' / 'compare_observers.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(['--out', str(tmp_path), '--duration', '9']) == 0
    assert (tmp_path / 'observers.md').exists()
    assert '- Overall:' in capsys.readouterr().out
    assert module.main(['--out', str(tmp_path), '--eso', str(tmp_path / 'missing.yaml')]) == 2
