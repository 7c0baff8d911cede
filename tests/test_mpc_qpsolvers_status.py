"""The ``"qpsolvers"`` path of :class:`~fishocp.control.mpc.controller.MPCController` maps OSQP's own status
through the one OSQP table (``fishocp.methods.qp.OSQP_STATUS``), not qpsolvers' found/not-found."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import osqp
import pytest
import qpsolvers

from fishocp.control.mpc.controller import qpsolvers_outcome
from fishocp.control.mpc.problem import EventTriggeredMPC
from fishocp.core.status import Status
from fishocp.methods.qp import OSQP_STATUS

X = np.array([0.5, 0.3, 0.1, 1.0])


@pytest.mark.parametrize("name", sorted(OSQP_STATUS))
def test_every_osqp_status_goes_through_the_table(name):
    info = SimpleNamespace(status_val=osqp.SolverStatus[name].value, iter=7)
    status, x, iters = qpsolvers_outcome(SimpleNamespace(extras={"info": info}, x=np.ones(3)))
    assert status is OSQP_STATUS[name] and iters == 7


def test_missing_or_nonfinite_x_is_no_solution():
    info = SimpleNamespace(status_val=osqp.SolverStatus.OSQP_SOLVED.value, iter=3)
    assert qpsolvers_outcome(SimpleNamespace(extras={"info": info}, x=np.array([1.0, np.nan])))[:2] == \
        (Status.SOLVER_ERROR, None)
    assert qpsolvers_outcome(SimpleNamespace(extras={}, x=None))[0] is Status.SOLVER_ERROR


def test_an_iteration_limit_through_qpsolvers_is_iteration_limit(monkeypatch):
    """OSQP stopped after 2 iterations: ``iteration_limit`` (qpsolvers' ``found`` made it solver_error)."""
    original = qpsolvers.solve_problem
    monkeypatch.setattr(qpsolvers, "solve_problem", lambda *a, **k: original(*a, **{**k, "max_iter": 2,
                                                                                     "polishing": False}))
    controller = EventTriggeredMPC(horizon=10, eps=1e-7, cost="lqr").compile("qpsolvers")
    status, plan = controller.solve(X)
    assert status is Status.ITERATION_LIMIT and plan is None
    step = controller.step(X)
    assert step.status is Status.ITERATION_LIMIT and np.isnan(step.u)


def test_a_solved_qp_through_qpsolvers_is_optimal_with_its_iterations():
    status, plan = EventTriggeredMPC(horizon=10, eps=1e-7, cost="petc").compile("qpsolvers").solve(X)
    assert status is Status.OPTIMAL and plan is not None and plan.iterations > 0
