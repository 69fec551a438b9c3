"""Tests of the formation protocol (seed 000, Eq. (7)), psi (Eq. (14)) and Eq. (15)."""

from ft_formation.core.controllers.delayed_consensus_tracker import (feasibility_residual,
                                                                     FormationController)
import numpy as np
import pytest


# seed 000, Example 1: two double integrators, x = [pE, vE, pN, vN]
A = np.kron(np.eye(2), [[0.0, 1.0], [0.0, 0.0]])
B = np.kron(np.eye(2), [[0.0], [1.0]])
K1 = np.array([[16.0204, 7.2694, 0, 0], [0, 0, 16.0204, 7.2694]])
K2 = np.array([[0.3360, 0.0699, 0, 0], [0, 0, 0.3360, 0.0699]])
PHI = np.arange(4) * np.pi / 2          # phi_i = (i - 1) pi / 2


def h_ex1(t, sign4=-1.0):
    """Return the (4, 4) formation offsets of Example 1 (sign4 = +1: the printed sign)."""
    a, b = 0.6 * t + PHI, 0.7 * t + PHI
    return np.stack([1.8 * np.sin(a), 1.08 * np.cos(a), 1.1 * np.cos(b),
                     sign4 * 0.77 * np.sin(b)], axis=1)


def hdot_ex1(t, sign4=-1.0):
    """Check: hdot_ex1."""
    a, b = 0.6 * t + PHI, 0.7 * t + PHI
    return np.stack([1.08 * np.cos(a), -0.648 * np.sin(a), -0.77 * np.sin(b),
                     sign4 * 0.539 * np.cos(b)], axis=1)


def r_ex1(t):
    """Check: r_ex1."""
    return np.array([t / 11, 1 / 11, t ** 2 / 200, t / 100])


def rdot_ex1(t):
    """Check: rdot_ex1."""
    return np.array([1 / 11, 0.0, t / 100, 1 / 100])


def test_psi_matches_closed_form_of_example_1():
    """Check: psi matches closed form of example 1."""
    ctl = FormationController(A, B, [K1], [K2])
    for t in np.linspace(0.0, 20.0, 41):
        psi = ctl.psi(h_ex1(t), hdot_ex1(t), r_ex1(t), rdot_ex1(t))
        want = np.stack([-0.648 * np.sin(0.6 * t + PHI),
                         -0.539 * np.cos(0.7 * t + PHI) + 1 / 100], axis=1)
        assert psi.shape == (4, 2)
        assert np.allclose(psi, want, atol=1e-12)
        single = ctl.psi(h_ex1(t)[2], hdot_ex1(t)[2], r_ex1(t), rdot_ex1(t))
        assert np.allclose(single, want[2])


def test_feasibility_residual_example_1():
    """Check: feasibility residual example 1."""
    times = np.linspace(0.0, 20.0, 81)
    restored = max(feasibility_residual(A, B, h_ex1(t), hdot_ex1(t), r_ex1(t), rdot_ex1(t))
                   for t in times)
    printed = max(feasibility_residual(A, B, h_ex1(t, +1.0), hdot_ex1(t, +1.0), r_ex1(t),
                                       rdot_ex1(t)) for t in times)
    assert restored < 1e-12
    # printed sign: h_i3' - h_i4 = -1.54 sin(0.7 t + phi_i), seen through an orthonormal
    # basis of span{e1, e3}: at least 1.54 / sqrt(2) at the peak
    assert printed > 1.0


def test_feasibility_residual_full_actuation_is_zero():
    """Check: feasibility residual full actuation is zero."""
    assert feasibility_residual(np.zeros((2, 2)), np.eye(2), [1, 2], [3, 4], [0, 0],
                                [0, 0]) == 0.0


