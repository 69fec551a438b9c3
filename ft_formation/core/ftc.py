"""
Distributed fault-tolerant controllers of seed 004 (relative outputs, undirected graph).

Seed 004 (Liu, Jiang, Patton, Zhang, IEEE TCNS 2018), Sec. IV, as
``../shared/papers/notes_004.md`` Sec. 3 reconstructs the OCR-damaged equations. Each
agent uses its own UIO estimates ``x_hat_i`` and ``f_hat_i`` (``core/uio.py``) and the
*relative outputs* ``y_i - y_j`` of its neighbours; all three laws regulate to the origin
(no formation offset, no reference).

* ``seed004_constant``, seed 004 Eq. (12)::

      u_i = -K_x x_hat_i - K_f f_hat_i + g K_g sum_j a_ij (y_i - y_j)

  The PLUS sign is the paper's (notes 3.1 and 5.1.6: with the printed Case 1 gains the
  closed loop ``I (x) (A - B K_x) + g L (x) B K_g C`` is stable, with a minus it is not).
* ``seed004_adaptive``, seed 004 Eqs. (21)-(22)::

      u_i   = -K_x x_hat_i - K_f f_hat_i + L_d d_i(t) sum_j a_ij (y_i - y_j)
      d_i'  = -tau_i sum_j a_ij y_i^T Xi_d (y_i - y_j)

  The sign before ``tau_i`` is lost in print; "-" is the one that cancels the cross terms
  of the proof, (28) -> (29) (notes 3.2). Note that (22) multiplies the agent's ABSOLUTE
  output ``y_i`` with the relative sum, as printed.
* ``seed004_decentralised``: the baseline of the paper's ref. [15] (Lan & Patton), the
  integrated FE/FTC of one agent alone: ``u_i = -K_x x_hat_i - K_f f_hat_i``.

``K = [K_x, K_f]`` with ``K_f = B^+ F`` (seed 004 below Eq. (12); ``B^+`` the
Moore-Penrose pseudo-inverse, since ``B^T B`` is singular in the paper's Case 1, notes
5.1.6). The UIO estimates the paper's fault ``f_hat_paper`` (``q`` entries, the
coordinates of ``F``); ``K_f f_hat_paper = B^+ F f_hat_paper`` is exactly what
``UnknownInputObserver.f_hat`` returns (the estimate in input units), so the
compensation term is ``-f_hat`` in input units. :meth:`Seed004Controller.command` takes
``f_hat_paper`` and applies ``K_f`` itself, as the paper writes it.

Implementation choices (not in the paper, which is continuous-time and delay-free):

* **Sampling.** The command is computed once per control period from the samples of
  that period and held (zero-order hold by the actuators).
* **Delay pairing.** A neighbour's output ``y_j(s)`` arrives with its stamp ``s``; the
  relative output is ``y_i(s) - y_j(s)`` with the agent's own output at the same stamp
  (from its own history), as for seed 000's consensus term. Without delay ``s`` is the
  previous tick (a sample is usable one period after it was taken).
* **Adaptive law.** ``d_i`` is integrated by forward Euler, once per control period:
  ``d_i(t_k+1) = d_i(t_k) + dt d_i'(t_k)`` with ``d_i'(t_k)`` from the relative outputs
  used in period ``k`` (each term ``y_i(s_j)^T Xi_d (y_i(s_j) - y_j(s_j))`` with the
  paired own output); the command of period ``k`` uses ``d_i(t_k)``.
"""

from __future__ import annotations

from typing import Sequence

from ft_formation.core.plant import as_matrix
import numpy as np
from numpy.typing import ArrayLike

__all__ = ['SEED004_KINDS', 'Seed004Controller', 'closed_loop_matrix', 'closed_loop_report',
           'fault_gain']

#: Controller kinds of seed 004 (scenario ``controller.type``).
SEED004_KINDS = ('seed004_constant', 'seed004_adaptive', 'seed004_decentralised')
#: A closed loop counts as Hurwitz when every eigenvalue has a real part below this.
HURWITZ_TOL = -1e-9


def fault_gain(B: ArrayLike, F: ArrayLike) -> np.ndarray:
    """
    Return ``K_f = B^+ F`` of seed 004 (below Eq. (12)), ``(m, q)``.

    Parameters
    ----------
    B, F : array_like
        ``(n, m)`` input and ``(n, q)`` fault matrices of seed 004, Eq. (1).

    Returns
    -------
    numpy.ndarray
        ``pinv(B) @ F`` (Moore-Penrose: ``B`` may lack full column rank, notes 5.1.6).

    """
    b = as_matrix(B, 'B')
    return np.linalg.pinv(b) @ as_matrix(F, 'F', rows=b.shape[0])


