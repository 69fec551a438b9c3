"""Metrics of a run (core/metrics.py) on synthetic traces with known answers."""

import json
import math

from ft_formation.core import metrics
from ft_formation.core.run_trace import Trace
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def make_trace(n_agents=2, n_ticks=201, n=4, q=2, dt=0.05, name='synthetic'):
    """Return a Trace with zero state, offsets, centre, inputs and faults."""
    shape_n = (n_agents, n_ticks, n)
    shape_q = (n_agents, n_ticks, q)
    return Trace(
        name=name, dt=dt, agent_ids=tuple(range(1, n_agents + 1)),
        t=np.arange(n_ticks) * dt,
        x=np.zeros(shape_n), x_hat=np.zeros(shape_n), h=np.zeros(shape_n),
        r=np.zeros((n_ticks, n)),
        u_cmd=np.zeros(shape_q), u=np.zeros(shape_q), f_true=np.zeros(shape_q),
        f_hat=np.zeros(shape_q), mode=np.ones((n_agents, n_ticks), dtype=int),
        used_stamp=[{} for _ in range(n_agents)])


def test_error_norm_full_and_position():
    """Check the full-state and position-only error norms."""
    trace = make_trace(n_agents=1, n_ticks=3, n=4)
    trace.x[0, :, :] = [3.0, 1.0, 4.0, 1.0]
    trace.h[0, :, :] = [1.0, 0.0, 1.0, 0.0]
    trace.r[:, :] = [-1.0, 0.0, 0.0, 0.0]
    # e = [3, 1, 3, 1]
    assert metrics.error_norms(trace)[0, 0] == pytest.approx(math.sqrt(20.0))
    assert metrics.error_norms(trace, position=True)[0, 0] == pytest.approx(math.sqrt(18.0))
    assert metrics.error_norms(trace, (1,), position=True)[0, 0] == pytest.approx(1.0)
    assert metrics.default_position_index(4) == (0, 2)
    assert metrics.default_position_index(1) == (0,)


def test_settling_time_of_exponential_decay_is_analytic():
    """Check the settling time of e0 exp(-a t) against ln(20) / a."""
    a, e0, dt = 0.8, 4.0, 0.01
    trace = make_trace(n_agents=2, n_ticks=1001, n=2, dt=dt)
    t = trace.t
    trace.x[0, :, 0] = e0 * np.exp(-a * t)
    trace.x[1, :, 0] = 0.5 * e0 * np.exp(-a * t)   # never the max
    out = metrics.settling(t, metrics.team_max_error(metrics.error_norms(trace)))
    # threshold 0.05 e0 = 0.2 > floor 0.05: e0 exp(-a t) < 0.05 e0  <=>  t > ln(20) / a
    t_s = math.log(20.0) / a
    assert out['threshold'] == pytest.approx(0.05 * e0)
    assert out['initial'] == pytest.approx(e0)
    assert t_s <= out['time'] <= t_s + dt + 1e-12
    assert out['max_after'] < out['threshold']
    assert out['max_after'] == pytest.approx(0.05 * e0, rel=a * dt * 1.01)


def test_settling_floor_never_settled_and_nan():
    """Check the threshold floor, a late bump, a run that never settles and NaN ticks."""
    t = np.arange(10) * 0.1
    # initial error 0.2 -> threshold is the floor 0.05
    decaying = np.array([0.2, 0.1, 0.06, 0.04, 0.2, 0.04, 0.03, 0.02, 0.01, 0.0])
    out = metrics.settling(t, decaying)
    assert out['threshold'] == pytest.approx(0.05)
    assert out['time'] == pytest.approx(0.5)      # after the bump at 0.4 s
    assert out['max_after'] == pytest.approx(0.04)
    assert math.isnan(metrics.settling(t, np.ones(10))['time'])
    with_gaps = decaying.copy()
    with_gaps[[0, 9]] = np.nan
    assert metrics.settling(t, with_gaps)['initial'] == pytest.approx(0.1)
    assert math.isnan(metrics.settling(t, np.full(10, np.nan))['time'])


