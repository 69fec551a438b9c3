"""
Seed 000's three examples run offline, asserting the paper's claims where checkable.

Each example file (``params/seed000_example{1,2,3}.yaml``) runs once through
``ft_formation.core.engine.simulate`` (module-scoped fixtures); the tests then read the
trace. ``e_i = x_i - h_i - r`` is the tracking error of seed 000, Definition 1.

Claims (notes_000 Sec. 7) and what is asserted:

* Ex 1: errors converge to 0 within 2 s and the 10-12 s disturbance is quickly
  suppressed: every agent's ``||e_i(t)|| < 1 % ||e_i(0)||`` on ``[2, 10)`` s and again on
  ``[14, 20]`` s (measured: 9e-4 at 2 s, 2e-4 at 14 s, floor 1e-5).
* Ex 2 (no horizon, no numbers in the paper): the errors converge to zero, i.e. the
  agents reach the time-varying formation ``x_i = h_i + r`` under faults and switching:
  ``||e_i|| < 1 % ||e_i(0)||`` from 8 s on and a residual below 5 mm over the last 5 s
  (measured: 0.3 % at 8 s, floor about 1.5 mm from holding psi_i over the 10 ms period).
* Ex 3: the formation centre ``mean_i(x_i - h_i)`` converges to ``r(t)`` within 8 s and
  the hexagon is kept. See the Ex 3 tests for the tolerances and for the part of the
  claim the printed uncertainty makes impossible.
"""

import copy
from pathlib import Path
import time

from ft_formation.core.agent import AgentCore
from ft_formation.core.engine import simulate
from ft_formation.core.scenario import load_scenario, scenario_from_dict
import numpy as np
import pytest
import yaml

YU2024 = Path(__file__).resolve().parents[1] / 'ft_formation/studies/yu2024/scenarios'

PARAMS = Path(__file__).resolve().parents[1] / 'params'
#: Whole-file budget (s) of the offline runs; each run is also printed (pytest -s).
RUN_BUDGET = 60.0
WALL: dict = {}


def _run(scenario, label):
    started = time.perf_counter()
    trace = simulate(scenario)
    WALL[label] = time.perf_counter() - started
    print(f'\n{label}: {scenario.duration:g} s simulated in {WALL[label]:.2f} s wall')
    return trace


def _between(trace, lo, hi):
    """Return the tick mask ``lo <= t < hi``."""
    return (trace.t >= lo - 1e-9) & (trace.t < hi - 1e-9)


def _relative_errors(trace):
    """Return ``||e_i(t)|| / ||e_i(0)||``, shape ``(N, K)``."""
    norms = np.linalg.norm(trace.error, axis=2)
    return norms / norms[:, :1]


# ------------------------------------------------------------------ runs (once each)
@pytest.fixture(scope='module')
def ex1():
    """Run Example 1 (20 s at 100 Hz)."""
    return _run(load_scenario(YU2024 / 'example1.yaml'), 'example1')


@pytest.fixture(scope='module')
def ex2():
    """Run Example 2 (20 s at 100 Hz)."""
    return _run(load_scenario(YU2024 / 'example2.yaml'), 'example2')


@pytest.fixture(scope='module')
def sc3():
    """Load Example 3."""
    return load_scenario(YU2024 / 'example3.yaml')


@pytest.fixture(scope='module')
def ex3(sc3):
    """Run Example 3 as printed (30 s at 50 Hz, with Delta A(t))."""
    return _run(sc3, 'example3')


@pytest.fixture(scope='module')
def ex3_nominal():
    """Run Example 3 without the simulated Delta A (everything else as printed)."""
    path = YU2024 / 'example3.yaml'
    data = yaml.safe_load(path.read_text(encoding='utf-8'))
    data = copy.deepcopy(data)
    del data['agents']['model']['delta_A']
    return _run(scenario_from_dict(data, str(path)), 'example3_without_delta_A')


