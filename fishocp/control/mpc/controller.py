"""The compiled event-triggered MPC: a configuration of :class:`~fishocp.control.linear_mpc.LinearMPC`.

The ``"petc"`` cost is :class:`LinearMPC` on the integrator-augmented model of Eq. 4.6 with
the PETC law Eq. 4.18 as its pre-stabilising ``feedback`` (condensed QP, ``Q = 0``, ``R =
rho``, no terminal cost); the ``"lqr"`` cost is :class:`LinearMPC` with the stage weight
of :attr:`EventTriggeredMPC.Q`, ``R = rho`` and the Riccati terminal cost (sparse QP).
See :mod:`fishocp.control.mpc.problem` for the QP and the two costs.
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np

from fishocp.control.linear_mpc import LinearMPC
from fishocp.core.errors import ProblemError
from fishocp.core.status import Status, map_status
from fishocp.methods.lti.model import DiscreteLTI, matrix_tuple
from fishocp.methods.qp import OSQP_STATUS

from .problem import EventTriggeredMPC, MPCCost, augmented_model, petc_gain

__all__ = ["MPCController", "MPCPlan", "StepResult", "linear_mpc", "qpsolvers_outcome"]


@dataclass(frozen=True)
class MPCPlan:
    """One MPC solution: ``inputs`` (N,) rad, predicted ``states`` (N+1, n+1), optimal ``cost``, solve ``time`` s."""

    inputs: np.ndarray
    states: np.ndarray
    cost: float
    iterations: int
    time: float


@dataclass(frozen=True)
class StepResult:
    """What :meth:`MPCController.step` returns.

    ``u`` is the first planned input (rad, ``nan`` on failure), ``status`` the mapped
    solver status, ``triggered`` the trigger's decision, ``solution`` the plan or ``None``.
    """

    u: float
    status: Status
    triggered: bool
    solution: MPCPlan | None


def qpsolvers_outcome(solution: object) -> tuple[Status, np.ndarray | None, int]:
    """Status, solution and iterations of an OSQP solve made through :func:`qpsolvers.solve_problem`.

    OSQP's own status (kept by qpsolvers in ``solution.extras["info"]``) goes through the one OSQP
    table, :data:`~fishocp.methods.qp.OSQP_STATUS`, so an inaccurate, infeasible or iteration-limit
    exit keeps its own status; a non-finite or missing ``x`` is no solution (``solver_error``), as
    in :meth:`fishocp.methods.qp.QPSolver.solve`.
    """
    import osqp

    info = (getattr(solution, "extras", None) or {}).get("info")
    if info is None:
        return Status.SOLVER_ERROR, None, 0
    names = {s.value: s.name for s in osqp.SolverStatus}
    status = map_status(OSQP_STATUS, names.get(info.status_val, "OSQP_UNSOLVED"))
    x = getattr(solution, "x", None)
    x = None if x is None or not np.isfinite(np.asarray(x, float)).all() else np.asarray(x, float)
    if x is None and status.has_solution:
        status = Status.SOLVER_ERROR
    return status, x, int(info.iter)


def linear_mpc(problem: EventTriggeredMPC) -> LinearMPC:
    """The :class:`LinearMPC` configuration of ``problem`` on the augmented model ``x' = [x; q]`` (Eq. 4.6)."""
    Aa, Ba = augmented_model(problem.model)
    model = DiscreteLTI(A=matrix_tuple(Aa), B=matrix_tuple(Ba), C=matrix_tuple(np.eye(Aa.shape[0])),
                        dt=problem.model.dt, name="steering_augmented")
    bounds = dict(u_bounds=problem.bias_max, du_bounds=problem.rate_max, eps=problem.eps)
    if problem.cost is MPCCost.PETC:
        return LinearMPC(model, problem.horizon, Q=0.0, R=problem.input_weight, P=None,
                         feedback=petc_gain(problem.gains)[None, :], formulation="condensed", **bounds)
    return LinearMPC(model, problem.horizon, Q=problem.Q, R=problem.input_weight, P="dare", formulation="sparse",
                     **bounds)


