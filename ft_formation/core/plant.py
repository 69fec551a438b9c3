"""
Linear agent model of seed 000, Eq. (2), with an exact zero-order-hold step.

The continuous model is seed 000, Eq. (2), plus seed 004's interaction term::

    x' = (A + Delta A(t)) x + B u^F + C w + xi,        y = Cy x

``u^F`` is the input the actuators really apply (after faults), ``w`` the external
disturbance and ``Delta A(t)`` the simulated model uncertainty (optional; the paper's
design describes it as ``E F(t) G_a`` with ``F^T F <= I``, which the scenario loader
checks, not this module). Departure from the paper: the paper has no measurement
equation (every agent knows its own state, Assumption A3); ``Cy`` is added so that
observers can be plugged in. ``Cy = I_n`` reproduces the paper.

``xi`` is the physical interaction term ``xi_i(x, t)`` of seed 004, Eq. (1)
(``core/interaction.py``): it depends on the other agents' true states, which the caller
provides once per step, so it is held constant over the step like ``u^F`` and ``w`` and
enters through ``Gamma_xi = int_0^dt exp(A s) ds`` (exact for the held value; the true
``xi(x(t))`` varies within the step, an ``O(dt)`` departure per step).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['DELTA_A_SAMPLING', 'LinearPlant', 'as_matrix', 'expm_taylor', 'positive_number',
           'propagate', 'zoh_discretise']

#: Where in the step ``[t_k, t_k + dt)`` a time-varying ``Delta A(t)`` is sampled.
DELTA_A_SAMPLING = ('start', 'midpoint')


def propagate(phi: np.ndarray, gamma: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """
    Return ``Phi x + Gamma u``, the zero-order-hold step, for rows of any leading shape.

    One plant (``(n, n)``, ``(n, q)``, ``(n,)``, ``(q,)``) or stacks with their own
    matrices (``(..., n, n)``, ``(..., n, q)``, ``(..., n)``, ``(..., q)``: the runs and
    agents of a batch, each with its plant error): :meth:`LinearPlant.step` and
    ``core/batch_engine.py`` both step through it.
    """
    return (phi @ x[..., None])[..., 0] + (gamma @ u[..., None])[..., 0]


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


def positive_number(value: Any, name: str) -> float:
    """Return ``value`` as a finite float > 0, or raise ValueError naming ``name``."""
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not np.isfinite(val) or val <= 0.0:
        raise ValueError(f'{name} must be finite and > 0, got {val}')
    return val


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


def expm_taylor(M: np.ndarray) -> np.ndarray:
    """
    Matrix exponential by scaling and squaring of a Taylor polynomial (numpy only).

    ``M`` is scaled by ``2**-s`` until its 1-norm ``theta`` is at most 0.5; the Taylor
    polynomial is evaluated by Horner's rule to the smallest degree ``d`` with remainder
    bound ``theta**(d+1) / (d+1)! * e**theta <= 2**-53`` (unit roundoff; ``d <= 16``,
    ``d = 9`` for a ZOH block with ``theta = 0.04``), then squared ``s`` times. The result
    agrees with ``scipy.linalg.expm`` to rounding (``test/test_plant.py``). Used for the
    per-step discretisation of a time-varying plant: ``scipy.linalg.expm`` calls LAPACK
    solvers that, with a multi-threaded OpenBLAS on a loaded machine, took 0.3-3 ms for a
    15 x 15 matrix here, against some 10-100 us for this routine (plain matrix products).

    Parameters
    ----------
    M : numpy.ndarray
        Square matrix.

    Returns
    -------
    numpy.ndarray
        ``exp(M)``.

    """
    n = M.shape[0]
    eye = np.eye(n)
    norm = float(np.abs(M).sum(axis=0).max()) if n else 0.0
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = M / (2.0 ** squarings)
    theta = norm / (2.0 ** squarings)
    degree, term = 1, theta
    bound = 2.0 ** -53 / np.exp(theta)
    while degree < 16:
        term *= theta / (degree + 1)           # theta**(d+1) / (d+1)!
        if term <= bound:
            break
        degree += 1
    out = eye
    for k in range(degree, 0, -1):
        out = eye + (X @ out) / k
    for _ in range(squarings):
        out = out @ out
    return out


class LinearPlant:
    """
    One agent ``x' = (A + Delta A(t)) x + B u^F + C w``, ``y = Cy x`` (seed 000, Eq. (2)).

    Without ``delta_A`` the step is the exact zero-order-hold solution with ``u^F`` and
    ``w`` (and ``xi``) constant over the step, computed once from one
    ``scipy.linalg.expm`` of ``[[A, B, C, I], [0, 0, 0, 0]] dt`` (the fast path: one
    matrix-vector product per step).

    With ``delta_A`` the step ``k`` (from ``t_k = k dt`` to ``t_k + dt``) uses the exact
    zero-order hold of the frozen matrix ``A_k = A + Delta A(s_k)``, held over the step,
    with ``s_k = t_k`` (``delta_A_sampling='start'``, the default) or
    ``s_k = t_k + dt / 2`` (``'midpoint'``). This is an approximation of a time-varying
    matrix, not an exact solution: the local error of one step is about
    ``dt**2 / 2 * ||Delta A'|| ||x||`` for ``'start'`` (global error first order in
    ``dt``) and ``O(dt**3)`` for ``'midpoint'`` (the exponential midpoint rule, global
    error second order; ``test/test_plant.py`` checks both orders against
    ``solve_ivp``). Cost: one matrix exponential (:func:`expm_taylor`) of the
    ``(n + q + m)``-square block matrix ``[[A_k, B, C], [0, 0, 0]] dt`` per step, about
    30-60 us for n = 6, q = 3, m = 6 here against about 1 us for the fast path (seed 000,
    Example 3: 6 agents x 1500 steps, about 0.5 s more per run); the discrete matrices
    are reused when ``Delta A`` returns the same value as at the previous step (e.g. a
    constant ``Delta A``).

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
    delta_A : callable, optional
        ``Delta A(t)``: time (s) -> ``(n, n)`` array, the simulated uncertainty of seed
        000, Eq. (2). ``None`` (default) for ``Delta A = 0`` and the fast path. It is
        evaluated at the plant's own clock :attr:`t` (steps since :meth:`reset` times
        ``dt``) unless :meth:`step` is given ``t``.
    delta_A_sampling : str
        ``'start'`` (default) or ``'midpoint'``, see above.
    interaction : bool
        Accept the interaction term ``xi`` of seed 004, Eq. (1) in :meth:`step` (an
        extra held input through ``Gamma_xi``). Default False.
    noise_std : array_like, optional
        Standard deviation of the measurement noise, one per output (or one for all);
        None or zeros for an exact measurement.
    noise_rng : numpy.random.Generator, optional
        The noise's generator (seeded by the caller for a reproducible run).

    Attributes
    ----------
    x : numpy.ndarray
        Current state ``(n,)``.
    t : float
        Time advanced by :meth:`step` since construction or :meth:`reset`: ``k dt``
        after ``k`` steps.
    Phi, Gamma_u, Gamma_w : numpy.ndarray
        Discrete matrices: ``x+ = Phi x + Gamma_u u + Gamma_w w (+ Gamma_xi xi)``. With
        ``delta_A`` those of the last step taken (the nominal ones before the first step).
    Gamma_xi : numpy.ndarray or None
        ``int_0^dt exp(A s) ds`` (``(n, n)``) with ``interaction=True``, else None.

    """

    def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike | None = None,
                 Cy: ArrayLike | None = None, x0: ArrayLike | None = None,
                 dt: float = 0.02,
                 delta_A: Callable[[float], ArrayLike] | None = None,
                 delta_A_sampling: str = 'start', interaction: bool = False,
                 noise_std: ArrayLike | None = None, noise_rng=None):
        """Validate the arguments and set up; parameters are on the class."""
        self.A = as_matrix(A, 'A')
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f'A must be square, got shape {self.A.shape}')
        self.B = as_matrix(B, 'B', rows=n)
        self.C = np.eye(n) if C is None else as_matrix(C, 'C', rows=n)
        self.Cy = np.eye(n) if Cy is None else as_matrix(Cy, 'Cy', cols=n)
        dt = positive_number(dt, 'dt')
        self.dt = dt
        self.n = n
        self.q = self.B.shape[1]
        self.m = self.C.shape[1]
        self.p = self.Cy.shape[0]
        if delta_A is not None and not callable(delta_A):
            raise ValueError(f'delta_A must be a callable t -> (n, n) array or None, got '
                             f'{type(delta_A).__name__}')
        if delta_A_sampling not in DELTA_A_SAMPLING:
            raise ValueError(f'delta_A_sampling must be one of {", ".join(DELTA_A_SAMPLING)}, '
                             f'got {delta_A_sampling!r}')
        self.delta_A = delta_A
        self.delta_A_sampling = delta_A_sampling
        self.noise_std = None
        if noise_std is not None and np.any(np.asarray(noise_std, dtype=float) > 0.0):
            self.noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float),
                                             (self.p,)).copy()
            self._noise_rng = (np.random.default_rng() if noise_rng is None else noise_rng)
        self.interaction = bool(interaction)
        inputs = [self.B, self.C] + ([np.eye(n)] if self.interaction else [])
        self.Phi, gammas = zoh_discretise(self.A, inputs, dt)
        self.Gamma_u, self.Gamma_w = gammas[0], gammas[1]
        self.Gamma_xi = gammas[2] if self.interaction else None
        self._nominal = (self.Phi, self.Gamma_u, self.Gamma_w, self.Gamma_xi)
        # Block [[A + Delta A, B, C, (I)], [0, 0, 0, (0)]] dt of the per-step ZOH; only the
        # top-left n x n part changes from step to step.
        width = n + self.q + self.m + (n if self.interaction else 0)
        self._block = np.zeros((width, width))
        self._block[:n, :n] = self.A * dt
        self._block[:n, n:n + self.q] = self.B * dt
        self._block[:n, n + self.q:n + self.q + self.m] = self.C * dt
        if self.interaction:
            self._block[:n, n + self.q + self.m:] = np.eye(n) * dt
        self._xi0 = np.zeros(n)
        self._last_delta: np.ndarray | None = None
        self._w0 = np.zeros(self.m)
        self.x = np.zeros(n)
        self.t = 0.0
        self._steps = 0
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
        self._steps = 0

    def step(self, u_applied: ArrayLike, w: ArrayLike | None = None,
             t: float | None = None, xi: ArrayLike | None = None) -> np.ndarray:
        """
        Advance one step with ``u_applied`` and ``w`` held constant; return the new state.

        Parameters
        ----------
        u_applied : array_like
            ``(q,)`` input applied by the actuators (after faults) over the step.
        w : array_like, optional
            ``(m,)`` disturbance over the step; default zeros.
        t : float, optional
            Start time (s) of the step, used only to evaluate ``delta_A``; default the
            plant's own clock :attr:`t`. The clock advances by ``dt`` either way.
        xi : array_like, optional
            ``(n,)`` interaction term of seed 004, Eq. (1), held over the step; needs
            ``interaction=True``. Default zeros.

        Returns
        -------
        numpy.ndarray
            A copy of the new state.

        Raises
        ------
        ValueError
            If an input has the wrong size or is not finite, or ``delta_A`` returns a
            matrix of the wrong shape or with non-finite entries; the state is then
            unchanged.

        """
        u = self._vector(u_applied, self.q, 'u_applied')
        wv = self._w0 if w is None else self._vector(w, self.m, 'w')
        if xi is not None and not self.interaction:
            raise ValueError('xi given to a plant built without interaction=True')
        xv = self._xi0 if xi is None else self._vector(xi, self.n, 'xi')
        if self.delta_A is not None:
            self._discretise_at(self.t if t is None else float(t))
        self.x = propagate(self.Phi, self.Gamma_u, self.x, u) + self.Gamma_w @ wv
        if self.interaction:
            self.x = self.x + self.Gamma_xi @ xv
        # k dt rather than a running sum: no drift of the clock that delta_A is read at.
        self._steps += 1
        self.t = self._steps * self.dt
        return self.x.copy()

    def _discretise_at(self, t_k: float) -> None:
        """Set Phi, Gamma_u, Gamma_w to the ZOH of ``A + Delta A(s_k)`` over this step."""
        s_k = t_k + 0.5 * self.dt if self.delta_A_sampling == 'midpoint' else t_k
        try:
            delta = np.array(self.delta_A(s_k), dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f'delta_A({s_k:g}) is not a numeric matrix: {exc}') from None
        if delta.shape != (self.n, self.n):
            raise ValueError(f'delta_A({s_k:g}) must have shape ({self.n}, {self.n}), got '
                             f'{delta.shape}')
        if not np.all(np.isfinite(delta)):
            raise ValueError(f'delta_A({s_k:g}) contains non-finite entries')
        if self._last_delta is not None and np.array_equal(delta, self._last_delta):
            return
        if not np.any(delta):
            self.Phi, self.Gamma_u, self.Gamma_w, self.Gamma_xi = self._nominal
        else:
            n, q, m = self.n, self.q, self.m
            self._block[:n, :n] = (self.A + delta) * self.dt
            expo = expm_taylor(self._block)
            self.Phi = expo[:n, :n].copy()
            self.Gamma_u = expo[:n, n:n + q].copy()
            self.Gamma_w = expo[:n, n + q:n + q + m].copy()
            if self.interaction:
                self.Gamma_xi = expo[:n, n + q + m:].copy()
        self._last_delta = delta

    def output(self) -> np.ndarray:
        """
        Return the measurement ``y = Cy x + v``.

        ``v`` is white Gaussian noise of standard deviation ``noise_std`` per output,
        one draw per call (the agent measures once per control period); 0 without
        ``noise_std``.
        """
        if self.noise_std is None:
            return self.Cy @ self.x
        return self.Cy @ self.x + self.noise_std * self._noise_rng.standard_normal(self.p)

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
