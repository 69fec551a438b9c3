"""
Seed 004's distributed constant-gain FTC design (Liu et al., IEEE TCNS 2018), Theorem 4.1.

Closed loop (seed 004, Eqs. (12)-(14), notes_004 Sec. 3.1)::

    u_i = -K xbar_hat_i + g K_g sum_j a_ij (y_i - y_j),     K = [K_x, K_f],  K_f = B^+ F
    x' = (I_N (x) (A - B K_x) + g L (x) B K_g C) x + (I_N (x) B K) e + xi
    e' = (I_N (x) M) e + (I_N (x) Gamma) xibar + (I_N (x) Gamma Dbar) d

with the UIO of :mod:`ft_formation.core.uio` (``M = Gamma Abar - J_1 Cbar``).

One assembler, two back-ends
----------------------------
:func:`lmi_matrices` writes every block of LMI (15) once and evaluates it with cvxpy
variables (the design) or numpy values (the re-check). The design variables enter
through the products ``W_1 = Q_c0 B K_x`` and ``W_2 = Q_c0 B K_g``: the design passes
``W_1 = B X_1``, ``W_2 = B X_2`` (valid only when ``Q_c0 B = B Q~_c0``), the re-check
passes ``Q_c0 B K_x`` and ``Q_c0 B K_g`` with the *recovered* gains
(:func:`values_from_gains`). So the certificate is the Lyapunov/H-inf inequality of
the actual closed loop (seed 004, Eq. (19) after the Schur complement), and any
residual of the equality constraint is caught by it.

Readings of the garbled LMI (notes_004 Sec. 3.1), each also next to the code:

* **Block order** of (15): ``x`` (nN), ``e`` ((n+q)N), ``d`` (qN), ``xi_x`` (nN,
  ``-eps_2c I``), ``xi_e`` ((n+q)N, ``-eps_1c I``), ``z`` (rN, ``-I``; printed ``-1,``).
* ``Omega_c11 = I (x) He(Q_c0 A - B X_1) + L (x) He(g B X_2 C) + (eps_1c + eps_2c) E^T E``;
  ``+ g L`` as the notes confirm from the reported gains (Sec. 5.1.6).
* ``Omega_c12 = I (x) [B X_1, Q_c0 B K_f]`` (``Q_c (I (x) B K)``), ``Omega_c14 = I (x) Q_c0``,
  ``Omega_c16 = I (x) C_xc0^T``, ``Omega_c26 = I (x) [C_ecx, C_ecf]^T``,
  ``Omega_c22 = I (x) He(P_c M)``, ``Omega_c23 = I (x) [0; P_c2]``,
  ``Omega_c25 = I (x) P_c Gamma``.
* ``Q_c0 B = B Q~_c0`` with an ``m x m`` ``Q~_c0`` (the print's ``B Q_c0`` cannot hold
  dimensionally); gains ``K_x = Q~^-1 X_1``, ``K_g = Q~^-1 X_2``, ``H_1 = P_c1^-1 X_3``,
  ``J_11 = P_c1^-1 X_4``, ``H_2 = P_c2^-1 X_5``, ``J_12 = P_c2^-1 X_6``.
* **Equality, Eq. (20).** Exactly as Remark 4.1: minimise ``eta`` subject to (15) and
  ``[[eta I_n, Q_c0 B - B Q~], [*, eta I_m]] > 0`` (i.e. ``||Q_c0 B - B Q~||_2 < eta``).
  Departure: we add ``He(Q~) > 0`` so that ``Q~`` is invertible (the paper needs
  ``Q~^-1`` and says nothing); the certificate does not rely on ``eta = 0`` (above).
* **gamma:** ``-gamma_c I`` as printed (attenuation ``sqrt(gamma_c)``, notes Sec. 3.1).
* **Graph, Lemma 2.1.** L must be symmetric with zero row sums (undirected) and
  ``lambda_2 > 0`` (connected, Lemma 2.1). We keep ``L (x) He(g B X_2 C)`` exactly
  (``L`` symmetric so ``He(Q_c (g L (x) B K_g C)) = L (x) He(g Q_c0 B K_g C)``, the paper's
  block) rather than replacing it by a ``lambda_2`` bound: ``He(B K_g C)`` is sign
  indefinite, so the inequality ``X^T L X >= lambda_2 X^T X`` does not bound it (the
  notes flag Corollary 4.1's use of it as heuristic). ``lambda_2`` is checked and
  reported (``result.lambda2``).
* ``formulation='cor41'`` is the printed Corollary 4.1, LMI (31), used for Case 2:
  ``K_x``, ``L_d`` direct variables, Young bounds, ``Omega_d11 = I (x) He(Q_d0 A) +
  (eps_1 + eps_2) E^T E``, ``Omega_d17 = I (x) [sqrt(2) Q_d0, K_x^T B^T,
  alpha lambda_2 C^T L_d^T B^T]`` (``-I_3nN``), ``Omega_d18 = I (x) Q_d0`` (``-I_nN``),
  ``Omega_d29 = I (x) [[K_x^T B^T, 0], [K_f^T B^T, 0]]`` (``-I``), ``Omega_d12 = 0``.
* ``formulation='thm42'`` is the printed Theorem 4.2, LMI (25): as (31) but
  ``Omega_d17 = I (x) [Q_d0, K_x^T B^T]`` (``-I_2nN``) and the extra column
  ``Omega_d1,10 = diag(lambda_1..lambda_N) (x) [Q_d0, alpha C^T L_d^T B^T]`` (``-I_2nN``),
  with ``lambda_i`` the eigenvalues of ``L`` placed as printed (in agent coordinates,
  although they belong to the eigenbasis of ``L``; the notes flag this).
* Both Young-bound forms (25) and (31) keep ``I (x) He(Q_d0 A)`` alone in the (1, 1)
  block, so they need ``A`` Hurwitz (:func:`diagnose`); the verified route that replaces
  them is :mod:`ft_formation.design.output_coupled_ftc_verified`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
from ft_formation.core.uio_gains import augment, observer_matrices
from ft_formation.design.certificate import certify, solve
from ft_formation.design.lmi_blocks import CvxpyOps, NumpyOps, symmetric
from ft_formation.design.uio_lmi import structural_obstructions
import numpy as np
import scipy.linalg

__all__ = ['OutputCoupledProblem', 'OutputCoupledResult', 'lmi_matrices', 'values_from_gains',
           'design_constant_gain', 'diagnose', 'diagnose_details', 'closed_loop_matrix']

_TOL = 1e-9
#: Clarabel's chordal decomposition panics (Rust index error) on these block patterns;
#: switched off. SCS is the fall-back.
_SOLVERS = (('CLARABEL', {'chordal_decomposition_enable': False}), 'SCS')
_FORMULATIONS = ('thm41', 'cor41', 'thm42')


def _mat(value: Any, name: str, rows: int | None = None, cols: int | None = None
         ) -> np.ndarray:
    try:
        mat = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{name} must be a numeric matrix: {exc}') from None
    if mat.ndim == 1:
        mat = mat.reshape(1, -1)
    if mat.ndim != 2:
        raise ValueError(f'{name} must be a 2-D matrix, got shape {mat.shape}')
    if not np.all(np.isfinite(mat)):
        raise ValueError(f'{name} has non-finite entries')
    if rows is not None and mat.shape[0] != rows:
        raise ValueError(f'{name} must have {rows} rows, got shape {mat.shape}')
    if cols is not None and mat.shape[1] != cols:
        raise ValueError(f'{name} must have {cols} columns, got shape {mat.shape}')
    return mat


@dataclass
class OutputCoupledProblem:
    """
    Data of seed 004, Theorem 4.1 (or the printed Corollary 4.1).

    Attributes
    ----------
    A, B, C, F : array_like
        Agent matrices of seed 004, Eq. (1): ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(n, q)``.
    laplacian : array_like
        ``(N, N)`` Laplacian of the undirected, connected graph.
    E : array_like or None
        Interaction bound ``xi^T xi <= x^T E^T E x`` (Assumption 2.2, Remark 2.1),
        ``(r_E, nN)``; ``None`` is ``xi = 0``.
    gamma, eps1, eps2, g : float
        ``gamma_c``, ``eps_1c``, ``eps_2c`` and the coupling scalar ``g`` (Eq. (12)).
    Cxc0, Cecx, Cecf : array_like
        Performance rows ``(r, n)``, ``(r, n)``, ``(r, q)`` of Eq. (14).
    formulation : str
        ``'thm41'`` (LMI (15) + (20)), ``'cor41'`` (printed LMI (31)) or ``'thm42'``
        (printed LMI (25)).
    alpha : float
        ``alpha`` of Theorem 4.2 / Corollary 4.1 (``'cor41'``, ``'thm42'``).
    margin : float
        Strictness margin the solver sees (``LMI <= -margin I``).
    name : str
        Label.

    """

    A: Any
    B: Any
    C: Any
    F: Any
    laplacian: Any
    E: Any = None
    gamma: float = 0.1
    eps1: float = 1.0
    eps2: float = 1.0
    g: float = 1.0
    Cxc0: Any = None
    Cecx: Any = None
    Cecf: Any = None
    formulation: str = 'thm41'
    alpha: float = 1.0
    margin: float = 1e-6
    name: str = ''

    def __post_init__(self):
        """Validate shapes, the graph and the scalars; raise ``ValueError`` if bad."""
        self.A = _mat(self.A, 'A')
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f'A must be square, got shape {self.A.shape}')
        self.B = _mat(self.B, 'B', rows=n)
        self.C = _mat(self.C, 'C', cols=n)
        self.F = _mat(self.F, 'F', rows=n)
        lap = _mat(self.laplacian, 'laplacian')
        if lap.shape[0] != lap.shape[1]:
            raise ValueError(f'laplacian must be square, got shape {lap.shape}')
        if not np.allclose(lap, lap.T, atol=1e-12):
            raise ValueError('laplacian must be symmetric: Theorem 4.1 and Lemma 2.1 need an '
                             'undirected graph')
        if not np.allclose(lap.sum(axis=1), 0.0, atol=1e-9):
            raise ValueError('laplacian rows must sum to zero')
        self.laplacian = lap
        N = lap.shape[0]
        if self.E is None:
            self.E = np.zeros((1, n * N))
        self.E = _mat(self.E, 'E', cols=n * N)
        for key in ('gamma', 'eps1', 'eps2', 'g', 'alpha', 'margin'):
            val = getattr(self, key)
            if not (isinstance(val, (int, float, np.floating)) and np.isfinite(val)
                    and val > 0):
                raise ValueError(f'{key} must be a positive number, got {val!r}')
        self.Cxc0 = _mat(np.ones((1, n)) if self.Cxc0 is None else self.Cxc0, 'Cxc0', cols=n)
        r = self.Cxc0.shape[0]
        self.Cecx = _mat(np.ones((r, n)) if self.Cecx is None else self.Cecx, 'Cecx',
                         rows=r, cols=n)
        self.Cecf = _mat(np.ones((r, self.q)) if self.Cecf is None else self.Cecf, 'Cecf',
                         rows=r, cols=self.q)
        if self.formulation not in _FORMULATIONS:
            raise ValueError(f'formulation must be one of {_FORMULATIONS}, got '
                             f'{self.formulation!r}')

    n = property(lambda self: self.A.shape[0])
    m = property(lambda self: self.B.shape[1])
    p = property(lambda self: self.C.shape[0])
    q = property(lambda self: self.F.shape[1])
    N = property(lambda self: self.laplacian.shape[0])
    r = property(lambda self: self.Cxc0.shape[0])

    @property
    def lambda2(self) -> float:
        """Return the algebraic connectivity ``lambda_2(L)`` (seed 004, Lemma 2.1)."""
        return float(np.linalg.eigvalsh(self.laplacian)[1]) if self.N > 1 else 0.0

    @property
    def Kf(self) -> np.ndarray:
        """Return ``K_f = B^+ F`` (Moore-Penrose; the paper's ``(B^T B)^-1 B^T`` if it exists)."""
        return np.linalg.pinv(self.B) @ self.F


@dataclass
class OutputCoupledResult:
    """
    Outcome of :func:`design_constant_gain`.

    Attributes
    ----------
    feasible : bool
        Solver found a point **and** every certificate holds.
    Kx, Kg, Kf, H, J1 : numpy.ndarray or None
        Recovered gains (``Kg = alpha L_d`` for ``'cor41'``).
    observer : object or None
        ``UioMatrices`` (``M, G, J, Gamma, ...``).
    margins : dict
        Certificate margin per LMI (``> 0`` holds).
    checks : list
        ``LmiCheck`` list.
    solve : object or None
        ``SolveReport``.
    reason : str
        Why infeasible (diagnosis + solver status), or ``'certified'``.
    diagnosis : list of str
        :func:`diagnose` of the problem.
    values : dict
        ``Q0, Qt, P1, P2, eta`` and the X's.
    eta : float
        Residual bound of Eq. (20), ``||Q_c0 B - B Q~|| < eta``.
    closed_loop_eig : numpy.ndarray
        Eigenvalues of agents + observers (:func:`closed_loop_matrix`).
    lambda2 : float
        ``lambda_2(L)``.

    """

    feasible: bool
    Kx: Any = None
    Kg: Any = None
    Kf: Any = None
    H: Any = None
    J1: Any = None
    observer: Any = None
    margins: dict = field(default_factory=dict)
    checks: list = field(default_factory=list)
    solve: Any = None
    reason: str = ''
    diagnosis: list = field(default_factory=list)
    values: dict = field(default_factory=dict)
    eta: float = float('nan')
    closed_loop_eig: Any = None
    lambda2: float = float('nan')


def _he(x):
    return x + x.T


def lmi_matrices(pb: OutputCoupledProblem, v: dict, backend: str = 'numpy', modal: bool = False
                 ) -> list[tuple[str, Any, str]]:
    """
    Return LMI (15) (or (31)) and the positivity conditions as ``(name, matrix, sense)``.

    Parameters
    ----------
    pb : OutputCoupledProblem
        The problem.
    v : dict
        ``Q0, P1, P2, X3, X4, X5, X6`` and, for ``'thm41'``, ``W1 = Q_c0 B K_x`` and
        ``W2 = Q_c0 B K_g`` (design: ``B X_1``, ``B X_2``), optionally ``Qt`` and ``eta``
        (adds Eq. (20) and ``He(Q~) > 0``); for ``'cor41'`` ``Kx`` and ``Ld``.
    backend : str
        ``'numpy'`` or ``'cvxpy'``.
    modal : bool
        Return the ``N`` per-eigenvalue LMIs instead of the ``N``-agent one: the
        orthogonal congruence ``diag(U (x) I, ...)`` with ``U^T L U = diag(lambda_i)``
        (Lemma 2.1) turns ``I (x) X`` into ``I (x) X`` and ``L (x) Y`` into
        ``diag(lambda_i) (x) Y``, so (15) is block diagonal and equivalent to the ``N``
        blocks (exact, not a bound) when ``E^T E`` is block diagonalised too.

    Returns
    -------
    list of (str, matrix, str)
        ``'LMI (15)'`` (or ``'LMI (31)'``) ``'<'``, ``'Q_c0'``, ``'P_c1'``, ``'P_c2'``
        ``'>'``, and ``'(20)'``, ``'He(Q~)'`` when given.

    """
    ops = CvxpyOps if backend == 'cvxpy' else NumpyOps
    n = pb.n
    if modal:
        U = _modal_basis(pb)
        if U is None:
            raise ValueError('modal=True: E^T E is not block-diagonalised by the eigenvectors '
                             'of L; use modal=False')
        lams = np.diag(U.T @ pb.laplacian @ U)
        big = np.kron(U, np.eye(n))
        ete = big.T @ pb.E.T @ pb.E @ big
        out = []
        for k in range(pb.N):
            blk = ete[k * n:(k + 1) * n, k * n:(k + 1) * n]
            part = _lmi_core(pb, v, ops, np.array([[lams[k]]]), blk)
            out.append((f'{part[0][0]}[lambda_{k + 1} = {lams[k]:.4g}]',) + part[0][1:])
        return out + _lmi_core(pb, v, ops, np.array([[0.0]]), np.zeros((n, n)))[1:]
    return _lmi_core(pb, v, ops, pb.laplacian, pb.E.T @ pb.E)


def _modal_basis(pb: OutputCoupledProblem):
    """
    Return the modal basis of L that also block-diagonalises ``E^T E``, or ``None``.

    ``U`` is orthogonal with ``U^T L U`` diagonal and ``(U (x) I)^T E^T E (U (x) I)``
    block diagonal. Lemma 2.1 (seed 004): L symmetric, eigenvalues
    ``0 = lambda_1 <= lambda_2 <= ...``,
    eigenvector ``1_N`` of ``lambda_1``. Inside repeated eigenvalues the basis is rotated
    to diagonalise the agent-level weight ``S_ij = trace(block_ij(E^T E))``.
    """
    n, N = pb.n, pb.N
    ete = pb.E.T @ pb.E
    S = np.array([[np.trace(ete[i * n:(i + 1) * n, j * n:(j + 1) * n]) for j in range(N)]
                  for i in range(N)])
    scale = max(1.0, np.abs(S).max())
    _, U = np.linalg.eigh(pb.laplacian + 1e-3 * S / scale)
    T = np.kron(U, np.eye(n)).T @ ete @ np.kron(U, np.eye(n))
    mask = np.kron(np.eye(N), np.ones((n, n))) == 0
    if np.abs(T[mask]).max(initial=0.0) > 1e-9 * max(1.0, np.abs(ete).max()):
        return None
    if np.abs(U.T @ pb.laplacian @ U - np.diag(np.diag(U.T @ pb.laplacian @ U))).max() > 1e-9:
        return None
    return U


def _lmi_core(pb: OutputCoupledProblem, v: dict, ops, lap: np.ndarray, ete: np.ndarray
              ) -> list[tuple[str, Any, str]]:
    A, B, C, F = pb.A, pb.B, pb.C, pb.F
    n, q, r = pb.n, pb.q, pb.r
    N = lap.shape[0]
    I_N = np.eye(N)
    Q0, P1, P2 = v['Q0'], v['P1'], v['P2']
    X3, X4, X5, X6 = v['X3'], v['X4'], v['X5'], v['X6']
    kron = ops.kron
    # Observer rows (seed 004, Eq. (15), Omega_c1..Omega_c4; He(P_c M) with
    # P_c = diag(P_c1, P_c2), checked in notes Sec. 3.1).
    om1 = P1 @ A - X3 @ C @ A - X4 @ C
    om2 = P1 @ F - X3 @ C @ F - A.T @ C.T @ X5.T - C.T @ X6.T
    om3 = -X5 @ C @ F
    he_pm = ops.bmat([[_he(om1), om2], [om2.T, _he(om3)]])
    pgam = ops.bmat([[P1 - X3 @ C, np.zeros((n, q))], [-X5 @ C, P2]])  # Omega_c25
    pdbar = ops.bmat([[np.zeros((n, q))], [P2]])                          # Omega_c23
    ce = np.hstack([pb.Cecx, pb.Cecf])
    kf = pb.Kf
    blocks = {}
    if pb.formulation == 'thm41':
        W1, W2 = v['W1'], v['W2']
        # Omega_c11: I (x) He(Q_c0 A - B X_1) + L (x) He(g B X_2 C) + (eps1 + eps2) E^T E
        om11 = (kron(I_N, _he(Q0 @ A - W1)) + kron(lap, _he(pb.g * W2 @ C))
                + (pb.eps1 + pb.eps2) * ete)
        blocks[(0, 0)] = om11
        blocks[(0, 1)] = kron(I_N, ops.bmat([[W1, Q0 @ B @ kf]]))    # Omega_c12
        dims = [n * N, (n + q) * N, q * N, n * N, (n + q) * N, r * N]
        name = 'LMI (15)'
    elif pb.formulation == 'thm42':
        Kx, Ld = v['Kx'], v['Ld']
        # Printed Theorem 4.2, LMI (25) (notes_004 Sec. 3.2).
        lams = np.linalg.eigvalsh(pb.laplacian) if lap.shape[0] == pb.N else np.diag(lap)
        blocks[(0, 0)] = kron(I_N, _he(Q0 @ A)) + (pb.eps1 + pb.eps2) * ete
        blocks[(0, 6)] = kron(I_N, ops.bmat([[Q0, Kx.T @ B.T]]))      # Omega_d17
        blocks[(0, 7)] = kron(I_N, Q0)                                  # Omega_d18
        bk_t = ops.bmat([[Kx.T @ B.T, np.zeros((n, q))], [kf.T @ B.T, np.zeros((q, q))]])
        blocks[(1, 8)] = kron(I_N, bk_t)                                # Omega_d29
        blocks[(0, 9)] = kron(np.diag(lams),                            # Omega_d1,10
                              ops.bmat([[Q0, pb.alpha * C.T @ Ld.T @ B.T]]))
        dims = [n * N, (n + q) * N, q * N, n * N, (n + q) * N, r * N, 2 * n * N, n * N,
                (n + q) * N, 2 * n * N]
        name = 'LMI (25)'
    else:
        Kx, Ld = v['Kx'], v['Ld']
        # Printed Corollary 4.1, LMI (31): Young bounds remove -He(B K_x) from Omega_d11.
        blocks[(0, 0)] = kron(I_N, _he(Q0 @ A)) + (pb.eps1 + pb.eps2) * ete
        blocks[(0, 6)] = kron(I_N, ops.bmat([[np.sqrt(2.0) * Q0, Kx.T @ B.T,
                                              pb.alpha * pb.lambda2 * C.T @ Ld.T @ B.T]]))
        blocks[(0, 7)] = kron(I_N, Q0)                                  # Omega_d18
        bk_t = ops.bmat([[Kx.T @ B.T, np.zeros((n, q))], [kf.T @ B.T, np.zeros((q, q))]])
        blocks[(1, 8)] = kron(I_N, bk_t)                                # Omega_d29
        dims = [n * N, (n + q) * N, q * N, n * N, (n + q) * N, r * N, 3 * n * N, n * N,
                (n + q) * N]
        name = 'LMI (31)'
    blocks[(0, 3)] = kron(I_N, Q0)                                      # Omega_c14
    blocks[(0, 5)] = kron(I_N, pb.Cxc0.T)                               # Omega_c16
    blocks[(1, 1)] = kron(I_N, he_pm)                                   # Omega_c22
    blocks[(1, 2)] = kron(I_N, pdbar)                                   # Omega_c23
    blocks[(1, 4)] = kron(I_N, pgam)                                    # Omega_c25
    blocks[(1, 5)] = kron(I_N, ce.T)                                    # Omega_c26
    blocks[(2, 2)] = -pb.gamma * np.eye(q * N)
    blocks[(3, 3)] = -pb.eps2 * np.eye(n * N)
    blocks[(4, 4)] = -pb.eps1 * np.eye((n + q) * N)
    blocks[(5, 5)] = -np.eye(r * N)
    for k in range(6, len(dims)):
        blocks[(k, k)] = -np.eye(dims[k])
    out = [(name, symmetric(blocks, dims, ops), '<'), ('Q_c0', Q0, '>'), ('P_c1', P1, '>'),
           ('P_c2', P2, '>')]
    if 'eta' in v and 'Qt' in v:
        m = pb.m
        res = Q0 @ B - B @ v['Qt']
        eq20 = symmetric({(0, 0): v['eta'] * np.eye(n), (0, 1): res,
                          (1, 1): v['eta'] * np.eye(m)}, [n, m], ops)
        out.append(('(20)', eq20, '>'))
        out.append(('He(Q~)', _he(v['Qt']), '>'))
    return out


def values_from_gains(pb: OutputCoupledProblem, Q0, P1, P2, Kx, Kg, H, J1, Ld=None) -> dict:
    """
    Build the numpy values of :func:`lmi_matrices` from the *recovered* gains.

    ``W_1 = Q_c0 B K_x``, ``W_2 = Q_c0 B K_g``, ``X_3 = P_c1 H_1``, ``X_4 = P_c1 J_11``,
    ``X_5 = P_c2 H_2``, ``X_6 = P_c2 J_12``: the re-check is the inequality of the actual
    closed loop, not of the solver's variables.

    Parameters
    ----------
    pb : OutputCoupledProblem
        The problem.
    Q0, P1, P2 : numpy.ndarray
        Lyapunov blocks.
    Kx, Kg, H, J1 : numpy.ndarray
        Gains.
    Ld : numpy.ndarray, optional
        ``L_d`` (``'cor41'``).

    Returns
    -------
    dict
        Values for :func:`lmi_matrices`.

    """
    n = pb.n
    v = {'Q0': Q0, 'P1': P1, 'P2': P2, 'X3': P1 @ H[:n], 'X4': P1 @ J1[:n],
         'X5': P2 @ H[n:], 'X6': P2 @ J1[n:]}
    if pb.formulation == 'thm41':
        v['W1'] = Q0 @ pb.B @ Kx
        v['W2'] = Q0 @ pb.B @ Kg
    else:
        v['Kx'], v['Ld'] = Kx, Ld
    return v


def closed_loop_matrix(pb: OutputCoupledProblem, Kx, Kg, H, J1) -> np.ndarray:
    """
    Return the block closed-loop matrix of N agents + N UIOs (``xi = 0``, ``f = 0``).

    State ``[x_1..x_N, z_1..z_N]``; plant (1), observer (4) with (7)-(9), controller
    (12): ``u_i = -K (z_i + H C x_i) + g K_g sum_j a_ij C (x_i - x_j)``. It is built from
    the physical equations, not from the error coordinates of (14).

    Parameters
    ----------
    pb : OutputCoupledProblem
        The problem.
    Kx, Kg, H, J1 : numpy.ndarray
        Gains.

    Returns
    -------
    numpy.ndarray
        ``(N (2n + q), N (2n + q))``.

    """
    aug = augment(pb.A, pb.B, pb.C, pb.F)
    obs = observer_matrices(aug, H, J1)
    N, lap = pb.N, pb.laplacian
    K = np.hstack([Kx, pb.Kf])
    I_N = np.eye(N)
    # u = U_x x + U_z z
    U_x = np.kron(I_N, -K @ obs.H @ pb.C) + pb.g * np.kron(lap, Kg @ pb.C)
    U_z = np.kron(I_N, -K)
    Bb = np.kron(I_N, pb.B)
    xx = np.kron(I_N, pb.A) + Bb @ U_x
    xz = Bb @ U_z
    G = np.kron(I_N, obs.G)
    zx = G @ U_x + np.kron(I_N, obs.J @ pb.C)
    zz = np.kron(I_N, obs.M) + G @ U_z
    return np.block([[xx, xz], [zx, zz]])


def diagnose_details(pb: OutputCoupledProblem) -> list[dict]:
    """
    Structural causes of infeasibility of the problem's formulation, with evidence.

    Parameters
    ----------
    pb : OutputCoupledProblem
        The problem.

    Returns
    -------
    list of dict
        Each with ``kind``, ``message`` and the numbers (see :func:`diagnose`).

    """
    out = []
    rng = np.random.default_rng(1)
    n, m, q, p, N = pb.n, pb.m, pb.q, pb.p, pb.N
    cf = pb.C @ pb.F
    rank_cf = int(np.linalg.matrix_rank(cf))
    if rank_cf < q:
        # Null vector of C F: the diagonal block Omega_c3 = He(-X_5 C F) vanishes along it,
        # and so does the whole diagonal entry of LMI (15) at the fault state of agent 1.
        vf = scipy.linalg.null_space(cf)[:, 0] if cf.size else np.eye(q)[:, 0]
        vals = []
        for _ in range(3):
            vrand = _random_values(pb, rng)
            lmi = lmi_matrices(pb, vrand)[0][1]
            w = np.zeros(lmi.shape[0])
            w[n * N + n:n * N + n + q] = vf   # e-block of agent 1, fault part
            vals.append(float(w @ lmi @ w))
        out.append({
            'kind': 'CF_rank', 'v': vf, 'rank_CF': rank_cf,
            'CFv_norm': float(np.linalg.norm(cf @ vf)), 'quad_forms': vals,
            'message': (f'rank(C F) = {rank_cf} < q = {q}: block Omega_c3 = He(-X5 C F) of '
                        f'LMI (15) is zero along v = {_vec(vf)} (||C F v|| = '
                        f'{np.linalg.norm(cf @ vf):.1e}); at random variables the diagonal '
                        f"entry w^T LMI w (w = v at agent 1's fault error) = "
                        f'{max(abs(x) for x in vals):.1e}, never < 0, so the strict LMI '
                        f'cannot hold'),
        })
    rank_b = int(np.linalg.matrix_rank(pb.B))
    if rank_b < q:
        vb = scipy.linalg.null_space(pb.B)
        vb = vb[:, 0] if vb.size else np.zeros(m)
        out.append({
            'kind': 'B_rank', 'rank_B': rank_b, 'v': vb,
            'Bv_norm': float(np.linalg.norm(pb.B @ vb)) if vb.any() else float('nan'),
            'message': (f'rank B = {rank_b} < n_f = q = {q} (m = {m}): B^T B is singular '
                        f'(B v = 0 for v = {_vec(vb)}, ||B v|| = '
                        f'{np.linalg.norm(pb.B @ vb):.1e}), so B^+ = (B^T B)^-1 B^T of '
                        f'K_f does not exist (Assumption 2.1(2) needs rank B = m)'),
        })
    try:
        aug = augment(pb.A, pb.B, pb.C, pb.F)
        for ob in structural_obstructions(aug):
            if ob['kind'] == 'unobservable_mode':
                out.append({'kind': 'unobservable_mode', 'w': ob['w'],
                            'eigenvalue': ob['eigenvalue'],
                            'M_residual_random': ob['M_residual_random'],
                            'message': 'observer: ' + ob['message']})
    except ValueError as exc:
        out.append({'kind': 'matching', 'message': str(exc)})
    if pb.formulation in ('cor41', 'thm42'):
        lmi_no = '31' if pb.formulation == 'cor41' else '25'
        eig, vec = np.linalg.eig(pb.A)
        k = int(np.argmax(eig.real))
        if eig[k].real >= -_TOL:
            va = vec[:, k].real if abs(eig[k].imag) < _TOL else vec[:, k]
            va = va / np.linalg.norm(va)
            q0 = _random_spd(n, rng)
            form = float(np.real(np.conj(va) @ _he(q0 @ pb.A) @ va))
            out.append({
                'kind': 'A_not_hurwitz', 'eigenvalue': complex(eig[k]), 'v': va,
                'Av_norm': float(np.linalg.norm(pb.A @ va - eig[k] * va)),
                'quad_form_random_Q0': form,
                'message': (f'the Young bounds of LMI ({lmi_no}) leave Omega_d11 = I (x) '
                            f'He(Q_d0 A) + PSD terms, whose Schur complement must be '
                            f'< 0: necessary He(Q_d0 A) < 0, i.e. A Hurwitz; but A v = '
                            f'{_fmt(eig[k])} v for '
                            f'v = {_vec(va)} (||A v - lambda v|| = '
                            f'{np.linalg.norm(pb.A @ va - eig[k] * va):.1e}), so v^T He(Q_d0 '
                            f'A) v = 2 Re(lambda) v^T Q_d0 v = {form:.1e} (random Q_d0) >= 0 for '
                            f'every Q_d0 > 0: violated'),
            })
    if pb.formulation == 'thm41':
        # Q_c0 B = B Q~ makes range(B) and its complement N_B invariant under Q_c0:
        # Q_c0 N_B = N_B S, S > 0, so N_B^T He(Q_c0 A - B X_1) N_B = He(S N_B^T A N_B):
        # the (x) block of (15) needs N_B^T A N_B Hurwitz (necessary condition).
        nb = scipy.linalg.null_space(pb.B.T)
        if nb.size:
            ap = nb.T @ pb.A @ nb
            eig, vec = np.linalg.eig(ap)
            k = int(np.argmax(eig.real))
            if eig[k].real >= -_TOL:
                w = vec[:, k].real if abs(eig[k].imag) < _TOL else vec[:, k]
                vx = nb @ w
                vx = vx / np.linalg.norm(vx)
                q0 = _random_spd(n, rng)
                proj = nb @ nb.T
                q0 = proj @ q0 @ proj + (np.eye(n) - proj) @ q0 @ (np.eye(n) - proj)
                form = float(np.real(np.conj(vx) @ _he(q0 @ pb.A) @ vx))
                out.append({
                    'kind': 'equality_projection', 'eigenvalue': complex(eig[k]), 'v': vx,
                    'quad_form_random_Q0': form, 'Bv_norm': float(np.linalg.norm(pb.B.T @ vx)),
                    'message': (f'Q_c0 B = B Q~ (Eq. (20)) forces Q_c0 N_B = N_B S (N_B = '
                                f'null(B^T)), so block (x) of (15) along v = {_vec(vx)} '
                                f'(||B^T v|| = {np.linalg.norm(pb.B.T @ vx):.1e}) is '
                                f'v^T He(Q_c0 A) v + PSD = 2 Re(lambda) v^T Q_c0 v + PSD with '
                                f'lambda = {_fmt(eig[k])} an eigenvalue of N_B^T A N_B (value '
                                f'{form:.1e} at a random admissible Q_c0): necessary '
                                f'N_B^T A N_B Hurwitz is violated, for every K_x'),
                })
    if pb.N > 1 and pb.lambda2 <= _TOL:
        out.append({'kind': 'disconnected', 'lambda2': pb.lambda2,
                    'message': f'graph not connected: lambda_2(L) = {pb.lambda2:.2e} '
                               f'(Lemma 2.1)'})
    _ = p
    return out


def diagnose(pb: OutputCoupledProblem) -> list[str]:
    """
    Return the structural causes of infeasibility, one line each, with the numbers.

    Causes tested: ``rank(C F) < q`` (the diagonal block ``Omega_c3`` of (15) vanishes
    along the null vector given), ``rank B < q`` (``(B^T B)^-1`` of ``K_f`` does not
    exist, null vector given), an unobservable fault/state mode of the UIO (``M w =
    lambda w`` for every ``H, J_1``), and for ``'cor41'`` the necessary condition
    ``He(Q_d0 A) < 0`` violated by an eigenvector of ``A`` with ``Re lambda >= 0``.

    Parameters
    ----------
    pb : OutputCoupledProblem
        The problem.

    Returns
    -------
    list of str
        Empty when no structural cause is found.

    """
    return [d['message'] for d in diagnose_details(pb)]


def _fmt(lam) -> str:
    lam = complex(lam)
    if abs(lam.imag) < 1e-12:
        return f'{lam.real + 0.0:.4g}'
    return f'{lam.real:.4g}{lam.imag:+.4g}j'


def _vec(w) -> str:
    w = np.asarray(w)
    if np.iscomplexobj(w):
        return '[' + ', '.join(_fmt(x) for x in w) + ']'
    return '[' + ', '.join(f'{x + 0.0:.4g}' for x in np.where(np.abs(w) < 5e-13, 0.0, w)) + ']'


def _random_spd(k: int, rng) -> np.ndarray:
    x = rng.standard_normal((k, k))
    return x @ x.T + k * np.eye(k)


def _random_values(pb: OutputCoupledProblem, rng) -> dict:
    n, m, p, q = pb.n, pb.m, pb.p, pb.q
    v = {'Q0': _random_spd(n, rng), 'P1': _random_spd(n, rng), 'P2': _random_spd(q, rng),
         'X3': rng.standard_normal((n, p)), 'X4': rng.standard_normal((n, p)),
         'X5': rng.standard_normal((q, p)), 'X6': rng.standard_normal((q, p))}
    if pb.formulation == 'thm41':
        v['W1'] = pb.B @ rng.standard_normal((m, n))
        v['W2'] = pb.B @ rng.standard_normal((m, p))
    else:
        v['Kx'], v['Ld'] = rng.standard_normal((m, n)), rng.standard_normal((m, p))
    return v


_PROOFS = ('CF_rank', 'unobservable_mode', 'A_not_hurwitz', 'equality_projection')


def design_constant_gain(pb: OutputCoupledProblem, solvers=_SOLVERS, solve_if_proven: bool = True
                         ) -> OutputCoupledResult:
    """
    Solve seed 004, Theorem 4.1 (LMI (15) with (20)), or the printed (31), and certify.

    Parameters
    ----------
    pb : OutputCoupledProblem
        The problem.
    solvers : sequence
        cvxpy solvers for :func:`ft_formation.design.certificate.solve`.
    solve_if_proven : bool
        Run the solver even when :func:`diagnose_details` has already proved the LMI
        infeasible (a necessary condition violated: ``CF_rank``, ``unobservable_mode``,
        ``A_not_hurwitz``, ``equality_projection``). Default True (the printed
        formulation is always *run*); False skips the solve, which takes minutes for
        (25) / (31), and reports status ``'not solved: proven infeasible'``.

    Returns
    -------
    OutputCoupledResult
        ``feasible`` only when the re-check with the recovered gains holds; otherwise
        ``reason`` gives the structural diagnosis and the solver status.

    """
    n, m, p, q = pb.n, pb.m, pb.p, pb.q
    details = diagnose_details(pb)
    diag = [d['message'] for d in details]
    if not solve_if_proven and any(d['kind'] in _PROOFS for d in details):
        res = OutputCoupledResult(False, diagnosis=diag, lambda2=pb.lambda2, Kf=pb.Kf)
        cause = '; '.join(diag)
        res.reason = f'{pb.formulation}: not solved: proven infeasible; cause: {cause}'
        return res
    v = {'Q0': cp.Variable((n, n), symmetric=True, name='Q_c0'),
         'P1': cp.Variable((n, n), symmetric=True, name='P_c1'),
         'P2': cp.Variable((q, q), symmetric=True, name='P_c2'),
         'X3': cp.Variable((n, p), name='X_3'), 'X4': cp.Variable((n, p), name='X_4'),
         'X5': cp.Variable((q, p), name='X_5'), 'X6': cp.Variable((q, p), name='X_6')}
    if pb.formulation == 'thm41':
        X1, X2 = cp.Variable((m, n), name='X_1'), cp.Variable((m, p), name='X_2')
        v['Qt'] = cp.Variable((m, m), name='Q~_c0')
        v['eta'] = cp.Variable(name='eta')
        v['W1'], v['W2'] = pb.B @ X1, pb.B @ X2     # Q_c0 B K = B Q~ K = B X (Remark 4.1)
        objective = cp.Minimize(v['eta'])           # seed 004, Eq. (20)
    else:
        v['Kx'], v['Ld'] = cp.Variable((m, n), name='K_x'), cp.Variable((m, p), name='L_d')
        objective = cp.Minimize(0)
    # Exact decoupling (Lemma 2.1), faster; (25) places diag(lambda) itself, so not there.
    modal = pb.formulation != 'thm42' and _modal_basis(pb) is not None
    cons = []
    for name, mat, sense in lmi_matrices(pb, v, 'cvxpy', modal=modal):
        k = mat.shape[0]
        sym = 0.5 * (mat + mat.T)
        if sense == '<':
            cons.append(sym << -pb.margin * np.eye(k))
        else:
            cons.append(sym >> pb.margin * np.eye(k))
    problem = cp.Problem(objective, cons)
    report = solve(problem, solvers=solvers)
    res = OutputCoupledResult(False, solve=report, diagnosis=diag, lambda2=pb.lambda2, Kf=pb.Kf)
    if not report.feasible or v['Q0'].value is None:
        cause = '; '.join(diag) if diag else 'no structural cause found'
        res.reason = (f'{pb.formulation}: solver status {report.status!r} ({report.solver}); '
                      f'cause: {cause}')
        return res
    val = {k: np.asarray(x.value, dtype=float) for k, x in v.items()
           if isinstance(x, cp.Variable)}
    P1, P2 = val['P1'], val['P2']
    H = np.vstack([np.linalg.solve(P1, val['X3']), np.linalg.solve(P2, val['X5'])])
    J1 = np.vstack([np.linalg.solve(P1, val['X4']), np.linalg.solve(P2, val['X6'])])
    Ld = None
    if pb.formulation == 'thm41':
        Kx = np.linalg.solve(val['Qt'], X1.value)     # K_x = Q~^-1 X_1
        Kg = np.linalg.solve(val['Qt'], X2.value)     # K_g = Q~^-1 X_2
        res.eta = float(val['eta'])
    else:
        Kx, Ld = val['Kx'], val['Ld']
        Kg = pb.alpha * Ld                            # d_i = alpha (Eq. (29))
    chk_vals = values_from_gains(pb, val['Q0'], P1, P2, Kx, Kg, H, J1, Ld)
    # The certificate is the full N-agent LMI, independent of the modal decoupling.
    checks = certify(lmi_matrices(pb, chk_vals))
    res.checks, res.margins = checks, {c.name: c.margin for c in checks}
    res.Kx, res.Kg, res.H, res.J1 = Kx, Kg, H, J1
    res.observer = observer_matrices(augment(pb.A, pb.B, pb.C, pb.F), H, J1)
    res.values = val
    res.closed_loop_eig = np.linalg.eigvals(closed_loop_matrix(pb, Kx, Kg, H, J1))
    bad = [c for c in checks if not c.ok]
    res.feasible = not bad
    res.reason = ('certified' if not bad else
                  f'solver {report.status!r} but certificate of {bad[0].name} fails '
                  f'(margin {bad[0].margin:.3g})')
    return res


# ----------------------------------------------------------------- paper's cases
