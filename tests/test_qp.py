"""The OSQP wrapper of fishocp.methods.qp: one status table, set-up once / update / warm start, failures as statuses."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from fishocp.core.errors import ConfigError
from fishocp.core.status import Status
from fishocp.methods.qp import OSQP_STATUS, QPSolver, solve_qp

EPS = dict(eps_abs=1e-10, eps_rel=1e-10, max_iter=20000, polishing=True)


def test_status_table_names_every_osqp_status():
    from osqp import SolverStatus

    assert set(OSQP_STATUS) == set(SolverStatus.__members__)
    assert OSQP_STATUS["OSQP_SOLVED"] is Status.OPTIMAL
    assert OSQP_STATUS["OSQP_MAX_ITER_REACHED"] is Status.ITERATION_LIMIT
    assert OSQP_STATUS["OSQP_PRIMAL_INFEASIBLE"] is Status.INFEASIBLE
    assert OSQP_STATUS["OSQP_DUAL_INFEASIBLE"] is Status.UNBOUNDED


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.1, 10.0), min_size=1, max_size=6), st.data())
def test_box_constrained_diagonal_qp_is_the_clipped_minimiser(diag, data):
    """``min 1/2 sum d_i w_i^2 + q_i w_i  s.t. -1 <= w <= 1`` has the solution ``clip(-q/d, -1, 1)``."""
    n = len(diag)
    q = np.array(data.draw(st.lists(st.floats(-20.0, 20.0), min_size=n, max_size=n)))
    d = np.array(diag)
    res = solve_qp(sp.diags(d), q, sp.identity(n), -np.ones(n), np.ones(n), **EPS)
    assert res.status is Status.OPTIMAL
    np.testing.assert_allclose(res.x, np.clip(-q / d, -1.0, 1.0), atol=1e-7)
    w = res.x
    assert res.objective == pytest.approx(0.5 * w @ (d * w) + q @ w, rel=1e-9, abs=1e-12)


def test_update_and_warm_start_reuse_the_workspace():
    """Changing ``q`` and the bounds in place gives the new problem's solution; a warm start needs fewer iterations."""
    P = sp.csc_matrix([[4.0, 1.0], [1.0, 2.0]])
    A = sp.csc_matrix([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    solver = QPSolver(P, np.array([1.0, 1.0]), A, np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.7, 0.7]), **EPS)
    first = solver.solve()
    assert first.status is Status.OPTIMAL
    np.testing.assert_allclose(first.x, [0.3, 0.7], atol=1e-7)  # the classic OSQP demo QP
    solver.update(q=np.array([2.0, 3.0]), l=np.array([1.0, -1.0, -1.0]), u=np.array([1.0, 1.0, 1.0]))
    second = solver.solve()
    cold = solve_qp(P, np.array([2.0, 3.0]), A, np.array([1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]), **EPS)
    np.testing.assert_allclose(second.x, cold.x, atol=1e-7)
    solver.warm_start(x=second.x, y=second.y)
    again = solver.solve()
    assert again.iterations <= cold.iterations


def test_infeasible_and_unbounded_are_statuses_without_numbers():
    A = sp.csc_matrix([[1.0], [1.0]])
    infeasible = solve_qp(sp.csc_matrix([[1.0]]), np.zeros(1), A, np.array([1.0, -np.inf]), np.array([np.inf, -1.0]))
    assert infeasible.status is Status.INFEASIBLE and not infeasible.status.has_solution
    unbounded = solve_qp(sp.csc_matrix((1, 1)), np.array([1.0]), sp.csc_matrix([[1.0]]), np.array([-np.inf]),
                         np.array([np.inf]))
    assert unbounded.status is Status.UNBOUNDED and not unbounded.status.has_solution


def test_bad_settings_are_config_errors():
    with pytest.raises(ConfigError, match="OSQP"):
        QPSolver(sp.identity(2), np.zeros(2), sp.identity(2), -np.ones(2), np.ones(2), eps_abs=-1.0)