# ------------------------------------------------------------------ Example 1
def test_example1_converges_within_2s_and_after_the_disturbance(ex1):
    """Ex 1: every error below 1 % of its initial norm on [2, 10) s and on [14, 20] s."""
    rel = _relative_errors(ex1)
    before = _between(ex1, 2.0, 10.0)
    after = ex1.t >= 14.0 - 1e-9
    assert rel[:, before].max() < 0.01, rel[:, before].max()
    assert rel[:, after].max() < 0.01, rel[:, after].max()
    # the disturbance is real: it lifts the errors well above the threshold meanwhile
    assert rel[:, _between(ex1, 10.0, 12.0)].max() > 0.05


# ------------------------------------------------------------------ Example 2
def test_example2_converges_to_the_formation(ex2):
    """Ex 2: x_i -> h_i + r under faults and switching (errors to 0 up to the ZOH floor)."""
    rel = _relative_errors(ex2)
    late = ex2.t >= 8.0 - 1e-9
    assert rel[:, late].max() < 0.01, rel[:, late].max()
    last = ex2.t >= ex2.t[-1] - 5.0
    assert np.linalg.norm(ex2.error, axis=2)[:, last].max() < 5e-3
    # the run really had faults and switching
    assert len(ex2.switches) > 2
    assert np.abs(ex2.f_true).max() > 0.01


# ------------------------------------------------------------------ Example 3
def _centre_error(trace):
    """Return ``||mean_i(x_i - h_i) - r||`` per tick (all six components)."""
    centre = (trace.x - trace.h).mean(axis=0)
    return np.linalg.norm(centre - trace.r, axis=1)


