"""
The vehicle outlives its controller, over ROS (issue 13, item 8).

One run of ``scripts/run_formation.sh --vehicle-node --restart --odometry 0,2 1,3`` on
the default scenario: the vehicles in their own process, the agents with ``-p
vehicle:=topic``. Agent 3's process is killed with SIGKILL at t = 4 s; the script
starts it again and it rejoins from its vehicle's measurements. Checked from the bag
and the logs:

* before the kill the run is the offline engine's (the parity rule of
  ``test_ros_run.py``): measurement and command over topics keep the timing;
* the timing claims need the machine to keep real time; when the live agents' vehicles
  held more than 5 % of their steps (the host stole time), those tests skip and say so;
* vehicle 3 stepped every tick through its agent's death (it did not stop, jump or
  restart from x(0)) and held the last command while its agent was down, and only
  then (the other vehicles almost never held one);
* the restarted agent rejoined within 2 s of being up, is back in the loop from then on,
  and its formation error (its vehicle drifted under the held command) contracts;
* every vehicle's ``nav_msgs/Odometry`` carries the state entries it was told.

Failing cases: with the plant inside the agent (``run_formation.sh`` without
``--vehicle-node``) the restarted agent is not restarted at all (the script refuses:
it would re-simulate its vehicle from t = 0), and ``test_ros_agent_death.py`` shows the
agent's telemetry gone after a kill.
"""

import os
from pathlib import Path
import re
import signal
import subprocess

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest
from test_ros_agent_death import _pid_of, _sleep_until_run_time

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'params' / 'default.yaml'
DURATION = 20.0
KILL_AT = 4.0
#: Seconds from the new agent's ready line to its vehicle under its control again (the
#: issue's 2 s; with Fast DDS's default 3 s re-announcement 5 of 10 restarts took longer, up
#: to 2.68 s; with params/fastdds_discovery.xml, which scripts/setup.sh exports, 6 of 6
#: took <= 0.69 s).
REJOIN_BOUND = 2.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """Run the team with its vehicles apart; kill agent 3 at KILL_AT; return the out dir."""
    out = tmp_path_factory.mktemp('vehicle_node') / 'run'
    proc = subprocess.Popen(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--out', str(out), '--vehicle-node', '--restart',
         '--start-delay', '8',
         '--odometry', '0,2', '1,3'],
        env=isolated_ros_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pid = _pid_of(out, 'agent_3')
        start = _sleep_until_run_time(out, KILL_AT)
        assert proc.poll() is None, 'the run ended before the kill'
        os.kill(pid, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout[-2000:] + stderr[-3000:]
    return out, start


@pytest.fixture(scope='module')
def traces(run):
    from ft_formation.core.engine import simulate, with_duration
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import scenario_trace_from_bag
    out, _ = run
    scenario = with_duration(load_scenario(SCENARIO), DURATION)
    return scenario, scenario_trace_from_bag(out / 'bag', scenario), simulate(scenario)


def _messages(bag: Path, topic: str):
    from ft_formation.report.bag import _reader
    with _reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=conns)]


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_before_the_kill_the_run_is_the_offline_engines(run, traces):
    """Parity over t in [2, KILL_AT]: per-agent RMS formation error within 10 % + 0.02."""
    scenario, ros, off = traces
    _require_real_time(run[0], run[1], scenario.dt, len(ros.t), (1.0, KILL_AT))
    window = (ros.t > 2.0) & (ros.t < KILL_AT)
    assert_rms_parity(ros.error, off.error, window)


