"""
The li2025 claims and their verdicts (``studies/li2025/claims.py``), and the report parts.

Checks and failing cases:

* the magnitude rule holds within a factor 2 and fails at 3, or with the other sign;
* an ordering holds only beyond the margin: equal peaks (12.3 vs 12.3) are no ordering;
* the actuators lost in scenario 1 are read from its failure entries (a scenario without
  faults has none);
* a short report of the redundant case has its verdict table and names the lost
  actuators; its ROS section gives parity "yes" for the offline run itself and "no" for
  a run with one follower 20 m off (the rule is relative: these raw errors are about
  60 m, so 5 m off, 7 %, still passes it).
"""

import dataclasses
import warnings

from ft_formation.core.engine import simulate, with_duration
from ft_formation.core.scenario import load_scenario
from ft_formation.studies import find
from ft_formation.studies.li2025.claims import claim_rows, outages, reproduced
from ft_formation.studies.li2025.report import _ros_lines, write_report
import numpy as np
import pytest


def _load(case, variant):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return load_scenario(find('li2025').scenario(case, variant))


def test_magnitude_rule():
    assert reproduced(5.9, 3.0) and reproduced(-1.0, -2.0)
    assert not reproduced(9.1, 3.0) and not reproduced(2.0, -2.0) and not reproduced(1.4, 3.0)
    assert reproduced(None, 3.0) is None and reproduced(float('nan'), 3.0) is None


def _numbers(peak_a, peak_b, count_a=1, count_b=4, dev_a=1.0, dev_b=2.0):
    def one(peak, count, dev):
        comps = ('x', 'y', 'vx', 'vy')
        return {'peak': dict.fromkeys(comps, peak), 'count': dict.fromkeys(comps, count),
                'deviation': dict.fromkeys(comps, dev)}
    return {'proposed': one(peak_a, count_a, dev_a), 'traditional': one(peak_b, count_b, dev_b),
            'no_ftc': one(-14.0, 1, 3.0)}


PEAKS = {'x': (3.0, 8.0), 'y': (-2.0, 5.0), 'vx': (2.0, 5.0), 'vy': (1.5, 4.0)}
COUNTS = {'x': (1, 4), 'y': (1, 3), 'vx': (1, 4), 'vy': (1, 3)}


def _verdict(rows, claim):
    row = next(r for r in rows if r.startswith(f'| {claim}'))
    return row.rsplit('|', 2)[1].strip()


def test_ordering_needs_more_than_rounding():
    rows = claim_rows(_numbers(3.0, 8.0), PEAKS, COUNTS, 15.0, True)
    assert _verdict(rows, '(a) peaks lower than (b) in e_x') == 'holds'
    assert _verdict(rows, '(a) fluctuates less than (b) in e_x') == 'holds'
    assert _verdict(rows, 'faults disturb (a) less than (b)') == 'holds'
    assert _verdict(rows, 'without FTC the X-velocity error reaches') == 'holds'
    rows = claim_rows(_numbers(12.3, 12.3, 1, 1, 2.0, 2.0), PEAKS, COUNTS, 15.0, True)
    assert _verdict(rows, '(a) peaks lower than (b) in e_x') == 'fails'
    assert _verdict(rows, '(a) fluctuates less than (b) in e_x') == 'fails'
    assert _verdict(rows, 'faults disturb (a) less than (b)') == 'fails'
    assert _verdict(rows, 'peak e_x of (a) is 3') == 'fails'
    # scenario 2: the stated values of (a) only
    rows = claim_rows({'proposed': _numbers(-1.0, 0)['proposed']}, PEAKS, COUNTS, 15.0, False)
    assert not any('(b)' in r for r in rows[2:])


def test_outages_are_read_from_the_failure_entries():
    lost = outages(_load('scenario1', 'proposed'))
    assert lost == [(4, 3, 5.0), (7, 2, 5.0), (8, 3, 5.0), (10, 2, 5.0)]
    assert outages(dataclasses.replace(_load('scenario1', 'proposed'), faults=[])) == []


@pytest.fixture(scope='module')
def short_case(tmp_path_factory):
    variants = {v: with_duration(_load('redundant1', v), 7.0)
                for v in ('proposed', 'traditional', 'no_ftc')}
    out = tmp_path_factory.mktemp('li2025_redundant1')
    text = write_report('redundant1', variants, out, 'ft-formation reproduce li2025',
                        progress=lambda line: None).read_text()
    return variants, text, out


def test_short_report_has_verdicts_and_the_lost_actuators(short_case):
    _, text, out = short_case
    for name in ('states.png', 'errors.png', 'space.png', 'actuators.png'):
        assert (out / name).stat().st_size > 1000 and f'({name})' in text
    assert "| realised cost, each scheme's own J" in text
    assert '## Verdicts' in text and '| faults disturb (a) less than (b) |' in text
    assert 'agent 4 channel 3 from 5 s' in text and 'the other bank takes the axis' in text
    assert "## The paper's gain: its integral cut at a horizon" in text
    # ln(67.3 m / 1 m) / 0.094: the team's slowest mode, not the homogeneous rate (10.5 s)
    assert ('Table 1 (67.3 m), the slowest mode alone needs about 44.8 s to reach the 1 m '
            'band (10.5 s at the homogeneous rate)') in text
    assert (out / 'integral_gain' / 'redundant_s1_proposed_integral_1s.yaml').exists()


