"""
The unknown input observer's structure and its cheap gain choice (no LMI, no cvxpy).

Seed 004 (Liu, Jiang, Patton, Zhang, IEEE TCNS 2018), Sec. III: the augmented system
``xbar = [x; f]`` of Eq. (3), the observer matrices of Eqs. (7)-(9) from the unknowns
``H`` and ``J_1``, the structural test that decides whether any ``H, J_1`` can make ``M``
Hurwitz, the check of the error dynamics, and the pole-placement design. The observer
that runs is ``core/uio.py``; the paper's LMI design is offline (``design/uio_lmi.py``).

References
----------
Liu, Jiang, Patton, Zhang, IEEE TCNS 2018: Eq. (3) (augmented system), Eqs. (7)-(9)
(``Gamma = I - H Cbar``, ``M = Gamma Abar - J_1 Cbar``, ``J_2 = M H``, ``G = Gamma Bbar``),
Eq. (10) (error dynamics).

"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ft_formation.core.errors import GainError
from ft_formation.core.plant import as_matrix, positive_number
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['AugmentedSystem', 'DesignReport', 'UioDesignError', 'UioMatrices', 'augment',
           'check_error_dynamics', 'default_poles', 'design_placement', 'observer_matrices',
           'unobservable_mode_obstructions']

#: Eigenvalues with real part >= -_HURWITZ_TOL count as not strictly stable.
_HURWITZ_TOL = 1e-9
#: Relative singular-value threshold of the rank / PBH tests.
_RANK_TOL = 1e-9


@dataclass(frozen=True)
class AugmentedSystem:
    """
    Fault-augmented agent of seed 004, Eq. (3).

    Attributes
    ----------
    A, B, F, C : numpy.ndarray
        Agent matrices of seed 004, Eq. (1): ``(n, n)``, ``(n, m)``, ``(n, q)``, ``(p, n)``.
    Abar, Bbar, Cbar, Dbar : numpy.ndarray
        ``[[A, F], [0, 0]]``, ``[B; 0]``, ``[C, 0]``, ``[0; I_q]`` (Eq. (3)).
    n, m, q, p : int
        State, input, fault and output dimensions.

    """

    A: np.ndarray
    B: np.ndarray
    F: np.ndarray
    C: np.ndarray
    Abar: np.ndarray
    Bbar: np.ndarray
    Cbar: np.ndarray
    Dbar: np.ndarray
    n: int
    m: int
    q: int
    p: int

    @property
    def Co(self) -> np.ndarray:
        """Return ``[Cbar Abar; Cbar]``: ``M = Abar - [H, J_1] Co`` (seed 004, Eq. (7))."""
        return np.vstack([self.Cbar @ self.Abar, self.Cbar])


@dataclass
class UioMatrices:
    """
    Observer matrices of seed 004, Eqs. (4) and (7)-(9).

    Attributes
    ----------
    H, J1 : numpy.ndarray
        Design unknowns, ``(n+q, p)`` each.
    Gamma : numpy.ndarray
        ``I - H Cbar``.
    M, G, J2, J : numpy.ndarray
        ``Gamma Abar - J_1 Cbar`` (Eq. (7)), ``Gamma Bbar`` (Eq. (9)), ``M H`` (Eq. (8)),
        ``J_1 + J_2``.

    """

    H: np.ndarray
    J1: np.ndarray
    Gamma: np.ndarray
    M: np.ndarray
    G: np.ndarray
    J2: np.ndarray
    J: np.ndarray


@dataclass
class DesignReport:
    """
    How an observer design went.

    Attributes
    ----------
    design : str
        ``'paper'`` (offline, ``ft_formation.design.uio_lmi``), ``'placement'`` or
        ``'given'``: the design actually used.
    requested : str
        The design asked for.
    cause : str or None
        Why the requested design failed.
    obstructions : list of dict
        Structural obstructions found.
    solve : object or None
        ``SolveReport`` of the LMI (``ft_formation.design.certificate``), paper design.
    checks : list
        ``LmiCheck`` certificates of the recovered gains, paper design.
    eig_M : numpy.ndarray
        Eigenvalues of ``M``.
    spectral_radius : float
        Spectral radius of ``expm(M dt)`` (discrete error dynamics).
    parameters : dict
        Design parameters used (gamma, eps1, decay, poles, ...).
    discretisation_defect : float
        Sampled-data residual of the discretised Eq. (4) (0 in continuous time).

    """

    design: str
    requested: str
    cause: str | None = None
    obstructions: list = field(default_factory=list)
    solve: Any = None
    checks: list = field(default_factory=list)
    eig_M: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spectral_radius: float = float('nan')
    parameters: dict = field(default_factory=dict)
    discretisation_defect: float = float('nan')


class UioDesignError(GainError):
    """
    A UIO design that cannot be made; ``cause`` is one line, ``evidence`` the numbers.

    Parameters
    ----------
    message : str
        One-line reason.
    obstructions : list of dict, optional
        Structural obstructions with their numerical evidence.
    solve : object, optional
        The solver report, if a solver ran.

    """

    def __init__(self, message: str, obstructions: list | None = None, solve: Any = None):
        self.cause = ' '.join(str(message).split())
        self.obstructions = list(obstructions or [])
        self.solve = solve
        super().__init__(self.cause)


# --------------------------------------------------------------------------- model
def augment(A: ArrayLike, B: ArrayLike, C: ArrayLike, F: ArrayLike | None = None
            ) -> AugmentedSystem:
    """
    Build the fault-augmented system of seed 004, Eq. (3).

    Parameters
    ----------
    A, B, C : array_like
        ``(n, n)``, ``(n, m)``, ``(p, n)`` agent matrices (seed 004, Eq. (1)).
    F : array_like, optional
        ``(n, q)`` fault distribution matrix; default ``B`` (our plant's convention
        ``u_applied = u_cmd + f``).

    Returns
    -------
    AugmentedSystem
        With ``Abar = [[A, F], [0, 0]]``, ``Bbar = [B; 0]``, ``Cbar = [C, 0]``,
        ``Dbar = [0; I_q]``.

    Raises
    ------
    ValueError
        Bad shapes, or the matching condition rank(B, F) = rank(B) of seed 004,
        Assumption 2.1(2) fails (the fault then cannot be expressed in input units).

    """
    a = as_matrix(A, 'A')
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError(f'A must be square, got shape {a.shape}')
    b = as_matrix(B, 'B', rows=n)
    c = as_matrix(C, 'C', cols=n)
    f = b.copy() if F is None else as_matrix(F, 'F', rows=n)
    m, q, p = b.shape[1], f.shape[1], c.shape[0]
    rank_b = int(np.linalg.matrix_rank(b))
    rank_bf = int(np.linalg.matrix_rank(np.hstack([b, f])))
    if rank_bf != rank_b:
        raise ValueError(f'matching condition fails: rank(B, F) = {rank_bf} != rank(B) = '
                         f'{rank_b} (seed 004, Assumption 2.1(2))')
    abar = np.zeros((n + q, n + q))
    abar[:n, :n] = a
    abar[:n, n:] = f
    bbar = np.vstack([b, np.zeros((q, m))])
    cbar = np.hstack([c, np.zeros((p, q))])
    dbar = np.vstack([np.zeros((n, q)), np.eye(q)])
    return AugmentedSystem(a, b, f, c, abar, bbar, cbar, dbar, n, m, q, p)


def observer_matrices(aug: AugmentedSystem, H: ArrayLike, J1: ArrayLike) -> UioMatrices:
    """
    Return ``M, G, J_2, J, Gamma`` from the design unknowns (seed 004, Eqs. (7)-(9)).

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system (Eq. (3)).
    H, J1 : array_like
        ``(n+q, p)`` each.

    Returns
    -------
    UioMatrices
        ``Gamma = I - H Cbar``, ``M = Gamma Abar - J_1 Cbar`` (Eq. (7)), ``J_2 = M H``
        (Eq. (8)), ``J = J_1 + J_2``, ``G = Gamma Bbar`` (Eq. (9)).

    """
    na = aug.n + aug.q
    h = as_matrix(H, 'H', rows=na, cols=aug.p)
    j1 = as_matrix(J1, 'J1', rows=na, cols=aug.p)
    gamma = np.eye(na) - h @ aug.Cbar
    m = gamma @ aug.Abar - j1 @ aug.Cbar
    j2 = m @ h
    return UioMatrices(h, j1, gamma, m, gamma @ aug.Bbar, j2, j1 + j2)


# ------------------------------------------------------------- structural analysis
def unobservable_mode_obstructions(aug: AugmentedSystem, decay: float = 0.0) -> list[dict]:
    """
    Find the modes no ``H, J_1`` can move: no Hurwitz ``M`` exists, with evidence.

    ``'unobservable_mode'`` (notes_004 Sec. 2.4): an eigenvalue ``lambda`` of ``Abar``
    with ``Re lambda >= -decay`` whose eigenvector ``w`` has ``Co w = 0``
    (``Co = [Cbar Abar; Cbar]``, PBH test). Then ``M w = Abar w - [H, J_1] Co w =
    lambda w`` for **every** ``H, J_1`` (seed 004, Eq. (7)): no design gives ``M``
    Hurwitz (with that decay). Evidence: ``||Abar w - lambda w||``, ``||Co w||`` and
    ``||M w - lambda w||`` for a random ``(H, J_1)``. Pole placement (run time) and the
    LMI diagnosis of ``ft_formation.design.uio_lmi`` (offline) both use it.

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system.
    decay : float
        Required decay rate (modes with ``Re lambda < -decay`` are harmless).

    Returns
    -------
    list of dict
        Each with ``kind``, ``message`` (one line) and numerical evidence.

    """
    out = []
    na = aug.n + aug.q
    co = aug.Co
    rng = np.random.default_rng(0)
    h_r, j_r = rng.standard_normal((na, aug.p)), rng.standard_normal((na, aug.p))
    m_r = observer_matrices(aug, h_r, j_r).M
    seen: list[complex] = []
    for lam in np.linalg.eigvals(aug.Abar):
        if lam.real < -decay - _HURWITZ_TOL or any(abs(lam - s) < 1e-7 for s in seen):
            continue
        pencil = np.vstack([lam * np.eye(na) - aug.Abar, co.astype(complex)])
        _, s, vt = np.linalg.svd(pencil)
        if s[-1] > _RANK_TOL * max(1.0, s[0]) * 10:
            continue
        seen.append(complex(lam))
        w = vt[-1].conj()
        w = w / np.linalg.norm(w)
        if np.allclose(w.imag, 0.0):
            w = w.real * np.sign(w.real[np.argmax(np.abs(w.real))])
        res_a = float(np.linalg.norm(aug.Abar @ w - lam * w))
        res_c = float(np.linalg.norm(co @ w))
        res_m = float(np.linalg.norm(m_r @ w - lam * w))
        out.append({
            'kind': 'unobservable_mode', 'eigenvalue': complex(lam), 'w': w,
            'Abar_residual': res_a, 'Co_residual': res_c, 'M_residual_random': res_m,
            'message': (f'M has the eigenvalue {_fmt(lam)} for every H, J1: w = '
                        f'{_fmt_vec(w)} satisfies Abar w = lambda w and Cbar w = '
                        f'Cbar Abar w = 0 (||Abar w - lambda w|| = {res_a:.1e}, '
                        f'||[Cbar Abar; Cbar] w|| = {res_c:.1e}; random H, J1: '
                        f'||M w - lambda w|| = {res_m:.1e}), this fault/state direction is '
                        f'unobservable'),
        })
    return out


def _fmt(lam: complex) -> str:
    lam = complex(lam)
    if abs(lam.imag) < 1e-12:
        return f'{lam.real:.4g}'
    return f'{lam.real:.4g}{lam.imag:+.4g}j'


def _fmt_vec(w: np.ndarray) -> str:
    w = np.asarray(w)
    if np.iscomplexobj(w):
        return '[' + ', '.join(_fmt(v + 0.0) for v in w) + ']'
    return '[' + ', '.join(f'{v + 0.0:.3g}' for v in np.where(np.abs(w) < 5e-13, 0.0, w)) + ']'


# ------------------------------------------------------------------ verification
def check_error_dynamics(M: ArrayLike, dt: float, min_decay: float = 0.0) -> dict:
    """
    Verify the observer error dynamics before use (seed 004, Eqs. (7), (10)).

    Parameters
    ----------
    M : array_like
        ``(n+q, n+q)`` observer matrix ``Gamma Abar - J_1 Cbar``.
    dt : float
        Control period (s).
    min_decay : float
        Required decay rate: every eigenvalue must have ``Re < -min_decay``.

    Returns
    -------
    dict
        ``eig_M``, ``max_real`` (continuous), ``Phi_M = expm(M dt)`` and its
        ``spectral_radius``.

    Raises
    ------
    GainError
        If ``M`` is not Hurwitz (or slower than ``min_decay``) or ``expm(M dt)`` is not
        Schur (one line each).

    """
    m = np.asarray(M, dtype=float)
    if not np.all(np.isfinite(m)):
        raise GainError('uio: M has non-finite entries')
    eig = np.linalg.eigvals(m)
    worst = eig[np.argmax(eig.real)]
    if worst.real >= -min_decay - _HURWITZ_TOL:
        what = 'not Hurwitz' if min_decay <= 0 else f'slower than the decay {min_decay:g}'
        raise GainError(f'uio: M = Gamma Abar - J1 Cbar is {what}: eigenvalue '
                        f'{_fmt(worst)} (seed 004, Eq. (7) needs M Hurwitz)')
    phi = scipy.linalg.expm(m * float(dt))
    rho = float(np.max(np.abs(np.linalg.eigvals(phi))))
    if not rho < 1.0:
        raise GainError(f'uio: discrete error dynamics expm(M dt) have spectral radius '
                        f'{rho:.6g} >= 1 (dt = {dt:g} s)')
    return {'eig_M': eig, 'max_real': float(worst.real), 'Phi_M': phi,
            'spectral_radius': rho}


# ------------------------------------------------------------- placement design
def default_poles(size: int, decay: float = 3.0) -> np.ndarray:
    """Return ``size`` distinct real poles from ``-decay`` to ``-2 decay``."""
    decay = positive_number(decay, 'decay')
    return -decay * (1.0 + np.linspace(0.0, 1.0, size))


def design_placement(aug: AugmentedSystem, poles: ArrayLike | None = None,
                     decay: float = 3.0) -> tuple[np.ndarray, np.ndarray, DesignReport]:
    """
    Fallback design: place the eigenvalues of ``M`` with ``[H, J_1]``.

    Seed 004, Eq. (7) reads ``M = (I - H Cbar) Abar - J_1 Cbar = Abar - [H, J_1] Co`` with
    ``Co = [Cbar Abar; Cbar]``: ``M`` is the closed loop of the dual pair
    ``(Abar^T, Co^T)`` with the gain ``[H, J_1]^T``. Seed 004 puts no decoupling
    constraint on ``H`` (Remark 3.2; ``Gamma Dbar = Dbar`` for every ``H`` since
    ``Cbar Dbar = 0``), so ``H`` and ``J_1`` are both free and ``M`` can be given any
    spectrum iff ``(Abar, Co)`` is observable; Eqs. (8)-(9) then give ``J_2, G`` and the
    error obeys Eq. (10) exactly. ``Co`` may have dependent rows, so it is reduced to
    ``Co = U_r S_r V_r^T``; ``scipy.signal.place_poles(Abar^T, V_r, poles)`` gives
    ``K_r`` and ``[H, J_1] = K_r S_r^-1 U_r^T`` (so ``[H, J_1] Co = K_r V_r^T``).

    If ``(Abar, Co)`` is not observable but its unobservable modes are all faster than
    ``-decay`` (detectable with margin), the gain is the dual LQR gain of
    ``(Abar + decay I, V_r^T)`` (``scipy.linalg.solve_continuous_are``), which makes
    every controllable mode of the dual faster than ``-decay``. An unobservable mode
    with ``Re >= -decay`` (e.g. at 0: a fault that never reaches the output) makes the
    design impossible.

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system.
    poles : array_like, optional
        ``n+q`` desired eigenvalues of ``M`` (conjugate pairs for complex ones); default
        :func:`default_poles` of ``decay``.
    decay : float
        Decay rate for the default poles and the detectable branch. Default 3 (1/s).

    Returns
    -------
    H, J1 : numpy.ndarray
        The design unknowns.
    report : DesignReport
        Eigenvalues and parameters.

    Raises
    ------
    UioDesignError
        An unobservable mode with ``Re >= -decay`` (named, with its evidence), or
        ``place_poles`` fails.

    """
    decay = positive_number(decay, 'decay')
    na, p = aug.n + aug.q, aug.p
    co = aug.Co
    if poles is None:
        target = default_poles(na, decay)
    else:
        target = np.asarray(poles, dtype=complex).reshape(-1)
        if np.allclose(target.imag, 0.0):
            target = target.real
        if target.size != na:
            raise UioDesignError(f'uio placement: {target.size} poles given, M is '
                                 f'{na} x {na}')
        if np.any(target.real >= 0):
            raise UioDesignError('uio placement: every pole must have a negative real part')
    u, s, vt = np.linalg.svd(co)
    rank = int(np.sum(s > _RANK_TOL * max(1.0, s[0])))
    if rank == 0:
        raise UioDesignError('uio placement: [Cbar Abar; Cbar] = 0, nothing is measured')
    u_r, s_r, v_r = u[:, :rank], s[:rank], vt[:rank].T
    obs = unobservable_mode_obstructions(aug, 0.0)
    # Any unobservable mode (also a stable one) defeats place_poles: decide the branch.
    all_unobs = _unobservable_modes(aug.Abar, co)
    params: dict[str, Any] = {'decay': decay}
    if obs:
        raise UioDesignError('uio placement impossible: ' + '; '.join(o['message'] for o in obs),
                             obs)
    if not all_unobs:
        # Imported here: scipy.signal costs ~0.2 s of CPU at import (scipy 1.17 parses
        # its docstrings), paid by every node that loads a scenario otherwise.
        import scipy.signal
        try:
            res = scipy.signal.place_poles(aug.Abar.T, v_r, target)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise UioDesignError(f'uio placement: place_poles failed: {exc}') from None
        k_r = np.real(res.gain_matrix.T)
        params['poles'] = np.asarray(target)
        branch = 'place_poles'
    else:
        slow = [lam for lam in all_unobs if lam.real >= -decay - _HURWITZ_TOL]
        if slow:
            raise UioDesignError(
                f'uio placement: unobservable mode {_fmt(slow[0])} of (Abar, [Cbar Abar; '
                f'Cbar]) is slower than the decay {decay:g}; lower the decay')
        shifted = aug.Abar + decay * np.eye(na)
        x = scipy.linalg.solve_continuous_are(shifted.T, v_r, np.eye(na), np.eye(rank))
        k_r = x @ v_r
        params['unobservable_stable_modes'] = all_unobs
        branch = 'dual_lqr'
    k = k_r @ np.diag(1.0 / s_r) @ u_r.T
    h, j1 = k[:, :p], k[:, p:]
    params['branch'] = branch
    return h, j1, DesignReport('placement', 'placement', parameters=params)


def _unobservable_modes(a: np.ndarray, c: np.ndarray) -> list[complex]:
    """Return the eigenvalues of ``a`` that fail the PBH observability test with ``c``."""
    na = a.shape[0]
    out: list[complex] = []
    for lam in np.linalg.eigvals(a):
        if any(abs(lam - s) < 1e-7 for s in out):
            continue
        sv = np.linalg.svd(np.vstack([lam * np.eye(na) - a, c.astype(complex)]),
                           compute_uv=False)
        if sv[-1] <= _RANK_TOL * max(1.0, sv[0]) * 10:
            out.append(complex(lam))
    return out
