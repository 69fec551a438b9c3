"""
Several agents in one process (issue 12, item 1): nothing outside can tell.

``agent --ros-args -p agent_ids:=[...]`` runs one node per agent in ``/agent_<i>``; the
run script groups agents with ``--agents-per-process K``. The test runs the default
scenario with three agents per process and checks the node names on the ROS graph, the
topics, every agent's telemetry in the bag (decimated by ``--telemetry-every``) and the
parity with the offline engine.
"""

import json
import os
from pathlib import Path
import subprocess
import sys
import time

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'params' / 'default.yaml'
DURATION = 10.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _graph_names(env, seconds=6.0):
    """Return the fully qualified node names visible on the domain of ``env``."""
    code = (
        'import rclpy, time\n'
        'rclpy.init()\n'
        'n = rclpy.create_node("probe")\n'
        'names = set()\n'
        f'end = time.time() + {seconds}\n'
        'while time.time() < end:\n'
        '    rclpy.spin_once(n, timeout_sec=0.2)\n'
        '    for name, ns in n.get_node_names_and_namespaces():\n'
        '        names.add(ns.rstrip("/") + "/" + name)\n'
        'import json; print(json.dumps(sorted(names)))\n')
    proc = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_agent_ids_makes_one_node_per_agent_in_its_namespace():
    env = isolated_ros_env()
    proc = subprocess.Popen(
        [sys.executable, '-m', 'ft_formation.nodes.agent', '--ros-args', '-p',
         f'scenario:={SCENARIO}', '-p', 'agent_ids:=[2,3,5]'], env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # Until the three nodes are discovered (not a fixed sleep: on a loaded machine
        # making three agents takes seconds), at most 30 s.
        deadline = time.monotonic() + 30.0
        time.sleep(2.0)
        names = _graph_names(env)
        while not {'/agent_2/agent', '/agent_3/agent', '/agent_5/agent'} <= set(names) \
                and time.monotonic() < deadline:
            time.sleep(1.0)
            names = _graph_names(env)
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=30)
    for i in (2, 3, 5):
        assert f'/agent_{i}/agent' in names, (names, out)
    assert '/agent_1/agent' not in names
    assert proc.returncode == 0, out


@pytest.mark.parametrize('ids, text', [('[2,2]', 'appears twice'),
                                       ('[1,9]', 'agent_ids'), ('[1.5]', 'agent_ids')])
def test_bad_agent_ids_are_one_line_errors(ids, text):
    proc = subprocess.run(
        [sys.executable, '-m', 'ft_formation.nodes.agent', '--ros-args', '-p',
         f'scenario:={SCENARIO}', '-p', f'agent_ids:={ids}'], env=isolated_ros_env(),
        capture_output=True, text=True, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and text in lines[0], proc.stderr


def test_a_grouped_run_is_the_same_run(tmp_path):
    """Three agents per process, telemetry every other tick: the offline run's numbers."""
    from ft_formation.core.engine import simulate, with_duration
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import scenario_trace_from_bag
    out = tmp_path / 'grouped'
    proc = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--out', str(out), '--agents-per-process', '3',
         '--telemetry-every', '2'],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert '(3 per process)' in proc.stdout
    assert sorted(p.name for p in (out / 'logs').glob('agents_*.log')) == [
        'agents_1-3.log', 'agents_4-6.log']
    scenario = with_duration(load_scenario(SCENARIO), DURATION)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    off = simulate(scenario)
    # Telemetry of every other tick (--telemetry-every 2), exactly those ticks.
    present = np.isfinite(ros.x[:, :, 0])
    assert np.all(present[:, 1::2] == False)                      # noqa: E712
    assert present[:, ::2].mean() > 0.98, present.mean(axis=1)
    window = ros.t > 2.0
    assert_rms_parity(ros.error, off.error, window)


@pytest.mark.parametrize('option,value', [('--agents-per-process', '0'),
                                          ('--team-wait', '-1'), ('--team-wait', '1.2.3'),
                                          ('--restart-timeout', '0'),
                                          ('--restart-timeout', '2.5')])
def test_the_run_script_refuses_a_bad_split_or_wait(tmp_path, option, value):
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'run_formation.sh'),
                           option, value, '--out', str(tmp_path)],
                          env={**os.environ, **isolated_ros_env()}, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and option.lstrip('-') in proc.stderr, proc.stderr