def test_command_matches_hand_computation():
    """Check: command matches hand computation."""
    a2 = [[0.0, 1.0], [0.0, 0.0]]
    b2 = [[0.0], [1.0]]
    k1 = [[[9.0, 9.0]], [[2.0, 3.0]]]        # mode 0 deliberately different
    k2 = [[[9.0, 9.0]], [[0.5, 1.0]]]
    e = np.array([1.0, -1.0])
    consensus = [(1.0, np.array([1.0, 0.0]), np.array([0.0, 0.0])),
                 (2.0, np.array([1.0, 1.0]), np.array([0.0, 2.0]))]
    psi = np.array([0.25])
    f_hat = np.array([0.1])
    # -K1 e = -(2 - 3) = 1; sum = [1, 0] + 2 [1, -1] = [3, -2]; -K2 sum = -(1.5 - 2) = 0.5
    on = FormationController(a2, b2, k1, k2, compensate=True)
    off = FormationController(a2, b2, k1, k2, compensate=False)
    assert on.command(1, e, consensus, psi, f_hat) == pytest.approx([1.65])
    assert off.command(1, e, consensus, psi, f_hat) == pytest.approx([1.75])
    assert on.command(1, e, [], psi, None) == pytest.approx([1.25])


def test_command_stacked_equals_per_agent_commands():
    """Check: command stacked equals per agent commands."""
    rng = np.random.default_rng(3)
    L = np.array([[1, 0, 0, -1], [-1, 2, 0, -1], [0, -1, 1, 0], [-1, 0, 0, 1]], float)
    ctl = FormationController(A, B, [K1], [K2], compensate=True)
    xi = rng.normal(size=(4, 4))
    e = rng.normal(size=(4, 4))
    psi = rng.normal(size=(4, 2))
    f_hat = rng.normal(size=(4, 2))
    stacked = ctl.command_stacked(0, e, L @ xi, psi, f_hat)
    for i in range(4):
        cons = [(-L[i, j], xi[i], xi[j]) for j in range(4) if j != i and L[i, j] != 0]
        assert np.allclose(stacked[i], ctl.command(0, e[i], cons, psi[i], f_hat[i]))


def test_validation():
    """Check: validation."""
    with pytest.raises(ValueError, match='full column rank'):
        FormationController(A, np.ones((4, 2)), [K1], [K2])
    with pytest.raises(ValueError, match=r'K1\[mode 2\]'):
        FormationController(A, B, [K1, K1[:, :3]], [K2, K2])
    with pytest.raises(ValueError, match='modes'):
        FormationController(A, B, [K1, K1], [K2])
    with pytest.raises(ValueError, match='full column rank'):
        feasibility_residual(A, np.ones((4, 2)), np.zeros(4), np.zeros(4), np.zeros(4),
                             np.zeros(4))


def test_one_formula_for_an_agent_a_team_and_a_batch_with_a_mode_per_run():
    """
    ``command_stacked`` with a mode per run equals ``command`` agent by agent.

    Failing case: the batch's runs all taking the first run's mode differ.
    """
    from ft_formation.core.controllers.base import NeighbourSample
    from ft_formation.core.controllers.delayed_consensus_tracker import lane_disagreement
    rng = np.random.default_rng(7)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    K1 = [rng.normal(size=(1, 2)) for _ in range(3)]
    K2 = [rng.normal(size=(1, 2)) for _ in range(3)]
    ctl = FormationController(A, B, K1, K2, compensate=True)
    runs, agents, lanes = 4, 3, 5
    mode = np.array([0, 2, 1, 2])
    e = rng.normal(size=(runs, agents, 2))
    psi, f_hat = rng.normal(size=(agents, 1)), rng.normal(size=(runs, agents, 1))
    w = rng.uniform(0.0, 2.0, size=(runs, lanes))
    own, theirs = rng.normal(size=(runs, lanes, 2)), rng.normal(size=(runs, lanes, 2))
    recv = np.array([0, 0, 1, 2, 2])
    incidence = np.zeros((agents, lanes))
    incidence[recv, np.arange(lanes)] = 1.0
    dis = lane_disagreement(w, own, theirs, incidence)
    batch = ctl.command_stacked(mode, e, dis, psi[None], f_hat)
    for r in range(runs):
        for i in range(agents):
            samples = [NeighbourSample(w[r, lane], own[r, lane], theirs[r, lane], 9, 0.0)
                       for lane in range(lanes) if recv[lane] == i]
            one = ctl.command(int(mode[r]), e[r, i], samples, psi[i], f_hat[r, i])
            assert np.allclose(batch[r, i], one, rtol=0, atol=1e-12)
    same_mode = ctl.command_stacked(np.zeros(runs, dtype=int), e, dis, psi[None], f_hat)
    assert np.max(np.abs(same_mode - batch)) > 1e-3
