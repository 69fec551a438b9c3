"""
Issue 9, items 2-5: observer neighbour data, fault estimation, FTC, the divergence guard.

Runs the study's Case 1 scenarios (``ft_formation/studies/jcse2022/scenarios``) for
14 s (faults at 10 s). Each check names its failing case in its docstring.
"""

import copy
from pathlib import Path
import warnings

from ft_formation.core.agent import AgentCore
from ft_formation.core.engine import simulate
from ft_formation.core.errors import ConfigError
from ft_formation.core.relative_error_fault_observer import RelativeErrorFaultObserver
from ft_formation.core.scenario import load_scenario, scenario_from_dict
from ft_formation.core.vehicles import VehicleLoadContext
from ft_formation.core.vehicles.linear_state_delay import read as read_model
from hypothesis import given, settings, strategies as st
import numpy as np
from parity import require_real_time
import pytest
import yaml

STUDY = Path(__file__).resolve().parents[1] / 'ft_formation' / 'studies' / 'jcse2022'
SCEN = STUDY / 'scenarios'
DURATION = 14.0


def _run(name, duration=DURATION, edit=None):
    path = SCEN / f'{name}.yaml'
    if edit is None:
        scenario = load_scenario(path)
    else:
        data = yaml.safe_load(path.read_text())
        edit(data)
        scenario = scenario_from_dict(data, str(path))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return simulate(scenario, duration=duration)


@pytest.fixture(scope='module')
def fixed():
    return _run('case1_signfixed')


@pytest.fixture(scope='module')
def no_ftc():
    return _run('case1_signfixed_noftc')


def _late(trace, t0=12.0):
    return trace.t >= t0


def test_payload_carries_the_observer_part():
    """Agents send y (controller) then y - yhat (observer); a leader edge is an edge."""
    scenario = load_scenario(SCEN / 'case1_signfixed.yaml')
    agent = AgentCore(scenario, 1)
    assert (agent.ctrl_size, agent.obs_size, agent.out_size) == (2, 2, 4)
    y0 = agent.plant.output()
    result = agent.step()
    assert result.output.shape == (4,)
    assert np.allclose(result.output[:2], y0)
    assert np.allclose(result.output[2:], 0.0)        # estimate starts at the true state
    assert agent._obs_parts == {0: 2, 4: 2}


def test_observer_gets_neighbour_parts_as_stamped():
    """The observer sees (a_ij, stamp, part); failing case: a sample that is too short."""
    scenario = load_scenario(SCEN / 'case1_signfixed.yaml')
    agent = AgentCore(scenario, 1)
    seen = []
    original = agent.observer.update

    def spy(u, y, neighbours=()):
        seen.append(list(neighbours))
        original(u, y, neighbours)

    agent.observer.update = spy
    agent.step()
    agent.receive(0, 0.0, 0, np.array([1.0, 2.0, 0.5, -0.5]))
    agent.receive(4, 0.0, 0, np.array([1.0, 2.0]))       # no observer part
    agent.step()
    assert len(seen[-1]) == 2
    got = [(a, s, p.tolist()) for a, s, p in seen[-1] if p is not None]
    assert got == [(1.0, 0.0, [0.5, -0.5])]
    assert sum(p is None for _, _, p in seen[-1]) == 1


def test_observer_needs_a_delay_model():
    """Failing case of the model check: a plain linear model is refused."""
    with pytest.raises(ValueError, match='linear_state_delay'):
        RelativeErrorFaultObserver(np.eye(3), np.ones((3, 1)), np.eye(2, 3), 0.01,
                                   model=None, A_f=[[-1]], B_f=[[0, 0]], C_f=[[1]],
                                   D_f=[[0, 0]])


def test_fault_estimates_follow_the_faults(fixed):
    """Signfixed: fhat_1 -> 1, fhat_4 -> 2 within 2 % (DC gain 0.998, notes Sec. 8)."""
    late = _late(fixed)
    assert np.abs(fixed.f_hat[1, late, 0] - 1.0).max() < 0.02
    assert np.abs(fixed.f_hat[4, late, 0] - 2.0).max() < 0.04


