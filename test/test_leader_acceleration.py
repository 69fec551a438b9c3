"""
The leader's acceleration declared or received (``core/leader_acceleration.py``).

Checks and failing cases:

* differencing the leader's received velocity recovers ``P_0d''`` at the midpoint of the
  two stamps, with stamp gaps (lost samples) too: a rate taken over one period instead
  of the stamp gap is off by the gap's factor and fails;
* a velocity ramp gives its slope exactly at any increasing stamps (hypothesis);
* a held sample (the same stamp again) changes nothing; with no rate the estimate is 0;
* without the leader the weighted mean of the neighbours' rates; with it, the leader's;
* the filter's first step is ``1 - exp(-dt / T)`` of the jump and it settles on it;
* the loader refuses a follower as ``received_from``, a mode where no follower receives
  the leader, a negative time constant, an unknown key (one line each);
* the study's fully distributed run: the pinned followers' estimates stay within 0.03 of
  the true ``P_0d''`` within the filter's lag (not exactly) and the team tracks; without
  the filter the same run diverges.
"""

import math
from pathlib import Path
from types import SimpleNamespace
import warnings

from ft_formation.core.agent import AgentCore
from ft_formation.core.controllers.adaptive_sliding_mode import _leader_acceleration
from ft_formation.core.controllers.base import NeighbourSample
from ft_formation.core.errors import ConfigError
from ft_formation.core.graph import Graph
from ft_formation.core.leader_acceleration import DeclaredAcceleration, ReceivedAcceleration
from ft_formation.core.scenario import scenario_from_dict
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
RECEIVED = (REPO / 'ft_formation' / 'studies' / 'zhang2025' / 'scenarios'
            / 'distributed_fixed_received.yaml')
VEL = (1, 3, 5)
DT = 0.005


def _velocity(t):
    return np.array([2.0, 1.25 * np.cos(0.25 * t), -np.sin(0.1 * t + 1) + 0.1 * np.cos(0.05 * t)])


def _acceleration(t):
    return np.array([0.0, -0.3125 * np.sin(0.25 * t),
                     -0.1 * np.cos(0.1 * t + 1) - 0.005 * np.sin(0.05 * t)])


def _sample(sender, stamp, velocity, weight=1.0):
    payload = np.zeros(6)
    payload[list(VEL)] = velocity
    return NeighbourSample(weight, np.zeros(6), payload, sender, stamp)


def test_the_leaders_rate_is_the_midpoint_derivative_with_stamp_gaps():
    est = ReceivedAcceleration(0, VEL, DT)
    stamps = [0.0, 0.005, 0.010, 0.030, 0.035, 0.100]     # gaps: lost samples
    for k, s in enumerate(stamps):
        out = est(s + DT, [_sample(0, s, _velocity(s))])
        if k == 0:
            assert est.source == 'none' and np.all(out == 0.0)
            continue
        mid = 0.5 * (s + stamps[k - 1])
        assert est.source == 'leader'
        assert np.max(np.abs(out - _acceleration(mid))) < 1e-5
        gap = s - stamps[k - 1]
        if gap > 1.5 * DT:  # dividing by one period instead of the gap is this far off
            wrong = (_velocity(s) - _velocity(stamps[k - 1])) / DT
            assert np.max(np.abs(wrong - _acceleration(mid))) > 1e-3


@settings(max_examples=60, deadline=None)
@given(slope=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
       gaps=st.lists(st.floats(1e-3, 0.5), min_size=2, max_size=12))
def test_a_velocity_ramp_gives_its_slope_at_any_stamps(slope, gaps):
    slope = np.array(slope)
    est = ReceivedAcceleration(0, VEL, DT)
    s = 0.0
    est(0.0, [_sample(0, s, np.ones(3))])
    for gap in gaps:
        s += gap
        out = est(s, [_sample(0, s, np.ones(3) + slope * s)])
        assert np.allclose(out, slope, rtol=1e-6, atol=1e-6)


def test_a_held_sample_changes_nothing():
    est = ReceivedAcceleration(0, VEL, DT)
    est(0.0, [_sample(0, 0.0, _velocity(0.0))])
    first = est(0.005, [_sample(0, 0.005, _velocity(0.005))]).copy()
    for k in range(5):                  # the link holds its last sample: the same stamp
        assert np.array_equal(est(0.01 + k * DT, [_sample(0, 0.005, _velocity(0.005))]), first)
    # an older sample (out of order) is ignored too
    assert np.array_equal(est(0.04, [_sample(0, 0.0, _velocity(0.5))]), first)


def test_neighbours_when_the_leader_is_not_received_the_leader_when_it_is():
    est = ReceivedAcceleration(0, VEL, DT)
    a2, a3 = np.array([1.0, 2.0, 3.0]), np.array([-3.0, 0.0, 6.0])
    for s in (0.0, 0.01):
        out = est(s, [_sample(2, s, a2 * s, weight=1.0), _sample(3, s, a3 * s, weight=3.0)])
    assert est.source == 'neighbours'
    assert np.allclose(out, (1.0 * a2 + 3.0 * a3) / 4.0)
    lead = np.array([0.5, 0.5, 0.5])
    for s in (0.02, 0.03):
        out = est(s, [_sample(0, s, lead * s), _sample(2, s, a2 * s), _sample(3, s, a3 * s)])
    assert est.source == 'leader' and np.allclose(out, lead)
    # nothing received: hold the last estimate
    assert np.allclose(est(0.04, []), lead) and est.source == 'none'


