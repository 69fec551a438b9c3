"""Integration: seed 000 Example 1 over ROS (one process per agent) against its claims."""

import dataclasses
from pathlib import Path
import subprocess

from ft_formation.launch_util import isolated_ros_env
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'params' / 'seed000_example1.yaml'
DURATION = 6.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def traces(tmp_path_factory):
    """Run Example 1 over ROS and offline for DURATION s; return both traces."""
    from ft_formation.core.engine import simulate
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import trace_from_bag
    scenario = dataclasses.replace(load_scenario(SCENARIO), duration=DURATION)
    out = tmp_path_factory.mktemp('example1')
    proc = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--out', str(out)],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    n_ticks = int(round(DURATION / scenario.dt)) + 1
    ros = trace_from_bag(out / 'bag', scenario.name, range(1, 5), 4, 2, scenario.dt, n_ticks)
    return ros, simulate(scenario)


def test_errors_converge_by_two_seconds(traces):
    """Seed 000, Fig. 1: the tracking errors converge to 0 by t = 2 s (paper's gains)."""
    ros, _ = traces
    err = np.linalg.norm(ros.error, axis=2)
    initial = np.nanmax(err[:, 0])
    after = np.nanmax(err[:, ros.t >= 2.0])
    assert initial > 10.0
    assert after < 0.01 * initial, (initial, after)


def test_example1_parity_with_offline(traces):
    """The ROS run follows the offline engine within 10 % + 0.02 (RMS error after 0.5 s)."""
    ros, off = traces
    window = ros.t > 0.5

    def rms(trace):
        return np.sqrt(np.nanmean(np.linalg.norm(trace.error[:, window], axis=2) ** 2, axis=1))
    assert np.all(np.abs(rms(ros) - rms(off)) <= 0.10 * rms(off) + 0.02), (rms(ros), rms(off))