def _outside_transients(trace):
    """Return the times outside the first 0.5 s and the 0.5 s after the fault onset."""
    t = trace.t
    return (t >= 0.5) & ~((t >= 10.0) & (t < 10.5))


def test_no_false_alarm_on_healthy_followers(fixed):
    """Healthy followers (agents 3, 4) keep |fhat| < 0.05 outside the two transients."""
    keep = _outside_transients(fixed)
    assert np.abs(fixed.f_hat[[2, 3]][:, keep, 0]).max() < 0.05


def test_false_alarm_check_fails_on_the_onset_transient(fixed):
    """Failing case: over the whole run the cross-talk at the onset (agent 3) exceeds it."""
    peak = np.abs(fixed.f_hat[[2, 3], :, 0]).max()
    assert 0.05 < peak < 0.5, peak


def test_estimation_check_fails_without_the_compensator_output():
    """Failing case of the estimation check: C_f = 0 and D_f = 0 give fhat = 0."""
    def edit(data):
        for typ in data['agents']['types'].values():
            typ['observer']['C_f'] = [[0.0, 0.0, 0.0]]
            typ['observer']['D_f'] = [[0.0, 0.0]]
    trace = _run('case1_signfixed', edit=edit)
    late = _late(trace)
    assert np.abs(trace.f_hat[1, late, 0] - 1.0).max() > 0.5


def _tracking(trace):
    y = trace.x[:, :, 1:]
    return np.abs(y[1:] - y[0][None]).max(axis=2)


def test_ftc_tracks_after_the_fault_and_without_ftc_does_not(fixed, no_ftc):
    """With FTC the outputs stay within 0.02 of the leader's; without, the error grows."""
    late = _late(fixed)
    with_ftc = _tracking(fixed)[:, late].max()
    without = _tracking(no_ftc)[:, late].max()
    assert with_ftc < 0.02
    assert without > 5 * with_ftc, (with_ftc, without)


def test_printed_gains_stop_cleanly_at_the_bound():
    """The printed gains diverge: the run stops with one clear message, no NaN."""
    with pytest.warns(RuntimeWarning, match='run stopped at t = .* left the bound'):
        trace = simulate(load_scenario(SCEN / 'case1_printed.yaml'), duration=DURATION)
    stopped = trace.meta['stopped']
    assert stopped['t'] < 1.0 and trace.t.size < 600
    assert np.all(np.isfinite(trace.x))


def test_guard_does_not_stop_a_stable_run(fixed):
    """Failing case of the guard test: the signfixed run goes to the end."""
    assert 'stopped' not in fixed.meta
    assert fixed.t[-1] == pytest.approx(DURATION)


@pytest.mark.parametrize('change, key', [
    (lambda c: c['gains'].pop('D_k'), 'agents.types.follower.controller.gains.D_k'),
    (lambda c: c['gains'].update(B_k=[[1.0]]), 'agents.types.follower.controller.gains.B_k'),
    (lambda c: c.update(input=['log(t - 200)']), 'agents.types.follower.controller.input'),
])
def test_controller_bad_input_is_one_line(change, key):
    data = yaml.safe_load((SCEN / 'case1_signfixed.yaml').read_text())
    change(data['agents']['types']['follower']['controller'])
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(copy.deepcopy(data), 'x.yaml')
    assert err.value.key == key and '\n' not in str(err.value)


def test_observer_bad_gain_is_one_line():
    data = yaml.safe_load((SCEN / 'case1_signfixed.yaml').read_text())
    data['agents']['types']['follower']['observer']['B_f'] = [[1.0, 2.0]]
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(data, 'x.yaml')
    assert 'B_f' in str(err.value) and '\n' not in str(err.value)


def test_history_that_does_not_fit_is_one_line():
    data = yaml.safe_load((SCEN / 'case1_signfixed.yaml').read_text())
    model = data['agents']['types']['follower']['model']
    model['history'] = [0.0, 0.0]
    with pytest.raises(ConfigError) as err:
        read_model(model, 'agents.model', VehicleLoadContext(np.arange(0, 1, 0.002)))
    assert err.value.key == 'agents.model.history'


