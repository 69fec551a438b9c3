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
  ``Omega_c11`` of the joint LMI (15), which belongs to the FTC part (offline, in
  ``ft_formation.design``). Our simulated agents have no interaction term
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

Designs (``design=``), all cheap enough for run time (numpy/scipy, no solver):

* ``'placement'`` (default), :func:`design_placement`: ``[H, J_1]`` places the
  eigenvalues of ``M = Abar - [H, J_1] [Cbar Abar; Cbar]`` (an identity of Eq. (7)) on
  the dual pair with ``scipy.signal.place_poles``.
* ``'given'``: explicit ``H`` and ``J1`` (checked like any other design), e.g. from a
  gains file written offline.

The paper's own design, the observer block of seed 004's LMI (15) (Theorem 4.1), needs an
SDP solver and runs offline: ``ft_formation.design.uio_lmi`` (``ft-formation design
SCENARIO`` with ``design.method: uio_lmi`` writes ``H, J_1`` to a gains file that
``observer.file`` reads). ``design='paper'`` here is refused with that hint.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ft_formation.core import fields
from ft_formation.core.errors import ConfigError, GainError
from ft_formation.core.gains_file import read_gains_file
from ft_formation.core.observer import read_params, register_observer
from ft_formation.core.plant import as_matrix, positive_number, zoh_discretise
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg
import scipy.signal

__all__ = [
    'AugmentedSystem', 'UioMatrices', 'DesignReport', 'UioDesignError', 'augment',
    'observer_matrices', 'unobservable_mode_obstructions', 'design_placement',
    'check_error_dynamics', 'UnknownInputObserver', 'make_uio', 'PAPER_DESIGN_OFFLINE',
]

