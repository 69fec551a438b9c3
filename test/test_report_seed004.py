"""
Tests of the seed 004 case reports (``ft_formation/report/seed004.py``).

Short offline runs (Case 1: 12 s, one fault switch inside; Case 2: 25 s, two) of the four
variants; every number checked here is recomputed from the traces by code of this file,
not by the module's helpers.
"""

import copy
import dataclasses
import math
from pathlib import Path
import re

from ft_formation import cli
from ft_formation.studies.liu2018 import report as seed004
import numpy as np
import pytest

LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'


def _runs(case, duration):
    scenarios = seed004.case_scenarios(case, LIU2018, duration=duration)
    traces = seed004.run_variants(scenarios)
    zero = seed004.run_variants({v: seed004.zero_state_variant(s)
                                 for v, s in scenarios.items()})
    return scenarios, traces, zero


@pytest.fixture(scope='module')
def case1():
    """Return Case 1's four variants, 12 s (the f_12 switch at 8 s inside)."""
    return _runs(1, 12.0)


@pytest.fixture(scope='module')
def case2():
    """Return Case 2's four variants, 25 s (switches at 8 and 20 s inside)."""
    return _runs(2, 25.0)


@pytest.fixture(scope='module')
def report1(case1, tmp_path_factory):
    """Write Case 1's report (with the certificate attempt of the printed gains)."""
    scenarios, traces, zero = case1
    out = tmp_path_factory.mktemp('case1')
    path = seed004.write_report(1, out, scenarios, traces, zero_traces=zero, command='cmd')
    return path, path.read_text()


@pytest.fixture(scope='module')
def report2(case2, tmp_path_factory):
    """Write Case 2's report (no certificate attempt: about a minute)."""
    scenarios, traces, zero = case2
    out = tmp_path_factory.mktemp('case2')
    path = seed004.write_report(2, out, scenarios, traces, zero_traces=zero, command='cmd',
                                certify=False)
    return path, path.read_text()


def _row(text, *cells):
    """Return the numbers of the table row starting with ``| cell | cell | ...``."""
    head = '| ' + ' | '.join(cells) + ' |'
    line = next(line for line in text.splitlines() if line.startswith(head))
    return [float(c) for c in line[len(head):].strip(' |').split(' | ')]


def _close(reported, value):
    """Compare a number reported with 4 significant digits (``.4g``)."""
    return math.isclose(reported, value, rel_tol=6e-4, abs_tol=1e-12)


def _my_windows(t, switches, skip=2.0):
    edges = [0.0] + [s for s in switches if s < t[-1]] + [float(t[-1])]
    out = []
    for k in range(len(edges) - 1):
        lo, hi = edges[k] + skip, edges[k + 1]
        if lo >= hi:
            continue
        last = k == len(edges) - 2
        out.append((t >= lo - 1e-9) & ((t <= hi + 1e-9) if last else (t < hi - 1e-9)))
    return out


def test_case1_report_files_exist(report1):
    """report.md and the redrawn figures are written."""
    path, text = report1
    for name in ('fig4_faults.png', 'fig5_yaw.png', 'fig6_pitch.png', 'fig7_roll.png'):
        assert (path.parent / name).stat().st_size > 5000
        assert f'![{name}]({name})' in text
    assert '## Claims of the paper against our numbers' in text
    assert 'output_coupled_constant_lmi' in text and 'proven infeasible' in text


def test_case1_fault_table_equals_an_independent_rmse(case1, report1):
    """Every RMSE of the fault table equals the one computed here from the traces."""
    scenarios, traces, _ = case1
    _, text = report1
    B = np.asarray(scenarios['printed'].model.B, float)
    proj = np.linalg.pinv(B) @ B
    for variant in ('printed', 'verified'):
        tr = traces[variant]
        masks = _my_windows(tr.t, (8.0, 20.0))
        assert len(masks) == 2                       # 2-8 s and 10-12 s
        for agent, channel in ((1, 2), (3, 4)):
            a, c = agent - 1, channel - 1
            err = tr.f_hat[a, :, c] - tr.f_true[a, :, c]
            mine = [np.sqrt(np.mean(err[m] ** 2)) for m in masks]
            row = _row(text, variant, f'agent {agent} ch {channel}')
            assert _close(row[0], np.max(np.abs(tr.f_true[a, :, c])))
            assert all(_close(r, x) for r, x in zip(row[1:], mine)), (row, mine)
            err_p = tr.f_hat[a, :, c] - (tr.f_true[a] @ proj.T)[:, c]
            mine_p = [np.sqrt(np.mean(err_p[m] ** 2)) for m in masks]
            row_p = _row(text, f'{variant} (vs B^+ B f)', f'agent {agent} ch {channel}')
            assert all(_close(r, x) for r, x in zip(row_p[1:], mine_p)), (row_p, mine_p)
            assert mine_p[0] < mine[0]               # the projection is what is estimated


