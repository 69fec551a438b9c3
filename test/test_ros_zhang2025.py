"""
Integration: the zhang2025 study's fixed law over ROS (not run by the seed session).

Short runs of ``scripts/run_formation.sh``: ``fixed.yaml``, the leader trajectory and the
three NN followers as nodes at 200 Hz, the printed term ``A^-1 O e'`` over the topics
(every follower subscribed to the leader and both other followers); and
``distributed_fixed_received.yaml``, the fully distributed law, whose ``P_0d''`` comes
from the velocities received over the topics (with their delay). Checks: every
agent ran and reported all its ticks; when the run kept real time (the NN agent is the
heaviest so far: four agents at 200 Hz kept it here on a fast day, 14 % of a core per
follower, and ran 76 % of their ticks late on a slow one), the followers track and the
run agrees with the offline engine (parity: same law, same links, only the transport
timing differs). A run that fell behind skips with its figures (``require_real_time``).
"""

import dataclasses
from pathlib import Path
import subprocess
import warnings

from ft_formation.launch_util import isolated_ros_env
import numpy as np
from parity import require_real_time
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / 'ft_formation/studies/zhang2025/scenarios'
DURATION = 12.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module', params=['fixed', 'distributed_fixed_received'])
def variant(request):
    return SCENARIOS / f'{request.param}.yaml'


@pytest.fixture(scope='module')
def scenario(variant):
    from ft_formation.core.scenario import load_scenario
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')                # Table 2's gain condition
        return dataclasses.replace(load_scenario(variant), duration=DURATION)


@pytest.fixture(scope='module')
def ros_run(tmp_path_factory, variant):
    out = tmp_path_factory.mktemp(f'zhang2025_{variant.stem}')
    proc = subprocess.run(
        ['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario', str(variant),
         '--duration', str(DURATION), '--out', str(out), '--start-delay', '4'],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        logs = ''.join(f'\n--- {p.name}\n' + p.read_text()[-1500:]
                       for p in sorted((out / 'logs').glob('*.log')))
        pytest.fail(f'run_formation.sh failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n'
                    f'{proc.stderr[-3000:]}{logs}')
    return out


@pytest.fixture(scope='module')
def traces(ros_run, scenario):
    from ft_formation.core.engine import simulate
    from ft_formation.report.bag import scenario_trace_from_bag
    return scenario_trace_from_bag(ros_run / 'bag', scenario), simulate(scenario)


def test_followers_track_and_match_the_engine(ros_run, traces, scenario):
    require_real_time(ros_run, 4, int(round(DURATION / scenario.dt)) + 1)
    ros, offline = traces
    t_end = int(round(DURATION / scenario.dt))
    for row in (1, 2, 3):
        e_ros = ros.error[row][t_end - 10:t_end, [0, 2, 4]]
        assert np.all(np.isfinite(e_ros))
        assert np.max(np.abs(e_ros[:, :2])) < 0.1           # X, Y tracked by 12 s
        gap = np.nanmax(np.abs(ros.x[row][:, [0, 2, 4]] - offline.x[row][:, [0, 2, 4]]))
        assert gap < 0.5, (row, gap)
