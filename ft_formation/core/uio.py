"""
Decentralised unknown input observer (UIO) of seed 004 for simultaneous state and fault estimation.

Seed 004 (Liu, Jiang, Patton, Zhang, IEEE TCNS 2018), Sec. III, with the equations as
``../shared/papers/notes_004.md`` reconstructs them (the OCR is damaged; notes Sec. 2).

Agent (seed 004, Eq. (1))::

    x' = A x + B u + F f + xi(x, t),      y = C x

Augmented with the fault, ``xbar = [x; f]`` and ``d = f'`` (seed 004, Eq. (3))::

    xbar' = Abar xbar + Bbar u + xibar + Dbar d,    y = Cbar xbar
    Abar = [[A, F], [0, 0]],  Bbar = [B; 0],  Dbar = [0; I_q],  Cbar = [C, 0]

Observer (seed 004, Eq. (4))::

    z' = M z + G u + J y,      xbar_hat = z + H y

with the design unknowns ``H`` and ``J_1`` and (seed 004, Eqs. (7)-(9))::

    Gamma = I - H Cbar,  M = Gamma Abar - J_1 Cbar (Hurwitz),  J_2 = M H,  J = J_1 + J_2,
    G = Gamma Bbar

so that the error ``e = xbar - xbar_hat`` obeys (seed 004, Eq. (10))::

    e' = M e + Gamma xibar + Gamma Dbar d.

Conventions of this package and departures, each repeated next to the code:

* **Fault units.** Our plant applies ``u_applied = u_cmd + f`` (``B f``, ``f`` in input
  units). Seed 004 writes ``F f`` with the matching condition rank(B, F) = rank(B)
  (Assumption 2.1(2)), so ``F f = B (B^+ F f)``: with the default ``F = B`` the paper's
  ``f`` *is* ours; for a general ``F`` the observer estimates the paper's ``f`` and
  reports ``f_hat = B^+ F f_hat_paper`` in input units (``f_hat_paper`` keeps the
  paper's).
* **Interaction term.** ``xi_i`` depends on the other agents' states and is not
  available to agent ``i`` (seed 004, decentralised FE hierarchy, notes Sec. 1.4): the
  observer does not use it, exactly as Eq. (4). The design LMI carries it as the paper
  does, through the ``-eps_1c I`` block with ``P Gamma`` (``Omega_c25`` of Eq. (15));
  its Lipschitz bound ``eps_1c E^T E`` (Assumption 2.2) sits in the state block
  ``Omega_c11`` of the joint LMI (15), which belongs to the FTC part (reported as
  ``DesignReport.ftc_coupling``). Our simulated agents have no interaction term
  (``xi = 0``), so the tests run with ``xi = 0``.
* **Discretisation.** The observer is continuous-time as in the paper. For a control
  period ``dt`` its own linear ODE (4) is discretised exactly (one matrix exponential)
  with ``u`` held over the step (the actuator holds it, so this is exact) and ``y``
  reconstructed over the step by a hold: ``hold='start'`` is the plain zero-order hold
  ``y(t) = y_k``, ``z+ = Phi_M z + Gamma_G u + Gamma_J y_k``; ``hold='mean'`` holds
  ``(y_k + y_k+1)/2``; ``hold='foh'`` (default) interpolates ``y`` linearly between the two
  samples that bound the step (both are known when :meth:`UnknownInputObserver.update`
  runs). Departure from a plain ZOH of ``y``, and why: the sampled error is
  ``e+ = Phi_M e + R xbar + S u`` (``Phi_M = expm(M dt)``); in continuous time Eqs.
  (7)-(9) make the residuals vanish, sampled they do not: the ZOH leaves
  ``R ~ (dt^2/2) J Cbar Abar`` (half a period of lag on ``y``), i.e. a bias proportional
  to the output *rate*, which grows with the velocity when only positions are measured
  (``DesignReport.discretisation_defect`` quantifies it; ``test_uio.py`` compares). The
  homogeneous discrete error dynamics are ``Phi_M`` for every hold;
  :func:`check_error_dynamics` verifies ``M`` Hurwitz and ``Phi_M`` Schur before use.

Designs (``design=``):

* ``'paper'``: the observer block of seed 004's joint LMI (15) (Theorem 4.1), see
  :func:`design_paper`; infeasibility is diagnosed with its structural cause
  (:func:`structural_obstructions`).
* ``'placement'``: the fallback, :func:`design_placement`: ``[H, J_1]`` places the
  eigenvalues of ``M = Abar - [H, J_1] [Cbar Abar; Cbar]`` (an identity of Eq. (7)) on
  the dual pair with ``scipy.signal.place_poles``.
* ``'given'``: explicit ``H`` and ``J1`` (checked like any other design).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any
import warnings

from ft_formation.core.errors import GainError
from ft_formation.core.observer import positive_number
from ft_formation.core.plant import as_matrix, zoh_discretise
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg
import scipy.signal

__all__ = [
    'AugmentedSystem', 'UioMatrices', 'DesignReport', 'UioDesignError', 'augment',
    'observer_matrices', 'structural_obstructions', 'design_paper', 'design_placement',
    'check_error_dynamics', 'UnknownInputObserver', 'make_uio',
]

#: Eigenvalues with real part >= -_HURWITZ_TOL count as not strictly stable.
_HURWITZ_TOL = 1e-9
#: Relative singular-value threshold of the rank / PBH tests.
_RANK_TOL = 1e-9
#: Strictness margin of the LMIs (the solver sees ``LMI <= -margin I``, ``P >= margin I``).
_LMI_MARGIN = 1e-6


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
        ``'paper'``, ``'placement'`` or ``'given'``: the design actually used.
    requested : str
        The design asked for.
    cause : str or None
        Why the requested design was not used (fallback) or failed.
    obstructions : list of dict
        Structural obstructions found (:func:`structural_obstructions`).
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
    ftc_coupling : dict
        What the FTC part of seed 004 (Eq. (15), ``Omega_c11``) must absorb:
        ``eps1`` and ``EtE = E^T E``.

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
    ftc_coupling: dict = field(default_factory=dict)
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
def _null_space(mat: np.ndarray, cols: int) -> np.ndarray:
    """Return an orthonormal basis ``(cols, k)`` of the null space of ``mat``."""
    if mat.size == 0:
        return np.eye(cols)
    _, s, vt = np.linalg.svd(mat)
    tol = _RANK_TOL * max(1.0, s[0] if s.size else 0.0)
    rank = int(np.sum(s > tol))
    return vt[rank:].T.conj()


def structural_obstructions(aug: AugmentedSystem, decay: float = 0.0) -> list[dict]:
    """
    Find what makes the paper's LMI infeasible or no Hurwitz ``M`` exist, with evidence.

    Two obstructions are tested (notes_004 Sec. 2.4):

    * ``'CF_rank'``: rank(C F) < q. The ``(2, 2)`` block of ``He(P M)`` with the
      block-diagonal ``P = diag(P_1, P_2)`` of Theorem 4.1 is ``Omega_c3 = He(-X_5 C F)``
      (seed 004, Eq. (15)); for ``v`` in null(C F) the LMI's quadratic form along
      ``[0_n; v; 0; ...]`` is ``v^T Omega_c3 v + 2 decay v^T P_2 v >= 0`` for every
      ``X_5``, so the strict LMI (15) cannot hold. Evidence: ``||C F v||``.
    * ``'unobservable_mode'``: an eigenvalue ``lambda`` of ``Abar`` with
      ``Re lambda >= -decay`` whose eigenvector ``w`` has ``Co w = 0``
      (``Co = [Cbar Abar; Cbar]``, PBH test). Then ``M w = Abar w - [H, J_1] Co w =
      lambda w`` for **every** ``H, J_1`` (seed 004, Eq. (7)): no design gives ``M``
      Hurwitz (with that decay). Evidence: ``||Abar w - lambda w||``, ``||Co w||`` and
      ``||M w - lambda w||`` for a random ``(H, J_1)``.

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
    cf = aug.C @ aug.F
    rank_cf = int(np.linalg.matrix_rank(cf, tol=_RANK_TOL * max(1.0, np.abs(cf).max(initial=0))))
    if rank_cf < aug.q:
        v = _null_space(cf, aug.q)[:, 0].real
        out.append({
            'kind': 'CF_rank', 'rank_CF': rank_cf, 'q': aug.q, 'v': v,
            'CFv_norm': float(np.linalg.norm(cf @ v)),
            'message': (f'rank(C F) = {rank_cf} < q = {aug.q}: the fault does not reach the '
                        f'output directly; for v in null(C F) (||C F v|| = '
                        f'{np.linalg.norm(cf @ v):.1e}) the diagonal block Omega_c3 = '
                        f'He(-X5 C F) of LMI (15) vanishes along [0; v] for every X5'),
        })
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


