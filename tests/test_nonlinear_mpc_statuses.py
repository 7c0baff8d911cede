"""Statuses of NonlinearMPC steps: native codes through the one table of their solver, then the point checked.

Every code below is provoked on a damped pendulum (IPOPT and the real-time iteration's
sqpmethod); the codes that cannot be provoked from the public API are checked on
:func:`~fishocp.control.nonlinear_mpc.step_status` against the table itself.
"""
from __future__ import annotations

import inspect

import casadi as ca
import numpy as np
import pytest

import fishocp.control.nonlinear_mpc as nonlinear_mpc
from fishocp import NonlinearMPC
from fishocp.core.status import Status
from fishocp.methods.nlp import INFEASIBLE_POINT, IPOPT_STATUS, SQPMETHOD_STATUS

KW = dict(dt=0.05, horizon=20, Q=np.diag([10.0, 0.1]), R=0.01, u_bounds=([-8.0], [8.0]))
TIGHT = dict(x_bounds=([-0.1, -1.0], [0.1, 1.0]))   # a hard angle box of ±0.1 rad


def pendulum() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("pendulum", [x, u], [ca.vertcat(x[1], -9.81 * ca.sin(x[0]) - 0.2 * x[1] + u)])


def native(mpc: NonlinearMPC, rti: bool) -> str:
    return str((mpc._rti_solver if rti else mpc._solver).stats()["return_status"])


def test_ipopt_solve_succeeded_is_optimal():
    mpc = NonlinearMPC(pendulum(), **KW)
    step = mpc.step([0.3, 0.0], [0.0, 0.0])
    assert native(mpc, False) == "Solve_Succeeded" and step.status is Status.OPTIMAL and step.ok


def test_ipopt_iteration_limit_has_no_input():
    mpc = NonlinearMPC(pendulum(), max_iter=1, **KW)
    step = mpc.step([0.3, 0.0], [0.0, 0.0])
    assert native(mpc, False) == "Maximum_Iterations_Exceeded" and step.status is Status.ITERATION_LIMIT
    assert np.isnan(step.u).all() and step.plan is None


def test_ipopt_infeasible_start():
    """A measured angle of 0.5 rad outside the hard box of ±0.1 rad: IPOPT detects the infeasibility."""
    mpc = NonlinearMPC(pendulum(), **KW, **TIGHT)
    step = mpc.step([0.5, 0.0], [0.0, 0.0])
    assert native(mpc, False) == "Infeasible_Problem_Detected" and step.status is Status.INFEASIBLE
    assert np.isnan(step.u).all()


def test_rti_converged_iteration_is_optimal():
    """At rest on the reference the SQP iteration has nothing to do: Solve_Succeeded, optimal."""
    mpc = NonlinearMPC(pendulum(), rti=True, **KW)
    first = mpc.step([0.0, 0.0], [0.0, 0.0])                      # the full IPOPT solve
    assert native(mpc, False) == "Solve_Succeeded" and first.status is Status.OPTIMAL
    step = mpc.step([0.0, 0.0], [0.0, 0.0])
    assert native(mpc, True) == "Solve_Succeeded" and step.status is Status.OPTIMAL and step.ok


def test_rti_one_iteration_is_feasible_not_optimal():
    """Away from the optimum the real-time iteration stops after its one SQP iteration
    (Maximum_Iterations_Exceeded, iteration_limit in the table); its iterate meets the constraints,
    so it is the usable, uncertified output of the scheme: feasible."""
    mpc = NonlinearMPC(pendulum(), rti=True, **KW)
    mpc.step([0.0, 0.0], [0.0, 0.0])
    step = mpc.step([0.3, 0.0], [0.0, 0.0])
    assert native(mpc, True) == "Maximum_Iterations_Exceeded"
    assert SQPMETHOD_STATUS["Maximum_Iterations_Exceeded"] is Status.ITERATION_LIMIT
    assert step.status is Status.FEASIBLE and step.status.has_solution and not step.ok
    assert np.isfinite(step.u).all() and abs(step.u[0]) <= 8.0


def test_rti_iterate_that_violates_the_constraints_is_no_solution():
    """0.5 rad against the hard box of ±0.1 rad: the one SQP iteration returns a point that violates the
    box by more than INFEASIBLE_POINT; it used to be reported feasible and applied."""
    mpc = NonlinearMPC(pendulum(), rti=True, **KW, **TIGHT)
    assert mpc.step([0.0, 0.0], [0.0, 0.0]).status is Status.OPTIMAL
    step = mpc.step([0.5, 0.0], [0.0, 0.0])
    assert native(mpc, True) == "Maximum_Iterations_Exceeded"
    assert step.status is Status.ITERATION_LIMIT and not step.status.has_solution
    assert np.isnan(step.u).all() and step.plan is None


@pytest.mark.parametrize("code", sorted(SQPMETHOD_STATUS) + ["Non_Regular_Sensitivities"])
def test_rti_codes_follow_the_sqpmethod_table(code):
    """Every sqpmethod code maps through SQPMETHOD_STATUS; only the RTI's iteration budget is refined, and
    no status with a solution survives a point that violates the constraints."""
    mapped = SQPMETHOD_STATUS.get(code, Status.SOLVER_ERROR)
    ok_point, bad_point = 0.5 * INFEASIBLE_POINT, 10 * INFEASIBLE_POINT
    expected = Status.FEASIBLE if mapped is Status.ITERATION_LIMIT else mapped
    assert nonlinear_mpc.step_status("sqpmethod", code, ok_point) is expected
    bad = nonlinear_mpc.step_status("sqpmethod", code, bad_point)
    assert not bad.has_solution and (bad is mapped if not mapped.has_solution else bad is Status.SOLVER_ERROR)
    assert not nonlinear_mpc.step_status("sqpmethod", code, float("inf")).has_solution


@pytest.mark.parametrize("code", sorted(IPOPT_STATUS))
def test_ipopt_codes_follow_the_ipopt_table(code):
    assert nonlinear_mpc.step_status("ipopt", code, 0.0) is IPOPT_STATUS[code]
    assert not nonlinear_mpc.step_status("ipopt", code, 10 * INFEASIBLE_POINT).has_solution


def test_no_status_table_inline():
    """The module maps no native code itself: the tables live in fishocp.methods.nlp."""
    source = inspect.getsource(nonlinear_mpc)
    for code in ("Solve_Succeeded", "Maximum_Iterations_Exceeded", "Status.OPTIMAL"):
        assert code not in source.split('"""', 2)[2], code
