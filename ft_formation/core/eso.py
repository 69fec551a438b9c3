"""
Extended-state observer (ESO) of the observer slot: a Kalman filter on ``[x; f]``.

It estimates the state and the lumped matched actuator fault ``f``
(``u_applied = u_cmd + f``, ``core/observer.py``) by treating ``f`` as a random walk
appended to the state, with the steady-state gain that :meth:`ExtendedStateObserver.check`
verifies (detectability by the PBH test, :func:`is_detectable`; error dynamics of
spectral radius < 1). ``core/observer.py`` registers it as the kind ``'eso'``; this
module does not import the slot, so the two do not import each other.
"""

from __future__ import annotations

import functools
from typing import Any

from ft_formation.core.errors import GainError
from ft_formation.core.plant import as_matrix, positive_number, zoh_discretise
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['ExtendedStateObserver', 'is_detectable']

#: Eigenvalues with ``|lambda| >= 1 - _UNIT_TOL`` count as unstable/marginal in the PBH test.
_UNIT_TOL = 1e-9


def _pbh_rank_deficient(phi: np.ndarray, H: np.ndarray, tol: float = 1e-8) -> list[complex]:
    """Return the unstable/marginal eigenvalues of ``phi`` that fail the PBH rank test."""
    n = phi.shape[0]
    bad = []
    for lam in np.linalg.eigvals(phi):
        if abs(lam) < 1.0 - _UNIT_TOL:
            continue
        pencil = np.vstack([lam * np.eye(n) - phi, H.astype(complex)])
        sv = np.linalg.svd(pencil, compute_uv=False)
        if sv[-1] <= tol * max(1.0, sv[0]) and all(abs(lam - b) > 1e-6 for b in bad):
            bad.append(complex(lam))
    return bad


def is_detectable(phi: ArrayLike, H: ArrayLike, tol: float = 1e-8) -> bool:
    """
    Return whether the discrete pair ``(phi, H)`` is detectable (PBH test).

    Parameters
    ----------
    phi : array_like
        ``(n, n)`` transition matrix.
    H : array_like
        ``(p, n)`` measurement matrix.
    tol : float
        Relative singular-value threshold of the rank test.

    Returns
    -------
    bool
        ``True`` if ``rank [lambda I - phi; H] = n`` for every eigenvalue with
        ``|lambda| >= 1``.

    """
    return not _pbh_rank_deficient(np.asarray(phi, float), np.asarray(H, float), tol)


def _observable(phi: np.ndarray, H: np.ndarray) -> bool:
    n = phi.shape[0]
    blocks = [H]
    for _ in range(n - 1):
        blocks.append(blocks[-1] @ phi)
    return bool(np.linalg.matrix_rank(np.vstack(blocks)) == n)


def _fmt_eigs(eigs: list[complex]) -> str:
    return ', '.join(f'{e.real:.4g}{e.imag:+.4g}j' if abs(e.imag) > 1e-12 else f'{e.real:.4g}'
                     for e in eigs)


