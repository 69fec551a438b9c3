"""Tests of the generic LMI certificate (ft_formation.design.certificate)."""

import cvxpy as cp
from ft_formation.design.certificate import certify, solve
import numpy as np
import pytest


def test_certify_margins_and_senses():
    checks = certify([('neg', -np.eye(3), '<'), ('pos', np.diag([1.0, 2.0]), '>'),
                      ('bad', np.diag([1.0, -0.5]), '>'), ('nan', np.full((2, 2), np.nan), '<')])
    assert [c.ok for c in checks] == [True, True, False, False]
    assert checks[0].margin == pytest.approx(1.0)
    assert checks[2].margin == pytest.approx(-0.5)
    assert checks[1].size == 2 and checks[1].sense == '>'
    # Only the symmetric part counts.
    assert certify([('skew', np.array([[-1.0, 5.0], [-5.0, -1.0]]), '<')])[0].ok
    assert not certify([('tol', -1e-9 * np.eye(2), '<')], tol=1e-6)[0].ok


def test_certify_rejects_bad_input():
    with pytest.raises(ValueError):
        certify([('x', np.ones((2, 3)), '<')])
    with pytest.raises(ValueError):
        certify([('x', np.eye(2), '<=')])


def test_solve_feasible_infeasible_and_fallback():
    x = cp.Variable((2, 2), symmetric=True)
    ok = cp.Problem(cp.Minimize(cp.trace(x)), [x >> np.eye(2)])
    rep = solve(ok, solvers=('NOT_A_SOLVER', 'CLARABEL', 'SCS'))
    assert rep.feasible and rep.solver == 'CLARABEL' and rep.status == 'optimal'
    bad = cp.Problem(cp.Minimize(0), [x >> np.eye(2), x << -np.eye(2)])
    rep = solve(bad)
    assert not rep.feasible and 'infeasible' in rep.status
    rep = solve(ok, solvers=(('SCS', {'eps_abs': 1e-8}),))
    assert rep.feasible and rep.solver == 'SCS'
