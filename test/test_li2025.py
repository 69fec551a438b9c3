"""
Study ``li2025`` (seed 002): its record, its scenarios as read, and what they show.

Checks with their failing cases: the scenario files are what ``scenarios_source.py``
writes (a hand edit fails); both fault tables are there with the stated readings; with
the literal C the proposed and the fault-blind schemes apply the same inputs (the
erratum: no fault dependence), with redundant actuators they do not; the outage bank is
commanded nothing and the healthy bank takes the axis; the UUVs stay at or below the
surface. The ROS run (marked ``ros`` and ``slow``) is the lead's to run.
"""

import dataclasses
from pathlib import Path
import subprocess

from ft_formation.core.agent import AgentCore
from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario
from ft_formation.launch_util import isolated_ros_env
from ft_formation.studies import find
from ft_formation.studies.li2025 import scenarios_source
import numpy as np
from parity import require_real_time
import pytest

REPO = Path(__file__).resolve().parents[1]
HERE = REPO / 'ft_formation/studies/li2025/scenarios'
SHORT = 7.0


def test_the_study_is_listed_with_its_doi():
    """``ft-formation studies`` finds li2025 with the paper's DOI and five cases."""
    study = find('li2025')
    assert study.paper.doi == '10.3390/jmse13050878' and study.paper.year == 2025
    assert set(study.cases) == {'scenario1', 'scenario2', 'redundant1', 'redundant2', 'weak1'}


def test_files_are_the_generated_ones():
    """Every committed file equals what the generator writes (failing case: an edit)."""
    for name in scenarios_source.VARIANTS:
        text = (HERE / f'{name}.yaml').read_text()
        assert text == scenarios_source.scenario_text(name), name
    assert scenarios_source.scenario_text('s1_proposed').replace('0.7**t', '0.7*t') != (
        HERE / 's1_proposed.yaml').read_text()


def test_both_fault_tables_with_the_stated_readings():
    """23 / 24 entries, the ambiguous ones read as written in the header."""
    s1, s2 = load_scenario(HERE / 's1_proposed.yaml'), load_scenario(HERE / 's2_proposed.yaml')
    assert len(s1.faults) == 23 and len(s2.faults) == 24
    values = {str(f['value']) for f in s1.faults}
    assert {'1/(2*t)', '1/(3*t)', '0.7**t', '0.3**t'} <= values
    assert all(f['type'] == 'failure' and f['start'] == 5.0 for f in s1.faults + s2.faults)
    header = (HERE / 's1_proposed.yaml').read_text().split('name:')[0]
    for phrase in ('1/(2t)', '0.7^t', 'CLIPPED', 'NEVER writes how P enters', 'z <= 0',
                   'DEPTHS', 'diverges'):
        assert phrase in header, phrase


def _applied(path, duration=SHORT):
    sc = load_scenario(path)
    return simulate(dataclasses.replace(sc, duration=duration))


def test_literal_C_has_no_fault_dependence_and_redundant_C_has():
    """(a) and (c) apply the same inputs with C = I; with C = [I I] they differ."""
    a, c = _applied(HERE / 's1_proposed.yaml'), _applied(HERE / 's1_no_ftc.yaml')
    assert np.nanmax(np.abs(a.u - c.u)) < 1e-6 * np.nanmax(np.abs(a.u))
    ra = _applied(HERE / 'redundant_s1_proposed.yaml')
    rc = _applied(HERE / 'redundant_s1_no_ftc.yaml')
    assert np.nanmax(np.abs(ra.u - rc.u)) > 1e-2


def test_the_outage_bank_gets_nothing_and_the_healthy_bank_the_axis():
    """UAV3's z actuator of bank 1 is out (rho = 1): after 5 s it is commanded 0."""
    trace = _applied(HERE / 'redundant_s1_proposed.yaml')
    t = trace.t
    after = t >= 5.0 + 0.02
    uav3 = 3                                   # 0-based row of agent 4
    assert np.all(trace.u_cmd[uav3, after, 2] == 0.0)
    before = (t > 1.0) & (t < 5.0)
    assert np.allclose(trace.u_cmd[uav3, before, 2], trace.u_cmd[uav3, before, 5])
    assert np.nanmax(np.abs(trace.u_cmd[uav3, after, 5])) > 0.0
    assert np.nanmax(trace.extra['alloc.slack'][1:, after]) < 1e-6   # C u = v is met
    # Failing case: with the literal C the outage axis cannot be met: the slack stage.
    literal = _applied(HERE / 's1_proposed.yaml')
    assert np.nanmax(literal.extra['alloc.slack'][uav3, after]) > 1e-3
    assert np.nanmax(literal.extra['alloc.stage'][uav3, after]) == 1.0


def test_uuvs_stay_at_or_below_the_surface():
    """Every UUV z <= 0 at every tick; the UAVs are not bounded (failing case)."""
    trace = _applied(HERE / 's1_proposed.yaml')
    assert np.all(trace.x[7:10, :, 2] <= 0.0)
    assert np.nanmax(trace.x[1:4, :, 2]) > 0.0
    assert np.any(trace.x[7:10, -1, 2] == 0.0)      # they reached it


def test_agents_report_the_allocator_on_telemetry():
    """Followers have the alloc group, the leader (allocator direct) has not."""
    sc = load_scenario(HERE / 'redundant_s1_proposed.yaml')
    leader, follower = AgentCore(sc, 0), AgentCore(sc, 1)
    assert not any(n.startswith('alloc.') for n in leader.step().telemetry_names)
    assert [n for n in follower.step().telemetry_names if n.startswith('alloc.')] == [
        'alloc.status', 'alloc.stage', 'alloc.slack', 'alloc.iterations']


@pytest.mark.ros
@pytest.mark.slow
def test_the_redundant_team_over_ros_as_offline(tmp_path):
    """
    Ten nodes through run_formation.sh: the same errors as the offline engine.

    When the run kept real time (here on a fast day: the run script's four processes at
    10-19 % of a core each; on a slow day 92.5 % of the ticks ran late and the delayed
    neighbour data destabilised the team), else it skips with its figures.
    """
    from ft_formation.core.engine import with_duration
    from ft_formation.report.bag import scenario_trace_from_bag
    from ft_formation.report.parity import same_samples_share
    path = HERE / 'redundant_s1_proposed.yaml'
    out = tmp_path / 'ros'
    proc = subprocess.run(['bash', str(REPO / 'scripts' / 'run_formation.sh'), '--scenario',
                           str(path), '--duration', str(SHORT), '--out', str(out),
                           '--start-delay', '6'], env=isolated_ros_env(),
                          capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    scenario = with_duration(load_scenario(path), SHORT)
    require_real_time(out, 10, int(round(SHORT / scenario.dt)) + 1)
    ros = scenario_trace_from_bag(out / 'bag', scenario)
    offline = simulate(scenario)
    window = ros.t > 1.0
    err_ros = np.linalg.norm(np.nan_to_num(ros.error[1:, window]), axis=2)
    err_off = np.linalg.norm(np.nan_to_num(offline.error[1:, window]), axis=2)
    assert np.all(np.abs(err_ros.mean(axis=1) - err_off.mean(axis=1))
                  <= 0.10 * err_off.mean(axis=1) + 0.05)
    assert 'alloc.slack' in ros.extra
    # the samples the agents used are the engine's (before agents held samples of a
    # tick they had not run yet, 13 % were one period newer: 87 %)
    assert same_samples_share(ros, offline) >= 0.97
