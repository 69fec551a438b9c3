"""
Linear agent model of seed 000, Eq. (2), with an exact zero-order-hold step.

The continuous model is (seed 000, Eq. (2), without the norm-bounded uncertainty
``Delta A``)::

    x' = A x + B u^F + C w,        y = Cy x

``u^F`` is the input the actuators really apply (after faults) and ``w`` the external
disturbance. Departure from the paper: the paper has no measurement equation (every
agent knows its own state, Assumption A3); ``Cy`` is added so that observers can be
plugged in. ``Cy = I_n`` reproduces the paper.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['LinearPlant', 'as_matrix', 'zoh_discretise']


def as_matrix(value: ArrayLike, name: str, rows: int | None = None,
              cols: int | None = None) -> np.ndarray:
    """
    Convert ``value`` to a finite 2-D float matrix and check its shape.

    Parameters
    ----------
    value : array_like
        The matrix.
    name : str
        Name used in error messages, e.g. ``'B'``.
    rows, cols : int, optional
        Required number of rows / columns; ``None`` accepts any.

    Returns
    -------
    numpy.ndarray
        A float copy of shape ``(rows, cols)``.

    Raises
    ------
    ValueError
        If the value is not 2-D, has the wrong shape or contains non-finite entries.

    """
    try:
        mat = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{name} must be a numeric matrix: {exc}') from None
    if mat.ndim != 2:
        raise ValueError(f'{name} must be a 2-D matrix, got shape {mat.shape}')
    want = (mat.shape[0] if rows is None else rows, mat.shape[1] if cols is None else cols)
    if mat.shape != want:
        need = (f'({"any" if rows is None else rows}, '
                f'{"any" if cols is None else cols})')
        raise ValueError(f'{name} must have shape {need}, got {mat.shape}')
    if not np.all(np.isfinite(mat)):
        raise ValueError(f'{name} contains non-finite entries')
    return mat


def zoh_discretise(A: np.ndarray, inputs: list[np.ndarray], dt: float
                   ) -> tuple[np.ndarray, list[np.ndarray]]:
    """
    Discretise ``x' = A x + sum_k G_k v_k`` exactly with every ``v_k`` held over ``dt``.

    One matrix exponential of the block matrix ``[[A, G_1, ..., G_m], [0, 0, ..., 0]] dt``
    gives ``[[Phi, Gamma_1, ..., Gamma_m], [0, I]]`` with ``Phi = exp(A dt)`` and
    ``Gamma_k = int_0^dt exp(A s) ds G_k``.

    Parameters
    ----------
    A : numpy.ndarray
        ``(n, n)`` system matrix.
    inputs : list of numpy.ndarray
        Input matrices ``G_k`` of shape ``(n, m_k)``.
    dt : float
        Hold period in seconds, > 0.

    Returns
    -------
    Phi : numpy.ndarray
        ``(n, n)`` state transition matrix.
    Gammas : list of numpy.ndarray
        The discrete input matrices, one per entry of ``inputs``.

    """
    n = A.shape[0]
    widths = [g.shape[1] for g in inputs]
    total = n + sum(widths)
    block = np.zeros((total, total))
    block[:n, :n] = A
    col = n
    for g, w in zip(inputs, widths):
        block[:n, col:col + w] = g
        col += w
    expo = scipy.linalg.expm(block * dt)
    phi = expo[:n, :n].copy()
    gammas = []
    col = n
    for w in widths:
        gammas.append(expo[:n, col:col + w].copy())
        col += w
    return phi, gammas


class LinearPlant:
    """
    One agent ``x' = A x + B u^F + C w``, ``y = Cy x`` (seed 000, Eq. (2), ``Delta A = 0``).

    The step is the exact zero-order-hold solution with ``u^F`` and ``w`` constant over
    the step, computed once from one ``scipy.linalg.expm`` of
    ``[[A, B, C], [0, 0, 0]] dt``.

    Parameters
    ----------
    A : array_like
        ``(n, n)`` system matrix.
    B : array_like
        ``(n, q)`` actuator input matrix.
    C : array_like, optional
        ``(n, m)`` disturbance input matrix. Default ``I_n`` (``m = n``) as in all of
        seed 000's examples; pass ``np.zeros((n, 1))`` for a plant without disturbance.
    Cy : array_like, optional
        ``(p, n)`` measurement matrix. Default ``I_n`` (full state, as in the paper).
    x0 : array_like, optional
        Initial state, default zeros.
    dt : float
        Step in seconds, > 0. Default 0.02 (50 Hz).

    Attributes
    ----------
    x : numpy.ndarray
        Current state ``(n,)``.
    t : float
        Time advanced by :meth:`step` since construction or :meth:`reset`.
    Phi, Gamma_u, Gamma_w : numpy.ndarray
        Discrete matrices: ``x+ = Phi x + Gamma_u u + Gamma_w w``.

    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike | None = None,
                 Cy: ArrayLike | None = None, x0: ArrayLike | None = None,
                 dt: float = 0.02):
        """Validate the arguments and set up; parameters are on the class."""
        self.A = as_matrix(A, 'A')
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f'A must be square, got shape {self.A.shape}')
        self.B = as_matrix(B, 'B', rows=n)
        self.C = np.eye(n) if C is None else as_matrix(C, 'C', rows=n)
        self.Cy = np.eye(n) if Cy is None else as_matrix(Cy, 'Cy', cols=n)
        try:
            dt = float(dt)
        except (TypeError, ValueError):
            raise ValueError(f'dt must be a number, got {dt!r}') from None
        if not np.isfinite(dt) or dt <= 0.0:
            raise ValueError(f'dt must be finite and > 0, got {dt}')
        self.dt = dt
        self.n = n
        self.q = self.B.shape[1]
        self.m = self.C.shape[1]
        self.p = self.Cy.shape[0]
        self.Phi, (self.Gamma_u, self.Gamma_w) = zoh_discretise(
            self.A, [self.B, self.C], dt)
        self._w0 = np.zeros(self.m)
        self.x = np.zeros(n)
        self.t = 0.0
        self.reset(np.zeros(n) if x0 is None else x0)

    def reset(self, x0: ArrayLike) -> None:
        """
        Set the state to ``x0`` and the step clock to 0.

        Parameters
        ----------
        x0 : array_like
            ``(n,)`` initial state.

        Raises
        ------
        ValueError
            If ``x0`` has the wrong size or non-finite entries.

        """
        self.x = self._vector(x0, self.n, 'x0')
        self.t = 0.0

    def step(self, u_applied: ArrayLike, w: ArrayLike | None = None) -> np.ndarray:
        """
        Advance one step with ``u_applied`` and ``w`` held constant; return the new state.

        Parameters
        ----------
        u_applied : array_like
            ``(q,)`` input applied by the actuators (after faults) over the step.
        w : array_like, optional
            ``(m,)`` disturbance over the step; default zeros.

        Returns
        -------
        numpy.ndarray
            A copy of the new state.

        Raises
        ------
        ValueError
            If an input has the wrong size or is not finite; the state is then unchanged.

        """
        u = self._vector(u_applied, self.q, 'u_applied')
        wv = self._w0 if w is None else self._vector(w, self.m, 'w')
        self.x = self.Phi @ self.x + self.Gamma_u @ u + self.Gamma_w @ wv
        self.t += self.dt
        return self.x.copy()

    def output(self) -> np.ndarray:
        """Return the measurement ``y = Cy x``."""
        return self.Cy @ self.x

    @staticmethod
    def _vector(value: ArrayLike, size: int, name: str) -> np.ndarray:
        try:
            vec = np.array(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f'{name} must be numeric, got {value!r}') from None
        if vec.size != size:
            raise ValueError(f'{name} must have {size} entries, got {vec.size}')
        if not np.all(np.isfinite(vec)):
            raise ValueError(f'{name} contains non-finite entries: {vec}')
        return vec
