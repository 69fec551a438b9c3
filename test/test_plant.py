"""Tests of the exact zero-order-hold agent model (seed 000, Eq. (2))."""

from ft_formation.core.plant import expm_taylor, LinearPlant
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm


A_DI = np.array([[0.0, 1.0], [0.0, 0.0]])
B_DI = np.array([[0.0], [1.0]])


def test_zoh_matches_solve_ivp_double_integrator():
    """Check: zoh matches solve ivp double integrator."""
    u = np.array([0.8])
    w = np.array([0.3, -0.2])
    x0 = np.array([1.0, -0.5])
    plant = LinearPlant(A_DI, B_DI, x0=x0, dt=0.1)
    for _ in range(20):
        plant.step(u, w)

    def rhs(_t, x):
        """Check: rhs."""
        return A_DI @ x + B_DI @ u + w

    sol = solve_ivp(rhs, (0.0, 2.0), x0, rtol=1e-11, atol=1e-12)
    assert np.allclose(plant.x, sol.y[:, -1], atol=1e-8)
    # closed form: p = p0 + v0 t + (u + w2) t^2 / 2 + w1 t
    acc = u[0] + w[1]
    assert plant.x[1] == pytest.approx(-0.5 + acc * 2.0)
    assert plant.x[0] == pytest.approx(1.0 - 0.5 * 2.0 + 0.5 * acc * 4.0 + 0.3 * 2.0)
    assert plant.t == pytest.approx(2.0)


def test_default_c_is_identity_and_output_uses_cy():
    """Check: default c is identity and output uses cy."""
    plant = LinearPlant(A_DI, B_DI, Cy=[[1.0, 0.0]], x0=[2.0, 3.0])
    assert plant.C.shape == (2, 2) and np.allclose(plant.C, np.eye(2))
    assert np.allclose(plant.output(), [2.0])
    no_dist = LinearPlant(A_DI, B_DI, C=np.zeros((2, 1)))
    no_dist.step([0.0], [5.0])
    assert np.allclose(no_dist.x, 0.0)


@pytest.mark.parametrize('kwargs, word', [
    ({'A': np.zeros((2, 3)), 'B': B_DI}, 'A'),
    ({'A': A_DI, 'B': np.zeros((3, 1))}, 'B'),
    ({'A': A_DI, 'B': B_DI, 'C': np.zeros((3, 2))}, 'C'),
    ({'A': A_DI, 'B': B_DI, 'Cy': np.zeros((1, 3))}, 'Cy'),
    ({'A': [[0.0, np.nan], [0.0, 0.0]], 'B': B_DI}, 'A'),
    ({'A': A_DI, 'B': B_DI, 'x0': [1.0]}, 'x0'),
    ({'A': A_DI, 'B': B_DI, 'dt': 0.0}, 'dt'),
    ({'A': A_DI, 'B': [0.0, 1.0]}, 'B'),
])
def test_bad_shapes_raise_naming_the_matrix(kwargs, word):
    """Check: bad shapes raise naming the matrix."""
    with pytest.raises(ValueError, match=word):
        LinearPlant(**kwargs)


def test_step_rejects_non_finite_and_keeps_state():
    """Check: step rejects non finite and keeps state."""
    plant = LinearPlant(A_DI, B_DI, x0=[1.0, 2.0])
    before = plant.x.copy()
    with pytest.raises(ValueError, match='u_applied'):
        plant.step([np.inf])
    with pytest.raises(ValueError, match='w'):
        plant.step([0.0], [np.nan, 0.0])
    with pytest.raises(ValueError, match='u_applied'):
        plant.step([0.0, 1.0])
    assert np.array_equal(plant.x, before)
    assert plant.t == 0.0