class Seed004Controller:
    """
    One agent's seed 004 controller: Eq. (12), Eqs. (21)-(22) or ref. [15]'s baseline.

    Parameters
    ----------
    kind : str
        One of :data:`SEED004_KINDS`.
    B, F : array_like
        ``(n, m)`` input and ``(n, q)`` fault matrices (``F`` is the UIO's).
    Kx : array_like
        ``(m, n)`` state-feedback gain.
    Kg : array_like, optional
        ``(m, p)`` constant coupling gain (``seed004_constant``).
    Ld, Xi : array_like, optional
        ``(m, p)`` coupling gain and ``(p, p)`` adaptation weight (``seed004_adaptive``).
    g : float
        Coupling weight of Eq. (12), > 0 (``seed004_constant``).
    tau : float
        Adaptation rate ``tau_i`` > 0 of Eq. (22).
    d0 : float
        Initial coupling weight ``d_i(0)`` of Eq. (21).
    dt : float
        Control period (s), the forward-Euler step of Eq. (22).
    compensate : bool
        Include ``-K_f f_hat`` (the paper always does; False switches it off).

    Raises
    ------
    ValueError
        Unknown kind, a missing gain of the kind, bad shapes or non-finite numbers.

    """

    def __init__(self, kind: str, B: ArrayLike, F: ArrayLike, Kx: ArrayLike,
                 Kg: ArrayLike | None = None, Ld: ArrayLike | None = None,
                 Xi: ArrayLike | None = None, g: float = 1.0, tau: float = 1.0,
                 d0: float = 1.0, dt: float = 0.01, compensate: bool = True):
        """Validate and set up; parameters are on the class."""
        if kind not in SEED004_KINDS:
            raise ValueError(f'unknown seed 004 controller {kind!r}; expected one of '
                             f'{", ".join(SEED004_KINDS)}')
        self.kind = kind
        self.B = as_matrix(B, 'B')
        n, m = self.B.shape
        self.K_x = as_matrix(Kx, 'Kx', rows=m, cols=n)
        self.K_f = fault_gain(self.B, F)
        self.compensate = bool(compensate)
        self.dt = _positive(dt, 'dt')
        self.gain = None
        self.Xi = None
        self.g = 0.0
        self.d = 0.0
        self.tau = 0.0
        if kind == 'seed004_constant':
            if Kg is None:
                raise ValueError('seed004_constant needs Kg')
            self.gain = as_matrix(Kg, 'Kg', rows=m)
            self.g = _positive(g, 'g')
        elif kind == 'seed004_adaptive':
            if Ld is None or Xi is None:
                raise ValueError('seed004_adaptive needs Ld and Xi')
            self.gain = as_matrix(Ld, 'Ld', rows=m)
            p = self.gain.shape[1]
            self.Xi = as_matrix(Xi, 'Xi', rows=p, cols=p)
            self.tau = _positive(tau, 'tau')
            self.d = _finite(d0, 'd0')
        self.p = None if self.gain is None else self.gain.shape[1]

    @property
    def coupling(self) -> float:
        """Return the neighbour-term weight in force: ``g``, ``d_i(t)`` or 0."""
        if self.kind == 'seed004_constant':
            return self.g
        if self.kind == 'seed004_adaptive':
            return self.d
        return 0.0

    @staticmethod
    def relative_output(consensus: Sequence[tuple[float, np.ndarray, np.ndarray]]
                        ) -> np.ndarray | None:
        """
        Return ``sum_j a_ij (y_i(s_j) - y_j(s_j))``, or None without neighbour samples.

        Parameters
        ----------
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            ``(a_ij, y_i(s_j), y_j(s_j))`` per neighbour sample in use.

        """
        total = None
        for a_ij, y_i, y_j in consensus:
            term = a_ij * (np.asarray(y_i, float) - np.asarray(y_j, float))
            total = term if total is None else total + term
        return total

    def command(self, x_hat: np.ndarray, f_hat_paper: np.ndarray | None,
                consensus: Sequence[tuple[float, np.ndarray, np.ndarray]]) -> np.ndarray:
        """
        Return ``u_i`` of Eq. (12), Eq. (21) or the decentralised baseline (hot path).

        Parameters
        ----------
        x_hat : numpy.ndarray
            ``(n,)`` state estimate.
        f_hat_paper : numpy.ndarray or None
            ``(q,)`` the UIO's estimate of the paper's fault (``f_hat_paper``); None or
            ``compensate=False`` leaves out ``-K_f f_hat``.
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            ``(a_ij, y_i(s_j), y_j(s_j))`` per neighbour sample in use (ignored by the
            decentralised baseline).

        Returns
        -------
        numpy.ndarray
            ``(m,)`` command before actuator faults.

        """
        u = -(self.K_x @ x_hat)
        if self.compensate and f_hat_paper is not None:
            u = u - self.K_f @ f_hat_paper
        if self.gain is not None:
            rel = self.relative_output(consensus)
            if rel is not None:
                # Seed 004, Eqs. (12) and (21): PLUS the weighted relative outputs.
                u = u + self.coupling * (self.gain @ rel)
        return u

    def adaptation_rate(self, consensus: Sequence[tuple[float, np.ndarray, np.ndarray]]
                        ) -> float:
        """
        Return ``d_i' = -tau_i sum_j a_ij y_i(s_j)^T Xi_d (y_i(s_j) - y_j(s_j))``, Eq. (22).

        Zero for the other kinds and without neighbour samples.
        """
        if self.Xi is None:
            return 0.0
        total = 0.0
        for a_ij, y_i, y_j in consensus:
            y_i = np.asarray(y_i, float)
            total += a_ij * float(y_i @ (self.Xi @ (y_i - np.asarray(y_j, float))))
        return -self.tau * total

    def advance(self, consensus: Sequence[tuple[float, np.ndarray, np.ndarray]]) -> float:
        """
        Integrate Eq. (22) over one control period (forward Euler); return the new ``d_i``.

        Parameters
        ----------
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            The same samples the period's :meth:`command` used.

        Raises
        ------
        ValueError
            If ``d_i`` would become non-finite (it is then left unchanged).

        """
        if self.Xi is None:
            return self.coupling
        new = self.d + self.dt * self.adaptation_rate(consensus)
        if not np.isfinite(new):
            raise ValueError(f'adaptive coupling d_i became non-finite ({new})')
        self.d = float(new)
        return self.d


