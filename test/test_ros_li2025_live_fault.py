"""
Integration: a live failure-matrix command over DDS moves the allocation (issue 10).

Seed 002's faults are the failure matrix P_i(t) = diag(rho) (fault type ``failure``).
The unit tests follow a command to the allocator without the transport
(``test_li2025_claims``); here it goes the whole way, as a user would send it: a team runs
through ``scripts/run_formation.sh`` (the leader UAV and UAV1 of the redundant variant,
two actuators per axis), ``ft-formation fault`` sends the command to the injector node,
the injector publishes the fault state, the agent's allocator moves the effort off the
failing actuator, and the recorder's bag shows it.

What could fail, each checked on both sides:

* the failing actuator's share of the x axis drops from 1/2 (before the onset) to the
  closed form (1 + eps - rho) / (2 + 2 eps - rho) of W = (1 + eps) I - P (Eq. (18)),
  within 1e-3, and the switch happens at the onset, not a tick before nor a second after;
* the healthy bank carries the rest, the applied input is (1 - rho) u_cmd on the failing
  actuator;
* a value outside [0, 1] is refused with the reason (exit 1) and changes nothing: the
  share after the onset is rho = 0.9's, not 1.5's clipped to 1 (which would be 0.001);
* the run equals the offline engine given the same fault in its file (parity of the
  live path with the scheduled path): the share to 1e-3, UAV1's position to 1e-3 of its
  range (measured: 0.004 m of 65 m). Offline without the fault the share after the onset
  is 0.41 off the closed form, so the check sees a fault that never arrived.
"""

from pathlib import Path
import subprocess
import time

from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
from ft_formation.launch_util import isolated_ros_env, resolve_executable
import numpy as np
from parity import require_real_time
import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[1]
REDUNDANT = REPO / 'ft_formation/studies/li2025/scenarios/redundant_s1_proposed.yaml'
DURATION = 12.0
ONSET = 8.0
RHO = 0.9
EPS = 1e-3            # the scenario's allocator epsilon
COMMAND = ['agent=2', 'channel=1', 'type=failure', f'value={RHO}', f'start={ONSET:g}']


def _two_agent_scenario(tmp_path: Path, faults: list) -> Path:
    """Write the leader and UAV1 of the redundant variant, with ``faults``, to a file."""
    spec = yaml.safe_load(REDUNDANT.read_text())
    spec['name'] = 'li2025_live_failure'
    spec['duration'] = DURATION
    spec['agents']['members'] = spec['agents']['members'][:2]
    spec['agents']['initial_states'] = spec['agents']['initial_states'][:2]
    spec['graphs']['modes'] = [{'name': 'pin', 'edges': [[2, 1]]}]
    spec['faults'] = faults
    path = tmp_path / f"{spec['name']}_{len(faults)}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _fault(env: dict, words: list) -> subprocess.CompletedProcess:
    return subprocess.run(resolve_executable('ft-formation') + ['fault', '--wait', '2'] + words,
                          env=env, capture_output=True, text=True, timeout=60)


def _share(trace) -> tuple[np.ndarray, np.ndarray]:
    """Return t and the failing actuator's share of UAV1's x-axis command."""
    u1, u2 = trace.u_cmd[1, :, 0], trace.u_cmd[1, :, 3]
    with np.errstate(invalid='ignore', divide='ignore'):
        return trace.t, u1 / (u1 + u2)


def test_live_failure_command_moves_the_allocation_over_dds(tmp_path):
    from ft_formation.report.bag import scenario_trace_from_bag
    from ft_formation.report.parity import same_samples_share
    env = isolated_ros_env()
    path = _two_agent_scenario(tmp_path, [])
    out = tmp_path / 'run'
    run = subprocess.Popen(['bash', str(REPO / 'scripts/run_formation.sh'), '--scenario',
                            str(path), '--out', str(out), '--start-delay', '4'], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while True:                       # until the run script's injector answers
            accepted = _fault(env, COMMAND)
            if accepted.returncode != 2 or time.monotonic() > deadline:
                break
        refused = _fault(env, ['agent=2', 'channel=1', 'type=failure', 'value=1.5',
                               f'start={ONSET:g}'])
        log, _ = run.communicate(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
    assert accepted.returncode == 0 and accepted.stdout.startswith('accepted: '), (
        accepted.stdout + accepted.stderr)
    assert refused.returncode == 1 and refused.stdout.startswith('rejected: '), refused.stdout
    assert '[0, 1]' in refused.stdout, refused.stdout
    assert run.returncode == 0, log[-3000:]
    scenario = load_scenario(path)
    require_real_time(out, 2, int(round(DURATION / scenario.dt)) + 1)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    t, share = _share(ros)
    before = (t > 1.0) & (t < ONSET - 0.05)
    after = t > ONSET + 0.05
    closed_form = (1 + EPS - RHO) / (2 + 2 * EPS - RHO)
    assert np.nanmax(np.abs(share[before] - 0.5)) < 1e-3
    assert np.nanmax(np.abs(share[after] - closed_form)) < 1e-3, (closed_form, share[after])
    switched = t[np.flatnonzero(np.abs(share - closed_form) < 1e-3)[0]]
    assert ONSET - 1e-9 <= switched <= ONSET + 2 * scenario.dt, switched
    u_applied = ros.u[1, after, 0]
    assert np.allclose(u_applied, (1 - RHO) * ros.u_cmd[1, after, 0], atol=1e-9)
    # the live path against the scheduled one: the same fault in the file, offline
    offline = simulate(load_scenario(_two_agent_scenario(tmp_path, [
        {'agent': 2, 'channel': 1, 'type': 'failure', 'value': RHO, 'start': ONSET}])))
    t_off, share_off = _share(offline)
    assert np.allclose(t_off, t)
    window = t > 1.0
    assert np.nanmax(np.abs(share[window] - share_off[window])) < 1e-3
    assert same_samples_share(ros, offline) >= 0.97
    gap = np.abs(ros.x[1, window, :3] - offline.x[1, window, :3])
    scale = np.abs(offline.x[1, window, :3]).max()
    assert gap.max() <= 1e-3 * scale, (gap.max(), scale)     # measured 0.004 m of 65 m
