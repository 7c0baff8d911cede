"""Dropout-aware event-triggered MPC for heading control (extends Sec. 4.2 with Eq. 4.6).

The remote side solves, at every controller sample, the linear MPC

.. math::

    \\min_{u_0..u_{N-1}} \\sum_{k=0}^{N-1} (x_k'^T Q x_k' + R u_k^2) + x_N'^T P x_N'
    \\quad x_{k+1}' = A' x_k' + B' u_k,\\ |u_k| \\le \\delta_{max},\\ |u_k - u_{k-1}| \\le \\Delta_{max}

on the integrator-augmented steering model ``A' = [[A, 0], [C, 1]], B' = [B; 0]``
(Eq. 4.6, ``x' = [x; q]``) with ``P`` the solution of the discrete Riccati equation,
so that without active bounds the first input is the infinite-horizon LQR
``u = -K_lqr x'`` (tested).  The QP is sparse (states and inputs are variables,
dynamics are equality rows) and is set up once in OSQP; :meth:`MPCController.step`
only updates the bounds that depend on ``x_0'`` and ``u_{-1}`` and warm-starts.

On a trigger the remote side sends the whole plan; the robot plays it (shifting)
while no packet arrives and falls back to the PETC predictor law Eq. 4.18 when the
buffer runs out (:class:`EventTriggeredMPCLoop`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ..errors import ProblemError
from ..models.steering import STEERING_A, STEERING_B, STEERING_C
from ..status import Status
from ..validation import require_finite
from .petc import Observer, Packet, PETCGains, PredictorSide, straight_state
from .triggers import CostRiseTrigger, PeriodicTrigger, StateErrorTrigger

__all__ = ["EventTriggeredMPC", "MPCController", "MPCPlan", "StepResult", "EventTriggeredMPCLoop",
           "augmented_model", "OSQP_STATUS"]

OSQP_STATUS: dict[str, Status] = {
    "OSQP_SOLVED": Status.OPTIMAL,
    "OSQP_SOLVED_INACCURATE": Status.OPTIMAL_INACCURATE,
    "OSQP_PRIMAL_INFEASIBLE": Status.INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": Status.INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE": Status.INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE_INACCURATE": Status.INFEASIBLE,
    "OSQP_MAX_ITER_REACHED": Status.ITERATION_LIMIT,
    "OSQP_TIME_LIMIT_REACHED": Status.TIME_LIMIT,
}
"""OSQP ``SolverStatus`` names -> :class:`~fishocp.status.Status`; anything else is a solver error."""


def augmented_model() -> tuple[np.ndarray, np.ndarray]:
    """``(A', B')`` of Eq. 4.6 from the steering model Eq. 4.1 (sample time 0.5 s)."""
    A, B, C = np.array(STEERING_A), np.array(STEERING_B), np.array(STEERING_C)
    Aa = np.block([[A, np.zeros((3, 1))], [C, np.eye(1)]])
    Ba = np.vstack([B, np.zeros((1, 1))])
    return Aa, Ba


@dataclass(frozen=True)
class MPCPlan:
    """One MPC solution: ``inputs`` (N,) rad, predicted ``states`` (N+1, 4), optimal ``cost``, solve ``time`` s."""

    inputs: np.ndarray
    states: np.ndarray
    cost: float
    iterations: int
    time: float


@dataclass(frozen=True)
class StepResult:
    """What :meth:`MPCController.step` returns (STYLE item 9).

    ``u`` is the first planned input (rad, ``nan`` on failure), ``status`` the mapped
    solver status, ``triggered`` the trigger's decision, ``solution`` the plan or ``None``.
    """

    u: float
    status: Status
    triggered: bool
    solution: MPCPlan | None


@dataclass(frozen=True)
class EventTriggeredMPC:
    """The MPC of this module: what is wanted (weights, horizon, bounds, trigger).

    Parameters
    ----------
    horizon
        Prediction horizon ``N`` in samples (>= 1).
    output_weight
        Weight on ``y^2 = (C x)^2`` (rad^-2).
    state_weight
        Small weight on ``||x||^2`` keeping ``Q`` positive definite.
    integral_weight
        Weight on ``q^2``.
    input_weight
        ``R`` on ``u^2`` (rad^-2), > 0.
    bias_max
        ``|u| <= bias_max`` rad (the servo limit, Sec. 2.5: 0.5 rad), > 0.
    rate_max
        ``|u_k - u_{k-1}| <= rate_max`` rad per sample, or ``None``.
    trigger
        A trigger object with ``should_update`` (default the state-error rule, sigma 0.2).
    eps
        OSQP absolute and relative tolerance.
    """

    horizon: int = 20
    output_weight: float = 1.0
    state_weight: float = 1e-3
    integral_weight: float = 1e-3
    input_weight: float = 30.0
    bias_max: float = 0.5
    rate_max: float | None = None
    trigger: StateErrorTrigger | CostRiseTrigger | PeriodicTrigger = StateErrorTrigger(0.2)
    eps: float = 1e-4

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or self.horizon < 1:
            raise ProblemError(f"`horizon` must be an integer >= 1 (got {self.horizon!r})")
        for name in ("output_weight", "state_weight", "integral_weight"):
            if require_finite(name, getattr(self, name)) < 0:
                raise ProblemError(f"`{name}` must be >= 0 (got {getattr(self, name)!r})")
        for name in ("input_weight", "bias_max", "eps"):
            if require_finite(name, getattr(self, name)) <= 0:
                raise ProblemError(f"`{name}` must be > 0 (got {getattr(self, name)!r})")
        if self.rate_max is not None and require_finite("rate_max", self.rate_max) <= 0:
            raise ProblemError(f"`rate_max` must be > 0 rad per sample or None (got {self.rate_max!r})")
        if self.state_weight == 0 and self.output_weight == 0:
            raise ProblemError("`state_weight` and `output_weight` cannot both be 0 (Q would not detect the state)")
        if not hasattr(self.trigger, "should_update"):
            raise ProblemError(f"`trigger` must have a should_update method (got {self.trigger!r})")

    @property
    def Q(self) -> np.ndarray:
        """Stage weight on ``x' = [x; q]``."""
        C = np.array(STEERING_C)
        Q = np.zeros((4, 4))
        Q[:3, :3] = self.output_weight * C.T @ C + self.state_weight * np.eye(3)
        Q[3, 3] = self.integral_weight + self.state_weight
        return Q

    def lqr(self) -> tuple[np.ndarray, np.ndarray]:
        """``(K_lqr, P)``: infinite-horizon LQR gain (``u = -K x'``) and Riccati solution (terminal cost)."""
        Aa, Ba = augmented_model()
        R = np.array([[self.input_weight]])
        P = scipy.linalg.solve_discrete_are(Aa, Ba, self.Q, R)
        K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
        return K, P

    def qp_matrices(self) -> dict[str, sp.csc_matrix | np.ndarray]:
        """Sparse QP ``min 1/2 w'Pw  s.t.  l <= A w <= u`` for ``w = [u_0..u_{N-1}, x_1'..x_N']`` at ``x_0' = 0``."""
        N, nx = self.horizon, 4
        Aa, Ba = augmented_model()
        _, P_T = self.lqr()
        H = sp.block_diag([sp.eye(N) * self.input_weight] + [sp.csc_matrix(self.Q)] * (N - 1)
                          + [sp.csc_matrix(P_T)], format="csc") * 2.0
        Bu = sp.kron(sp.eye(N), -Ba)
        Ax = sp.eye(N * nx) - sp.kron(sp.eye(N, k=-1), Aa)
        Aeq = sp.hstack([Bu, Ax])
        Abox = sp.hstack([sp.eye(N), sp.csc_matrix((N, N * nx))])
        rows, lo, hi = [Aeq, Abox], [np.zeros(N * nx), -self.bias_max * np.ones(N)], [np.zeros(N * nx), self.bias_max * np.ones(N)]
        if self.rate_max is not None:
            D = sp.eye(N) - sp.eye(N, k=-1)
            rows.append(sp.hstack([D, sp.csc_matrix((N, N * nx))]))
            lo.append(-self.rate_max * np.ones(N))
            hi.append(self.rate_max * np.ones(N))
        return {"P": sp.triu(H, format="csc"), "P_full": H.tocsc(), "A": sp.vstack(rows, format="csc"),
                "l": np.concatenate(lo), "u": np.concatenate(hi)}

    def qp(self, x0: np.ndarray, u_prev: float = 0.0) -> object:
        """The QP at ``x_0'``, ``u_{-1}`` as a :class:`qpsolvers.Problem` (reference path, tests)."""
        import qpsolvers

        m = self.qp_matrices()
        l, u = self._bounds(m, np.asarray(x0, float), u_prev)
        A = m["A"].tocsr()
        eq = np.isclose(l, u)
        G = sp.vstack([A[~eq], -A[~eq]], format="csc")
        h = np.concatenate([u[~eq], -l[~eq]])
        return qpsolvers.Problem(m["P_full"], np.zeros(A.shape[1]), G, h, A[eq].tocsc(), l[eq])

    def _bounds(self, m: dict, x0: np.ndarray, u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        l, u = m["l"].copy(), m["u"].copy()
        Aa, _ = augmented_model()
        l[:4] = u[:4] = Aa @ x0
        if self.rate_max is not None:
            r0 = 4 * self.horizon + self.horizon
            l[r0], u[r0] = u_prev - self.rate_max, u_prev + self.rate_max
        return l, u

    def compile(self, solver: str = "osqp") -> MPCController:
        """Build the QP once; ``solver`` is ``"osqp"`` (in-place updates, warm start) or ``"qpsolvers"``."""
        if solver not in ("osqp", "qpsolvers"):
            raise ProblemError(f"`solver` must be 'osqp' or 'qpsolvers' (got {solver!r})")
        return MPCController(self, solver)


class MPCController:
    """A compiled :class:`EventTriggeredMPC`: ``step(x, u_prev, ...)`` updates, warm-starts, solves."""

    def __init__(self, problem: EventTriggeredMPC, solver: str = "osqp") -> None:
        import osqp

        self.problem, self.solver = problem, solver
        self.m = problem.qp_matrices()
        self.N = problem.horizon
        self.Aa, self.Ba = augmented_model()
        self.Q, (self.K_lqr, self.P_T) = problem.Q, problem.lqr()
        self.osqp = osqp.OSQP()
        self.osqp.setup(self.m["P"], np.zeros(self.m["A"].shape[1]), self.m["A"], self.m["l"], self.m["u"],
                        eps_abs=problem.eps, eps_rel=problem.eps, polishing=False, verbose=False, warm_starting=True,
                        max_iter=4000)
        self._status = {s.value: OSQP_STATUS.get(s.name, Status.SOLVER_ERROR) for s in osqp.SolverStatus}

    def solve(self, x: np.ndarray, u_prev: float = 0.0) -> tuple[Status, MPCPlan | None]:
        """Solve the QP at augmented state ``x`` (4,) with previous input ``u_prev`` rad."""
        x = np.asarray(x, float)
        l, u = self.problem._bounds(self.m, x, u_prev)
        t0 = time.perf_counter()
        if self.solver == "osqp":
            self.osqp.update(l=l, u=u)
            res = self.osqp.solve()
            status = self._status.get(res.info.status_val, Status.SOLVER_ERROR)
            w, iters = res.x, int(res.info.iter)
        else:
            import qpsolvers

            sol = qpsolvers.solve_problem(self.problem.qp(x, u_prev), solver="osqp", eps_abs=self.problem.eps,
                                          eps_rel=self.problem.eps, polishing=True)
            status = Status.OPTIMAL if sol.found else Status.SOLVER_ERROR
            w, iters = sol.x, 0
        elapsed = time.perf_counter() - t0
        if not status.has_solution or w is None:
            return status, None
        N = self.N
        inputs = np.asarray(w[:N])
        states = np.vstack([x, np.asarray(w[N:]).reshape(N, 4)])
        cost = float(x @ self.Q @ x + 0.5 * w @ (self.m["P_full"] @ w))
        return status, MPCPlan(inputs, states, cost, iters, elapsed)

    def plan_cost(self, x: np.ndarray, inputs: np.ndarray) -> float:
        """Cost-to-go of playing ``inputs`` from ``x`` (stage costs, then the terminal Riccati cost)."""
        R, J, z = self.problem.input_weight, 0.0, np.asarray(x, float)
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


class _PlanRobot:
    """Robot side (and its remote mirror): buffered plan, PETC predictor fallback."""

    def __init__(self, gains: PETCGains) -> None:
        self.pred = PredictorSide(gains)
        self.buffer: list[float] = []
        self.last_u = 0.0

    def receive(self, packet: Packet, k: int) -> None:
        self.pred.receive(packet, k)
        self.buffer = list(packet.plan[k - packet.k:])

    def control(self) -> float:
        return self.buffer[0] if self.buffer else self.pred.control()

    def advance(self, u: float) -> None:
        self.pred.advance(u)
        self.last_u = u
        if self.buffer:
            self.buffer.pop(0)


class EventTriggeredMPCLoop:
    """Remote observer + MPC + trigger, and the robot's plan buffer, for :func:`~fishocp.control.loop.run_loop`.

    Parameters
    ----------
    controller
        A compiled :class:`MPCController`.
    gains
        Observer gain ``L`` and the fallback ``K, H`` (Eq. 4.20).
    """

    name = "MPC"

    def __init__(self, controller: MPCController, gains: PETCGains | None = None) -> None:
        self.ctrl = controller
        self.gains = gains or PETCGains.seed()
        self.observer = Observer(self.gains)
        self.robot, self.mirror = _PlanRobot(self.gains), _PlanRobot(self.gains)
        self.event = (0.0, 0.0)
        self.failures, self.solve_times = 0, []
        self.fresh = True

    def reset(self, k: int, y: float) -> None:
        """Task divider: observer, predictors and buffers restart (Sec. 4.2.2)."""
        x0 = straight_state(y)
        self.observer.reset(x0)
        for side in (self.robot, self.mirror):
            side.pred.reset(k, x0)
            side.buffer = []
        self.fresh = True

    def remote_packet(self, k: int, y: float) -> Packet | None:
        """Solve the MPC; send the plan when the trigger fires."""
        xbar, q3 = self.observer.xbar, self.observer.q3
        x = np.append(xbar, q3)
        x_pred = np.append(self.mirror.pred.z, self.mirror.pred.q)
        buffered = np.array(self.mirror.buffer) if self.mirror.buffer else None
        res = self.ctrl.step(x, self.mirror.last_u, k * 0.5, x_pred=x_pred, buffered=buffered)
        self.event = (float(np.linalg.norm(x_pred[:3] - xbar)), float(np.linalg.norm(xbar)))
        if res.solution is None:
            self.failures += 1
            return None
        self.solve_times.append(res.solution.time)
        if not (res.triggered or self.fresh):
            return None
        self.fresh = False
        return Packet(k=k, xbar=xbar.copy(), q3=q3, y=y, plan=tuple(res.solution.inputs))

    def deliver(self, packet: Packet, k: int) -> None:
        """The plan arrives at the robot and (acknowledged) at the mirror.

        A new sub-task sends its first plan unconditionally (the buffer is empty).
        """
        self.robot.receive(packet, k)
        self.mirror.receive(packet, k)

    def robot_input(self) -> float:
        """Buffered plan input, or Eq. 4.18 on the predictor when the buffer is empty, rad."""
        return self.robot.control()

    def mirror_input(self) -> float:
        """The remote clone of :meth:`robot_input`, rad."""
        return self.mirror.control()

    def advance(self, u_robot: float, u_mirror: float, y: float) -> None:
        """Step buffers, predictors and the observer."""
        self.robot.advance(u_robot)
        self.mirror.advance(u_mirror)
        self.observer.update(u_mirror, y)

    def stats(self) -> dict[str, float]:
        """Solver failures and the median solve time of the run."""
        return {"solver_failures": self.failures,
                "median_solve_time": float(np.median(self.solve_times)) if self.solve_times else float("nan")}