def test_the_vehicle_went_on_through_its_agents_death(run, traces):
    """Vehicle 3 published every tick and held the command only while its agent was down."""
    out, _ = run
    scenario = traces[0]
    n_ticks = int(round(DURATION / scenario.dt)) + 1
    states = _messages(out / 'bag', '/agent_3/vehicle/state')
    start = run[1]
    ticks = sorted({int(round((_stamp(m) - start) / scenario.dt)) for m in states})
    # It stepped on to the end (its own counter, published once a second, so the last
    # one recorded is up to a second or two old); the bag holds most ticks (a recorder
    # that falls behind drops some: the no-jump check below takes consecutive ones).
    assert _last_vehicles_diagnostics(out / 'bag')['vehicle.3.tick'] >= 0.9 * n_ticks
    assert ticks[0] == 0 and len(ticks) >= 0.5 * n_ticks    # 80 to 100 % seen
    # No jump: x = [px, vx, py, vy] moves as a double integrator under a held input,
    # p_k+1 - p_k = dt (v_k + v_k+1) / 2 up to the disturbance (a restart from x(0)
    # breaks it by metres); checked on consecutive recorded ticks.
    k = np.array([int(round((_stamp(m) - start) / scenario.dt)) for m in states])
    x = np.array([m.position[4:8] for m in states])
    step = np.diff(k) == 1
    dt = scenario.dt
    for p, v in ((0, 1), (2, 3)):
        slip = np.diff(x[:, p]) - dt * 0.5 * (x[1:, v] + x[:-1, v])
        assert np.abs(slip[step]).max() < 1e-4, np.abs(slip[step]).max()
    # Per tick, from the bag: the command vehicle i used for step k (in its state k+1)
    # against the one its agent sent for t_k; a hold is a step without that command.
    held = {i: _holds(out / 'bag', i, start, scenario.dt, n_ticks) for i in range(1, 7)}
    t = np.arange(n_ticks) * scenario.dt
    rejoin = _rejoin(out)[1]
    down = (t > KILL_AT + 0.5) & (t < rejoin - 0.1)
    back = t > rejoin + 1.0
    # Its agent was dead: every recorded step of that time applied one command, the
    # last one it had (fail-safe "hold", not zero), and its agent sent none then.
    used = np.array([m.position[8:10] for m in states
                     if KILL_AT + 0.5 < _stamp(m) - start < rejoin - 0.1])
    assert len(used) > 0.5 * down.sum(), (len(used), down.sum())
    assert np.all(used == used[0]) and np.any(used[0] != 0.0), used[:3]
    assert not np.isfinite(held[3][down]).any()
    _require_real_time(out, start, scenario.dt, n_ticks, (rejoin + 1.0, DURATION - 1.0))
    assert _share(held[3][back]) < 0.1
    # The bag's reading is bounded by the vehicles' own counters (the steps up to their
    # last recorded /diagnostics): the holds it saw <= the holds counted <= those + the
    # steps it could not tell.
    counters = _last_vehicles_diagnostics(out / 'bag')
    for i in (1, 2, 4, 5, 6):
        steps = held[i][:int(counters[f'vehicle.{i}.tick'])]
        seen, unknown = np.nansum(steps), np.isnan(steps).sum()
        assert seen <= counters[f'vehicle.{i}.command.held'] <= seen + unknown, (
            i, seen, unknown, counters[f'vehicle.{i}.command.held'])


def _require_real_time(out: Path, start: float, dt: float, n_ticks: int, window) -> None:
    """
    Skip, saying why, when the machine did not keep real time in ``window`` (t0, t1).

    The precondition of the timing claims: the vehicles of the live agents (all but 3)
    used their agents' own commands on at least 95 % of their steps. A vehicle that
    waits ``hold_after`` and then holds is what a late agent means; on this 2-core
    machine that happens when the host steals time (seen here: 5 to 30 % steal).
    """
    t = np.arange(n_ticks) * dt
    inside = (t > window[0]) & (t < window[1])
    held = [_holds(out / 'bag', i, start, dt, n_ticks)[inside] for i in (1, 2, 4, 5, 6)]
    known = min(np.isfinite(h).mean() for h in held)
    if known < 0.5:     # the recorder fell behind: the bag cannot say
        pytest.skip(f'the bag recorded only {known:.0%} of the steps of t = {window[0]:g}'
                    f'..{window[1]:g} s of a live vehicle: the machine did not keep real '
                    'time')
    share = max(_share(h) for h in held)
    if share > 0.05:
        pytest.skip(f'the machine did not keep real time in t = {window[0]:g}..'
                    f"{window[1]:g} s: a live agent's vehicle held {share:.0%} of its steps")


def _last_vehicles_diagnostics(bag: Path) -> dict:
    """Return the vehicles node's last /diagnostics values in the bag, as numbers."""
    last = {}
    for msg in _messages(bag, '/diagnostics'):
        for status in msg.status:
            if status.hardware_id == 'vehicles':
                last = {kv.key: float(kv.value) for kv in status.values}
    return last


def _holds(bag: Path, i: int, start: float, dt: float, n_ticks: int) -> np.ndarray:
    """
    Return per tick 1.0 if vehicle i's step held, 0.0 if it used its agent's command.

    NaN where the bag cannot tell (the vehicle's state k+1 or the agent's command for
    t_k is not recorded: a recorder that falls behind drops some).
    """
    sent = {int(round((_stamp(m) - start) / dt)): np.array(m.position[:2])
            for m in _messages(bag, f'/agent_{i}/vehicle/command')}
    held = np.full(n_ticks, np.nan)
    for m in _messages(bag, f'/agent_{i}/vehicle/state'):
        k = int(round((_stamp(m) - start) / dt)) - 1
        if 0 <= k < n_ticks and k in sent:
            held[k] = float(not np.array_equal(np.array(m.position[8:10]), sent[k]))
    return held


def _share(values: np.ndarray) -> float:
    """Return the mean of the known (finite) entries; NaN if none is known."""
    known = values[np.isfinite(values)]
    return float(known.mean()) if known.size else float('nan')


