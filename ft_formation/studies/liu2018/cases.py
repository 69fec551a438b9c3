"""
Printed data of seed 004's two simulation cases, as problems of the output-coupled FTC designs.

Paper data, not a method: Liu, Jiang, Patton, Zhang, IEEE TCNS 2018, Sec. V (Case 1: three
quadrotor attitude agents; Case 2: three-machine power system), as
``../shared/papers/notes_004.md`` Secs. 5.1-5.2 read the OCR-damaged print, plus the
corrected and verified variants of this package. Study data: the design library
(``ft_formation/design``) never imports it.

References
----------
.. [1] C. Liu, B. Jiang, R. J. Patton, K. Zhang, IEEE Transactions on Control of Network
   Systems, 2018 ("seed 004"), Sec. V; ``../shared/papers/notes_004.md`` Secs. 5.1-5.2.

"""

from __future__ import annotations

from ft_formation.design.output_coupled_ftc_lmi import OutputCoupledProblem
import numpy as np

__all__ = ['case1_printed', 'case1_corrected', 'case2_printed', 'case2_corrected',
           'case1_problem', 'case2_problem']


_B1 = np.array([[0.0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0],
                [-0.0326, -0.0326, 0.0326, 0.0326],
                [0.4235, -0.4235, 0, 0], [0, 0, 0.4235, -0.4235]])
_A1 = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 6))]])
_L1 = np.array([[2.0, -1, -1], [-1, 1, 0], [-1, 0, 1]])
_CXC1 = np.array([[1.0, 0, 1, 1, 0, 1]])
_CECX1 = np.array([[1.0, 1, 1, 0, 1, 1]])
_CECF1 = np.array([[1.5, 1.5, 0, 0.5]])


def case1_printed() -> OutputCoupledProblem:
    """
    Return Case 1 as printed (notes_004 Sec. 5.1): 3 quadrotors, Theorem 4.1.

    ``C = [I_3, 0]``, ``F = B`` (q = 4), ``xi = 0``, ``gamma_c = 0.1``,
    ``g = eps_1c = eps_2c = 1``.

    Returns
    -------
    OutputCoupledProblem
        The printed problem.

    """
    return OutputCoupledProblem(A=_A1, B=_B1, C=np.hstack([np.eye(3), np.zeros((3, 3))]), F=_B1,
                                laplacian=_L1, gamma=0.1, eps1=1.0, eps2=1.0, g=1.0, Cxc0=_CXC1,
                                Cecx=_CECX1, Cecf=_CECF1, name='case 1 printed')


def case1_corrected() -> OutputCoupledProblem:
    """
    Return the corrected Case 1.

    Changes (departures from the paper, notes Sec. 6.3 item 1, options (b)):

    * **Fault re-parametrised onto range(B):** ``B = U S V^T`` has rank 3, the fault
      along ``1_4`` (null(B)) has no effect and cannot be estimated; ``F_r = B V_3``
      (6 x 3, full column rank, ``f_r = V_3^T f``), ``q = 3``; ``C_ecf`` becomes
      ``C_ecf V_3`` (same weight on the identifiable part).
    * **Output matrix ``C = I_6``** (angles and rates, i.e. gyros added): ``rank(C F_r) =
      3 = q``, so ``Omega_c3`` can be negative definite.

    Everything else as printed.

    Returns
    -------
    OutputCoupledProblem
        The corrected problem.

    """
    _, _, vt = np.linalg.svd(_B1)
    v3 = vt[:3].T
    return OutputCoupledProblem(A=_A1, B=_B1, C=np.eye(6), F=_B1 @ v3, laplacian=_L1, gamma=0.1,
                                eps1=1.0, eps2=1.0, g=1.0, Cxc0=_CXC1, Cecx=_CECX1,
                                Cecf=_CECF1 @ v3, name='case 1 corrected')


_A2 = np.array([[0.0, 1, 0, 0], [0, -0.2941, 30.7999, 0], [0, 0, -2.8571, 2.8571],
                [0, -0.6366, 0, -10]])     # A(4,2) = -0.6366 as the notes restore (Sec. 5.2.2)
_B2 = np.array([[0.0], [0], [0], [10]])
_C2 = np.array([[1.0, 0, 0, 0], [0, 0, 0, 1]])   # not printed; the notes' minimal choice
_L2 = np.array([[2.0, -1, -1], [-1, 2, -1], [-1, -1, 2]])
_LA = np.array([[0.6598, -0.3299, -0.3299], [-0.2772, 0.5544, -0.2772],
                [-0.3299, -0.2772, 0.6071]])


def _case2_E() -> np.ndarray:
    """Return ``E`` with ``E^T E = psd(sym(L_a)) (x) C_a^T C_a`` (notes Sec. 5.2.4)."""
    w, u = np.linalg.eigh(0.5 * (_LA + _LA.T))
    root = u @ np.diag(np.sqrt(np.clip(w, 0.0, None))) @ u.T
    ca = np.array([[1.0, 0, 0, 0]])
    return np.kron(root, ca)


