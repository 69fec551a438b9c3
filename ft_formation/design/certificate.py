"""
Independent certificates of LMI solutions, and a solver wrapper with fall-back.

A solver's word ("optimal") is not a proof: interior-point and first-order solvers stop
at a tolerance and may return a point that violates a strict LMI by a little.
:func:`certify` re-checks the *numerical values* of the LMI matrices, assembled in
numpy from the solution, by their eigenvalues: for ``M < 0`` the margin is the smallest
eigenvalue of ``-(M + M^T)/2``, for ``M > 0`` the smallest eigenvalue of
``(M + M^T)/2``; the LMI holds strictly iff the margin is > 0. Only the symmetric part
is used because the quadratic form ``x^T M x`` only sees it; the designs build their
matrices symmetric, so this changes nothing for them.

:func:`solve` runs a ``cvxpy.Problem`` with a list of solvers in turn and falls back to
the next one when a solver fails, is not installed, or returns an inaccurate status.
It never raises for an infeasible problem: the status tells.
"""

from __future__ import annotations

from dataclasses import dataclass
import time
from typing import Iterable

import cvxpy as cp
import numpy as np

__all__ = ['LmiCheck', 'certify', 'SolveReport', 'solve']

_SENSES = ('<', '>')


@dataclass
class LmiCheck:
    """
    Result of the eigenvalue re-check of one LMI.

    Attributes
    ----------
    name : str
        Name of the LMI (e.g. ``'Psi[mode 1, vertex 2]'``).
    size : int
        Dimension of the (square) matrix.
    sense : str
        ``'<'`` for ``M < 0``, ``'>'`` for ``M > 0``.
    margin : float
        Smallest eigenvalue of ``-(M+M^T)/2`` (``'<'``) or ``(M+M^T)/2`` (``'>'``);
        ``> 0`` means the strict LMI holds.
    ok : bool
        ``margin > tol``.

    """

    name: str
    size: int
    sense: str
    margin: float
    ok: bool


def certify(constraints: Iterable, tol: float = 0.0) -> list[LmiCheck]:
    """
    Re-check LMIs from their numerical matrices.

    Parameters
    ----------
    constraints : iterable of (str, array_like, str)
        ``(name, M, sense)`` with ``M`` a square numeric matrix and ``sense`` ``'<'``
        (``M < 0``) or ``'>'`` (``M > 0``).
    tol : float
        An LMI is ``ok`` when its margin is ``> tol``.

    Returns
    -------
    list of LmiCheck
        One per constraint, in order. A matrix with a non-finite entry gets margin
        ``-inf``.

    Raises
    ------
    ValueError
        A matrix that is not square or an unknown sense.

    """
    checks = []
    for name, value, sense in constraints:
        if sense not in _SENSES:
            raise ValueError(f'{name}: sense must be one of {_SENSES}, got {sense!r}')
        mat = np.asarray(value, dtype=float)
        if mat.ndim == 0:
            mat = mat.reshape(1, 1)
        if mat.ndim != 2 or mat.shape[0] != mat.shape[1]:
            raise ValueError(f'{name}: LMI matrix must be square, got shape {mat.shape}')
        if not np.all(np.isfinite(mat)):
            margin = -np.inf
        else:
            sym = 0.5 * (mat + mat.T)
            if sense == '<':
                sym = -sym
            margin = float(np.linalg.eigvalsh(sym)[0]) if sym.size else np.inf
        checks.append(LmiCheck(str(name), int(mat.shape[0]), sense, margin,
                               bool(margin > tol)))
    return checks


@dataclass
class SolveReport:
    """
    What a solve produced.

    Attributes
    ----------
    status : str
        cvxpy status of the last solver tried (``'optimal'``, ``'infeasible'``, ...),
        or ``'solver_error'`` when every solver failed.
    solver : str
        Name of that solver.
    time_s : float
        Wall time of all attempts (setup included).
    feasible : bool
        True when the status is ``optimal`` or ``optimal_inaccurate`` from the last
        solver (a solution exists to re-check; only :func:`certify` decides whether it
        is a certificate).

    """

    status: str
    solver: str
    time_s: float
    feasible: bool


def solve(problem: cp.Problem, solvers=('CLARABEL', 'SCS'), verbose: bool = False
          ) -> SolveReport:
    """
    Solve ``problem`` with the first solver in ``solvers`` that gives a clean answer.

    A solver is skipped when it is not installed or raises ``cvxpy.SolverError``; an
    ``*_inaccurate`` status also moves on to the next solver, but is kept as the
    answer when no later solver does better. ``infeasible`` and ``unbounded`` are
    clean answers and stop the search.

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem (its variables receive the solution).
    solvers : sequence of str or (str, dict)
        cvxpy solver names, tried in order (case-insensitive); an entry may be a pair
        ``(name, options)`` whose options go to ``Problem.solve`` (e.g. ``('SCS',
        {'eps_abs': 1e-6})``).
    verbose : bool
        Passed to ``Problem.solve``.

    Returns
    -------
    SolveReport
        Status, solver, time and whether a solution is available.

    """
    start = time.perf_counter()
    installed = set(cp.installed_solvers())
    best = None
    last = ('solver_error', '')
    for entry in solvers:
        name, options = (entry, {}) if isinstance(entry, str) else entry
        name = str(name).upper()
        if name not in installed:
            last = ('solver_error', name)
            continue
        try:
            problem.solve(solver=name, verbose=verbose, **dict(options))
        except (cp.error.SolverError, ArithmeticError, ValueError):
            last = ('solver_error', name)
            continue
        status = str(problem.status)
        if status in (cp.OPTIMAL, cp.INFEASIBLE, cp.UNBOUNDED):
            return SolveReport(status, name, time.perf_counter() - start,
                               status == cp.OPTIMAL)
        if status == cp.OPTIMAL_INACCURATE and best is None:
            best = (status, name, {v.id: v.value for v in problem.variables()})
        last = (status, name)
    if best is not None:
        status, name, values = best
        for var in problem.variables():
            var.value = values[var.id]
        return SolveReport(status, name, time.perf_counter() - start, True)
    return SolveReport(last[0], last[1], time.perf_counter() - start, False)