# ------------------------------------------------------------------ paper design
def _paper_parameters(aug: AugmentedSystem, gamma: float, eps1: float, Ce: ArrayLike | None,
                      decay: float) -> tuple[float, float, np.ndarray, float]:
    gamma = positive_number(gamma, 'gamma')
    eps1 = positive_number(eps1, 'eps1')
    decay = _nonnegative(decay, 'decay')
    na = aug.n + aug.q
    ce = np.ones((1, na)) if Ce is None else as_matrix(np.atleast_2d(Ce), 'Ce', cols=na)
    return gamma, eps1, ce, decay


def paper_lmi_value(aug: AugmentedSystem, P1: np.ndarray, P2: np.ndarray, mats: UioMatrices,
                    gamma: float, eps1: float, Ce: np.ndarray, decay: float = 0.0
                    ) -> np.ndarray:
    """
    Evaluate the observer block of seed 004's LMI (15) at given ``P`` and gains.

    The block is rows/columns 2, 3, 5, 6 of Eq. (15) (one agent; the ``I_N (x)`` blocks
    are block diagonal)::

        [ He(P M) + 2 decay P   P Dbar      P Gamma     Ce^T ]
        [ *                     -gamma I    0           0    ]
        [ *                     *           -eps1 I     0    ]
        [ *                     *           *           -I   ]

    with ``P = diag(P_1, P_2)``; ``He(P M)`` expands to ``Omega_c1, Omega_c2, Omega_c3``,
    ``P Dbar = Omega_c23``, ``P Gamma = Omega_c25``, ``Ce^T = Omega_c26``. The term
    ``2 decay P`` is our addition (``decay = 0`` is the printed LMI).

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system.
    P1, P2 : numpy.ndarray
        ``(n, n)`` and ``(q, q)`` Lyapunov blocks.
    mats : UioMatrices
        The observer matrices.
    gamma, eps1 : float
        ``gamma_c`` and ``eps_1c``.
    Ce : numpy.ndarray
        ``(r, n+q)`` performance weight ``[C_ecx, C_ecf]``.
    decay : float
        Decay-rate shift.

    Returns
    -------
    numpy.ndarray
        The symmetric LMI matrix, which must be negative definite.

    """
    na = aug.n + aug.q
    q, r = aug.q, Ce.shape[0]
    p = scipy.linalg.block_diag(P1, P2)
    pm = p @ mats.M
    top = np.hstack([pm + pm.T + 2.0 * decay * p, p @ aug.Dbar, p @ mats.Gamma, Ce.T])
    row2 = np.hstack([(p @ aug.Dbar).T, -gamma * np.eye(q), np.zeros((q, na + r))])
    row3 = np.hstack([(p @ mats.Gamma).T, np.zeros((na, q)), -eps1 * np.eye(na),
                      np.zeros((na, r))])
    row4 = np.hstack([Ce, np.zeros((r, q + na)), -np.eye(r)])
    lmi = np.vstack([top, row2, row3, row4])
    return 0.5 * (lmi + lmi.T)