def test_rms_over_window_default_last_quarter():
    """Check the RMS over the default window (last 25 %) and a given one."""
    trace = make_trace(n_agents=2, n_ticks=101, n=2, dt=0.1)   # t in [0, 10]
    trace.x[0, :, 0] = np.where(trace.t < 7.5 - 1e-9, 100.0, 2.0)
    trace.x[1, :, 0] = np.where(trace.t < 7.5 - 1e-9, 100.0, 1.0)
    out = metrics.rms_error(trace)
    assert out['window'] == pytest.approx([7.5, 10.0])
    assert out['per_agent'] == pytest.approx([2.0, 1.0])
    assert out['team'] == pytest.approx(math.sqrt(2.5))
    assert out['max'] == pytest.approx(2.0)
    early = metrics.rms_error(trace, window=(0.0, 1.0))
    assert early['team'] == pytest.approx(100.0)


def test_window_follows_the_recorded_span():
    """Check that the default window follows the ticks actually recorded."""
    trace = make_trace(n_agents=1, n_ticks=101, n=2, dt=0.1)
    trace.x[:, 51:] = np.nan          # the run stopped at t = 5 s
    assert metrics.run_span(trace) == pytest.approx((0.0, 5.0))
    assert metrics.default_window(trace) == pytest.approx((3.75, 5.0))


def test_fault_estimation_error_over_fault_ticks_and_after_2s():
    """Check the fault-estimation RMS over fault ticks, after 2 s and in a window."""
    trace = make_trace(n_agents=2, n_ticks=201, n=2, q=2, dt=0.05)   # 0..10 s
    t = trace.t
    on = t >= 4.0
    trace.f_true[0, on, 1] = -0.5
    # the estimate lags: error 0.3 during the first 2 s of the fault, 0.1 after
    err = np.where(t - 4.0 < 2.0 - 1e-9, 0.3, 0.1)
    trace.f_hat[0, :, 1] = trace.f_true[0, :, 1] + np.where(on, err, 0.0)
    trace.f_hat[0, ~on, 0] = 7.0      # outside the fault: not measured by default
    out = metrics.fault_estimation_error(trace)
    first = out['per_agent'][0]
    n_lag = np.count_nonzero(on & (t < 6.0 - 1e-9))
    n_all = np.count_nonzero(on)
    expected = math.sqrt((n_lag * 0.09 + (n_all - n_lag) * 0.01) / n_all)
    assert first['rms'] == pytest.approx(expected)
    assert first['rms_after'] == pytest.approx(0.1)
    assert first['per_channel'][0] == pytest.approx(0.0)
    assert first['ticks'] == n_all
    assert first['onsets'] == pytest.approx([4.0])
    assert math.isnan(out['per_agent'][1]['rms'])    # agent 2 has no fault
    assert out['max_rms'] == pytest.approx(expected)
    windowed = metrics.fault_estimation_error(trace, window=(0.0, 1.0))
    assert windowed['per_agent'][0]['rms'] == pytest.approx(7.0)


def test_fault_estimation_is_nan_safe():
    """Check that missing f_hat / f_true ticks are skipped."""
    trace = make_trace(n_agents=1, n_ticks=50, n=2, q=1, dt=0.1)
    trace.f_true[0, 10:, 0] = 1.0
    trace.f_hat[0, 10:, 0] = 1.5
    trace.f_hat[0, 20:25, 0] = np.nan
    trace.f_true[0, 30, 0] = np.nan
    out = metrics.fault_estimation_error(trace)['per_agent'][0]
    assert out['rms'] == pytest.approx(0.5)
    assert out['onsets'] == pytest.approx([1.0, 3.1])


def _with_link(trace, stamps):
    trace.used_stamp[1][1] = np.asarray(stamps, dtype=float)
    trace.links['1->2'] = {'sent': 10, 'delivered': 8, 'dropped': 2, 'expired': 0}
    return trace


def test_link_delays_and_tau_check_detects_a_violation():
    """Check delivered delays from used_stamp and that the tau check finds a violation."""
    trace = make_trace(n_agents=2, n_ticks=8, n=2, dt=0.1)
    t = trace.t
    # delay 0.2 s on every sample, held for two ticks each; NaN before the first arrival
    stamps = np.array([np.nan, np.nan, 0.0, 0.0, 0.2, 0.2, 0.4, 0.4])
    _with_link(trace, stamps)
    good = metrics.link_statistics(trace, tau=lambda s: 0.2)
    link = good['per_link']['1->2']
    assert link['samples'] == 3
    assert link['delay_mean'] == pytest.approx(0.2)
    assert link['delay_min'] == pytest.approx(0.2)
    assert link['delay_max'] == pytest.approx(0.2)
    assert link['age_mean'] == pytest.approx(np.nanmean(t - stamps))
    assert link['delivered_ratio'] == pytest.approx(0.8)
    assert good['delay_ok'] is True
    assert good['delivered_ratio'] == pytest.approx(0.8)
    assert good['sent'] == 10 and good['dropped'] == 2
    # a sample used 0.05 s too early for tau = 0.25 s
    bad = metrics.link_statistics(trace, tau=lambda s: 0.25)
    assert bad['delay_ok'] is False
    assert bad['margin_min'] == pytest.approx(-0.05)
    # tau depending on the stamp: only the sample stamped 0.4 violates
    varying = metrics.link_statistics(trace, tau=lambda s: 0.3 if s > 0.3 else 0.1)
    assert varying['margin_min'] == pytest.approx(-0.1)
    assert metrics.link_statistics(trace)['delay_ok'] is None


