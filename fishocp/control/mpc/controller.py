"""The compiled event-triggered MPC: the QP set up once in OSQP, updated and warm-started each step.

See :mod:`fishocp.control.mpc.problem` for the QP and the two costs.
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.status import Status
from fishocp.methods.qp import QPSolver

from .problem import EventTriggeredMPC, MPCCost, augmented_model, petc_gain

__all__ = ["MPCController", "MPCPlan", "StepResult"]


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


class MPCController:
    """A compiled :class:`EventTriggeredMPC`: ``step(x, u_prev, ...)`` updates, warm-starts, solves."""

    def __init__(self, problem: EventTriggeredMPC, solver: str = "osqp") -> None:
        if solver not in ("osqp", "qpsolvers"):
            raise ProblemError(f"`solver` must be 'osqp' or 'qpsolvers' (got {solver!r})")
        self.problem, self.solver = problem, solver
        self.m = problem.qp_matrices()
        self.N = problem.horizon
        self.Aa, self.Ba = augmented_model(problem.model)
        self.Q, (self.K_lqr, self.P_T) = problem.Q, problem.lqr()
        self.qp = QPSolver(self.m["P"], np.zeros(self.m["A"].shape[1]), self.m["A"], self.m["l"], self.m["u"],
                           eps_abs=problem.eps, eps_rel=problem.eps)
        # per-step data, precomputed so that a step is one bound update + one warm-started solve
        self._E, self._F, self._l0, self._u0 = self.m["E"], self.m["F"], self.m["l"], self.m["u"]
        self._petc = problem.cost is MPCCost.PETC

    def fresh(self) -> MPCController:
        """A copy with its own, newly set-up OSQP workspace: behaves exactly as a new ``problem.compile()``.

        The QP matrices and the LQR are shared (read-only); only the workspace -- and with it the
        warm start and OSQP's adapted step size -- is new.  Independent closed-loop runs each need
        one, else a run starts from the previous run's last solve.
        """
        clone = copy.copy(self)
        clone.qp = QPSolver(self.m["P"], np.zeros(self.m["A"].shape[1]), self.m["A"], self.m["l"], self.m["u"],
                            eps_abs=self.problem.eps, eps_rel=self.problem.eps)
        return clone

    def solve(self, x: np.ndarray, u_prev: float = 0.0) -> tuple[Status, MPCPlan | None]:
        """Solve the QP at augmented state ``x`` (4,) with previous input ``u_prev`` rad.

        ``"osqp"``: in-place update of the bounds and a warm-started solve; ``"qpsolvers"``:
        the QP of :meth:`EventTriggeredMPC.qp` built and solved cold.
        """
        x = np.asarray(x, float)
        t0 = time.perf_counter()
        if self.solver == "osqp":
            shift = self._E @ x + self._F * u_prev
            self.qp.update(l=self._l0 - shift, u=self._u0 - shift)
            res = self.qp.solve()  # failures map to a Status, never raise
            status, w, iters = res.status, res.x, res.iterations
        else:
            import qpsolvers

            sol = qpsolvers.solve_problem(self.problem.qp(x, u_prev), solver="osqp", eps_abs=self.problem.eps,
                                          eps_rel=self.problem.eps, polishing=True, verbose=False)
            status = Status.OPTIMAL if sol.found else Status.SOLVER_ERROR
            w, iters = sol.x, 0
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
             buffered: np.ndarray | None = None) -> StepResult:
        """Solve at ``x`` and ask the trigger whether to send (``x_pred``: the robot's assumed state)."""
        status, plan = self.solve(x, u_prev)
        if plan is None:
            return StepResult(float("nan"), status, False, None)
        plan_cost = self.plan_cost(x, buffered) if buffered is not None and len(buffered) else None
        x_pred = x if x_pred is None else x_pred
        fire = bool(self.problem.trigger.should_update(x, x_pred, t, plan_cost=plan_cost, optimal_cost=plan.cost))
        return StepResult(float(plan.inputs[0]), status, fire, plan)
