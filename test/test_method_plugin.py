"""
A method is one module: a controller registered from a test file runs offline and over ROS.

``test/plugins/damped_consensus.py`` is not part of the package. It is imported through
``FT_FORMATION_PLUGINS`` by every process (the offline CLI, each ROS node started by
``scripts/run_formation.sh``), and nothing in ``ft_formation/`` names it. Its law records
its own ``coupling`` (0.6 here) in the telemetry, so the bag tells which law ran.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
PLUGIN = REPO / 'test' / 'plugins' / 'damped_consensus.py'
COUPLING = 0.6
DURATION = 10.0


def _scenario(tmp_path: Path) -> Path:
    data = yaml.safe_load((REPO / 'params' / 'default.yaml').read_text())
    data['name'] = 'plugin_run'
    data['duration'] = DURATION
    data['controller'] = {'type': 'damped_consensus', 'coupling': COUPLING}
    path = tmp_path / 'plugin.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def _cli(args, env):
    return subprocess.run([sys.executable, '-m', 'ft_formation.cli', *args], env=env,
                          capture_output=True, text=True, timeout=120, cwd=REPO)


def _env(plugins=None, base=None):
    env = dict(base if base is not None else os.environ)
    env['PYTHONPATH'] = f'{REPO}{os.pathsep}{env.get("PYTHONPATH", "")}'
    env.pop('FT_FORMATION_PLUGINS', None)
    if plugins is not None:
        env['FT_FORMATION_PLUGINS'] = plugins
    return env


def test_without_the_plugin_the_name_is_unknown(tmp_path):
    proc = _cli(['check', str(_scenario(tmp_path))], _env())
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "controller.type: unknown controller 'damped_consensus'" in lines[0]


def test_a_plugin_that_cannot_be_imported_is_one_line(tmp_path):
    proc = _cli(['check', str(_scenario(tmp_path))], _env(str(tmp_path / 'missing.py')))
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert 'FT_FORMATION_PLUGINS' in lines[0] and 'missing.py' in lines[0]


def test_the_plugin_runs_offline(tmp_path):
    out = tmp_path / 'offline'
    proc = _cli(['simulate', str(_scenario(tmp_path)), '--out', str(out)], _env(str(PLUGIN)))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['headline']['formation_rms'] < 0.05
    # The package's own tracker on the same scenario gives other numbers: it really is
    # the plugin's law that ran.
    data = yaml.safe_load(_scenario(tmp_path).read_text())
    data['controller'] = {'type': 'delayed_consensus_tracker'}
    own = tmp_path / 'own.yaml'
    own.write_text(yaml.safe_dump(data))
    proc = _cli(['simulate', str(own), '--out', str(tmp_path / 'own')], _env())
    assert proc.returncode == 0, proc.stderr
    other = json.loads((tmp_path / 'own' / 'summary.json').read_text())
    assert other['headline']['formation_rms'] != summary['headline']['formation_rms']


@pytest.mark.ros
@pytest.mark.slow
def test_the_plugin_runs_over_ros_as_offline(tmp_path):
    from ft_formation.core.engine import simulate
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import trace_from_bag
    path = _scenario(tmp_path)
    out = tmp_path / 'ros'
    env = _env(str(PLUGIN), base=isolated_ros_env())
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario',
                           str(path), '--duration', str(DURATION), '--out', str(out),
                           '--start-delay', '4'], env=env, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    os.environ['FT_FORMATION_PLUGINS'] = str(PLUGIN)
    try:
        scenario = load_scenario(path)
    finally:
        del os.environ['FT_FORMATION_PLUGINS']
    n_ticks = int(round(DURATION / scenario.dt)) + 1
    ros = trace_from_bag(out / 'bag', scenario.name, range(1, scenario.n_agents + 1),
                         scenario.model.n, scenario.model.q, scenario.dt, n_ticks)
    recorded = np.isfinite(ros.coupling)
    assert recorded.mean() > 0.95
    assert np.all(ros.coupling[recorded] == COUPLING)   # the plugin's law, in every agent
    off = simulate(scenario)
    window = ros.t > 2.0
    assert_rms_parity(ros.error, off.error, window)
    timing = json.loads((out / 'summary.json').read_text())['timing']
    assert set(timing['per_agent']) == {str(i) for i in range(1, 7)}
    assert timing['fell_behind'] == (timing['late_fraction'] > 0.01)
    # An agent's timing comes with its diagnostics, once a second: its last report may
    # precede its last tick by up to a second (a CI run: 477 of 501 ticks). An agent that
    # stopped earlier than that, or counted ticks twice, fails.
    per_second = int(round(1.0 / scenario.dt))
    assert all(n_ticks - per_second - 1 <= a['ticks'] <= n_ticks
               for a in timing['per_agent'].values()), timing['per_agent']


@pytest.mark.ros
@pytest.mark.slow
def test_a_run_that_falls_behind_says_so(tmp_path):
    """50 ms of work per 20 ms period: the headline says the run fell behind (issue 12)."""
    data = yaml.safe_load((REPO / 'params' / 'default.yaml').read_text())
    data.update(name='slow_run', duration=3.0)
    data['controller'] = {'type': 'slow_tracker'}
    path = tmp_path / 'slow.yaml'
    path.write_text(yaml.safe_dump(data))
    env = _env(str(REPO / 'test' / 'plugins' / 'slow_tracker.py'), base=isolated_ros_env())
    out = tmp_path / 'ros'
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario',
                           str(path), '--out', str(out), '--start-delay', '4'], env=env,
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    timing = json.loads((out / 'summary.json').read_text())['timing']
    assert timing['fell_behind'] is True and timing['late_fraction'] > 0.5, timing
    assert timing['worst_lateness_s'] > 0.5 and len(timing['per_agent']) == 6
    assert 'real time: FELL BEHIND' in proc.stdout
