"""
Integration: seed 004's Case 2 (printed gains) and Case 1 (verified design) over ROS.

One short run each of ``scripts/run_formation.sh`` (real processes, real DDS, the
recorder's MCAP bag): ``params/seed004_case2_printed.yaml``, three machines coupled
physically through ``/agent_<i>/physics_state`` (the sin interaction of Eq. (1)), the
adaptive coupling d_i(t) of Eqs. (21)-(22), compared with the offline engine; and
``params/seed004_case1_verified.yaml``, the three quadrotors with the verified gains,
compared with the engine and checked to estimate the identifiable part of the fault.
"""

import dataclasses
from pathlib import Path
import subprocess
import warnings

from ft_formation.launch_util import isolated_ros_env
from ft_formation.report.bag import last_agent_diagnostics
import numpy as np
from parity import assert_rms_parity
import pytest

LIU2018 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'

REPO = Path(__file__).resolve().parents[1]
SCENARIO = LIU2018 / 'case2_printed.yaml'
DURATION = 10.0
CASE1 = LIU2018 / 'case1_verified.yaml'
CASE1_DURATION = 8.0
#: Largest physics lag (ticks) searched when matching xi_phys to the recorded states.
MAX_LAG = 40

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def scenario():
    from ft_formation.core.scenario import load_scenario
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')                # Assumption 2.2 report
        return dataclasses.replace(load_scenario(SCENARIO), duration=DURATION)


def _run_formation(scenario_file, duration, out):
    """Run a scenario over ROS with scripts/run_formation.sh; fail with the logs."""
    proc = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario',
         str(scenario_file), '--duration', str(duration), '--out', str(out),
         '--start-delay', '4'],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=240)
    if proc.returncode != 0:
        logs = ''.join(f'\n--- {p.name}\n' + p.read_text()[-1500:]
                       for p in sorted((out / 'logs').glob('*.log')))
        pytest.fail(f'run_formation.sh failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n'
                    f'{proc.stderr[-3000:]}{logs}')
    return out


@pytest.fixture(scope='module')
def ros_run(tmp_path_factory):
    """Run Case 2 over ROS for DURATION s; return the output directory."""
    return _run_formation(SCENARIO, DURATION, tmp_path_factory.mktemp('seed004_case2'))


@pytest.fixture(scope='module')
def ros_trace(ros_run, scenario):
    from ft_formation.report.bag import trace_from_bag
    n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    return trace_from_bag(ros_run / 'bag', scenario.name, range(1, scenario.n_agents + 1),
                          scenario.model.n, scenario.model.q, scenario.dt, n_ticks)


@pytest.fixture(scope='module')
def offline_trace(scenario):
    from ft_formation.core.engine import simulate
    return simulate(scenario)


def test_physics_state_topics_recorded(ros_run, scenario):
    """Every agent published its true state after (nearly) every step, all recorded."""
    from ft_formation.report.bag import topic_counts
    counts = topic_counts(ros_run / 'bag')
    ticks = int(round(scenario.duration / scenario.dt)) + 1
    for i in range(1, scenario.n_agents + 1):
        assert counts.get(f'/agent_{i}/physics_state', 0) >= 0.98 * ticks, counts


def test_xi_phys_nonzero_and_from_the_recorded_true_states(ros_trace, scenario):
    """
    xi_phys_i(t_k) is the sin coupling of x_i(t_k) and the coupled x_j(t_k - lag_j dt).

    Lag 0 is the normal case (x_j(t_k), published by j after its step k-1); a late
    process makes an agent use an older state (counted as physics.<j>.late). Every
    recorded tick must be explained exactly by some lags in 0..MAX_LAG.
    """
    inter = scenario.interaction
    x, xi = ros_trace.x, ros_trace.xi_phys
    assert np.nanmax(np.abs(xi)) > 1e-3
    exact_share = []
    for i in range(scenario.n_agents):
        coupled = inter.coupled(i)
        assert len(coupled) == 2
        j1, j2 = coupled
        matched = exact = total = 0
        for k in range(x.shape[1]):
            if not (np.all(np.isfinite(x[:, k])) and np.all(np.isfinite(xi[i, k]))):
                continue
            total += 1
            lags = np.arange(0, min(MAX_LAG, k) + 1)
            d_i = x[i, k, inter.state]
            s1 = inter.weights[i, j1] * np.sin(d_i - x[j1, k - lags, inter.state])
            s2 = inter.weights[i, j2] * np.sin(d_i - x[j2, k - lags, inter.state])
            combos = s1[:, None] + s2[None, :]
            hit = np.abs(combos - xi[i, k, inter.row]) < 1e-9
            if np.any(np.isnan(combos)):
                hit &= np.isfinite(combos)
            matched += bool(hit.any())
            exact += bool(hit[0, 0])
            others = np.delete(xi[i, k], inter.row)
            assert np.all(others == 0.0)
        assert total >= 0.98 * x.shape[1]
        assert matched == total, (i + 1, matched, total)
        exact_share.append(exact / total)
    assert min(exact_share) > 0.0, exact_share


