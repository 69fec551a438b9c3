"""Tests of the observer slot: extended-state Kalman observer, pass-through, registry."""

from ft_formation.core.controllers.delayed_consensus_tracker import FormationController
from ft_formation.core.errors import GainError
from ft_formation.core.observer import (
    ExtendedStateObserver, make_observer, Observer, observer_kinds, PassThroughObserver,
    register_observer,
)
from ft_formation.core.plant import LinearPlant
import numpy as np
import pytest


A_DI = np.array([[0.0, 1.0], [0.0, 0.0]])
B_DI = np.array([[0.0], [1.0]])
DT = 0.02


def test_eso_estimates_constant_bias():
    """Check: eso estimates constant bias."""
    plant = LinearPlant(A_DI, B_DI, x0=[1.0, -0.5], dt=DT)
    obs = ExtendedStateObserver(A_DI, B_DI, np.eye(2), DT)
    obs.reset([0.0, 0.0])          # wrong initial state on purpose
    assert obs.report['spectral_radius'] < 1.0 and obs.report['observable']
    bias = 0.7
    for k in range(int(round(3.0 / DT))):
        u_cmd = np.array([np.sin(0.5 * k * DT)])
        plant.step(u_cmd + bias)             # u_applied = u_cmd + f
        obs.update(u_cmd, plant.output())    # after the step, with the command sent
    assert abs(obs.f_hat[0] - bias) < 0.02
    assert np.allclose(obs.x_hat, plant.x, atol=1e-3)
    assert isinstance(obs, Observer)


def test_eso_position_only_measurement_is_detectable():
    """Check: eso position only measurement is detectable."""
    obs = ExtendedStateObserver(A_DI, B_DI, [[1.0, 0.0]], DT)
    assert obs.report['observable']
    plant = LinearPlant(A_DI, B_DI, Cy=[[1.0, 0.0]], dt=DT)
    for _ in range(int(round(6.0 / DT))):
        plant.step([0.0 + 0.4])
        obs.update([0.0], plant.output())
    assert abs(obs.f_hat[0] - 0.4) < 0.02


def _tracking_rms(compensate, rho=0.5, t_end=15.0):
    """Return the RMS position tracking error on [5 s, t_end] under loss of effectiveness."""
    ctl = FormationController(A_DI, B_DI, [[[4.0, 2.8]]], [[[0.0, 0.0]]],
                              compensate=compensate)
    plant = LinearPlant(A_DI, B_DI, x0=[1.0, 0.0], dt=DT)
    obs = ExtendedStateObserver(A_DI, B_DI, np.eye(2), DT)
    obs.reset(plant.x)
    t = 0.0
    errs = []
    for _ in range(int(round(t_end / DT))):
        r = np.array([np.sin(t), np.cos(t)])
        rdot = np.array([np.cos(t), -np.sin(t)])
        psi = ctl.psi(np.zeros(2), np.zeros(2), r, rdot)
        u_cmd = ctl.command(0, obs.x_hat - r, [], psi, obs.f_hat)
        plant.step(rho * u_cmd)
        t += DT
        obs.update(u_cmd, plant.output())
        if t >= 5.0:
            errs.append(plant.x[0] - np.sin(t))
    return float(np.sqrt(np.mean(np.square(errs))))


def test_eso_compensation_reduces_tracking_error_under_loss_of_effectiveness():
    # Without compensation: e'' = -0.5 K1 e + 0.5 sin t, steady amplitude
    # 0.5 / |1 + 1.4 j| = 0.29, RMS 0.205. With compensation f_hat ~ -0.5 u_cmd restores
    # the nominal loop; measured RMS ~0.005 (40x smaller).
    """Check: eso compensation reduces tracking error under loss of effectiveness."""
    rms_off = _tracking_rms(False)
    rms_on = _tracking_rms(True)
    assert rms_off == pytest.approx(0.205, abs=0.02)
    assert rms_on < 0.05 * rms_off


def test_check_rejects_velocity_only_measurement():
    # With y = velocity, the position p is unobservable and its mode is the marginal
    # eigenvalue 1 of Phi_aug: the position error of the estimate never decays, so the
    # pair is undetectable (PBH: (Phi - I) e_p = 0 and H e_p = 0).
    """Check: check rejects velocity only measurement."""
    with pytest.raises(GainError, match='not detectable'):
        ExtendedStateObserver(A_DI, B_DI, [[0.0, 1.0]], DT)


