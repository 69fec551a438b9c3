"""
A dead agent does not take the run with it (issue 13, item 8, first part).

``scripts/run_formation.sh`` runs the default scenario, one process per agent; the test
kills agent 4's process with SIGKILL a few seconds into the run. The run must go on: the
script says which process died and how, lists it in ``logs/deaths.txt``, the recorder
keeps recording the other five agents to the end and writes the summary, and the script
exits 3 (completed, a process died). Failing case: before this change the script aborted
the whole run with exit 1 as soon as one process had exited.
"""

import os
from pathlib import Path
import signal
import subprocess
import time

from ft_formation.launch_util import isolated_ros_env
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'params' / 'default.yaml'
DURATION = 12.0
KILL_AT = 4.0          # s after the topology manager's t = 0 (start delay 4 s)
#: Seconds after a restarted manager is up by which every agent has heard it (DDS).
#: Measured over 5 restarts with params/fastdds_discovery.xml: 0.04-1.6 s; with Fast
#: DDS's 3 s heartbeat (before the profile set 0.2 s) 3.0-3.3 s in 3 of 5, and 7.6 s once
#: in a CI run.
DISCOVERY = 2.5

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _pid_of(out: Path, name: str, timeout: float = 60.0, nth: int = 1) -> int:
    """Return the pid of the ``nth`` start of process ``name`` (from logs/pids.txt)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        path = out / 'logs' / 'pids.txt'
        if path.exists():
            found = [int(parts[1]) for parts in map(str.split, path.read_text().splitlines())
                     if len(parts) == 2 and parts[0] == name]
            if len(found) >= nth:
                return found[nth - 1]
        time.sleep(0.02 if nth > 1 else 0.2)
    raise AssertionError(f'{name} never appeared {nth} time(s) in pids.txt')


def _sleep_until_run_time(out: Path, t: float, timeout: float = 90.0) -> float:
    """Sleep until scenario time ``t`` of the run (its origin from logs/origin.json)."""
    deadline = time.monotonic() + timeout
    path = out / 'logs' / 'origin.json'
    while not path.exists():
        assert time.monotonic() < deadline, 'the topology manager wrote no origin'
        time.sleep(0.2)
    time.sleep(0.2)
    start = __import__('json').loads(path.read_text())['start_time']
    time.sleep(max(0.0, start + t - time.time()))
    return start


def test_a_killed_agent_leaves_the_rest_of_the_run_going(tmp_path):
    from ft_formation.core.engine import with_duration
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import scenario_trace_from_bag
    out = tmp_path / 'run'
    proc = subprocess.Popen(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--out', str(out), '--one-process-per-agent'],
        env=isolated_ros_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pid = _pid_of(out, 'agent_4')
        _sleep_until_run_time(out, KILL_AT)
        assert proc.poll() is None, 'the run ended before the kill'
        os.kill(pid, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 3, stdout[-2000:] + stderr[-2000:]
    assert 'agent_4 died (signal 9)' in stderr and 'goes on without it' in stderr, stderr
    assert (out / 'logs' / 'deaths.txt').read_text().split('\n')[0] == 'agent_4 signal 9'
    assert (out / 'summary.json').exists()
    scenario = with_duration(load_scenario(SCENARIO), DURATION)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    present = np.isfinite(ros.x[:, :, 0])
    alive = [i for i in range(6) if i != 3]
    # The others to the end of the run; agent 4 not after its death (within 2 s).
    assert present[alive].mean(axis=1).min() > 0.95, present.mean(axis=1)
    late = ros.t > KILL_AT + 2.0
    assert not present[3, late].any()
    assert present[3, ros.t < KILL_AT - 1.0].mean() > 0.9


def test_restarted_manager_and_injector_keep_origin_modes_and_faults(tmp_path):
    """
    Restarted manager and injector keep the run's origin, mode path and faults.

    ``--restart``: kill -9 of the topology manager and of the fault injector after a live
    fault command; both are started again and the run keeps its time origin (no agent
    refuses a topology message), the offline engine's mode path and the live fault.
    The injector's first restart is made to hang (SIGSTOP before it has logged a line,
    as the one unexplained hung restart did): with ``--restart-timeout 3`` the script
    kills it and starts a third, which comes up with the live fault.
    Failing cases: without ``origin_file`` / ``state_file`` a new manager picks a new
    origin (``RunClock`` refuses it, counted) and a new injector publishes the
    scenario's schedule without the live fault; without the restart watchdog the hung
    injector stays (two starts in pids.txt, no "hung" line in deaths.txt).
    """
    from ft_formation.core.engine import switching_path, with_duration
    from ft_formation.core.scenario import load_scenario
    from ft_formation.launch_util import resolve_executable
    from ft_formation.report.bag import scenario_trace_from_bag
    out = tmp_path / 'run'
    env = isolated_ros_env()
    proc = subprocess.Popen(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--out', str(out), '--restart',
         '--restart-timeout', '3'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        manager = _pid_of(out, 'topology_manager')
        injector = _pid_of(out, 'fault_injector')
        start = _sleep_until_run_time(out, 1.0)
        fault = subprocess.run(resolve_executable('ft-formation') + [
            'fault', 'agent=6', 'channel=1', 'type=loe', 'value=0.5', 'start=now'],
            env=env, capture_output=True, text=True, timeout=60)
        assert fault.returncode == 0, fault.stdout + fault.stderr
        os.kill(injector, signal.SIGKILL)
        hung = _pid_of(out, 'fault_injector', nth=2)       # its first restart: made to hang
        os.kill(hung, signal.SIGSTOP)
        hung_log = (out / 'logs' / 'fault_injector.log').read_text()
        time.sleep(1.0)
        killed = time.time() - start
        os.kill(manager, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout[-2000:] + stderr[-2000:]
    deaths = (out / 'logs' / 'deaths.txt').read_text().splitlines()
    assert sorted(deaths) == ['fault_injector hung after restart, killed',
                              'fault_injector signal 9 restarted',
                              'fault_injector signal 9 restarted',
                              'topology_manager signal 9 restarted'], deaths
    starts = [line for line in (out / 'logs' / 'pids.txt').read_text().splitlines()
              if line.startswith('fault_injector ')]
    injector_log = (out / 'logs' / 'fault_injector.log').read_text()
    # stopped before it logged (else the test did not make a hang), and the third came up
    assert hung_log.count('faults published') == 1, hung_log[-500:]
    assert len(starts) == 3 and injector_log.count('faults published') == 2, injector_log
    scenario = with_duration(load_scenario(SCENARIO), DURATION)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    # The mode every agent ran in is the offline path's (up to a tick at a switch), but
    # while no manager runs no switch is announced: from the kill until the new manager
    # is up plus DISCOVERY s (an agent hears it once DDS has matched the new process and
    # repaired the latched sample it missed), left out.
    log = (out / 'logs' / 'topology_manager.log').read_text()
    up = -float(log.rsplit('run starts in ', 1)[1].split(' s')[0])
    assert log.count('run starts in') == 2 and up > killed
    path = switching_path(scenario)
    expected = np.array([path.mode_at(t) + 1 for t in ros.t])
    known = np.isfinite(ros.x[:, :, 0])
    wrong = known & (ros.mode != expected[None, :]) & (ros.t > up)
    heard = [ros.t[wrong[i]].max() - up if wrong[i].any() else 0.0 for i in range(6)]
    seen = known & ((ros.t < killed) | (ros.t > up + DISCOVERY))
    agree = [(ros.mode[i, seen[i]] == expected[seen[i]]).mean() for i in range(6)]
    assert min(agree) > 0.98, (agree, 'last wrong mode, s after the manager was up:', heard)
    # The live fault survives the injector's restart: agent 6 channel 1 at half effect.
    end = seen[5] & (ros.t > DURATION - 2.0)
    ratio = ros.u[5, end, 0] / ros.u_cmd[5, end, 0]
    assert np.allclose(ratio[np.abs(ros.u_cmd[5, end, 0]) > 1e-6], 0.5, atol=1e-6)
    log = (out / 'logs' / 'agent_1.log').read_text()
    assert 'is not the run origin' not in log            # no topology message refused