def test_ros_lines_apply_the_parity_rule(short_case):
    variants, _, _ = short_case
    scenario = variants['proposed']
    off = simulate(scenario)
    moved = dataclasses.replace(off, x=off.x.copy())
    moved.x[3][np.asarray(off.t) > 5.0, 0] += 20.0
    # agent 2 used its neighbours' samples of the same tick (one period newer): 1 of 9
    newer = [dict(d) if d else d for d in off.used_stamp]
    newer[1] = {j: stamps + scenario.dt for j, stamps in newer[1].items()}
    moved = dataclasses.replace(moved, used_stamp=newer)
    timing = {'proposed': {'fell_behind': False, 'late_fraction': 0.0,
                           'worst_lateness_s': 0.002}}
    same = _ros_lines({'proposed': (scenario, off)}, {'proposed': off}, timing)
    other = _ros_lines({'proposed': (scenario, off)}, {'proposed': moved}, {})
    assert '| proposed | kept (0.0% of ticks late, worst 2.0 ms) | yes |' in '\n'.join(same)
    assert '| proposed | no timing recorded | no |' in '\n'.join(other)
    assert '| 100.00% |' in same[-2] and '| 100.00% |' not in other[-2], (same, other)
    uses = [np.isfinite(s).sum() for d in off.used_stamp if d for s in d.values()]
    share = 1 - sum(np.isfinite(s).sum() for s in off.used_stamp[1].values()) / sum(uses)
    assert other[-2].endswith(f'| {share:.2%} |'), other[-2]


def test_realised_cost_is_each_schemes_own_objective():
    """
    A UAV 1 m off in x, both x actuators at 1 (v_x = C u = 2): J = (50 + 40 * 4) T.

    Failing case: the actuator command read as the virtual input (no C) gives (50 + 40 *
    2) T instead.
    """
    from ft_formation.studies.li2025.report import realised_cost
    scenario = with_duration(_load('redundant1', 'proposed'), 1.0)
    trace = simulate(scenario)
    space = list(scenario.space.components)
    uav = next(a for a in range(scenario.n_agents)
               if scenario.agent_type(a).name == 'uav' and a != scenario.space.leader)
    error = np.zeros_like(np.asarray(trace.error))
    error[uav, :, space.index('x')] = 1.0
    u = np.zeros_like(np.asarray(trace.u_cmd))
    u[uav, :, [0, 3]] = 1.0
    fake = dataclasses.replace(trace, u_cmd=u)
    # error is derived from the states; give this trace the chosen one instead
    fake.__class__ = type('Fixed', (type(trace),), {'error': property(lambda self: error)})
    T = len(trace.t) * trace.dt
    assert realised_cost(scenario, fake) == pytest.approx((50.0 + 40.0 * 4.0) * T)
    assert abs(realised_cost(scenario, fake) - (50.0 + 40.0 * 2.0) * T) > 1.0


def test_a_live_failure_command_moves_the_allocation():
    """
    A live failure command reaches the allocator: the other bank takes the axis.

    The path of a ROS run without the transport: ``apply_command`` (the injector), its
    JSON message (``fault_injector._publish``'s layout), ``apply_fault_state`` (the
    agent's fault-state reader), ``AgentCore.set_faults``. Failing case: the same command
    on a channel the agent lacks is refused and the allocation is unchanged.
    """
    import json
    from types import SimpleNamespace
    from ft_formation.core.agent import AgentCore
    from ft_formation.core.fault_commands import apply_command
    from ft_formation.core.faults import FaultSpecError
    from ft_formation.ros.inputs import apply_fault_state
    scenario = dataclasses.replace(with_duration(_load('redundant1', 'proposed'), 1.0),
                                   faults=[])
    agent = AgentCore(scenario, 1)                     # UAV1: actuators x1 y1 z1 x2 y2 z2
    v = np.array([1.0, -2.0, 0.5])
    before = agent.allocator.allocate(v, 0.5)
    assert np.allclose(before[:3], before[3:])         # healthy: an equal split
    specs, revision = {2: []}, {2: 0}
    apply_command('agent=2 channel=1 type=failure value=0.8 start=0', specs, revision,
                  scenario.n_agents, 6)
    msg = SimpleNamespace(data=json.dumps({'sender': 'fault_injector', 'agent': 2,
                                           'revision': revision[2], 'faults': specs[2]}))
    dropped = []
    assert apply_fault_state(msg, 2, agent.set_faults, lambda *a: dropped.append(a)) == 1
    after = agent.allocator.allocate(v, 0.5)
    assert not dropped and abs(after[0]) < 0.5 * abs(before[0])
    assert abs(after[3]) > abs(before[3]) and np.allclose(after[1:3], after[4:6])
    with pytest.raises(FaultSpecError):
        apply_command('agent=2 channel=7 type=failure value=0.8', specs, revision,
                      scenario.n_agents, 6)
    assert np.allclose(agent.allocator.allocate(v, 0.5), after)