def closed_loop_matrix(A: ArrayLike, B: ArrayLike, C: ArrayLike, Kx: ArrayLike,
                       L: ArrayLike, Kc: ArrayLike | None = None,
                       weights: ArrayLike | float = 1.0) -> np.ndarray:
    """
    Return the stacked delay-free, fault-free closed loop of seed 004, Eqs. (14) / (24).

    ``I_N (x) (A - B K_x) + (W L) (x) (B K_c C)`` with ``W = diag(weights)``: ``K_c = K_g``,
    ``W = g I`` for Eq. (12) (Eq. (14)); ``K_c = L_d``, ``W = Lambda_d = diag(d_i)`` for
    Eq. (21) (Eq. (24)); ``K_c = None`` for the decentralised baseline. Estimation errors
    and the interaction term are left out (``x_hat = x``, ``xi = 0``).

    Parameters
    ----------
    A, B, C : array_like
        ``(n, n)``, ``(n, m)``, ``(p, n)`` agent matrices.
    Kx : array_like
        ``(m, n)``.
    L : array_like
        ``(N, N)`` Laplacian.
    Kc : array_like, optional
        ``(m, p)`` coupling gain.
    weights : float or array_like
        ``g`` or the ``N`` values ``d_i``.

    Returns
    -------
    numpy.ndarray
        ``(N n, N n)``.

    """
    a, b = as_matrix(A, 'A'), as_matrix(B, 'B')
    lap = as_matrix(L, 'L')
    n_agents = lap.shape[0]
    out = np.kron(np.eye(n_agents), a - b @ as_matrix(Kx, 'Kx'))
    if Kc is not None:
        w = np.broadcast_to(np.asarray(weights, dtype=float), (n_agents,))
        out = out + np.kron(np.diag(w) @ lap, b @ as_matrix(Kc, 'Kc') @ as_matrix(C, 'C'))
    return out


def closed_loop_report(A: ArrayLike, B: ArrayLike, C: ArrayLike, Kx: ArrayLike,
                       laplacians: Sequence[ArrayLike], Kc: ArrayLike | None = None,
                       weights: ArrayLike | float = 1.0) -> dict:
    """
    Return the eigenvalues of :func:`closed_loop_matrix` for every topology mode.

    Parameters
    ----------
    A, B, C, Kx, Kc, weights
        See :func:`closed_loop_matrix`.
    laplacians : sequence of array_like
        One Laplacian per mode.

    Returns
    -------
    dict
        ``hurwitz`` (every mode), ``formula``, ``agent_max_real`` (largest real part of
        ``eig(A - B K_x)``) and ``modes``: per mode ``mode`` (1-based), ``hurwitz``,
        ``max_real`` and ``eigenvalues`` (``[re, im]`` pairs, sorted by real part).

    """
    a, b = as_matrix(A, 'A'), as_matrix(B, 'B')
    modes = []
    for k, lap in enumerate(laplacians):
        eig = np.linalg.eigvals(closed_loop_matrix(a, b, C, Kx, lap, Kc, weights))
        eig = eig[np.argsort(eig.real)]
        modes.append({'mode': k + 1, 'max_real': float(eig.real.max()),
                      'hurwitz': bool(eig.real.max() < HURWITZ_TOL),
                      'eigenvalues': [[float(e.real), float(e.imag)] for e in eig]})
    agent = np.linalg.eigvals(a - b @ as_matrix(Kx, 'Kx'))
    formula = ('I (x) (A - B Kx)' if Kc is None else
               'I (x) (A - B Kx) + (W L) (x) (B Kc C), W = diag(coupling weights)')
    return {'hurwitz': all(m['hurwitz'] for m in modes), 'formula': formula,
            'agent_max_real': float(agent.real.max()), 'modes': modes}


def _positive(value, name: str) -> float:
    val = _finite(value, name)
    if val <= 0.0:
        raise ValueError(f'{name} must be > 0, got {val:g}')
    return val


def _finite(value, name: str) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not np.isfinite(val):
        raise ValueError(f'{name} must be finite, got {val}')
    return val
