"""
The zhang2025 report: its metrics on analytic signals and one short report.

Failing cases: an error that never returns to its band gives recovery None (and the
2 s claim fails on it), an error that leaves and comes back gives the time it came back,
the RMSE windows differ when the error differs between them.
"""

import dataclasses
import warnings

from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
from ft_formation.studies import find
from ft_formation.studies.zhang2025 import VARIANTS
from ft_formation.studies.zhang2025.report import (CLAIMS, recovery_time, rmse, ros_parity,
                                                   write_report)
import numpy as np
import pytest

T = np.linspace(0.0, 40.0, 4001)


def test_recovery_time_on_analytic_excursions():
    quiet = np.full(T.size, 0.01)
    assert recovery_time(T, quiet, 10.0) == 0.0
    bump = quiet + np.where((T >= 10.0) & (T < 11.5), 1.0, 0.0)
    assert recovery_time(T, bump, 10.0) == pytest.approx(1.5, abs=0.011)
    drift = quiet + np.where(T >= 10.0, T - 10.0, 0.0)
    assert recovery_time(T, drift, 10.0) is None
    claim = CLAIMS[1][3]
    assert not claim([{'recovery': None}]) and claim([{'recovery': 1.5}])


def test_rmse_windows():
    err = np.zeros((T.size, 3))
    err[T > 10.0, 2] = 2.0
    assert rmse(T, err, 10.0, 40.0, open_left=True) == pytest.approx(2.0)
    assert rmse(T, err, 0.0, 40.0) == pytest.approx(2.0 * np.sqrt(3000 / 4001))
    assert rmse(T, err, 0.0, 10.0) == 0.0


@pytest.fixture(scope='module')
def short_runs():
    study = find('zhang2025')
    runs = {}
    for variant in ('fixed', 'printed', 'distributed_fixed', 'distributed_fixed_received'):
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            scenario = load_scenario(study.directory / 'scenarios' / VARIANTS[variant])
        scenario = dataclasses.replace(scenario, duration=12.0)
        runs[variant] = (scenario, simulate(scenario))
    return runs


def test_short_report(tmp_path, short_runs):
    runs = short_runs
    text = write_report(runs, tmp_path, {}, 'ft-formation reproduce zhang2025').read_text()
    assert 'doi:10.3390/drones9090630' in text
    assert 'Holds: **False**' in text            # Table 2 fails K_i1 > 1/(2 eta^2) I
    assert '| fixed | 1 (agent 2) |' in text and '| printed | 3 (agent 4) |' in text
    assert 'The erratum' in text and 'Not run' in text
    assert 'declared (Assumption A1) against received' in text and 'T = 0.2 s' in text
    assert '| distributed_fixed_received |' in text
    for name in ('tracking.png', 'velocities.png', 'space.png', 'disturbance.png',
                 'erratum.png', 'a_hat.png', 'inputs.png'):
        assert (tmp_path / name).stat().st_size > 1000 and f'({name})' in text


def test_the_ros_section_applies_the_parity_rule_and_says_the_timing(tmp_path, short_runs):
    """
    A ROS trace equal to the offline one is in parity, the real-time verdict printed.

    Failing case: a trace with a follower 3 m off after the fault is not in parity.
    """
    scenario, offline = short_runs['fixed']
    same = ros_parity(scenario, offline, offline)
    assert same[2] and np.allclose(same[0], same[1])
    off = dataclasses.replace(offline, x=offline.x.copy())
    off.x[2][offline.t > 10.0, 0] += 3.0
    moved = ros_parity(scenario, off, offline)
    assert not moved[2] and moved[0][1] > moved[1][1] + 0.5
    timing = {'fixed': {'fell_behind': False, 'late_fraction': 0.002,
                        'worst_lateness_s': 0.0031},
              'printed': {'fell_behind': True, 'late_fraction': 0.25,
                          'worst_lateness_s': 0.4}}
    runs = {v: short_runs[v] for v in ('fixed', 'printed')}
    text = write_report(runs, tmp_path, {'fixed': offline, 'printed': runs['printed'][1]},
                        'ft-formation reproduce zhang2025 --ros', timing).read_text()
    assert '| fixed | kept (0.2% of ticks late, worst 3.1 ms) |' in text
    assert '| printed | fell behind (25.0% of ticks late, worst 400.0 ms) |' in text
    assert text.count(' | yes | ') == 2