class ExtendedStateObserver:
    """
    Discrete Kalman filter on the augmented state ``[x; f]`` (extended-state observer).

    Model (continuous, then discretised exactly with a zero-order hold of ``u_cmd``)::

        x' = A x + B (u_cmd + f),   f' = white noise (random walk),   y = Cy x

    so ``Phi_aug = expm([[A, B], [0, 0]] dt)`` and the input matrix is its top-right
    block (``u_cmd`` and ``f`` enter through the same ``B``). The filter is
    ``filterpy.kalman.KalmanFilter``.

    Gain choice: the constructor solves the discrete algebraic Riccati equation
    (``scipy.linalg.solve_discrete_are``) for the steady-state prior covariance
    ``P_ss``, forms the steady-state gain ``K = P_ss H^T (H P_ss H^T + R)^-1``, writes it
    into ``kf.K`` and runs filterpy's ``predict_steadystate``/``update_steadystate``.
    The gain used is therefore exactly the gain whose error dynamics :meth:`check`
    verified, and the 50 Hz hot path does no covariance update. ``kf.P`` holds the
    steady-state posterior covariance for reference.

    Parameters
    ----------
    A, B, Cy : array_like
        ``(n, n)``, ``(n, q)``, ``(p, n)`` agent matrices.
    dt : float
        Sample period in seconds, > 0.
    fault_noise : float
        Intensity of the random walk of ``f``, in (input units)^2 / s; the per-step
        variance added to ``f`` is ``fault_noise * dt``. Larger means faster fault
        tracking and noisier ``f_hat``. Default 10.0.
    state_noise : float
        Per-step variance added to each state component, in (state units)^2
        (discrete covariance ``state_noise * I_n``; model error of ``x``). Default 1e-6.
    meas_noise : float
        Variance of each measurement component, in (output units)^2
        (``R = meas_noise * I_p``). Default 1e-6.

    Raises
    ------
    ValueError
        Bad shapes or non-positive noise levels.
    GainError
        If :meth:`check` fails (undetectable pair or unstable error dynamics).

    Notes
    -----
    Departure from an exact (Van Loan) noise discretisation: the process covariance is
    taken block diagonal, ``blkdiag(state_noise I_n, fault_noise dt I_q)``; the
    correlation that the random walk of ``f`` induces on ``x`` within a step is of
    order ``dt^2`` and is absorbed in ``state_noise``.

    """

    name = 'eso'

    def __init__(self, A: ArrayLike, B: ArrayLike, Cy: ArrayLike, dt: float,
                 fault_noise: float = 10.0, state_noise: float = 1e-6,
                 meas_noise: float = 1e-6):
        """Validate the arguments and set up; parameters are on the class."""
        self.A = as_matrix(A, 'A')
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f'A must be square, got shape {self.A.shape}')
        self.B = as_matrix(B, 'B', rows=n)
        self.Cy = as_matrix(Cy, 'Cy', cols=n)
        self.dt = positive_number(dt, 'dt')
        self.fault_noise = positive_number(fault_noise, 'fault_noise')
        self.state_noise = positive_number(state_noise, 'state_noise')
        self.meas_noise = positive_number(meas_noise, 'meas_noise')
        self.n = n
        self.q = self.B.shape[1]
        self.p = self.Cy.shape[0]
        na = n + self.q
        a_aug = np.zeros((na, na))
        a_aug[:n, :n] = self.A
        a_aug[:n, n:] = self.B
        self.Phi, _ = zoh_discretise(a_aug, [], self.dt)
        self.Gamma = np.zeros((na, self.q))
        self.Gamma[:n, :] = self.Phi[:n, n:]
        self.H = np.hstack([self.Cy, np.zeros((self.p, self.q))])
        self.Q = scipy.linalg.block_diag(self.state_noise * np.eye(n),
                                         self.fault_noise * self.dt * np.eye(self.q))
        self.R = self.meas_noise * np.eye(self.p)
        self.K = np.zeros((na, self.p))
        self.P_prior = np.eye(na)
        self.P_post = np.eye(na)
        self.report = self.check()
        self.reset(np.zeros(n))

    def check(self) -> dict[str, Any]:
        """
        Verify that the observer can be trusted; compute and store the steady-state gain.

        Returns
        -------
        dict
            ``spectral_radius`` of the error dynamics ``(I - K H) Phi``,
            ``observable`` (full observability of ``(Phi_aug, H_aug)``),
            ``detectable`` (PBH), ``gain`` (the ``(n+q, p)`` steady-state gain),
            ``error_eigenvalues``.

        Raises
        ------
        GainError
            If the augmented pair is not detectable, the Riccati equation has no
            stabilising solution, or the error dynamics have spectral radius >= 1.

        """
        bad = _pbh_rank_deficient(self.Phi, self.H)
        observable = _observable(self.Phi, self.H)
        if bad:
            raise GainError(
                'eso: augmented pair (Phi, [Cy 0]) is not detectable: PBH rank test fails '
                f'at eigenvalue(s) {_fmt_eigs(bad)}')
        try:
            p_prior = scipy.linalg.solve_discrete_are(self.Phi.T, self.H.T, self.Q, self.R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            msg = ' '.join(str(exc).split())
            raise GainError(f'eso: Riccati equation has no stabilising solution: {msg}'
                            ) from None
        p_prior = 0.5 * (p_prior + p_prior.T)
        s = self.H @ p_prior @ self.H.T + self.R
        gain = np.linalg.solve(s, self.H @ p_prior).T
        i_kh = np.eye(self.Phi.shape[0]) - gain @ self.H
        err = i_kh @ self.Phi
        eigs = np.linalg.eigvals(err)
        rho = float(np.max(np.abs(eigs)))
        if not np.isfinite(rho) or rho >= 1.0:
            raise GainError(f'eso: error dynamics (I - K H) Phi have spectral radius '
                            f'{rho:.6g} >= 1')
        self.K = gain
        self.P_prior = p_prior
        self.P_post = i_kh @ p_prior @ i_kh.T + gain @ self.R @ gain.T
        return {
            'spectral_radius': rho,
            'observable': observable,
            'detectable': True,
            'gain': gain.copy(),
            'error_eigenvalues': eigs,
        }

    @property
    def x_hat(self) -> np.ndarray:
        """Return the ``(n,)`` state estimate."""
        return self.kf.x[:self.n, 0].copy()

    @property
    def f_hat(self) -> np.ndarray:
        """Return the ``(q,)`` lumped actuator-fault estimate."""
        return self.kf.x[self.n:, 0].copy()

    def reset(self, x0_hat: ArrayLike, f0_hat: ArrayLike | None = None) -> None:
        """
        Restart from ``x0_hat`` (and ``f0_hat``, default zeros).

        Parameters
        ----------
        x0_hat : array_like
            ``(n,)`` initial state estimate.
        f0_hat : array_like, optional
            ``(q,)`` initial fault estimate.

        """
        x0 = np.asarray(x0_hat, float).reshape(-1)
        if x0.size != self.n:
            raise ValueError(f'x0_hat must have {self.n} entries, got {x0.size}')
        f0 = np.zeros(self.q) if f0_hat is None else np.asarray(f0_hat, float).reshape(-1)
        if f0.size != self.q:
            raise ValueError(f'f0_hat must have {self.q} entries, got {f0.size}')
        self._start = np.concatenate([x0, f0]).reshape(-1, 1)
        if 'kf' in self.__dict__:
            self.kf.x = self._start.copy()
            self.kf.P = self.P_post.copy()

    @functools.cached_property
    def kf(self):
        """
        Return the filterpy Kalman filter, made on first use.

        Not made with the observer: ``filterpy.kalman`` imports ``scipy.stats`` (~1 s of
        CPU, scipy#22510), and every node checks the scenario's observers when it loads
        the scenario, but only the agents run them.
        """
        from filterpy.kalman import KalmanFilter
        kf = KalmanFilter(dim_x=self.n + self.q, dim_z=self.p, dim_u=self.q)
        kf.F = self.Phi
        kf.B = self.Gamma
        kf.H = self.H
        kf.Q = self.Q
        kf.R = self.R
        kf.K = self.K
        kf.x = self._start.copy()
        kf.P = self.P_post.copy()
        return kf

    def update_stacked(self, xa: np.ndarray, u_cmd: np.ndarray, y: np.ndarray) -> np.ndarray:
        """
        Return :meth:`update` for rows of any leading shape (the runs and agents of a batch).

        filterpy's ``predict_steadystate`` then ``update_steadystate``, ``x = Phi x +
        Gamma u`` then ``x = x + K (y - H x)``, on stacked rows: filterpy's filter takes
        one ``(dim_z, 1)`` measurement per call (``reshape_z`` refuses more), so a batch
        cannot call it; ``test/test_observer.py`` checks the two agree to 1e-12.

        Parameters
        ----------
        xa : numpy.ndarray
            ``(..., n + q)`` augmented estimates ``[x_hat, f_hat]``.
        u_cmd : numpy.ndarray
            ``(..., q)`` commands held over the step that just ended.
        y : numpy.ndarray
            ``(..., p)`` measurements taken after it.

        """
        xa = xa @ self.Phi.T + u_cmd @ self.Gamma.T
        return xa + (y - xa @ self.H.T) @ self.K.T

    def update(self, u_cmd: ArrayLike, y: ArrayLike) -> None:
        """
        Predict over the step just ended with ``u_cmd`` held, then correct with ``y``.

        Parameters
        ----------
        u_cmd : array_like
            ``(q,)`` command sent to the actuators during the step that just ended
            (before faults).
        y : array_like
            ``(p,)`` measurement taken after the step.

        """
        u = np.asarray(u_cmd, float).reshape(self.q, 1)
        self.kf.predict_steadystate(u=u)
        self.kf.update_steadystate(np.asarray(y, float).reshape(self.p, 1))