def test_case1_state_table_equals_an_independent_peak(case1, report1):
    """Peaks and settling times of the state table match a computation from the traces."""
    _, traces, _ = case1
    _, text = report1
    names = ('psi', 'theta', 'phi', "psi'", "theta'", "phi'")
    prop, base = traces['printed'], traces['decentralised']
    for c, name in enumerate(names):
        line = next(ln for ln in text.splitlines()
                    if ln.startswith(f'| printed vs decentralised | {name} |'))
        cells = line.strip(' |').split(' | ')
        amp_p = np.max(np.abs(prop.x[:, :, c]), axis=0)
        amp_b = np.max(np.abs(base.x[:, :, c]), axis=0)
        assert _close(float(cells[2]), amp_p.max()) and _close(float(cells[3]), amp_b.max())
        band = 0.1 * max(amp_p.max(), amp_b.max())
        above = np.flatnonzero(amp_p >= band)
        settle = ('never' if above[-1] == len(amp_p) - 1
                  else f'{prop.t[above[-1] + 1]:.2f}')
        assert cells[5] == settle, (name, cells, settle)


def _my_ratio(trace, scenario, design, masks=None):
    """||z||_2 / ||d||_2 as the report defines it, written out independently."""
    B = np.asarray(scenario.model.B, float)
    F = np.asarray(scenario.observer.params.get('F', B), float)
    Kf = np.linalg.pinv(B) @ F
    W = np.linalg.pinv(Kf)
    z2 = d2 = 0.0
    for a in range(trace.n_agents):
        fr = np.array([W @ f for f in trace.f_true[a]])
        frh = np.array([W @ f for f in trace.f_hat[a]])
        e = np.hstack([trace.x[a] - trace.x_hat[a], fr - frh])
        z = (np.asarray(design['Cxc0'], float) @ trace.x[a].T
             + np.hstack([np.asarray(design['Cecx'], float),
                          np.asarray(design['Cecf'], float)]) @ e.T)
        d = np.diff(np.vstack([np.zeros((1, fr.shape[1])), fr]), axis=0) / trace.dt
        keep = np.ones(len(trace.t), bool) if masks is None else np.any(masks, axis=0)
        z2 += float(np.sum(z[:, keep] ** 2))
        d2 += float(np.sum(d[keep] ** 2))
    return math.sqrt(z2 * trace.dt) / math.sqrt(d2 * trace.dt)


def test_attenuation_equals_an_independent_computation(case1, case2, report1):
    """||z||_2 / ||d||_2 (whole run and smooth windows) as computed here."""
    runs = ((case1, (8.0, 20.0)), (case2, (8.0, 20.0, 40.0)))
    for (scenarios, traces, zero), switches in runs:
        design = scenarios['verified'].design
        for variant in ('printed', 'verified'):
            tr = zero[variant]
            wins = seed004.windows(seed004.case_of(scenarios[variant].name),
                                   float(tr.t[-1]))
            got = seed004.attenuation(tr, scenarios[variant], design, wins)
            masks = _my_windows(tr.t, switches)
            assert math.isclose(got['ratio'], _my_ratio(tr, scenarios[variant], design),
                                rel_tol=1e-9)
            assert math.isclose(got['ratio_smooth'],
                                _my_ratio(tr, scenarios[variant], design, masks),
                                rel_tol=1e-9)
            assert any(abs(p[0] - 8.0) < 1e-6 for p in got['pulses']), got['pulses']
    scenarios, _, zero = case1
    _, text = report1
    section = text[text.index('### Achieved attenuation'):]
    row = _row(section, 'printed')
    assert _close(row[2], _my_ratio(zero['printed'], scenarios['printed'],
                                    scenarios['verified'].design))


