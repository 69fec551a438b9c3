"""Tests of the exact zero-order-hold agent model (seed 000, Eq. (2))."""

from ft_formation.core.plant import LinearPlant
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.integrate import solve_ivp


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
