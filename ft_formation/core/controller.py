"""
Formation-tracking protocol of seed 000, Eq. (7), with the feed-forward of Eq. (14).

Protocol (seed 000, Eq. (7), minus signs restored as in notes_000 section 5.1)::

    u_i = -K_a1 (x_i - h_i - r)
          -K_a2 sum_j a_ij [ (x_i(s) - h_i(s)) - (x_j(s) - h_j(s)) ]
          + psi_i - f_hat_i            (the last term only when compensating)

with ``a = sigma(t)`` the active topology mode (0-based here), ``xi_i = x_i - h_i``.

Reading of the delayed term: the paper writes one common delay ``e(t - tau(t))``. In the
networked implementation every neighbour sample carries its sender's stamp ``s``
(``s = t - tau_ij(t)``); the receiver pairs the neighbour's ``xi_j(s)`` with *its own*
``xi_i(s)`` looked up in its own history at the same stamp, so each bracket is the
paper's bracket evaluated at the delayed instant. The caller provides both vectors.

Departures from seed 000: in the paper ``psi_i`` is added after the fault matrix
(``u^F = F u + psi``, Eq. (7)); here ``psi`` is part of the command and passes through
the actuators (and their faults) like the rest of it, which is what a real actuator
does. The optional ``- f_hat`` term (fault compensation with an observer estimate) is
not in the paper.
"""

from __future__ import annotations

from typing import Sequence

from ft_formation.core.plant import as_matrix
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg


__all__ = ['FormationController', 'feasibility_residual', 'left_inverse', 'left_annihilator']


def _check_model(A: ArrayLike, B: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    a = as_matrix(A, 'A')
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f'A must be square, got shape {a.shape}')
    b = as_matrix(B, 'B', rows=n)
    rank = int(np.linalg.matrix_rank(b))
    if rank < b.shape[1]:
        raise ValueError(f'B must have full column rank (seed 000, Assumption A2): '
                         f'rank {rank} < q = {b.shape[1]}')
    return a, b


def left_inverse(B: ArrayLike) -> np.ndarray:
    """
    Return ``B_bar = pinv(B)``, a left inverse of a full-column-rank ``B``.

    Seed 000, Eq. (14) uses any ``B_bar`` with ``B_bar B = I``; the pseudo-inverse is the
    choice of the notes for all examples (``B_bar = B^T`` when ``B`` selects states).

    Raises
    ------
    ValueError
        If ``B`` lacks full column rank.

    """
    b = as_matrix(B, 'B')
    return np.linalg.pinv(_check_model(np.zeros((b.shape[0],) * 2), b)[1])


def left_annihilator(B: ArrayLike) -> np.ndarray:
    """
    Return ``B_tilde``, an orthonormal basis of the left null space of ``B`` (rows).

    ``B_tilde B = 0`` (seed 000, Eq. (15)); ``B_tilde = null_space(B^T)^T``, shape
    ``(n - q, n)``.
    """
    b = as_matrix(B, 'B')
    return scipy.linalg.null_space(b.T).T


def feasibility_residual(A: ArrayLike, B: ArrayLike, h: ArrayLike, hdot: ArrayLike,
                         r: ArrayLike, rdot: ArrayLike) -> float:
    """
    Return the formation-feasibility residual of seed 000, Eq. (15), at one instant.

    ``|| B_tilde (h' + r' - A (h + r)) ||_inf`` with ``B_tilde`` an orthonormal basis of
    the left null space of ``B``. Zero means the formation ``h`` and centre ``r`` can be
    followed exactly by some input (the part ``B_bar (...)`` is supplied by ``psi``).

    Parameters
    ----------
    A, B : array_like
        ``(n, n)`` and ``(n, q)`` agent matrices; ``B`` must have full column rank.
    h, hdot : array_like
        ``(n,)`` or ``(N, n)`` formation offsets and their time derivatives.
    r, rdot : array_like
        ``(n,)`` formation centre and its time derivative.

    Returns
    -------
    float
        The largest absolute entry over all agents (0.0 if ``q = n``).

    Notes
    -----
    The orthonormal basis differs from the notes' selection ``B_tilde`` (e.g. rows
    ``e1, e3`` in Example 1) by an orthogonal transform, so zero is zero but a nonzero
    value may differ by a factor of at most ``sqrt(n - q)``.

    """
    a, b = _check_model(A, B)
    annih = scipy.linalg.null_space(b.T).T
    if annih.shape[0] == 0:
        return 0.0
    drift = (np.asarray(hdot, float) + np.asarray(rdot, float)
             - (np.asarray(h, float) + np.asarray(r, float)) @ a.T)
    return float(np.max(np.abs(drift @ annih.T)))


