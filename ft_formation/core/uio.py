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

from pathlib import Path
from typing import Mapping

from ft_formation.core import fields
from ft_formation.core.errors import ConfigError
from ft_formation.core.gains_file import read_gains_at
from ft_formation.core.observer import read_params, register_observer
from ft_formation.core.plant import as_matrix, positive_number, zoh_discretise
from ft_formation.core.uio_gains import (augment, check_error_dynamics, design_placement,
                                         DesignReport, observer_matrices)
import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg

__all__ = ['PAPER_DESIGN_OFFLINE', 'UnknownInputObserver', 'make_uio', 'read_section']

#: Why ``design='paper'`` is refused at run time (one line; the loader prefixes the key).
PAPER_DESIGN_OFFLINE = (
    "design 'paper' (seed 004's LMI (15)) is solved offline, not at load: run "
    "'ft-formation design SCENARIO' with design.method: uio_lmi and reference the gains "
    'file with observer.file')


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
    # Any kind: a controller's gains file also holds its UIO's H and J1.
    found, path = read_gains_at(section['file'], fkey, base_dir, needed=('H', 'J1'),
                                reader='the UIO')
    params.update(design='given', H=found.gains['H'].tolist(), J1=found.gains['J1'].tolist())
    return params, {'file': str(path), 'meta': found.record}, fkey


register_observer('uio', make_uio, read=read_section, traits={'fault_coordinates': True},
                  summary='unknown input observer of state and fault (Liu et al., IEEE TCNS '
                          '2018, Eqs. (3)-(11))')