def test_adaptive_coupling_recorded_and_close_to_offline(ros_trace, offline_trace):
    """d_i(t) is in the telemetry, moves away from d0 = 1, and follows the engine's."""
    ros, off = ros_trace.coupling, offline_trace.coupling
    assert np.mean(np.isfinite(ros)) >= 0.98
    assert np.allclose(ros[:, 0], 1.0)
    assert np.nanmax(np.abs(ros - 1.0)) > 1e-4
    spread = np.nanmax(np.abs(off - 1.0))
    assert np.nanmax(np.abs(ros - off)) <= 0.1 * spread + 1e-3


def test_ros_run_matches_offline_engine(ros_trace, offline_trace):
    """Per-agent RMS state norm after 0.5 s within 10 % + 0.02 of the offline engine's."""
    window = ros_trace.t > 0.5
    assert_rms_parity(ros_trace.error, offline_trace.error, window)
    fault = ros_trace.f_true[:, window]
    assert np.nanmax(np.abs(fault - offline_trace.f_true[:, window])) < 1e-9


def test_physics_counters_on_diagnostics(ros_run, scenario):
    """Each agent counts its physics inputs; nothing was dropped."""
    diags = last_agent_diagnostics(ros_run / 'bag')
    ticks = int(round(scenario.duration / scenario.dt)) + 1
    for i in range(1, scenario.n_agents + 1):
        values = diags[i]
        for j in scenario.interaction.coupled(i - 1):
            used = int(values[f'physics.{j + 1}.used'])
            late = int(values[f'physics.{j + 1}.late'])
            assert used >= 0.98 * ticks and 0 <= late <= used, values
        assert not any(k.startswith('dropped.') for k in values), values


# ------------------------------------------------------------ Case 1, verified design
@pytest.fixture(scope='module')
def case1():
    """Return Case 1 with the verified design, shortened to CASE1_DURATION s."""
    from ft_formation.core.scenario import load_scenario
    return dataclasses.replace(load_scenario(CASE1), duration=CASE1_DURATION)


@pytest.fixture(scope='module')
def case1_traces(case1, tmp_path_factory):
    """Run Case 1 (verified) over ROS and offline; return (ROS trace, offline trace)."""
    from ft_formation.core.engine import simulate
    from ft_formation.report.bag import trace_from_bag
    out = _run_formation(CASE1, CASE1_DURATION, tmp_path_factory.mktemp('seed004_case1'))
    n_ticks = int(round(case1.duration / case1.dt)) + 1
    ros = trace_from_bag(out / 'bag', case1.name, range(1, case1.n_agents + 1),
                         case1.model.n, case1.model.q, case1.dt, n_ticks)
    return ros, simulate(case1)


def test_case1_verified_ros_run_matches_offline_engine(case1_traces):
    """Every tick recorded; states agree with the engine (RMS 10 % + 0.002, max 0.01)."""
    ros, off = case1_traces
    assert np.mean(np.all(np.isfinite(ros.x), axis=2)) >= 0.98
    window = ros.t > 0.5
    assert_rms_parity(ros.x, off.x, window, tol=0.002)
    assert np.nanmax(np.abs(ros.x - off.x)) < 0.01
    assert np.nanmax(np.abs(ros.f_true[:, window] - off.f_true[:, window])) < 1e-9
    assert np.allclose(ros.coupling[np.isfinite(ros.coupling)], 1.0)      # g = 1


def test_case1_verified_ros_fault_estimate_tracks_the_identifiable_projection(case1,
                                                                              case1_traces):
    """
    Over ROS, f_hat follows B^+ B f (notes 6.3.1), not f itself.

    On 2-8 s (after the start, before the f_12 switch) the RMS of f_hat - B^+ B f on the
    faulty channels is below 10 % of the fault's peak and well below that of f_hat - f.
    """
    ros, _ = case1_traces
    B = np.asarray(case1.model.B, float)
    proj = np.linalg.pinv(B) @ B
    window = (ros.t >= 2.0) & (ros.t < 8.0)
    for agent, channel in ((1, 2), (3, 4)):
        a, c = agent - 1, channel - 1
        f = ros.f_true[a, window]
        fh = ros.f_hat[a, window, c]
        err_proj = np.sqrt(np.nanmean((fh - (f @ proj.T)[:, c]) ** 2))
        err_true = np.sqrt(np.nanmean((fh - f[:, c]) ** 2))
        peak = np.nanmax(np.abs(f[:, c]))
        assert err_proj < 0.10 * peak, (agent, err_proj, peak)
        assert err_proj < 0.5 * err_true, (agent, err_proj, err_true)