#: Eigenvalues with real part >= -_HURWITZ_TOL count as not strictly stable.
_HURWITZ_TOL = 1e-9
#: Relative singular-value threshold of the rank / PBH tests.
_RANK_TOL = 1e-9
#: Why ``design='paper'`` is refused at run time (one line; the loader prefixes the key).
PAPER_DESIGN_OFFLINE = (
    "design 'paper' (seed 004's LMI (15)) is solved offline, not at load: run "
    "'ft-formation design SCENARIO' with design.method: uio_lmi and reference the gains "
    'file with observer.file')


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
        ``'placement'`` (default) or ``'given'`` (needs ``H`` and ``J1``); ``'paper'`` is
        refused (:data:`PAPER_DESIGN_OFFLINE`: it is an offline design).
    poles : array_like, optional
        Placement poles (``n+q``).
    decay : float, optional
        Placement: default poles from ``-decay`` to ``-2 decay`` (default 3).
    H, J1 : array_like, optional
        Gains for ``design='given'``.
    hold : str
        ``'foh'`` (default, linear ``y`` over a step), ``'mean'`` or ``'start'`` (plain
        zero-order hold of ``y``); see the module notes.

    Raises
    ------
    ValueError
        Bad arguments, or ``design='paper'``.
    GainError
        No usable design (:class:`UioDesignError` names the cause), or the error dynamics
        fail :func:`check_error_dynamics`.

    """

    name = 'uio'

    def __init__(self, A: ArrayLike, B: ArrayLike, Cy: ArrayLike, dt: float,
                 F: ArrayLike | None = None, design: str = 'placement',
                 poles: ArrayLike | None = None, decay: float | None = None,
                 H: ArrayLike | None = None, J1: ArrayLike | None = None,
                 hold: str = 'foh'):
        """Validate, design, check and discretise; parameters are on the class."""
        self.aug = augment(A, B, Cy, F)
        self.dt = positive_number(dt, 'dt')
        if hold not in ('foh', 'mean', 'start'):
            raise ValueError(f"hold must be 'foh', 'mean' or 'start', got {hold!r}")
        self.hold = hold
        if design == 'paper':
            raise ValueError(PAPER_DESIGN_OFFLINE)
        if design not in ('placement', 'given'):
            raise ValueError(f"design must be 'placement' or 'given', got {design!r}")
        aug = self.aug
        self.n, self.q, self.p = aug.n, aug.m, aug.p     # q: input-units fault size
        if design == 'given':
            if H is None or J1 is None:
                raise ValueError("design 'given' needs H and J1")
            h, j1 = as_matrix(H, 'H'), as_matrix(J1, 'J1')
            rep = DesignReport('given', 'given')
        else:
            h, j1, rep = design_placement(aug, poles, 3.0 if decay is None else decay)
        self.matrices = observer_matrices(aug, h, j1)
        chk = check_error_dynamics(self.matrices.M, self.dt)
        rep.eig_M, rep.spectral_radius = chk['eig_M'], chk['spectral_radius']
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
             F: ArrayLike | None = None, design: str = 'placement',
             poles: ArrayLike | None = None, decay: float | None = None,
             H: ArrayLike | None = None, J1: ArrayLike | None = None,
             hold: str = 'foh') -> UnknownInputObserver:
    """
    Build a :class:`UnknownInputObserver`; the factory registered as ``'uio'``.

    Parameters
    ----------
    A, B, Cy, dt, F, design, poles, decay, H, J1, hold
        See :class:`UnknownInputObserver`.

    Returns
    -------
    UnknownInputObserver
        The checked observer.

    """
    return UnknownInputObserver(A, B, Cy, dt, F=F, design=design, poles=poles, decay=decay,
                                H=H, J1=J1, hold=hold)


def read_section(section: Mapping, key: str, base_dir: Path) -> tuple[dict, dict | None, str]:
    """
    Read the UIO's ``observer`` section: parameters, or ``file`` with ``H`` and ``J1``.

    ``observer.file`` names a gains file (``core/gains_file.py``, e.g. written by
    ``ft-formation design``) with ``H`` and ``J1``; the design is then ``given``.
    ``design: paper`` is refused with the command that solves it offline.

    Returns
    -------
    tuple
        ``(params, gains_file, error_key)`` as :func:`ft_formation.core.observer.read_params`.

    """
    params, _, error_key = read_params({k: v for k, v in section.items() if k != 'file'},
                                       key, base_dir)
    if 'file' not in section:
        if params.get('design') == 'paper':
            # Before the observer's own keys: an old paper section names the fix.
            raise ConfigError(fields.join_key(key, 'design'), PAPER_DESIGN_OFFLINE)
        return params, None, error_key
    fkey = fields.join_key(key, 'file')
    for name in ('H', 'J1'):
        if name in params:
            raise ConfigError(fields.join_key(key, name), 'give H and J1 in observer.file or '
                              'here, not both')
    if params.get('design', 'given') != 'given':
        raise ConfigError(fields.join_key(key, 'design'), "must be 'given' (or absent) with "
                          'observer.file')
    path = fields.resolve_path(section['file'], fkey, base_dir)
    try:
        # Any kind: a controller's gains file also holds its UIO's H and J1.
        found = read_gains_file(path)
        gains, meta = found.gains, found.record
    except OSError as exc:
        raise ConfigError(fkey, f'cannot read gains file {path}: '
                          f'{exc.strerror or exc}') from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(fkey, f'gains file {path}: {exc}') from None
    missing = [name for name in ('H', 'J1') if name not in gains]
    if missing:
        raise ConfigError(fkey, f'gains file {path} has no {missing[0]} (the UIO needs H '
                          'and J1)')
    params.update(design='given', H=gains['H'].tolist(), J1=gains['J1'].tolist())
    return params, {'file': str(path), 'meta': meta}, fkey


register_observer('uio', make_uio, read=read_section, traits={'fault_coordinates': True},
                  summary='unknown input observer of state and fault (Liu et al., IEEE TCNS '
                          '2018, Eqs. (3)-(11))')