class MPCController:
    """A compiled :class:`EventTriggeredMPC`: ``step(x, u_prev, ...)`` updates, warm-starts, solves."""

    def __init__(self, problem: EventTriggeredMPC, solver: str = "osqp") -> None:
        if solver not in ("osqp", "qpsolvers"):
            raise ProblemError(f"`solver` must be 'osqp' or 'qpsolvers' (got {solver!r})")
        self.problem, self.solver = problem, solver
        self.N = problem.horizon
        self.Aa, self.Ba = augmented_model(problem.model)
        self.Q, (self.K_lqr, self.P_T) = problem.Q, problem.lqr()
        self._petc = problem.cost is MPCCost.PETC
        self.linear = linear_mpc(problem)
        self._m = None

    @property
    def m(self) -> dict:
        """The QP matrices of :meth:`EventTriggeredMPC.qp_matrices` (reference path)."""
        if self._m is None:
            self._m = self.problem.qp_matrices()
        return self._m

    def fresh(self) -> MPCController:
        """A copy with its own, newly set-up OSQP workspace: behaves exactly as a new ``problem.compile()``.

        The QP matrices and the LQR are shared (read-only); only the workspace -- and with it the
        warm start and OSQP's adapted step size -- is new.  Independent closed-loop runs each need
        one, else a run starts from the previous run's last solve.
        """
        clone = copy.copy(self)
        clone.linear = linear_mpc(self.problem)
        return clone

    def solve(self, x: np.ndarray, u_prev: float = 0.0) -> tuple[Status, MPCPlan | None]:
        """Solve the QP at augmented state ``x`` (4,) with previous input ``u_prev`` rad.

        ``"osqp"``: in-place update of the bounds and a warm-started solve; ``"qpsolvers"``:
        the QP of :meth:`EventTriggeredMPC.qp` built and solved cold.
        """
        x = np.asarray(x, float)
        t0 = time.perf_counter()
        if self.solver == "osqp":
            step = self.linear.step(x, u_prev=u_prev)  # failures map to a Status, never raise
            elapsed = time.perf_counter() - t0
            if step.plan is None:
                return step.status, None
            return step.status, MPCPlan(step.plan.inputs[:, 0], step.plan.states, step.plan.cost, step.iterations,
                                        elapsed)
        else:
            import warnings

            import qpsolvers

            with warnings.catch_warnings():   # qpsolvers warns on every unsolved exit; the status says it
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(self.problem.qp(x, u_prev), solver="osqp", eps_abs=self.problem.eps,
                                              eps_rel=self.problem.eps, polishing=True, verbose=False)
            status, w, iters = qpsolvers_outcome(sol)
        elapsed = time.perf_counter() - t0
        if not status.has_solution or w is None:
            return status, None
        inputs, states = self.problem.decode(self.m, x, w)
        if self._petc:
            cost = float(self.problem.input_weight * (w @ w))
        else:
            cost = float(x @ self.Q @ x + 0.5 * w @ (self.m["P_full"] @ w))
        return status, MPCPlan(inputs, states, cost, iters, elapsed)

    def plan_cost(self, x: np.ndarray, inputs: np.ndarray) -> float:
        """Cost-to-go of playing ``inputs`` from ``x`` (stage costs, then the terminal cost; none for ``"petc"``)."""
        R, J, z = self.problem.input_weight, 0.0, np.asarray(x, float)
        if self.problem.cost is MPCCost.PETC:
            Ka = petc_gain(self.problem.gains)
            for v in inputs:
                J += R * (v + float(Ka @ z)) ** 2
                z = self.Aa @ z + self.Ba[:, 0] * v
            return J
        for v in inputs:
            J += float(z @ self.Q @ z) + R * v * v
            z = self.Aa @ z + self.Ba[:, 0] * v
        return J + float(z @ self.P_T @ z)

    def step(self, x: np.ndarray, u_prev: float = 0.0, t: float = 0.0, *, x_pred: np.ndarray | None = None,
             buffered: np.ndarray | None = None, x_now: np.ndarray | None = None,
             robot_inputs: np.ndarray | None = None, p_deliver: float = 1.0) -> StepResult:
        """Solve at ``x`` and ask the trigger whether to send.

        ``x_pred`` is the robot's assumed state and ``x_now`` the observed one (default ``x``; they
        differ from ``x`` when the plan is computed for a delayed arrival); ``buffered`` the robot's
        remaining plan from ``x`` (cost-rise trigger); ``robot_inputs`` what the robot will apply
        without a packet, from ``x``, and ``p_deliver`` the channel's delivery probability
        (input-gap trigger).
        """
        status, plan = self.solve(x, u_prev)
        if plan is None:
            return StepResult(float("nan"), status, False, None)
        plan_cost = self.plan_cost(x, buffered) if buffered is not None and len(buffered) else None
        x_now = x if x_now is None else x_now
        x_pred = x_now if x_pred is None else x_pred
        fire = bool(self.problem.trigger.should_update(x_now, x_pred, t, plan_cost=plan_cost, optimal_cost=plan.cost,
                                                       robot_inputs=robot_inputs, plan_inputs=plan.inputs,
                                                       p_deliver=p_deliver))
        return StepResult(float(plan.inputs[0]), status, fire, plan)