def test_check_rejects_indistinguishable_faults():
    # Two actuators acting through the same column: f1 and f2 enter only as f1 + f2, so
    # f1 - f2 is a marginal (random-walk) direction that no measurement ever sees.
    """Check: check rejects indistinguishable faults."""
    B2 = np.array([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(GainError, match='eigenvalue'):
        ExtendedStateObserver(A_DI, B2, np.eye(2), DT)


def test_bad_noise_and_shapes():
    """Check: bad noise and shapes."""
    with pytest.raises(ValueError, match='fault_noise'):
        ExtendedStateObserver(A_DI, B_DI, np.eye(2), DT, fault_noise=0.0)
    with pytest.raises(ValueError, match='Cy'):
        ExtendedStateObserver(A_DI, B_DI, np.eye(3), DT)


def test_pass_through():
    """Check: pass through."""
    obs = PassThroughObserver(A_DI, B_DI, np.eye(2), DT)
    obs.update([1.0], [0.3, -0.2])
    assert np.allclose(obs.x_hat, [0.3, -0.2]) and np.allclose(obs.f_hat, [0.0])
    obs.reset([1.0, 2.0])
    assert np.allclose(obs.x_hat, [1.0, 2.0])
    with pytest.raises(GainError, match='rank'):
        PassThroughObserver(A_DI, B_DI, [[1.0, 0.0]], DT)


def test_make_observer_registry():
    """Check: make observer registry."""
    assert {'eso', 'none'} <= set(observer_kinds())
    obs = make_observer('eso', A_DI, B_DI, np.eye(2), DT, fault_noise=5.0)
    assert obs.name == 'eso' and obs.fault_noise == 5.0
    assert make_observer('none', A_DI, B_DI, np.eye(2), DT).name == 'none'
    with pytest.raises(ValueError, match="unknown observer kind 'no_such_kind'.*eso.*none"):
        make_observer('no_such_kind', A_DI, B_DI, np.eye(2), DT)
    with pytest.raises(ValueError, match="'gain'"):
        make_observer('eso', A_DI, B_DI, np.eye(2), DT, gain=3.0)


def test_register_observer_plugs_in_new_kind():
    """Check: register observer plugs in new kind."""
    def factory(A, B, Cy, dt, scale=1.0):
        """Check: factory."""
        obs = PassThroughObserver(A, B, Cy, dt)
        obs.name = 'test_scaled'
        return obs

    register_observer('test_scaled', factory, replace=True)
    assert make_observer('test_scaled', A_DI, B_DI, np.eye(2), DT, scale=2.0).name == \
        'test_scaled'
    with pytest.raises(ValueError, match='already registered'):
        register_observer('test_scaled', factory)
    with pytest.raises(ValueError, match="'other'"):
        make_observer('test_scaled', A_DI, B_DI, np.eye(2), DT, other=1)


def test_the_stacked_update_is_filterpys_on_every_row():
    """
    ``update_stacked`` on (runs, agents) rows equals filterpy's update run per row.

    Failing case: a predict without the input term (``Gamma u`` left out) differs.
    """
    A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    rng = np.random.default_rng(4)
    rows = [ExtendedStateObserver(A, B, np.eye(4), DT) for _ in range(6)]
    xa = rng.normal(size=(2, 3, 6))
    for obs, start in zip(rows, xa.reshape(6, 6)):
        obs.reset(start[:4], start[4:])
    for _ in range(20):
        u, y = rng.normal(size=(2, 3, 2)), rng.normal(size=(2, 3, 4))
        xa = rows[0].update_stacked(xa, u, y)
        for obs, uk, yk in zip(rows, u.reshape(6, 2), y.reshape(6, 4)):
            obs.update(uk, yk)
        single = np.array([np.concatenate([o.x_hat, o.f_hat]) for o in rows])
        assert np.max(np.abs(xa.reshape(6, 6) - single)) < 1e-12
    obs = rows[0]
    no_input = xa @ obs.Phi.T
    no_input = no_input + (y - no_input @ obs.H.T) @ obs.K.T
    assert np.max(np.abs(no_input - obs.update_stacked(xa, u, y))) > 1e-3