def case2_printed(formulation: str = 'cor41') -> OutputCoupledProblem:
    """
    Return Case 2 as printed (notes Sec. 5.2): 3-machine power system, Corollary 4.1.

    ``C`` (not printed) and ``C_edx`` (garbled) are the notes' choices ``[e_1; e_4]^T``
    and ``[1 1 0.11 0]``; ``E^T E = sym(L_a)`` clipped to PSD ``(x) C_a^T C_a``;
    ``gamma_d = 0.1``, ``alpha = eps_1d = eps_2d = 1``.

    Parameters
    ----------
    formulation : str
        ``'cor41'`` (Corollary 4.1, LMI (31)) or ``'thm42'`` (Theorem 4.2, LMI (25)).

    Returns
    -------
    OutputCoupledProblem
        The printed problem.

    """
    return OutputCoupledProblem(A=_A2, B=_B2, C=_C2, F=_B2, laplacian=_L2, E=_case2_E(),
                                gamma=0.1, eps1=1.0, eps2=1.0, g=1.0, alpha=1.0,
                                Cxc0=np.array([[0.01, 0.1, 0.15, 1.0]]),
                                Cecx=np.array([[1.0, 1, 0.11, 0]]), Cecf=np.array([[0.1]]),
                                formulation=formulation, name=f'case 2 printed ({formulation})')


def case2_corrected() -> OutputCoupledProblem:
    """
    Return the corrected Case 2: the same data under Theorem 4.1, LMI (15) + (20).

    Change: the controller block keeps ``-He(B X_1)`` through the change of variables
    ``X_1 = Q~ K_x`` with ``Q_c0 B = B Q~`` (Theorem 4.1) instead of Corollary 4.1's Young
    bounds, so an unstable/marginal ``A`` can be stabilised; the node-based gain is
    frozen at ``d_i = alpha = 1`` (``g K_g = alpha L_d``, the constant-gain law the paper
    reduces (29) to).

    Returns
    -------
    OutputCoupledProblem
        The corrected problem (formulation ``'thm41'``).

    """
    pb = case2_printed()
    return OutputCoupledProblem(A=pb.A, B=pb.B, C=pb.C, F=pb.F, laplacian=pb.laplacian, E=pb.E,
                                gamma=pb.gamma, eps1=pb.eps1, eps2=pb.eps2, g=1.0, Cxc0=pb.Cxc0,
                                Cecx=pb.Cecx, Cecf=pb.Cecf, formulation='thm41',
                                name='case 2 corrected')


def case1_problem() -> OutputCoupledProblem:
    """
    Return Case 1 (three quadrotors) for the verified design.

    As printed (notes_004 Sec. 5.1: ``A``, ``B``, ``C = [I_3, 0]``, path graph, ``g = 1``,
    the printed ``C_xc0, C_ecx``) except for one change: the fault is re-parametrised
    onto range(B), ``F_r = B V`` with ``V = [[1, 1, 0], [1, -1, 0], [-1, 0, 1],
    [-1, 0, -1]]`` (yaw, pitch and roll voltage patterns, orthogonal to null(B) =
    ``1_4``; ``q = 3``), because the component of ``f`` along ``1_4`` has no effect on the
    plant and no observer can estimate it (``M`` has an eigenvalue at 0 for every
    ``H, J_1`` with ``F = B``; :func:`ft_formation.design.output_coupled_ftc_lmi.diagnose`).
    ``C_ecf`` becomes ``C_ecf V = [2.5, 0, -0.5]``. The output matrix is the printed one:
    the full ``P`` of step 1 does not need ``rank(C F) = q``. Same data as
    ``params/seed004_case1_verified.yaml``.

    Returns
    -------
    OutputCoupledProblem
        The problem.

    """
    pb = case1_printed()
    V = np.array([[1.0, 1, 0], [1, -1, 0], [-1, 0, 1], [-1, 0, -1]])
    return OutputCoupledProblem(A=pb.A, B=pb.B, C=pb.C, F=pb.B @ V, laplacian=pb.laplacian,
                                gamma=pb.gamma, g=1.0, Cxc0=pb.Cxc0, Cecx=pb.Cecx,
                                Cecf=pb.Cecf @ V, name='case 1 verified')


def case2_problem() -> OutputCoupledProblem:
    """
    Return Case 2 (three-machine power system) for the verified design.

    The data of :func:`case2_printed` (``A(4,2) = -0.6366``,
    ``C = [e_1, e_4]^T`` and ``C_edx = [1, 1, 0.11, 0]`` are the notes' readings),
    ``alpha = 1``, node-based law.

    Returns
    -------
    OutputCoupledProblem
        The problem.

    """
    pb = case2_printed()
    return OutputCoupledProblem(A=pb.A, B=pb.B, C=pb.C, F=pb.F, laplacian=pb.laplacian, E=pb.E,
                                gamma=pb.gamma, alpha=pb.alpha, Cxc0=pb.Cxc0, Cecx=pb.Cecx,
                                Cecf=pb.Cecf, name='case 2 verified')