@pytest.mark.ros
@pytest.mark.slow
def test_case1_over_ros_as_offline(tmp_path, fixed):
    """
    Run the sign-fixed Case 1 over ROS (every agent a node): fhat and tracking as offline.

    500 Hz may not keep real time on a loaded machine: the recorder's headline says so.
    A tick run late, in a catch-up burst, may find a neighbour's sample one period later
    than offline; that shows as a short spike of the estimate's difference (0.21 seen,
    against 0.003 typical), so the estimate is compared by its RMS over the late window,
    with a bound on the spike.
    """
    import subprocess
    from ft_formation.core.engine import with_duration
    from ft_formation.launch_util import isolated_ros_env
    from ft_formation.report.bag import scenario_trace_from_bag
    repo = Path(__file__).resolve().parents[1]
    out = tmp_path / 'ros'
    proc = subprocess.run(['bash', str(repo / 'scripts' / 'run_formation.sh'), '--scenario',
                           str(SCEN / 'case1_signfixed.yaml'), '--duration', str(DURATION),
                           '--out', str(out), '--start-delay', '4'], env=isolated_ros_env(),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    # Five agents at 500 Hz on two cores: 0.6-0.8 % of ticks late on a fast day (stop 21),
    # 79-100 % on the slow days of stops 15-19 (the test was then not run below 4 cores).
    # Behind real time the links see other arrival orders than offline: not a result
    # about the method, so the shared rule skips with the figures.
    require_real_time(out, 5, int(round(DURATION * 500)) + 1)
    scenario = with_duration(load_scenario(SCEN / 'case1_signfixed.yaml'), DURATION)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    late = _late(ros)
    diff = ros.f_hat[1, late, 0] - fixed.f_hat[1, late, 0]
    assert np.sqrt(np.nanmean(diff ** 2)) < 0.02 and np.nanmax(np.abs(diff)) < 0.5
    assert np.nanmax(_tracking(ros)[:, late]) < 0.05


def _pair(history=None, observer_history=None):
    from ft_formation.core.vehicles.linear_state_delay import DelayedLinearPlant
    data = yaml.safe_load((SCEN / 'case1_signfixed.yaml').read_text())
    sec = data['agents']['types']['follower']['model']
    model = read_model(dict(sec, history=history) if history else sec, 'agents.model',
                       VehicleLoadContext(np.arange(0, 1, 0.002)))
    obs_model = model if observer_history is None else read_model(
        dict(sec, history=observer_history), 'agents.model',
        VehicleLoadContext(np.arange(0, 1, 0.002)))
    gains = {k: data['agents']['types']['follower']['observer'][k]
             for k in ('A_f', 'B_f', 'C_f', 'D_f')}
    x0 = np.array([0.1, -0.2, 0.05])
    plant = DelayedLinearPlant(model, x0, 0.002)
    observer = RelativeErrorFaultObserver(model.A, model.B, model.Cy, 0.002, model=obs_model,
                                          **gains)
    observer.reset(x0)
    return plant, observer


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_observer_without_neighbours_is_the_plant(seed):
    """Invariant: no neighbour, no fault, same input: xhat = x (the leader's e_y = 0)."""
    rng = np.random.default_rng(seed)
    plant, observer = _pair(history=['0.1*cos(t)', -0.2, 0.05])
    for _ in range(1200):                       # 2.4 s: past one delay
        u = rng.normal(size=1)
        plant.step(u, np.zeros(1))
        observer.update(u, plant.output(), [])
    assert np.allclose(observer.x_hat, plant.x, atol=1e-9)
    assert np.allclose(observer.payload(), 0.0, atol=1e-9)


def test_observer_with_another_history_is_not_the_plant():
    """Failing case of the invariant: the observer assumes another history."""
    plant, observer = _pair(history=['0.1*cos(t)', -0.2, 0.05], observer_history=[0, 0, 0])
    for _ in range(1200):
        plant.step(np.ones(1), np.zeros(1))
        observer.update(np.ones(1), plant.output(), [])
    assert not np.allclose(observer.x_hat, plant.x, atol=1e-3)
