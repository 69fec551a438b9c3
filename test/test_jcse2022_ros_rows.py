"""
The jcse2022 report's ROS section (``studies/jcse2022/ros_runs.py``), offline.

The bags are stood in for by traces (``scenario_trace_from_bag`` and ``agent_timing``
patched): the offline run itself must pass, a run whose followers are 50 % off must
fail the parity rule (it passed the rule's default absolute part 0.02, which is larger
than these errors), and the printed gains' row says where each run left the bound.
The real bags of ``reproduce jcse2022 --ros`` go through the same two readers, tested
with ROS runs elsewhere (``test_ros_run``, ``test_delay_ftc``).
"""

import copy
import dataclasses
import warnings

from ft_formation.core.engine import simulate, STATE_BOUND
from ft_formation.core.scenario import load_scenario
from ft_formation.report import bag
from ft_formation.studies import find
from ft_formation.studies.jcse2022.report import FAULTY
from ft_formation.studies.jcse2022.ros_runs import escape_time, ros_rows
import numpy as np
import pytest

DURATION = 11.0


@pytest.fixture(scope='module')
def runs():
    study = find('jcse2022')
    scenarios = {v: dataclasses.replace(load_scenario(study.scenario('case1', v)),
                                        duration=DURATION) for v in ('signfixed', 'printed')}
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        traces = {v: simulate(s) for v, s in scenarios.items()}
    return scenarios, traces


def _rows(monkeypatch, runs, stand_in: dict, late: float = 0.0):
    scenarios, traces = runs
    monkeypatch.setattr(bag, 'scenario_trace_from_bag', lambda path, sc: stand_in[path])
    monkeypatch.setattr(bag, 'agent_timing', lambda path: {
        'fell_behind': late > 0.01, 'late_fraction': late, 'worst_lateness_s': 0.05})
    lines = ros_rows({v: v for v in stand_in}, scenarios, traces, FAULTY)
    return {line.split('|')[1].strip(): line for line in lines if line.startswith('| ')}


def test_the_offline_run_itself_is_in_parity(monkeypatch, runs):
    rows = _rows(monkeypatch, runs, {'signfixed': runs[1]['signfixed']})
    cells = [c.strip() for c in rows['signfixed'].split('|')]
    assert cells[2].startswith('kept (0.0% of ticks late')
    assert cells[4] == 'yes' and cells[5] == '0 0'


def test_followers_half_again_off_fail_the_rule(monkeypatch, runs):
    off = copy.deepcopy(runs[1]['signfixed'])
    x = np.asarray(off.x, dtype=float)
    x[1:, :, 1:] = x[0][None, :, 1:] + 1.5 * (x[1:, :, 1:] - x[0][None, :, 1:])
    off.x = x
    rows = _rows(monkeypatch, runs, {'signfixed': off}, late=0.3)
    cells = [c.strip() for c in rows['signfixed'].split('|')]
    assert cells[2].startswith('fell behind (30.0% of ticks late')
    assert cells[4] == 'no'


def test_the_printed_row_says_where_each_run_left_the_bound(monkeypatch, runs):
    printed = runs[1]['printed']
    assert printed.meta['stopped']['t'] == pytest.approx(0.02)
    bounded = copy.deepcopy(runs[1]['signfixed'])
    rows = _rows(monkeypatch, runs, {'printed': bounded})
    assert 'over ROS stayed within' in rows['printed'] and '| no (both' in rows['printed']
    left = copy.deepcopy(bounded)
    x = np.asarray(left.x, dtype=float)
    x[3, 10:, 0] = np.inf
    left.x = x
    rows = _rows(monkeypatch, runs, {'printed': left})
    assert 'left the bound at t = 0.020 s' in rows['printed']


def test_escape_time_ignores_missing_ticks_and_sees_inf_and_large():
    class T:
        t = np.arange(5) * 0.5
        x = np.zeros((2, 5, 3))
    T.x[0, 1, 0] = np.nan                       # a tick the bag lacks
    assert escape_time(T) is None
    T.x[1, 3, 2] = 2 * STATE_BOUND
    assert escape_time(T) == 1.5
    T.x[0, 2, 1] = -np.inf
    assert escape_time(T) == 1.0


def test_no_bags_no_section(runs):
    assert ros_rows({}, *runs, FAULTY) == []
