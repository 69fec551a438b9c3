"""
Integration: seed 000's Example 3 over ROS (one process per agent) against the engine.

Example 3 is the one of the three that has everything the other two have (switching
modes, failure-distribution faults) and more agents; Examples 1 and 2 run the same
nodes on other numbers, so over ROS they only cost suite time (about 60 s here). Their
claims are checked offline (``test_examples_offline.py``: Example 1 converges within
2 s, Example 2 to the formation) and in their reports.
"""

import dataclasses
from pathlib import Path
import subprocess

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'

REPO = Path(__file__).resolve().parents[1]
#: Example and the shortened duration (s) its ROS run gets in the suite.
EXAMPLES = {3: 8.0}

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _run(example: int, tmp_path_factory):
    """Run one example over ROS and offline; return (scenario, ros trace, offline trace)."""
    from ft_formation.core.engine import simulate
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import trace_from_bag
    path = YU2024 / f'example{example}.yaml'
    scenario = dataclasses.replace(load_scenario(path), duration=EXAMPLES[example])
    out = tmp_path_factory.mktemp(f'example{example}')
    proc = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(path),
         '--duration', str(scenario.duration), '--out', str(out)],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    n_ticks = int(round(scenario.duration / scenario.dt)) + 1
    ros = trace_from_bag(out / 'bag', scenario.name, range(1, scenario.n_agents + 1),
                         scenario.model.n, scenario.model.q, scenario.dt, n_ticks)
    return scenario, ros, simulate(scenario)


@pytest.fixture(scope='module', params=sorted(EXAMPLES))
def example(request, tmp_path_factory):
    """Yield (number, scenario, ros trace, offline trace) of each example."""
    return (request.param,) + _run(request.param, tmp_path_factory)


def test_ros_run_follows_the_offline_engine(example):
    """Per-agent RMS error after 0.5 s within 10 % + 0.02 of the offline engine's."""
    _, _, ros, off = example
    window = ros.t > 0.5
    assert np.all(np.isfinite(ros.x[:, window, 0]))
    assert_rms_parity(ros.error, off.error, window)


def test_switching_and_faults_reach_the_agents(example):
    """The modes switch and the failure-distribution faults act, as offline."""
    _, _, ros, off = example
    assert len(np.unique(ros.mode[ros.mode > 0])) >= 2
    applied = np.nanmax(np.abs(ros.f_true))
    assert applied > 0.01
    # Switches are announced ahead (topology_manager announce_lead), so every agent
    # changes mode at the same tick as in the engine.
    assert np.array_equal(ros.mode, off.mode), np.mean(ros.mode == off.mode)