@settings(max_examples=40, deadline=None)
@given(dt=st.floats(0.001, 0.5), u=st.floats(-5, 5), a=st.floats(-2, 2))
def test_two_half_steps_equal_one_step(dt, u, a):
    """Check: two half steps equal one step."""
    A = np.array([[0.0, 1.0], [a, -0.3]])
    full = LinearPlant(A, B_DI, x0=[0.4, -1.0], dt=dt)
    half = LinearPlant(A, B_DI, x0=[0.4, -1.0], dt=dt / 2)
    full.step([u])
    half.step([u])
    half.step([u])
    assert np.allclose(full.x, half.x, rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ Delta A(t), Eq. (2)
A_OSC = np.array([[0.0, 1.0], [-1.0, -0.5]])


def test_constant_delta_a_equals_lti_plant_with_a_plus_delta():
    """A constant Delta A gives the LTI plant of A + Delta A (to rounding)."""
    delta = np.array([[0.0, 0.3], [-0.4, 0.2]])
    tv = LinearPlant(A_OSC, B_DI, x0=[1.0, -2.0], dt=0.05, delta_A=lambda t: delta)
    lti = LinearPlant(A_OSC + delta, B_DI, x0=[1.0, -2.0], dt=0.05)
    for k in range(60):
        u, w = [np.sin(0.3 * k)], [0.1, -0.2 * k / 60]
        tv.step(u, w)
        lti.step(u, w)
    assert np.allclose(tv.x, lti.x, rtol=1e-12, atol=1e-12)
    assert tv.t == pytest.approx(3.0) and tv.t == 60 * 0.05


def test_zero_delta_a_is_the_nominal_plant():
    """Delta A = 0 reuses the nominal discrete matrices (bit-identical states)."""
    zero = LinearPlant(A_OSC, B_DI, x0=[0.5, 0.5], dt=0.02, delta_A=lambda t: np.zeros((2, 2)))
    plain = LinearPlant(A_OSC, B_DI, x0=[0.5, 0.5], dt=0.02)
    for _ in range(30):
        zero.step([0.7], [0.0, 0.1])
        plain.step([0.7], [0.0, 0.1])
    assert np.array_equal(zero.x, plain.x)


def _tv_error(dt, sampling, T=4.0):
    """Final-state error of the ZOH plant against solve_ivp for a time-varying Delta A."""
    def delta(t):
        return np.array([[0.0, 0.5 * np.cos(t)], [0.8 * np.sin(2.0 * t), 0.0]])

    u = np.array([0.4])
    w = np.array([0.1, -0.3])
    x0 = np.array([1.0, 0.5])
    plant = LinearPlant(A_OSC, B_DI, x0=x0, dt=dt, delta_A=delta, delta_A_sampling=sampling)
    for _ in range(int(round(T / dt))):
        plant.step(u, w)

    def rhs(t, x):
        return (A_OSC + delta(t)) @ x + B_DI @ u + w

    sol = solve_ivp(rhs, (0.0, T), x0, rtol=1e-12, atol=1e-12)
    return float(np.linalg.norm(plant.x - sol.y[:, -1]))


@pytest.mark.parametrize('sampling, order', [('start', 1), ('midpoint', 2)])
def test_time_varying_delta_a_against_solve_ivp(sampling, order):
    """
    Time-varying Delta A against solve_ivp (rtol 1e-12): the held-matrix error and order.

    Holding ``A + Delta A(s_k)`` over a step of ``dt`` has the local error
    ``int_0^dt Phi (Delta A(t_k + s) - Delta A(s_k)) x ds``: about
    ``dt**2 / 2 ||Delta A'|| ||x||`` for ``s_k = t_k`` and ``O(dt**3)`` at the midpoint.
    Over ``T = 4 s`` with ``||Delta A'|| <= 1.7``, ``||x||`` of order 1 and a damped
    nominal ``A`` the global error of 'start' is of order ``T dt / 2 * 1.7 = 3.4 dt``; we
    assert ``2 dt`` (measured 0.3 dt), and ``2 dt**2`` for the midpoint (measured
    0.03 dt**2), plus the orders themselves: halving ``dt`` divides the error by
    ``2**order`` within 20 % (measured 2.01 and 4.00).
    """
    dt = 0.02
    coarse, fine = _tv_error(dt, sampling), _tv_error(dt / 2, sampling)
    assert coarse < 2.0 * dt ** order
    ratio = coarse / fine
    assert 0.8 * 2 ** order < ratio < 1.2 * 2 ** order, ratio


def test_step_time_argument_overrides_the_clock():
    """step(..., t=T) reads Delta A at T; the clock still advances by dt."""
    seen = []

    def delta(t):
        seen.append(t)
        return np.zeros((2, 2))

    plant = LinearPlant(A_DI, B_DI, dt=0.1, delta_A=delta)
    plant.step([0.0])
    plant.step([0.0], t=7.5)
    plant.step([0.0])
    assert seen == [0.0, 7.5, pytest.approx(0.2)]
    assert plant.t == pytest.approx(0.3)
    mid = LinearPlant(A_DI, B_DI, dt=0.1, delta_A=delta, delta_A_sampling='midpoint')
    seen.clear()
    mid.step([0.0])
    assert seen == [pytest.approx(0.05)]
    mid.reset([1.0, 0.0])
    assert mid.t == 0.0


def test_bad_delta_a_raises_and_keeps_state():
    """A wrong-shaped or non-finite Delta A is a ValueError; the state is unchanged."""
    plant = LinearPlant(A_DI, B_DI, x0=[1.0, 2.0], delta_A=lambda t: np.zeros((3, 3)))
    with pytest.raises(ValueError, match='shape'):
        plant.step([0.0])
    assert np.array_equal(plant.x, [1.0, 2.0]) and plant.t == 0.0
    plant = LinearPlant(A_DI, B_DI, x0=[1.0, 2.0], delta_A=lambda t: [[np.nan, 0], [0, 0]])
    with pytest.raises(ValueError, match='non-finite'):
        plant.step([0.0])
    assert np.array_equal(plant.x, [1.0, 2.0])
    with pytest.raises(ValueError, match='delta_A'):
        LinearPlant(A_DI, B_DI, delta_A=np.zeros((2, 2)))
    with pytest.raises(ValueError, match='delta_A_sampling'):
        LinearPlant(A_DI, B_DI, delta_A=lambda t: np.zeros((2, 2)), delta_A_sampling='end')


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(0.0, 30.0), seed=st.integers(0, 2 ** 16))
def test_expm_taylor_matches_scipy(scale, seed):
    """expm_taylor agrees with scipy.linalg.expm to rounding."""
    M = np.random.default_rng(seed).normal(size=(7, 7)) * scale / 7
    ref = expm(M)
    assert np.allclose(expm_taylor(M), ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max())