class FormationController:
    """
    Mode-dependent formation-tracking protocol, seed 000, Eq. (7), psi from Eq. (14).

    Parameters
    ----------
    A, B : array_like
        ``(n, n)`` and ``(n, q)`` agent matrices (``B`` full column rank, seed 000
        Assumption A2).
    K1, K2 : sequence of array_like
        One ``(q, n)`` tracking gain ``K_a1`` and one consensus gain ``K_a2`` per
        topology mode ``a`` (index 0 is mode 1).
    compensate : bool
        Subtract the observer's fault estimate ``f_hat`` from the command.

    Raises
    ------
    ValueError
        Bad shapes (named ``K1[mode 2]`` etc., 1-based), different numbers of ``K1`` and
        ``K2``, or rank-deficient ``B``.

    """

    def __init__(self, A: ArrayLike, B: ArrayLike, K1: Sequence[ArrayLike],
                 K2: Sequence[ArrayLike], compensate: bool = False):
        """Validate the arguments and set up; parameters are on the class."""
        self.A, self.B = _check_model(A, B)
        self.n, self.q = self.B.shape
        self.K1 = _gain_stack(K1, 'K1', self.q, self.n)
        self.K2 = _gain_stack(K2, 'K2', self.q, self.n)
        if self.K1.shape[0] != self.K2.shape[0]:
            raise ValueError(f'K1 has {self.K1.shape[0]} modes but K2 has '
                             f'{self.K2.shape[0]}')
        self.n_modes = self.K1.shape[0]
        self.compensate = bool(compensate)
        self.B_bar = np.linalg.pinv(self.B)
        self._bbar_a = self.B_bar @ self.A

    def psi(self, h: ArrayLike, hdot: ArrayLike, r: ArrayLike, rdot: ArrayLike) -> np.ndarray:
        """
        Return the feed-forward ``psi = B_bar (h' + r') - B_bar A (h + r)``, seed 000 Eq. (14).

        Parameters
        ----------
        h, hdot : array_like
            ``(n,)`` for one agent or ``(N, n)`` for all agents.
        r, rdot : array_like
            ``(n,)`` formation centre and its derivative.

        Returns
        -------
        numpy.ndarray
            ``(q,)`` or ``(N, q)``.

        """
        h = np.asarray(h, float)
        r = np.asarray(r, float)
        return ((np.asarray(hdot, float) + np.asarray(rdot, float)) @ self.B_bar.T
                - (h + r) @ self._bbar_a.T)

    @staticmethod
    def disagreement(consensus: Sequence[tuple[float, np.ndarray, np.ndarray]]
                     ) -> np.ndarray | None:
        """
        Return ``sum_j a_ij (xi_i(s_j) - xi_j(s_j))``, or None for no neighbours.

        Parameters
        ----------
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            ``(a_ij, xi_i(s_j), xi_j(s_j))`` per neighbour sample, ``xi = x - h``.

        """
        if not consensus:
            return None
        total = None
        for a_ij, xi_i, xi_j in consensus:
            term = a_ij * (np.asarray(xi_i, float) - np.asarray(xi_j, float))
            total = term if total is None else total + term
        return total

    def command(self, mode: int, e: np.ndarray,
                consensus: Sequence[tuple[float, np.ndarray, np.ndarray]],
                psi: np.ndarray, f_hat: np.ndarray | None) -> np.ndarray:
        """
        Return the actuator command ``u_i`` of seed 000, Eq. (7) (hot path, no checks).

        Parameters
        ----------
        mode : int
            Active topology mode, 0-based.
        e : numpy.ndarray
            ``(n,)`` tracking error ``x_i - h_i - r`` at the current time.
        consensus : sequence of (float, numpy.ndarray, numpy.ndarray)
            ``(a_ij, xi_i(s_j), xi_j(s_j))`` for every neighbour sample in use, with
            ``xi = x - h`` and ``s_j`` the stamp of neighbour ``j``'s sample; empty if
            no neighbour information is available.
        psi : numpy.ndarray
            ``(q,)`` feed-forward from :meth:`psi`.
        f_hat : numpy.ndarray or None
            ``(q,)`` fault estimate; used only if ``compensate`` (None means zeros).

        Returns
        -------
        numpy.ndarray
            ``(q,)`` command (before actuator faults).

        """
        u = psi - self.K1[mode] @ e
        dis = self.disagreement(consensus)
        if dis is not None:
            u = u - self.K2[mode] @ dis
        if self.compensate and f_hat is not None:
            u = u - f_hat
        return u

    def command_stacked(self, mode: int, e: np.ndarray, disagreement: np.ndarray,
                        psi: np.ndarray, f_hat: np.ndarray | None = None) -> np.ndarray:
        """
        Return the commands of all agents at once (vectorised Eq. (7)).

        Parameters
        ----------
        mode : int
            Active topology mode, 0-based.
        e : numpy.ndarray
            ``(N, n)`` tracking errors.
        disagreement : numpy.ndarray
            ``(N, n)`` rows ``sum_j a_ij (xi_i(s_j) - xi_j(s_j))``; for the delay-free
            case with Laplacian ``L`` this is ``L @ xi``.
        psi : numpy.ndarray
            ``(N, q)`` feed-forwards.
        f_hat : numpy.ndarray, optional
            ``(N, q)`` fault estimates; used only if ``compensate``.

        Returns
        -------
        numpy.ndarray
            ``(N, q)`` commands.

        """
        u = psi - e @ self.K1[mode].T - disagreement @ self.K2[mode].T
        if self.compensate and f_hat is not None:
            u = u - f_hat
        return u


def _gain_stack(gains: Sequence[ArrayLike], name: str, q: int, n: int) -> np.ndarray:
    if isinstance(gains, np.ndarray) and gains.ndim == 2:
        raise ValueError(f'{name} must be a sequence of (q, n) matrices, one per mode; '
                         f'wrap a single gain in a list')
    mats = [as_matrix(g, f'{name}[mode {k + 1}]', rows=q, cols=n)
            for k, g in enumerate(gains)]
    if not mats:
        raise ValueError(f'{name} must contain at least one mode')
    return np.stack(mats)
