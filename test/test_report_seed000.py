"""Tests of the seed 000 example reports (figures, claims, verification runs)."""

import dataclasses
from pathlib import Path

from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
from ft_formation.studies.yu2024 import report as seed000
import numpy as np
import pytest

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'


@pytest.fixture(scope='module')
def example1():
    """Return Example 1 shortened to 12 s (covers convergence and the disturbance)."""
    return dataclasses.replace(load_scenario(YU2024 / 'example1.yaml'), duration=12.0)


def test_performance_output_removes_the_common_error(example1):
    """Y = (D (x) H) e vanishes when every agent has the same error (D 1 = 0)."""
    trace = simulate(dataclasses.replace(example1, duration=0.5))
    common = trace.error[:1].repeat(trace.n_agents, axis=0)
    trace.x = trace.h + trace.r[None] + common
    assert np.allclose(seed000.performance_output(trace), 0.0)


def test_attenuation_is_measured_from_a_zero_initial_error(example1):
    """The zero-initial-state run has e(0) = 0 and a finite ratio below the paper's gamma."""
    result = seed000.empirical_attenuation(example1)
    assert result['w_l2'] > 0 and result['y_l2'] > 0
    assert result['ratio'] < result['gamma'] == 12.5


def test_example1_report_states_the_2s_claim(example1, tmp_path):
    """The report holds the claims table, the verification and the redrawn figures."""
    trace = simulate(example1)
    path = seed000.write_report(example1, tmp_path, trace, 'cmd')
    text = path.read_text()
    assert '| tracking errors converge to 0 (Fig. 1) | by t = 2 s |' in text
    row = next(line for line in text.splitlines() if 'by t = 2 s' in line)
    assert '| yes |' in row
    assert 'constant worst delay tau_bar = 0.4 s' in text
    for name in ('errors.png', 'performance.png', 'trajectories.png'):
        assert (tmp_path / name).stat().st_size > 5000


def test_worst_delay_beyond_what_the_gains_tolerate_is_not_stable(example1):
    """A tau_bar far beyond the gains' tolerance is reported as not stable."""
    wild = dataclasses.replace(example1, design={**example1.design, 'tau_bar': 3.0},
                               duration=8.0)
    assert not seed000.worst_delay_run(wild)['stable']


def test_design_section_certifies_the_paper_gains_and_checks_ours(example1):
    """Theorem 1 is feasible at Example 1's parameters; designed gains pass the checks."""
    text = '\n'.join(seed000.design_section(example1))
    assert "| feasible at the paper's parameters" in text
    feasible = next(line for line in text.splitlines() if 'feasible at the paper' in line)
    assert '| yes, worst re-checked margin' in feasible
    printed = next(line for line in text.splitlines() if 'printed gains admit' in line)
    assert printed.endswith('| yes |')
    assert '(stable)' in text


@pytest.mark.parametrize('name', ['example1', 'example3'])
def test_claims_of_a_run_shorter_than_the_claim_windows(name):
    scenario = load_scenario(YU2024 / f'{name}.yaml')
    trace = simulate(scenario, duration=2.0)
    rows = seed000.claims(scenario, trace, 'cmd')
    assert any('not reached: the run ends before' in row for row in rows)