def test_case2_report_and_d_box(case2, report2, tmp_path):
    """d_i(t) stays in the certified box [0, 2]; a box the run leaves is flagged."""
    scenarios, traces, zero = case2
    path, text = report2
    assert (path.parent / 'd_i.png').stat().st_size > 5000
    assert (path.parent / 'fig8_faults.png').stat().st_size > 5000
    for v in ('printed', 'verified'):
        d = traces[v].coupling
        chk = seed004.d_box_check(traces[v], (0.0, 2.0))
        assert chk['inside'] and chk['min'] == d.min() and chk['max'] == d.max()
        line = next(ln for ln in text.splitlines()
                    if ln.startswith(f'| {v}: d_i(t) stayed in [0, 2]'))
        assert '| yes (min' in line
        mid = 0.5 * (d.min() + d.max())
        assert not seed004.d_box_check(traces[v], (mid, 10.0))['inside']
    # The report flags it too when the certified box is one the run leaves.
    d = traces['verified'].coupling
    box = [float(d.max() - 0.25 * (d.max() - d.min())), 3.0]
    ver = scenarios['verified']
    meta = copy.deepcopy(ver.controller.gains_file)
    meta['meta']['d_box'] = box
    ctrl = dataclasses.replace(ver.controller, gains_file=meta)
    changed = dict(scenarios, verified=dataclasses.replace(ver, controller=ctrl))
    text = seed004.write_report(2, tmp_path, changed, traces, zero_traces=zero,
                                design=False).read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith('| verified: d_i(t) stayed'))
    assert '| **no** (min' in line


def test_case2_claims_have_derived_verdicts(report2):
    """Every claim row carries a verdict word; the printed LMIs are proven infeasible."""
    _, text = report2
    claims = text[text.index('## Claims'):text.index('## Metrics')]
    rows = [ln for ln in claims.splitlines() if ln.startswith('| ') and ' | `cmd` |' in ln]
    assert len(rows) == 9                 # 3 tracking, 2 amplitude, 2 LMIs, 2 gamma
    for line in rows:
        assert re.search(r'\*\*(holds|partly|does not hold|not shown)', line), line
    for method in ('output_coupled_adaptive_lmi', 'output_coupled_adaptive_lmi_lambda2'):
        line = next(ln for ln in text.splitlines() if f'({method})' in ln)
        assert '**does not hold**' in line


def test_bad_inputs_raise(case1):
    """Unknown case, missing variants, traces of different agent sets: ValueError."""
    scenarios, traces, _ = case1
    with pytest.raises(ValueError, match='unknown seed 004 case'):
        seed004.write_report(3, '/nonexistent', scenarios, traces)
    with pytest.raises(ValueError, match='missing variant'):
        seed004.write_report(1, '/nonexistent', scenarios,
                             {k: v for k, v in traces.items() if k != 'verified'})
    short = copy.copy(traces['verified'])
    short.agent_ids = (1, 2)
    with pytest.raises(ValueError, match='different agent sets'):
        seed004.write_report(1, '/nonexistent', scenarios, dict(traces, verified=short))
    with pytest.raises(ValueError, match='lo <= hi'):
        seed004.d_box_check(traces['printed'], (1.0, 0.0))
    with pytest.raises(ValueError):
        seed004.case_of('liu2018_case7_printed')
    with pytest.raises(ValueError):
        seed004.parse_bags('nonsense=x', 'printed')
    assert seed004.parse_bags('a/bag', 'verified') == {'verified': 'a/bag'}
    assert seed004.parse_bags('printed=p,verified=v', 'printed') == {'printed': 'p',
                                                                     'verified': 'v'}


def test_cli_reproduce_dispatches_to_the_case_report(tmp_path, capsys):
    """``ft-formation reproduce`` of a seed 004 scenario writes the case report."""
    rc = cli.main(['reproduce', str(LIU2018 / 'case1_verified.yaml'), '--duration',
                   '9', '--out', str(tmp_path), '--no-design'])
    assert rc == 0
    text = (tmp_path / 'report.md').read_text()
    assert text.startswith('# Seed 004, Case 1')
    assert (tmp_path / 'fig4_faults.png').exists()
    rc = cli.main(['reproduce', str(LIU2018 / 'case1_verified.yaml'), '--duration',
                   '9', '--out', str(tmp_path), '--bag', f'bogus={tmp_path}'])
    assert rc == 2
    assert '--bag' in capsys.readouterr().err
    rc = cli.main(['reproduce', str(LIU2018 / 'case1_verified.yaml'), '--duration',
                   '9', '--out', str(tmp_path), '--bag', f'printed={tmp_path / "none"}'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and 'no such bag' in err[0]
