"""
The whole team's linear closed loop (``studies/li2025/team_spectrum.py``).

Checks and failing cases:

* the matrix exponential of the follower matrix reproduces the engine's fault-free run
  (x and y of every follower at 2, 5 and 10 s within 0.15 m of errors of ~60 m); with
  the USV's attitude read as its own (difference left out, the other reading of the
  pairing) it does not;
* with every cross-type edge at weight 1 the team has the slow common mode -0.094 +-
  0.277j that the homogeneous gain check (-0.399) does not see; the weak-coupling
  reading (0.1) moves it below -0.35;
* the report says so for the first and not for the second.
"""

import dataclasses
import warnings

from ft_formation.core.engine import simulate, with_duration
from ft_formation.core.scenario import load_scenario
from ft_formation.studies import find
from ft_formation.studies.li2025.report import _spectrum_lines
from ft_formation.studies.li2025.team_spectrum import follower_matrix, slowest_poles
import numpy as np
import pytest
import scipy.linalg


def _load(case):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return load_scenario(find('li2025').scenario(case, 'proposed'))


def _leader_relative(scenario, X, k, blocks):
    space = list(scenario.space.components)
    lead = scenario.space.leader
    return np.concatenate([X[a, k, [space.index(c) for c in comps]]
                           - X[lead, k, [space.index(c) for c in comps]]
                           for a, comps, _ in blocks])


def _worst_gap(scenario, M, blocks, trace):
    X = np.asarray(trace.formation_x)
    xi0 = _leader_relative(scenario, X, 0, blocks)
    planar = [off + comps.index(c) for _, comps, off in blocks for c in ('x', 'y')]
    gaps = []
    for T in (2.0, 5.0, 10.0):
        k = int(round(T / trace.dt))
        model = scipy.linalg.expm(M * T) @ xi0
        gaps.append(np.max(np.abs(model[planar]
                                  - _leader_relative(scenario, X, k, blocks)[planar])))
    return max(gaps)


@pytest.fixture(scope='module')
def fault_free():
    scenario = dataclasses.replace(with_duration(_load('redundant1'), 10.0), faults=[])
    return scenario, simulate(scenario)


def test_the_matrix_is_the_engines_team(fault_free):
    scenario, trace = fault_free
    M, blocks = follower_matrix(scenario)
    assert _worst_gap(scenario, M, blocks, trace) < 0.15
    # The other pairing reading (a USV neighbour's missing attitude left out): not ours.
    other = dataclasses.replace(scenario, types=tuple(
        dataclasses.replace(t, controller=dataclasses.replace(t.controller, unshared_zero=()))
        if hasattr(t.controller, 'unshared_zero') else t for t in scenario.types))
    M2, _ = follower_matrix(other)
    assert _worst_gap(scenario, M2, blocks, trace) > 1.0


def test_the_slow_common_mode_and_the_weak_reading():
    strong = slowest_poles(_load('redundant1'))[0]
    assert strong.real == pytest.approx(-0.094, abs=2e-3)
    assert strong.imag == pytest.approx(0.277, abs=2e-3)
    weak = slowest_poles(_load('weak1'))[0]
    assert weak.real < -0.35

    def lines(case):
        scenario = _load(case)
        return '\n'.join(_spectrum_lines(scenario, simulate(with_duration(scenario, 0.05))))

    assert 'does not see the coupling' in lines('redundant1')
    assert 'does not see' not in lines('weak1')


#: notes_002 Sec. 5.2, signs restored: the followers' Laplacian (UAV1-3, USV1-3, UUV1-3).
NOTES_LAPLACIAN = np.array([
    [3, -1, -1, -1, 0, 0, 0, 0, 0], [-1, 3, -1, 0, -1, 0, 0, 0, 0],
    [-1, -1, 3, 0, 0, -1, 0, 0, 0], [-1, 0, 0, 4, -1, -1, -1, 0, 0],
    [0, -1, 0, -1, 4, -1, 0, -1, 0], [0, 0, -1, -1, -1, 4, 0, 0, -1],
    [0, 0, 0, -1, 0, 0, 3, -1, -1], [0, 0, 0, 0, -1, 0, -1, 3, -1],
    [0, 0, 0, 0, 0, -1, -1, -1, 3]], dtype=float)
#: notes_002 Sec. 6.4 (Table 1), in the scenario's component order.
TABLE_1 = {
    1: [5, 5, 5, 5, 5, 5], 2: [10, 15, 18, 10, 15, 25], 3: [50, 20, 15, 20, 25, 35],
    4: [27, 19, 50, 29, 20, 20], 5: [50, 55, 25, 20], 6: [20, 50, 35, 15],
    7: [10, 20, 15, 25], 8: [30, 45, 60, 25, 10, 10], 9: [50, 10, 20, 20, 10, 10],
    10: [20, 25, 35, 15, 35, 10]}


def test_the_graph_and_the_initial_values_are_the_notes():
    """
    The scenario's graph is the notes' Laplacian with the pinning L_l, Table 1 the states.

    Reading checked here too: the UUV z values are depths (negated); the attitude entries
    start at 0. Failing case: the weak-coupling case's graph is not the notes' Laplacian.
    """
    scenario = _load('redundant1')
    followers = list(range(1, 10))
    A = np.array(scenario.graphs[0].adjacency, dtype=float)
    lap = np.diag(A[followers][:, followers].sum(axis=1)) - A[followers][:, followers]
    assert np.array_equal(lap, NOTES_LAPLACIAN)
    assert np.array_equal(A[followers, 0], [1, 0, 0, 1, 0, 0, 1, 0, 0])
    eigs = np.sort(np.linalg.eigvalsh(lap + np.diag(A[followers, 0])))
    assert np.allclose(eigs, [0.2679, 1.2679, 3, 3.2679, 3.7321, 4, 4.7321, 6, 6.7321],
                       atol=1e-4)
    for agent, values in TABLE_1.items():
        x0 = np.asarray(scenario.x0[agent - 1], dtype=float)
        expect = list(values)
        if agent >= 8:
            expect[2] = -expect[2]
        assert np.array_equal(x0[:len(values)], expect), agent
        assert not np.any(x0[len(values):])
    weak = np.array(_load('weak1').graphs[0].adjacency)
    assert not np.array_equal(weak, A)