def _rejoin(out: Path) -> tuple[float, float]:
    """
    Return the restarted agent's first rejoin: its log line's wall time and its tick's time.

    The wall time is in s since the epoch, the tick's in scenario time; a later rejoin
    would be a gap.
    """
    log = (out / 'logs' / 'agent_3.log').read_text()
    found = re.findall(r'\[(\d+\.\d+)\] \[[^\]]*\]: rejoined at tick \d+ \(t = ([0-9.]+) s\)',
                       log)
    assert found, log[-2000:]
    return float(found[0][0]), float(found[0][1])


def test_the_restarted_agent_rejoins_and_gets_back_in_formation(run, traces):
    """
    Its vehicle is under its control again <= REJOIN_BOUND after the new process was up.

    "Up": the new agent node's ready line; "under control": the first step of vehicle 3
    after the kill that used the agent's own command (from the bag). From then on its
    formation error (its vehicle drifted under the held command) contracts, or ends at
    the noise level of the team.
    """
    out, start = run
    scenario, ros, _ = traces
    _require_real_time(out, start, scenario.dt, len(ros.t), (1.0, DURATION - 1.0))
    log = (out / 'logs' / 'agent_3.log').read_text()
    stamps = re.findall(r'\[(\d+\.\d+)\] \[[^\]]*\]: agent 3/6 .* ready', log)
    assert len(stamps) == 2, log[-3000:]
    up = float(stamps[1]) - start
    n_ticks = len(ros.t)
    held = _holds(out / 'bag', 3, start, scenario.dt, n_ticks)
    after_kill = np.where((held == 0.0) & (ros.t > KILL_AT + 0.5))[0]
    assert after_kill.size, 'vehicle 3 never got a command again'
    back = ros.t[after_kill[0]]
    # The issue asks 2 s. With Fast DDS's default discovery timing it was not met here: a
    # CI run was up at 6.55 s, got its first measurement at 8.29 s (wall) and its commands
    # were used from the tick at 9.04 s; an exchange missed at start waited for the next
    # participant announcement, 3 s later. params/fastdds_discovery.xml re-announces every
    # 0.5 s. The bound catches a rejoin that waits for anything else (a topology message,
    # a timeout). A run that did not keep real time skipped above. ``back`` is a tick's
    # stamp: the vehicle may lag the clock by up to hold_after, so it can be a little
    # before ``up``.
    heard_wall, rejoin = _rejoin(out)
    heard = heard_wall - start
    parts = (f'up at {up:.2f} s, first measurement at {heard:.2f} s, own command used '
             f'from the tick at {back:.2f} s')
    assert KILL_AT < up - 0.25 < back <= up + REJOIN_BOUND, parts
    assert up < heard <= up + REJOIN_BOUND, parts
    assert rejoin <= back
    assert back < DURATION - 4.0
    err = np.linalg.norm(ros.error, axis=2)
    gap = (ros.t > KILL_AT + 0.5) & (ros.t < rejoin - 0.1)
    assert not np.isfinite(ros.x[2, gap, 0]).any()        # no telemetry while it was down
    late = ros.t > DURATION - 4.0
    assert np.isfinite(ros.x[2, late, 0]).mean() > 0.95   # and (nearly) all at the end
    at_back = np.nanmax(err[2, (ros.t >= back) & (ros.t < back + 1.0)])
    final = ros.t > DURATION - 2.0
    end = np.nanmax(err[2, final])
    # Back in formation: its error contracts to a quarter of what the drift left, or (a
    # quick rejoin leaves little drift: 0.017 seen, with the team itself still at 0.05)
    # it ends within 1.5 x the noise level of the agents that were never killed.
    others = np.nanmax(err[[0, 1, 3, 4, 5]][:, final])
    assert end <= max(0.25 * at_back, 1.5 * others), (at_back, end, others)


def test_every_vehicle_publishes_its_odometry(run):
    """nav_msgs/Odometry on /agent_<i>/vehicle/odom: position (x0, x2), velocity (x1, x3)."""
    out, start = run
    states = {round(_stamp(m), 4): m.position[4:8]
              for m in _messages(out / 'bag', '/agent_2/vehicle/state')}
    odom = _messages(out / 'bag', '/agent_2/vehicle/odom')
    assert len(odom) >= 0.95 * len(states)
    for m in odom[::50]:
        x = states[round(_stamp(m), 4)]
        assert m.child_frame_id == 'agent_2' and m.header.frame_id == 'world'
        assert (m.pose.pose.position.x, m.pose.pose.position.y) == (x[0], x[2])
        assert (m.twist.twist.linear.x, m.twist.twist.linear.y) == (x[1], x[3])