def design_paper(aug: AugmentedSystem, gamma: float = 1.0, eps1: float = 100.0,
                 Ce: ArrayLike | None = None, decay: float = 0.0,
                 solvers: tuple = ('CLARABEL', 'SCS')) -> tuple[np.ndarray, np.ndarray,
                                                                DesignReport]:
    """
    Design ``H, J_1`` with the observer block of seed 004's LMI (15) (Theorem 4.1).

    Decision variables (seed 004, Theorem 4.1): ``P_c1 = P_1 > 0`` (n x n),
    ``P_c2 = P_2 > 0`` (q x q), ``X_3, X_4`` (n x p), ``X_5, X_6`` (q x p), with

    ``Omega_c1 = He(P_1 A - X_3 C A - X_4 C)``,
    ``Omega_c2 = P_1 F - X_3 C F - A^T C^T X_5^T - C^T X_6^T``,
    ``Omega_c3 = He(-X_5 C F)``, ``Omega_c23 = [0; P_2]``,
    ``Omega_c25 = [[P_1 - X_3 C, 0], [-X_5 C, P_2]]``, ``Omega_c26 = [C_ecx, C_ecf]^T``;

    the LMI is rows/columns 2, 3, 5, 6 of (15) (see :func:`paper_lmi_value`), a
    principal sub-matrix of (15) and hence necessary for it; on its own it is the H-inf
    condition of the error system (10): ``V = e^T P e`` gives
    ``V' + z_e^T z_e < gamma d^T d + eps1 xibar^T xibar`` (seed 004, Eqs. (16), (19)).
    The controller rows of (15) (``Q_c0, X_1, X_2``) are the FTC part (not here). Gains
    as the paper recovers them: ``H_1 = P_1^-1 X_3``, ``J_11 = P_1^-1 X_4``,
    ``H_2 = P_2^-1 X_5``, ``J_12 = P_2^-1 X_6``, ``H = [H_1; H_2]``,
    ``J_1 = [J_11; J_12]``.

    Before solving, :func:`structural_obstructions` looks for the causes of
    infeasibility; the solver still runs, and the recovered gains are certified
    (``ft_formation.design.certificate.certify``) on the LMI *re-evaluated* from
    ``P_1, P_2, H, J_1`` in numpy.

    Parameters
    ----------
    aug : AugmentedSystem
        The augmented system.
    gamma : float
        ``gamma_c``: attenuation of ``d = f'`` (as printed, ``-gamma I`` in (15), i.e.
        ``||z_e|| < sqrt(gamma) ||d||``; notes Sec. 3.1 on gamma vs gamma^2). Default 1.
    eps1 : float
        ``eps_1c``, the multiplier of the interaction channel. Default 100: our agents have
        no interaction (``E = 0``), so ``(eps_1c + eps_2c) E^T E`` in ``Omega_c11`` vanishes
        for any ``eps_1c`` and a large value removes the weight on the absent channel
        (the paper's 1 makes the LMI infeasible for a double integrator with ``F = B``:
        an interaction along ``B`` is indistinguishable from a fault).
    Ce : array_like, optional
        ``(r, n+q)`` performance weight ``[C_ecx, C_ecf]``; default a row of ones.
    decay : float
        Extra ``2 decay P`` on ``He(P M)`` (departure, not in the paper): guarantees
        ``Re eig(M) < -decay``. ``0`` is the printed LMI.
    solvers : tuple of str
        cvxpy solvers, tried in order.

    Returns
    -------
    H, J1 : numpy.ndarray
        The design unknowns.
    report : DesignReport
        Solver report, certificates, eigenvalues.

    Raises
    ------
    UioDesignError
        Infeasible (message: the structural cause if one was found, else the solver
        status) or the recovered gains fail their certificate.

    """
    import cvxpy as cp
    from ft_formation.design.certificate import certify, solve

    gamma, eps1, ce, decay = _paper_parameters(aug, gamma, eps1, Ce, decay)
    n, q, p = aug.n, aug.q, aug.p
    na, r = n + q, ce.shape[0]
    a, f, c = aug.A, aug.F, aug.C
    obstructions = structural_obstructions(aug, decay)
    p1 = cp.Variable((n, n), symmetric=True, name='P_c1')
    p2 = cp.Variable((q, q), symmetric=True, name='P_c2')
    x3, x4 = cp.Variable((n, p), name='X_3'), cp.Variable((n, p), name='X_4')
    x5, x6 = cp.Variable((q, p), name='X_5'), cp.Variable((q, p), name='X_6')
    z = np.zeros
    om1 = p1 @ a - x3 @ c @ a - x4 @ c                      # seed 004, Eq. (15), Omega_c1
    om2 = p1 @ f - x3 @ c @ f - a.T @ c.T @ x5.T - c.T @ x6.T   # Omega_c2
    om3 = -x5 @ c @ f                                        # Omega_c3 = He(-X5 C F)
    om22 = cp.bmat([[om1 + om1.T + 2 * decay * p1, om2],
                    [om2.T, om3 + om3.T + 2 * decay * p2]])
    om23 = cp.vstack([z((n, q)), p2])                        # Omega_c23 = P Dbar
    om25 = cp.bmat([[p1 - x3 @ c, z((n, q))], [-x5 @ c, p2]])  # Omega_c25 = P Gamma
    lmi = cp.bmat([
        [om22, om23, om25, ce.T],
        [om23.T, -gamma * np.eye(q), z((q, na)), z((q, r))],
        [om25.T, z((na, q)), -eps1 * np.eye(na), z((na, r))],
        [ce, z((r, q)), z((r, na)), -np.eye(r)],
    ])
    size = lmi.shape[0]
    lmi_sym = 0.5 * (lmi + lmi.T)
    problem = cp.Problem(cp.Minimize(0), [
        lmi_sym << -_LMI_MARGIN * np.eye(size),
        p1 >> _LMI_MARGIN * np.eye(n), p2 >> _LMI_MARGIN * np.eye(q)])
    report = solve(problem, solvers=solvers)
    params = {'gamma': gamma, 'eps1': eps1, 'Ce': ce, 'decay': decay}
    if not report.feasible or p1.value is None:
        if obstructions:
            cause = '; '.join(o['message'] for o in obstructions)
        else:
            cause = f'solver status {report.status!r} ({report.solver}), no structural cause found'
        raise UioDesignError(f'uio paper design (seed 004, Eq. (15)) infeasible: {cause}',
                             obstructions, report)
    v1, v2 = np.asarray(p1.value), np.asarray(p2.value)
    h = np.vstack([np.linalg.solve(v1, x3.value), np.linalg.solve(v2, x5.value)])
    j1 = np.vstack([np.linalg.solve(v1, x4.value), np.linalg.solve(v2, x6.value)])
    mats = observer_matrices(aug, h, j1)
    checks = certify([
        ('observer block of LMI (15)', paper_lmi_value(aug, v1, v2, mats, gamma, eps1, ce,
                                                       decay), '<'),
        ('P_c1', v1, '>'), ('P_c2', v2, '>')])
    bad = [chk for chk in checks if not chk.ok]
    if bad:
        raise UioDesignError(
            f'uio paper design: solver reported {report.status!r} but the recovered gains '
            f'fail the certificate of {bad[0].name} (margin {bad[0].margin:.3g})',
            obstructions, report)
    rep = DesignReport('paper', 'paper', obstructions=obstructions, solve=report,
                       checks=checks, parameters=params)
    return h, j1, rep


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
    obs = [o for o in structural_obstructions(aug, 0.0) if o['kind'] == 'unobservable_mode']
    # Any unobservable mode (also a stable one) defeats place_poles: decide the branch.
    all_unobs = _unobservable_modes(aug.Abar, co)
    params: dict[str, Any] = {'decay': decay}
    if obs:
        raise UioDesignError('uio placement impossible: ' + '; '.join(o['message'] for o in obs),
                             obs)
    if not all_unobs:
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