def test_delay_upper_bound_and_stale_use_are_checked():
    """A first use later than tau_max + dt fails the check; holding a sample is stale use."""
    trace = make_trace(n_agents=2, n_ticks=8, n=2, dt=0.1)
    # delay 0.2 s, each sample held for two ticks: ages 0.2 and 0.3 = tau_max + dt
    _with_link(trace, np.array([np.nan, np.nan, 0.0, 0.0, 0.2, 0.2, 0.4, 0.4]))
    good = metrics.link_statistics(trace, tau=lambda s: 0.2, tau_max=0.2)
    assert good['delay_ok'] is True and good['upper_margin_min'] == pytest.approx(0.1)
    assert good['stale_fraction'] == 0.0
    # The same samples against tau_max = 0.1: every first use is 0.2 - 0.1 - 0.1 = 0 late,
    # every held tick (age 0.3 > 0.2) is stale.
    tight = metrics.link_statistics(trace, tau=lambda s: 0.0, tau_max=0.1)
    assert tight['delay_ok'] is True and tight['upper_margin_min'] == pytest.approx(0.0)
    assert tight['stale_fraction'] == pytest.approx(0.5)
    # A sample first used 0.4 s after its stamp with tau_max 0.2: the upper bound fails.
    _with_link(trace, np.array([np.nan, np.nan, np.nan, np.nan, 0.0, 0.0, 0.4, 0.4]))
    late = metrics.link_statistics(trace, tau=lambda s: 0.0, tau_max=0.2)
    assert late['delay_ok'] is False and late['upper_margin_min'] == pytest.approx(-0.1)
    # Each count one thing: loss from the loss model, supersession apart.
    trace.links['1->2'] = {'sent': 100, 'delivered': 70, 'dropped': 10, 'expired': 5,
                           'discarded': 20}
    rates = metrics.link_statistics(trace)
    assert (rates['loss_rate'], rates['superseded_fraction'], rates['expired_fraction']) == \
        (pytest.approx(0.1), pytest.approx(0.2), pytest.approx(0.05))


def test_topology_switches_and_time_per_mode():
    """Count switches and time per mode, from switches or from the mode array."""
    trace = make_trace(n_agents=1, n_ticks=101, n=2, dt=0.1)   # span 0..10 s (+1 tick)
    trace.switches = [(0.0, 1), (2.0, 2), (5.0, 1), (5.0, 1), (8.0, 3)]
    out = metrics.topology_statistics(trace)
    assert out['switches'] == 3
    assert out['initial_mode'] == 1
    assert out['time_per_mode']['1'] == pytest.approx(2.0 + 3.0)
    assert out['time_per_mode']['2'] == pytest.approx(3.0)
    assert out['time_per_mode']['3'] == pytest.approx(2.1)
    # a switch announced for after the last tick did not happen in the run (ROS headline)
    trace.switches = trace.switches + [(10.05, 2)]
    assert metrics.topology_statistics(trace)['switches'] == 3
    trace.switches = trace.switches[:-1] + [(10.0, 2)]
    assert metrics.topology_statistics(trace)['switches'] == 4
    # without switches: the modes the agents used
    trace.switches = []
    trace.mode[:, 50:] = 2
    derived = metrics.topology_statistics(trace)
    assert derived['switches'] == 1
    assert derived['entries'] == [[0.0, 1], [5.0, 2]]


