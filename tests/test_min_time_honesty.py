"""Statuses of the numerical minimum-time backends say what was certified.

``optimal`` only when the refinement converged on the detected structure and the refined
trajectory re-integrates; a failed refinement keeps the grid solution as ``feasible``.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import fishocp
from fishocp import MinTimeJerk, Status


def test_failed_refinement_is_not_optimal():
    """A wrong structure from a loose arc tolerance: the arc NLP is infeasible, the grid answer is only feasible."""
    problem = MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=0.5, acceleration_max=0.3)
    sol = problem.solve("ipopt", arc_tolerance=0.2, intervals=40)
    assert sol.status is Status.FEASIBLE and not sol.ok
    assert "refinement failed" in sol.message and sol.stats.extras["refined"] is False
    assert sol.final_time > problem.solve().final_time      # grid-bound, hence slower
    with pytest.raises(fishocp.SolveFailed):
        sol.raise_for_status()
    assert sol.raise_for_status(allow_inaccurate=True) is sol


def test_fatrop_iteration_limit_maps_to_iteration_limit():
    sol = MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=0.5).solve("fatrop", max_iter=2)
    assert sol.status is Status.ITERATION_LIMIT and sol.stats.backend_status == "1"
    assert sol.x is None


def test_fatrop_convergence_maps_to_optimal():
    sol = MinTimeJerk(0.0, 1.0, jerk_max=1.0).solve("fatrop", refine=False)
    assert sol.status is Status.OPTIMAL and sol.stats.backend_status == "0"


@pytest.mark.parametrize("bad", [dict(tol=float("inf")), dict(tol=float("nan")), dict(tol=-1.0),
                                 dict(time_limit=0.0), dict(max_iter=0)])
def test_non_finite_or_non_positive_options_are_refused(bad):
    with pytest.raises(fishocp.ProblemError, match=next(iter(bad))):
        MinTimeJerk(0.0, 1.0, jerk_max=1.0).solve("ipopt", **bad)


def test_a_small_move_far_from_the_origin_is_exact():
    """1 m starting at 1e15 m: transcribed relative to the start, the numerical time is the closed form's."""
    problem = MinTimeJerk(1e15, 1e15 + 1.0, jerk_max=1.0, velocity_max=0.5)
    exact = problem.solve("analytic")
    for solver in ("ipopt", "fatrop"):
        sol = problem.solve(solver)
        assert sol.ok, sol.message
        assert sol.final_time == pytest.approx(exact.final_time, rel=1e-9)
        assert sol.structure == exact.structure


def test_default_wall_time_limit_can_be_raised_and_is_a_status():
    problem = MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=0.5)
    assert fishocp.methods.nlp.DEFAULT_TIME_LIMIT > 0
    sol = problem.solve("ipopt", time_limit=1e-6)
    assert sol.status is Status.TIME_LIMIT and sol.x is None
    assert problem.solve("ipopt", time_limit=float("inf")).ok


def test_a_subclass_never_gets_the_closed_form():
    """Overriding ocp() (here: a stronger positive jerk) must be solved as written, not by the analytic backend."""

    @dataclasses.dataclass(frozen=True)
    class Asymmetric(MinTimeJerk):
        def ocp(self):
            base = super().ocp()
            return dataclasses.replace(base, u_ub=2 * base.u_ub)

    p = Asymmetric(0.0, 1.0, jerk_max=1.0)
    sol = p.solve()
    assert sol.solver == "ipopt" and sol.ok
    symmetric = MinTimeJerk(0.0, 1.0, jerk_max=1.0).solve()
    stronger = MinTimeJerk(0.0, 1.0, jerk_max=2.0).solve()
    assert stronger.final_time < sol.final_time < symmetric.final_time
    with pytest.raises(fishocp.SolverNotFound):
        p.solve("analytic")


def test_seed_problems_are_instances_of_ocp():
    """MinTimeJerk and the BCD depth change build a fishocp.OCP; solving it directly gives the same optimum."""
    mj = MinTimeJerk(5.0, 5.05, jerk_max=3.955e-3, velocity_max=0.0208)
    ocp = mj.to_ocp(intervals=100)
    assert isinstance(ocp, fishocp.OCP) and ocp.objective == "min_time"
    direct = ocp.solve("ipopt", tol=1e-10)
    via = mj.solve("ipopt")
    assert direct.final_time == pytest.approx(via.final_time, rel=1e-12)
    assert direct.structure == via.structure == "bang-bang"
    bcd = fishocp.BCDMinTimeDepthChange(5.0, 5.05).to_ocp()
    assert bcd.spec.nx == 3 and bcd.spec.x_ub[1] == pytest.approx(fishocp.BCDMinTimeDepthChange(5.0, 5.05).velocity_bound)
    np.testing.assert_allclose(bcd.spec.u_ub, [fishocp.BCDMinTimeDepthChange(5.0, 5.05).input_bound])


def test_a_user_problem_with_only_ocp_is_solvable():
    """A user's Problem that describes itself by ocp() alone finds ipopt and fatrop (no kinematics needed)."""
    import casadi as ca

    from fishocp.core.problem import Problem
    from fishocp.methods.min_time_ocp import MinTimeOCP
    from fishocp.models import Model

    class Cart(Model):
        state_names, input_names = ("p", "v"), ("F",)

        def _rhs(self, x, u):
            return ca.vertcat(x[1], u[0])

    @dataclasses.dataclass(frozen=True)
    class CartMove(Problem):
        def ocp(self):
            return MinTimeOCP(model=Cart(), x0=np.zeros(2), xf=np.array([1.0, 0.0]), u_lb=np.array([-1.0]),
                              u_ub=np.array([1.0]), x_lb=np.full(2, -np.inf), x_ub=np.full(2, np.inf),
                              x_scale=np.ones(2), u_scale=np.ones(1), time_guess=2.0)

    sol = CartMove().solve()
    assert sol.ok and sol.final_time == pytest.approx(2.0, abs=1e-9)
    assert not hasattr(sol, "kinematics")
    assert CartMove().solve("fatrop").ok
