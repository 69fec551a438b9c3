"""
Integration: the default scenario as separate node processes, read back from the bag.

One run of ``scripts/run_formation.sh`` (real processes, real DDS, the recorder's MCAP
bag) is shared by the tests of this module; each test asserts one promise of the run.
"""

from pathlib import Path
import subprocess

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest


REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'params' / 'default.yaml'
DURATION = 16.0
START_DELAY = 4.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def scenario():
    from ft_formation.core.scenario import load_scenario
    import dataclasses
    return dataclasses.replace(load_scenario(SCENARIO), duration=DURATION)


@pytest.fixture(scope='module')
def ros_run(tmp_path_factory):
    """Run the default scenario over ROS for DURATION s; return the output directory."""
    out = tmp_path_factory.mktemp('ros_run')
    env = isolated_ros_env()
    proc = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--out', str(out), '--start-delay', str(START_DELAY)],
        env=env, capture_output=True, text=True, timeout=240)
    if proc.returncode != 0:
        logs = ''.join(f'\n--- {p.name}\n' + p.read_text()[-1500:]
                       for p in sorted((out / 'logs').glob('*.log')))
        pytest.fail(f'run_formation.sh failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n'
                    f'{proc.stderr[-3000:]}{logs}')
    return out, proc.stdout


@pytest.fixture(scope='module')
def ros_trace(ros_run, scenario):
    from ft_formation.report.bag import trace_from_bag
    out, _ = ros_run
    n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    return trace_from_bag(out / 'bag', scenario.name, range(1, scenario.n_agents + 1),
                          scenario.model.n, scenario.model.q, scenario.dt, n_ticks)


@pytest.fixture(scope='module')
def offline_trace(scenario):
    from ft_formation.core.engine import simulate
    return simulate(scenario)


def test_run_leaves_bag_summary_and_plot(ros_run):
    out, stdout = ros_run
    assert (out / 'summary.json').is_file()
    assert (out / 'formation.png').stat().st_size > 10_000
    assert list((out / 'bag').glob('*.mcap')), 'no MCAP file in the bag directory'
    assert (out / 'bag' / 'metadata.yaml').is_file()
    assert 'formation' in stdout.lower()


def test_every_agent_recorded_nearly_every_period(ros_trace, scenario):
    expected = int(round(scenario.duration / scenario.dt)) + 1
    recorded = np.sum(np.isfinite(ros_trace.x[:, :, 0]), axis=1)
    assert np.all(recorded >= 0.98 * expected), recorded


def test_formation_error_converges(ros_trace):
    err = np.linalg.norm(ros_trace.error, axis=2)          # (N, K)
    t = ros_trace.t
    early = np.nanmax(err[:, t < 1.0])
    late = np.nanmax(err[:, t > DURATION - 3.0])
    assert early > 0.5, 'the run should start away from the formation'
    assert late < 0.25 * early and late < 0.5, (early, late)


def test_faults_were_applied_and_estimated(ros_trace, scenario):
    for spec in scenario.faults:
        a, c, start = int(spec['agent']) - 1, int(spec['channel']) - 1, float(spec['start'])
        if start > DURATION - 3.0:
            continue
        window = (ros_trace.t > start + 2.0) & np.isfinite(ros_trace.f_true[a, :, c])
        f_true = ros_trace.f_true[a, window, c]
        f_hat = ros_trace.f_hat[a, window, c]
        assert np.sqrt(np.mean(f_true ** 2)) > 0.05, f'fault {spec} was not applied'
        before = ros_trace.t < start
        assert np.nanmax(np.abs(ros_trace.f_true[a, before, c])) < 1e-9
        rms = np.sqrt(np.mean((f_hat - f_true) ** 2))
        assert rms < 0.3 * np.sqrt(np.mean(f_true ** 2)) + 0.02, (spec, rms)


def test_topology_switched(ros_trace, offline_trace):
    assert len(offline_trace.switches) >= 2, 'scenario seed gives no switch: pick another'
    in_run = [s for s in ros_trace.switches if s[0] <= DURATION]
    assert [m for _, m in in_run] == [m for _, m in offline_trace.switches]
    assert np.allclose([t for t, _ in in_run], [t for t, _ in offline_trace.switches])
    used = set(np.unique(ros_trace.mode[ros_trace.mode > 0]))
    assert len(used) >= 2, used