# ---------------------------------------------------------------------- observer
class UnknownInputObserver:
    """
    Seed 004's decentralised UIO (Eq. (4)) for one agent, discretised for ``dt``.

    Parameters
    ----------
    A, B, Cy : array_like
        Agent matrices (seed 004, Eq. (1): ``A, B, C``).
    dt : float
        Control period (s).
    F : array_like, optional
        ``(n, q)`` fault matrix of seed 004 with rank(B, F) = rank(B); default ``B`` (then
        the paper's ``f`` equals our input-units fault).
    design : str
        ``'paper'`` (default: LMI (15), falling back to ``'placement'`` with a warning
        naming the cause), ``'placement'`` or ``'given'`` (needs ``H`` and ``J1``).
    poles : array_like, optional
        Placement poles (``n+q``).
    decay : float, optional
        Paper design: the LMI decay shift (default 0, the printed LMI). Placement:
        default poles from ``-decay`` to ``-2 decay`` (default 3).
    gamma, eps1, Ce : optional
        Paper-design weights, see :func:`design_paper`.
    H, J1 : array_like, optional
        Gains for ``design='given'``.
    fallback : bool
        Allow the paper design to fall back to placement (default True).
    hold : str
        ``'foh'`` (default, linear ``y`` over a step), ``'mean'`` or ``'start'`` (plain
        zero-order hold of ``y``); see the module notes.
    E : array_like, optional
        Interaction bound of Assumption 2.2 (``sqrt(alpha_i) E_i``); only reported for the
        FTC part (``report.ftc_coupling``), the observer LMI does not contain it.

    Raises
    ------
    ValueError
        Bad arguments.
    GainError
        No usable design (:class:`UioDesignError` names the cause), or the error dynamics
        fail :func:`check_error_dynamics`.

    """

    name = 'uio'

    def __init__(self, A: ArrayLike, B: ArrayLike, Cy: ArrayLike, dt: float,
                 F: ArrayLike | None = None, design: str = 'paper',
                 poles: ArrayLike | None = None, decay: float | None = None,
                 gamma: float = 1.0, eps1: float = 100.0, Ce: ArrayLike | None = None,
                 H: ArrayLike | None = None, J1: ArrayLike | None = None,
                 fallback: bool = True, hold: str = 'foh', E: ArrayLike | None = None):
        """Validate, design, check and discretise; parameters are on the class."""
        self.aug = augment(A, B, Cy, F)
        self.dt = positive_number(dt, 'dt')
        if hold not in ('foh', 'mean', 'start'):
            raise ValueError(f"hold must be 'foh', 'mean' or 'start', got {hold!r}")
        self.hold = hold
        if design not in ('paper', 'placement', 'given'):
            raise ValueError(f"design must be 'paper', 'placement' or 'given', got {design!r}")
        aug = self.aug
        self.n, self.q, self.p = aug.n, aug.m, aug.p     # q: input-units fault size
        if design == 'given':
            if H is None or J1 is None:
                raise ValueError("design 'given' needs H and J1")
            h, j1 = as_matrix(H, 'H'), as_matrix(J1, 'J1')
            rep = DesignReport('given', 'given')
        elif design == 'paper':
            try:
                h, j1, rep = design_paper(aug, gamma, eps1, Ce, 0.0 if decay is None else decay)
            except UioDesignError as exc:
                if not fallback:
                    raise
                warnings.warn(f'{exc.cause}; falling back to pole placement', stacklevel=2)
                h, j1, rep = design_placement(aug, poles, 3.0 if decay is None or decay <= 0
                                              else decay)
                rep.requested, rep.cause = 'paper', exc.cause
                rep.obstructions, rep.solve = exc.obstructions, exc.solve
        else:
            h, j1, rep = design_placement(aug, poles, 3.0 if decay is None else decay)
        self.matrices = observer_matrices(aug, h, j1)
        chk = check_error_dynamics(self.matrices.M, self.dt)
        rep.eig_M, rep.spectral_radius = chk['eig_M'], chk['spectral_radius']
        etE = None if E is None else as_matrix(E, 'E').T @ as_matrix(E, 'E')
        rep.ftc_coupling = {'eps1': float(eps1), 'EtE': etE}
        self.report = rep
        mats = self.matrices
        self.Phi, self.Gamma_G, self.Gamma_J, self.Gamma_V = _discretise(
            mats.M, mats.G, mats.J, self.dt)
        rep.discretisation_defect = self._defect()
        # f_hat in input units: F f = B (B^+ F f) under the matching condition.
        self.T_f = np.linalg.pinv(aug.B) @ aug.F
        self._z = np.zeros(aug.n + aug.q)
        self._y_prev = np.zeros(aug.p)
        self._xbar_hat = np.zeros(aug.n + aug.q)
        self.reset(np.zeros(aug.n))

    def _defect(self) -> float:
        """
        Return the sampled-data residual of the error dynamics (0 in continuous time).

        With ``xbar+ = Phibar xbar + Gammabar u`` (exact for ``f`` held over the step),
        ``e+ = Phi_M e + R xbar + S u``: with ``y_k+1 = Cbar (Phibar xbar + Gammabar u)``
        substituted into the hold, ``R = Gamma Phibar - Phi_M Gamma - (y-coefficient)`` and
        ``S = Gamma Gammabar - Gamma_G - (u part of y_k+1)``. Returns
        ``max(||R||, ||S||)`` (2-norms).
        """
        aug, mats = self.aug, self.matrices
        phib, (gamb,) = zoh_discretise(aug.Abar, [aug.Bbar], self.dt)
        na = aug.n + aug.q
        c_next_x, c_next_u = aug.Cbar @ phib, aug.Cbar @ gamb
        c_now = aug.Cbar
        if self.hold == 'start':
            y_x, y_u = self.Gamma_J @ c_now, np.zeros((na, aug.m))
        elif self.hold == 'mean':
            y_x = self.Gamma_J @ (0.5 * (c_now + c_next_x))
            y_u = self.Gamma_J @ (0.5 * c_next_u)
        else:
            y_x = self.Gamma_J @ c_now + self.Gamma_V @ (c_next_x - c_now) / self.dt
            y_u = self.Gamma_V @ c_next_u / self.dt
        res_x = mats.Gamma @ phib - self.Phi @ mats.Gamma - y_x
        res_u = mats.Gamma @ gamb - self.Gamma_G - y_u
        return float(max(np.linalg.norm(res_x, 2), np.linalg.norm(res_u, 2)))

    @property
    def x_hat(self) -> np.ndarray:
        """Return the ``(n,)`` state estimate (first ``n`` entries of ``xbar_hat``)."""
        return self._xbar_hat[:self.n].copy()

    @property
    def f_hat_paper(self) -> np.ndarray:
        """Return the paper's fault estimate (last ``q`` entries of ``xbar_hat``)."""
        return self._xbar_hat[self.n:].copy()

    @property
    def f_hat(self) -> np.ndarray:
        """Return the fault estimate in input units, ``B^+ F f_hat_paper``."""
        return self.T_f @ self._xbar_hat[self.n:]

    def reset(self, x0_hat: ArrayLike, f0_hat: ArrayLike | None = None) -> None:
        """
        Restart from ``xbar_hat = [x0_hat; f0_hat]`` (``f0_hat`` in the paper's units).

        The measurement at the restart is taken as ``y0 = C x0_hat``, so
        ``z0 = xbar_hat0 - H y0`` (Eq. (4)).

        Parameters
        ----------
        x0_hat : array_like
            ``(n,)`` initial state estimate.
        f0_hat : array_like, optional
            ``(q,)`` initial fault estimate (paper's ``f``), default zeros.

        """
        x0 = np.asarray(x0_hat, dtype=float).reshape(-1)
        if x0.size != self.n:
            raise ValueError(f'x0_hat must have {self.n} entries, got {x0.size}')
        qf = self.aug.q
        f0 = np.zeros(qf) if f0_hat is None else np.asarray(f0_hat, dtype=float).reshape(-1)
        if f0.size != qf:
            raise ValueError(f'f0_hat must have {qf} entries, got {f0.size}')
        self._xbar_hat = np.concatenate([x0, f0])
        self._y_prev = self.aug.C @ x0
        self._z = self._xbar_hat - self.matrices.H @ self._y_prev

    def update(self, u_cmd: ArrayLike, y: ArrayLike) -> None:
        """
        Advance Eq. (4) over the step just ended, then read ``xbar_hat = z + H y``.

        Parameters
        ----------
        u_cmd : array_like
            ``(m,)`` command of the step just ended (before faults).
        y : array_like
            ``(p,)`` measurement after the step.

        """
        u = np.asarray(u_cmd, dtype=float).reshape(-1)
        yv = np.asarray(y, dtype=float).reshape(-1)
        if u.size != self.aug.m or yv.size != self.p:
            raise ValueError(f'u_cmd must have {self.aug.m} and y {self.p} entries, got '
                             f'{u.size} and {yv.size}')
        if self.hold == 'foh':
            slope = (yv - self._y_prev) / self.dt
            self._z = (self.Phi @ self._z + self.Gamma_G @ u + self.Gamma_J @ self._y_prev
                       + self.Gamma_V @ slope)
        else:
            y_hold = 0.5 * (self._y_prev + yv) if self.hold == 'mean' else self._y_prev
            self._z = self.Phi @ self._z + self.Gamma_G @ u + self.Gamma_J @ y_hold
        self._xbar_hat = self._z + self.matrices.H @ yv
        self._y_prev = yv