def test_summarize_is_json_with_headline_and_nan_as_none():
    """Check that summarize() is strict JSON with a headline and NaN as None."""
    trace = make_trace(n_agents=2, n_ticks=61, n=2, q=1, dt=0.05)
    trace.x[0, :, 0] = np.exp(-trace.t)
    trace.x[1, 10:20] = np.nan
    trace.switches = [(0.0, 1), (1.0, 2)]
    _with_link(trace, np.where(trace.t >= 0.1, np.floor(trace.t * 10) / 10 - 0.1, np.nan))
    summary = metrics.summarize(trace, tau=lambda s: 0.0)
    text = json.dumps(summary, allow_nan=False)
    again = json.loads(text)
    head = again['headline']
    assert set(head) >= {'formation_rms', 'settling_time', 'fault_rms_max', 'loss_rate',
                         'superseded_fraction', 'expired_fraction', 'stale_fraction',
                         'switches', 'delay_ok'}
    assert head['fault_rms_max'] is None         # no fault: NaN became None
    assert head['switches'] == 1
    assert head['loss_rate'] == pytest.approx(0.2)      # dropped / sent
    assert head['formation_rms'] == pytest.approx(
        summary['formation_error']['full']['team'])
    assert again['formation_error']['position_index'] == [0]


def test_summarize_empty_trace_does_not_raise():
    """Summarize a trace without any state."""
    trace = make_trace(n_agents=2, n_ticks=5, n=2, q=1)
    trace.x[:] = np.nan
    summary = metrics.summarize(trace)
    json.dumps(summary, allow_nan=False)
    assert summary['headline']['formation_rms'] is None
    assert summary['headline']['settling_time'] is None


def test_jsonable_converts_numpy_and_non_finite():
    """Convert numpy scalars / arrays and non-finite floats."""
    out = metrics.jsonable({1: np.float64('nan'), 'a': np.arange(3), 'b': (np.int64(2),
                            float('inf'), np.bool_(True))})
    assert out == {'1': None, 'a': [0, 1, 2], 'b': [2, None, True]}


@settings(max_examples=60, deadline=None)
@given(c=st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
       n_ticks=st.integers(min_value=1, max_value=80),
       n_agents=st.integers(min_value=1, max_value=4))
def test_rms_of_a_constant_error_is_its_magnitude(c, n_ticks, n_agents):
    """Check (property) that the RMS of a constant error c is |c|."""
    trace = make_trace(n_agents=n_agents, n_ticks=n_ticks, n=2, q=1)
    trace.x[:, :, 0] = c
    out = metrics.rms_error(trace)
    assert out['team'] == pytest.approx(abs(c), rel=1e-12, abs=1e-300)
    assert out['per_agent'] == pytest.approx([abs(c)] * n_agents, rel=1e-12, abs=1e-300)


def test_fault_recovery_of_an_exponential_excursion_is_analytic():
    """Baseline 0.01, a fault at 5 s, a jump to 0.05 decaying at rate a: 90 % back."""
    a, dt = 2.0, 0.01
    trace = make_trace(n_agents=1, n_ticks=1001, n=2, q=1, dt=dt)
    t = trace.t
    base, jump = 0.01, 0.04
    trace.x[0, :, 0] = base + np.where(t >= 5.0, jump * np.exp(-a * (t - 5.0)), 0.0)
    trace.f_true[0, t >= 5.0, 0] = 0.3
    out = metrics.fault_recovery(trace, metrics.team_max_error(metrics.error_norms(trace)))
    assert len(out) == 1 and out[0]['time'] == pytest.approx(5.0)
    assert out[0]['baseline'] == pytest.approx(base) and out[0]['excursion'] == \
        pytest.approx(jump)
    # base + jump exp(-a s) <= base + 0.1 jump  <=>  s >= ln(10) / a
    expected = math.log(10.0) / a
    assert expected <= out[0]['recovery_time'] <= expected + dt + 1e-9
    head = metrics.summarize(trace)['headline']
    assert head['recovery_time_max'] == pytest.approx(out[0]['recovery_time'])
    # The same fault with no recovery: the headline says so (None), it does not hide it.
    trace.x[0, t >= 5.0, 0] = base + jump
    assert math.isnan(metrics.fault_recovery(
        trace, metrics.team_max_error(metrics.error_norms(trace)))[0]['recovery_time'])
    assert metrics.summarize(trace)['headline']['recovery_time_max'] is None


def test_settling_band_is_a_parameter():
    """A band below the default shows the transient the default band hides."""
    trace = make_trace(n_agents=1, n_ticks=201, n=2, q=1, dt=0.05)
    trace.x[0, :, 0] = np.exp(-trace.t) + np.where((trace.t > 6) & (trace.t < 7), 0.02, 0.0)
    wide = metrics.summarize(trace)['headline']['settling_time']
    narrow = metrics.summarize(trace, settle_band=0.01)['headline']['settling_time']
    assert wide < 3.5 and narrow >= 7.0