def test_every_delivered_sample_was_delayed_at_least_tau(ros_trace, scenario):
    model = scenario.link.delay_model()

    def tau(stamp):
        return model.delay(stamp, 0.0)
    checked = 0
    for a, per_agent in enumerate(ros_trace.used_stamp):
        for j, stamps in per_agent.items():
            ok = np.isfinite(stamps)
            delay = ros_trace.t[ok] - stamps[ok]
            margin = delay - np.array([tau(s) for s in stamps[ok]])
            assert np.all(margin >= -1e-6), (a + 1, j, margin.min())
            checked += int(ok.sum())
    assert checked > 1000


def test_delivered_delays_keep_the_upper_bound_too(ros_run, scenario):
    """
    First use at most tau_bar + dt after the stamp (one more period for DDS transport).

    The in-use age passes tau_bar + dt only by holding the last sample after a loss:
    links carry samples in every mode, so a re-activated link is fresh (issue 13, item 1).
    A sender that ran late published late, so in a run that fell behind real time a
    sample may come later by as much as its sender's worst lateness, and no more (11 %
    of ticks late, worst 0.58 s, gave -0.08 s on a loaded machine).
    """
    import json
    out, _ = ros_run
    summary = json.loads((out / 'summary.json').read_text())
    links, timing = summary['links'], summary['timing']
    late = timing['worst_lateness_s'] if timing['fell_behind'] else 0.0
    assert links['upper_margin_min'] >= -scenario.dt - late - 1e-6, (
        links['upper_margin_min'], timing)
    assert links['margin_min'] >= -1e-6
    p = scenario.link.loss['p']
    assert 0.0 <= links['stale_fraction'] <= 2 * p, links['stale_fraction']


def test_ros_run_matches_offline_engine(ros_trace, offline_trace):
    """
    Parity: per-agent RMS formation error within 10 % + 0.02 of the offline run.

    Differences come from the transport: a sample arriving after the tick at which its
    artificial delay expired is used one period later, which shifts the trajectory
    slightly. (Mode switches are announced ahead and agree tick for tick.)
    """
    window = ros_trace.t > 2.0
    assert_rms_parity(ros_trace.error, offline_trace.error, window)


def test_links_lost_about_the_configured_share(ros_trace, scenario):
    p = float(scenario.link.loss.get('p', 0.0))
    sent = sum(v['sent'] for v in ros_trace.links.values())
    dropped = sum(v['dropped'] for v in ros_trace.links.values())
    assert sent > 1000
    assert abs(dropped / sent - p) < 4 * np.sqrt(p * (1 - p) / sent) + 0.005


def test_each_agent_timer_calls_about_once_per_tick(ros_run):
    """
    An agent's timer aligns to the tick grid (ros/tick_timer.py): one call per tick.

    Lower side: every tick not caught up in a later tick's call needed a call of its
    own. Upper side: 10 % over the ticks (the former dt / 4 polling made 4 per tick).
    """
    from ft_formation.report.bag import agent_timing
    out, _ = ros_run
    per_agent = agent_timing(out / 'bag')['per_agent']
    assert len(per_agent) == 6, per_agent
    for agent, entry in per_agent.items():
        assert entry['ticks'] - entry['caught_up'] <= entry['calls'] <= 1.1 * entry['ticks'], (
            agent, entry)


def test_the_manager_wakes_for_its_switches_not_every_few_ms(ros_run, scenario):
    """
    The topology manager's timer is called when a switch is due for announcement.

    From its last ``/diagnostics`` status (stamp s, ``switches`` k announced after the
    first mode, ``timer_calls`` c): c is at most one call per ``LONGEST_WAIT`` since the
    origin was fixed plus one per switch (the former 200 Hz poll made ~200 a second), and
    at least one per ``LONGEST_WAIT`` until switch k's announcement (the timer never
    waits longer). Mode parity (test_topology_switched) shows the switches came in time.
    """
    import json
    import math
    from ft_formation.core.engine import switching_path
    from ft_formation.nodes.topology_manager import ANNOUNCE_LEAD, LONGEST_WAIT
    from ft_formation.report.bag import last_diagnostics
    out, _ = ros_run
    start = json.loads((out / 'logs' / 'origin.json').read_text())['start_time']
    stamp, values = last_diagnostics(out / 'bag')['topology_manager']
    k, calls = int(values['switches']), int(values['timer_calls'])
    since_fixed = stamp - start + START_DELAY
    assert k >= 1, values
    announced = switching_path(scenario).times[k] - ANNOUNCE_LEAD + START_DELAY
    assert math.floor(announced / LONGEST_WAIT) - 1 <= calls, (calls, announced)
    assert calls <= math.ceil(since_fixed / LONGEST_WAIT) + k + 2, (calls, since_fixed, k)