def _forced_centre_bound(scenario):
    """
    Bound the steady centre error forced by the printed Delta A(t) acting on r(t).

    The six offsets sum to zero over the hexagon, so the centre obeys the agent model
    with ``Delta A(t) r(t)`` as input: ``0.2 sin t`` in the east acceleration
    (``Delta A(2,6) r_6``), ``0.2 cos t`` and ``0.2 sin t`` in the north and vertical
    position rows (``Delta A(3,4) r_4``, ``Delta A(5,6) r_6``; unmatched, no input can
    cancel them). Per axis the amplitude of the response at 1 rad/s of the closed loop
    ``A - rho B K1`` is taken at its worst over the three modes' gains and
    ``rho in {rho_min, 0.9}``; the bound is the norm over the three axes. The consensus
    gains (about 1 % of ``K1``) and the delay are neglected.
    """
    axes = ((0, [0.0, 0.2]), (2, [0.2, 0.0]), (4, [0.2, 0.0]))
    worst = []
    for row, dist in axes:
        amp = 0.0
        for K1 in scenario.controller.K1:
            a, b = K1[row // 2, row], K1[row // 2, row + 1]
            for rho in (0.65, 0.9):
                acl = np.array([[0.0, 1.0], [-rho * a, -rho * b]])
                resp = np.linalg.solve(1j * np.eye(2) - acl, np.array(dist, dtype=complex))
                amp = max(amp, float(np.linalg.norm(resp)))
        worst.append(amp)
    return float(np.linalg.norm(worst))


def test_agent_core_simulates_delta_A(sc3):
    """The agents' plants carry the scenario's Delta A(t) (core/agent.py passes it)."""
    core = AgentCore(sc3, 0)
    assert core.plant.delta_A is sc3.model.delta_A, (
        'core/agent.py must build LinearPlant(..., delta_A=model.delta_A)')


def test_example3_gains_and_uncertainty_report(sc3):
    """Ex 3: the printed gains pass check_gains on our graphs; the bound is violated."""
    assert sc3.controller.gains_source == 'scenario'
    assert sc3.controller.check['worst'] < -0.3
    rep = sc3.uncertainty_report
    assert rep['within_bound'] is False
    assert rep['max_F_norm'] == pytest.approx(4 * np.sqrt(2), rel=1e-4)
    assert rep['design_bound_norm'] == pytest.approx(0.25)


def test_example3_centre_converges_within_8s(sc3, ex3):
    """
    Ex 3: from 8 s the centre stays within the band forced by the printed Delta A.

    Tolerance: 2 % of ``||r(t)||`` cannot be met with the printed uncertainty (the
    forced centre error is about 0.25 m while ``||r(8)|| = 2.5 m``). The printed
    ``Delta A(t) r(t)`` keeps the centre error oscillating at up to
    :func:`_forced_centre_bound` (0.44 m, 9 % of the hexagon radius 5 m), so the claim
    checked is: the initial transient (11 m) has died out into that band by 8 s, and the
    centre returns into it after the 10-12 s pulses (by 18 s; measured 16.1 s).
    Measured: max 0.29 m on [8, 10) s and 0.43 m on [18, 30] s.
    """
    bound = _forced_centre_bound(sc3)
    assert 0.3 < bound < 0.6
    err = _centre_error(ex3)
    assert err[0] > 10 * bound                      # a real initial transient
    assert err[_between(ex3, 8.0, 10.0)].max() < bound
    assert err[ex3.t >= 18.0 - 1e-9].max() < bound
    assert err[_between(ex3, 10.0, 18.0)].max() > bound   # the pulses are felt


def _hexagon_mismatch(trace, t_from):
    """Return the largest ``| |p_i - p_j| - |h_i - h_j| |`` (E-N) outside 10-18 s."""
    sel = (trace.t >= t_from - 1e-9) & ~_between(trace, 10.0, 18.0)
    pos = trace.x[:, sel][:, :, [0, 2]]
    off = trace.h[:, sel][:, :, [0, 2]]
    dx = np.linalg.norm(pos[:, None] - pos[None, :], axis=3)
    dh = np.linalg.norm(off[:, None] - off[None, :], axis=3)
    return float(np.abs(dx - dh).max())


def test_example3_hexagon_without_delta_A(ex3_nominal):
    """
    Ex 3 without the simulated Delta A: the E-N pattern matches h from 8 s on.

    The pairwise E-N distances of the agents equal those of the offsets (a regular
    hexagon of radius 5 m, side 5 m) within 2 % of the side, outside the 10-18 s
    disturbance and recovery window. Measured: 0.05 m at 8 s, below 0.02 m from 18 s.
    """
    assert _hexagon_mismatch(ex3_nominal, 8.0) < 0.1


@pytest.mark.xfail(strict=True, reason='the printed Delta A(t) (amplitude 1, 5.7 times '
                   'the design bound E F G_a) forces 2-4 m errors on every agent: '
                   'Delta A(3,4) h_i4 = -2 cos t sin(0.4t + phi_i) in the north position '
                   'row cannot be cancelled by any input')
def test_example3_hexagon_with_printed_delta_A(ex3):
    """Ex 3 as printed: the paper's 'regular hexagon' within 2 % of the side (fails)."""
    assert _hexagon_mismatch(ex3, 8.0) < 0.1


def test_example3_printed_delta_A_distortion_is_bounded(ex3):
    """Ex 3 as printed: the hexagon is distorted by metres, not lost (measured 3.9 m)."""
    mismatch = _hexagon_mismatch(ex3, 8.0)
    assert 1.0 < mismatch < 5.0
    assert len(ex3.switches) > 2


# ------------------------------------------------------------------ cost
def test_run_times(ex1, ex2, ex3, ex3_nominal):
    """Every run was timed; together they stay within the file's budget."""
    print('\nwall times (s): ' + ', '.join(f'{k} {v:.2f}' for k, v in WALL.items()))
    assert set(WALL) >= {'example1', 'example2', 'example3', 'example3_without_delta_A'}
    assert sum(WALL.values()) < RUN_BUDGET


def test_links_exist_for_possible_in_neighbours_only():
    """An agent owns a link per agent that sends to it in some mode, no other."""
    from ft_formation.core.agent import AgentCore
    scenario = load_scenario(YU2024 / 'example3.yaml')
    for i in range(scenario.n_agents):
        agent = AgentCore(scenario, i)
        union = {j for g in scenario.graphs for j, _ in g.in_neighbours(i)}
        assert set(agent.links) == union == set(agent.possible_in_neighbours())
        assert i not in union
