"""
Multi-host over DDS (issue 13, item 12): two network namespaces joined by a veth pair.

``scripts/multi_host.sh`` puts agents 1-3 with the recorder, injector, reference and
topology manager on host A and agents 4-6 on host B, each host with its own /dev/shm, so
discovery and data must cross the veth: once with multicast discovery, once through a
Fast DDS discovery server. The run must record every agent and keep parity with the
offline engine. Needs root (``ip netns``); skipped otherwise, with the reason.
"""

import json
import os
from pathlib import Path
import subprocess

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import assert_rms_parity
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'params' / 'default.yaml'
DURATION = 10.0


def _netns_available() -> bool:
    if os.geteuid() != 0:
        return False
    probe = f'ft_probe_{os.getpid()}'
    made = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True)
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True)
    return made.returncode == 0


pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not _netns_available(),
                                 reason='needs root and ip netns (network namespaces)')]


@pytest.mark.parametrize('discovery', ['multicast', 'server'])
def test_a_team_split_over_two_hosts_is_the_same_run(tmp_path, discovery):
    from ft_formation.core.engine import simulate, with_duration
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import last_diagnostics, scenario_trace_from_bag
    out = tmp_path / discovery
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'multi_host.sh'), '--discovery',
                           discovery, '--duration', str(DURATION), '--out', str(out)],
                          env=isolated_ros_env(), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    # The manager saw the whole team across the link (with a discovery server only as a
    # super client; before that it waited all of team_wait, 60 s, missing 6 of 7).
    manager = last_diagnostics(out / 'bag')['topology_manager'][1]
    assert manager['team_wait.missing'] == '0', manager
    assert 0.0 <= float(manager['team_wait.waited_s']) < 20.0, manager
    crossed = json.loads((out / 'multi_host.json').read_text())
    # Host B's three agents send 50 Hz outputs and telemetry to host A: far more than
    # discovery alone (a few kB) could explain.
    assert crossed['veth_rx_bytes'] > 500_000, crossed
    scenario = with_duration(load_scenario(SCENARIO), DURATION)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    present = np.isfinite(ros.x[:, :, 0]).mean(axis=1)
    assert np.all(present > 0.98), present                   # agents of both hosts
    links = json.loads((out / 'summary.json').read_text())['links']
    assert links['delay_ok'], links
    off = simulate(scenario)
    window = ros.t > 2.0
    assert_rms_parity(ros.error, off.error, window)


def test_the_script_refuses_bad_options():
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'multi_host.sh'), '--discovery',
                           'carrier-pigeon'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'multicast or server' in proc.stderr