def _discretise(M: np.ndarray, G: np.ndarray, J: np.ndarray, dt: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Discretise Eq. (4) exactly for ``u`` held and ``y(s) = y_k + s v`` over a step.

    One ``expm`` of ``[[M, G, J, 0], [0, 0, 0, 0], [0, 0, 0, I], [0, 0, 0, 0]] dt`` (states
    ``z, u, y(s), v``) gives ``z+ = Phi z + Gamma_G u + Gamma_J y_k + Gamma_V v``;
    ``Gamma_V = int_0^dt exp(M (dt - s)) J s ds``. With ``v = 0`` it is the plain ZOH.

    Returns
    -------
    Phi, Gamma_G, Gamma_J, Gamma_V : numpy.ndarray
        The discrete matrices.

    """
    na, m, p = M.shape[0], G.shape[1], J.shape[1]
    size = na + m + 2 * p
    block = np.zeros((size, size))
    block[:na, :na] = M
    block[:na, na:na + m] = G
    block[:na, na + m:na + m + p] = J
    block[na + m:na + m + p, na + m + p:] = np.eye(p)
    expo = scipy.linalg.expm(block * dt)
    return (expo[:na, :na].copy(), expo[:na, na:na + m].copy(),
            expo[:na, na + m:na + m + p].copy(), expo[:na, na + m + p:].copy())


def make_uio(A: ArrayLike, B: ArrayLike, Cy: ArrayLike, dt: float,
             F: ArrayLike | None = None, design: str = 'paper',
             poles: ArrayLike | None = None, decay: float | None = None,
             gamma: float = 1.0, eps1: float = 100.0, Ce: ArrayLike | None = None,
             H: ArrayLike | None = None, J1: ArrayLike | None = None,
             fallback: bool = True, hold: str = 'foh',
             E: ArrayLike | None = None) -> UnknownInputObserver:
    """
    Build a :class:`UnknownInputObserver`; the factory registered as ``'uio'``.

    Parameters
    ----------
    A, B, Cy, dt, F, design, poles, decay, gamma, eps1, Ce, H, J1, fallback, hold, E
        See :class:`UnknownInputObserver`.

    Returns
    -------
    UnknownInputObserver
        The checked observer.

    """
    return UnknownInputObserver(A, B, Cy, dt, F=F, design=design, poles=poles, decay=decay,
                                gamma=gamma, eps1=eps1, Ce=Ce, H=H, J1=J1,
                                fallback=fallback, hold=hold, E=E)


def _nonnegative(value: Any, name: str) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not np.isfinite(val) or val < 0.0:
        raise ValueError(f'{name} must be finite and >= 0, got {val}')
    return val