def test_the_filter_steps_by_its_discretisation_and_settles():
    T = 0.2
    est = ReceivedAcceleration(0, VEL, DT, time_constant=T)
    a = np.array([1.0, -2.0, 0.5])
    est(0.0, [_sample(0, 0.0, np.zeros(3))])
    out = est(DT, [_sample(0, DT, a * DT)])
    alpha = 1.0 - math.exp(-DT / T)
    assert np.allclose(out, alpha * a) and not np.allclose(out, a)
    for k in range(2, 2000):
        out = est(k * DT, [_sample(0, k * DT, a * k * DT)])
    assert np.allclose(out, a, atol=1e-9)


def test_declared_is_the_function_of_time():
    fn = DeclaredAcceleration(_acceleration)
    assert np.array_equal(fn(3.0, []), _acceleration(3.0))


def _data():
    return yaml.safe_load(RECEIVED.read_text())


def _load(data):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return scenario_from_dict(data, str(RECEIVED))


@pytest.mark.parametrize('value, where, text', [
    ({'received_from': 2}, 'received_from', 'runs this law'),
    ({'received_from': 9}, 'received_from', ''),
    ({'received_from': 1, 'time_constant': -1.0}, 'time_constant', ''),
    ({'received_from': 1, 'filter': 1.0}, 'leader_acceleration', ''),
    ({'time_constant': 0.1}, 'leader_acceleration', 'received_from'),
])
def test_bad_received_forms_are_one_line(value, where, text):
    data = _data()
    data['controller']['leader_acceleration'] = value
    with pytest.raises(ConfigError) as info:
        _load(data)
    message = str(info.value)
    assert '\n' not in message and where in message and text in message


def test_a_mode_without_a_leader_link_is_refused():
    # A spanning tree from the leader already implies a link in a leader-follower team;
    # with another agent outside the law (e.g. a second type) the names can disagree.
    graph = Graph(np.array([[0, 0, 0, 0], [1, 0, 1, 0], [0, 1, 0, 0], [1, 0, 0, 0]]))
    ctx = SimpleNamespace(n_agents=4, graphs=[graph], check_grid=np.zeros(1))
    ok = _leader_acceleration({'received_from': 1}, 'controller.leader_acceleration', 3, ctx,
                              (1, 2))
    assert ok == {'leader': 0, 'time_constant': 0.0}
    with pytest.raises(ConfigError, match='no follower receives agent 4') as info:
        _leader_acceleration({'received_from': 4}, 'controller.leader_acceleration', 3, ctx,
                             (1, 2))
    assert '\n' not in str(info.value)


DECLARED = [0, '-0.3125*sin(0.25*t)', '-0.1*cos(0.1*t + 1) - 0.005*sin(0.05*t)']


def _run(scenario, ticks, check=True):
    agents = [AgentCore(scenario, i) for i in range(scenario.n_agents)]
    worst = np.zeros(scenario.n_agents)
    for k in range(ticks):
        results = [(i, a.step()) for i, a in enumerate(agents)]
        for sender, res in results:
            for j, other in enumerate(agents):
                if j != sender:
                    other.receive(sender, res.t, res.tick, res.output)
        t = results[0][1].t
        if check and t >= 1.0:
            for i in (1, 3):        # the pinned followers: the leader's rate
                acc = agents[i].controller.acc
                assert acc.source == 'leader'
                worst[i] = max(worst[i], np.max(np.abs(acc.estimate - _acceleration(t))))
        if not np.all(np.isfinite(results[1][1].output)) or np.max(np.abs(
                agents[1].plant.x)) > 1e4:
            return agents, worst, False
    return agents, worst, True


def test_the_distributed_study_run_estimates_and_tracks():
    scenario = _load(_data())
    agents, worst, finite = _run(scenario, 2400)          # 12 s at 200 Hz
    assert finite
    # the filter's lag, T times the jerk (0.3125 x 0.25 m/s^3): about 0.016; not exact
    assert 1e-3 < worst[1] < 0.03 and 1e-3 < worst[3] < 0.03
    assert agents[2].controller.acc.source == 'neighbours'
    declared = _data()
    declared['controller']['leader_acceleration'] = DECLARED
    known, _, _ = _run(_load(declared), 2400, check=False)

    def errors(team):
        leader = team[0].plant.x[[0, 2, 4]]
        return np.array([np.linalg.norm(team[i].plant.x[[0, 2, 4]] - off - leader)
                         for i, off in ((1, [2, 2, 2]), (2, [-2, -2, 2]), (3, [1, -1, 1]))])
    got, want = errors(agents), errors(known)
    # as close to formation at 12 s (two s after the fault) as with P_0d'' known
    assert np.all(got < 1.2 * want + 0.02), (got, want)


def test_without_the_filter_the_distributed_run_diverges():
    data = _data()
    data['controller']['leader_acceleration'] = {'received_from': 1, 'time_constant': 0.0}
    _, _, finite = _run(_load(data), 1200)
    assert not finite
