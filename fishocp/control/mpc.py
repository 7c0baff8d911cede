"""Dropout-aware event-triggered MPC for heading control (extends Sec. 4.2 with Eq. 4.6).

The remote side solves, at every controller sample, a linear MPC on the
integrator-augmented steering model ``A' = [[A, 0], [C, 1]], B' = [B; 0]`` (Eq. 4.6,
``x' = [x; q]``) from the PETC's own observer state ``x_0' = [x_bar; q_3]``
(Eq. 4.14, 4.17), with the servo bound and an optional rate bound:

.. math::

    \\min_{u_0..u_{N-1}} J \\quad x_{k+1}' = A' x_k' + B' u_k,\\ |u_k| \\le \\delta_{max},\\
    |u_k - u_{k-1}| \\le \\Delta_{max}.

Two costs (:class:`MPCCost`):

* ``"petc"`` (default), the closed-loop paradigm around the PETC law Eq. 4.18:
  ``J = sum_k rho c_k^2`` with ``c_k = u_k + K_a x_k'``, ``K_a = [K, -H]`` (Eq. 4.20).
  Without active bounds ``c = 0`` and the first input is ``u = -K x_bar + H q_3``,
  exactly the PETC's (tested); with the bound active the plan is the feasible input
  sequence closest to the PETC's.  The integral action is therefore the PETC's
  integrator, with the PETC's gain, and inherits its robustness to the plant/model
  mismatch (see :class:`EventTriggeredMPC`, Notes).
* ``"lqr"``: ``J = sum_k (x_k'^T Q x_k' + R u_k^2) + x_N'^T P x_N'`` with ``P`` the
  discrete Riccati solution, so that without active bounds the first input is the
  infinite-horizon LQR ``u = -K_lqr x'`` (tested).  It oscillates on the Fish2D plant.

The ``"petc"`` QP is condensed in the deviations ``c`` (Hessian ``2 rho I``, ``N``
servo-bound rows and optionally ``N`` rate rows); the ``"lqr"`` QP is sparse (states
and inputs are variables, dynamics are equality rows).  Either is set up once in
OSQP; :meth:`MPCController.step` only updates the bounds that depend on ``x_0'`` and
``u_{-1}`` and warm-starts.

On a trigger the remote side sends the whole plan; the robot plays it (shifting)
while no packet arrives and falls back to the PETC predictor law Eq. 4.18 when the
buffer runs out (:class:`EventTriggeredMPCLoop`).
"""
from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ..errors import ProblemError
from ..models.steering import STEERING_A, STEERING_B, STEERING_C
from ..status import Status
from ..validation import require_finite
from .petc import MirroredRemote, Observer, Packet, PETCGains, PredictorSide, straight_state
from .triggers import CostRiseTrigger, PeriodicTrigger, StateErrorTrigger

__all__ = [
    "OSQP_STATUS",
    "EventTriggeredMPC",
    "EventTriggeredMPCLoop",
    "MPCController",
    "MPCCost",
    "MPCPlan",
    "StepResult",
    "augmented_model",
    "petc_gain",
]


class MPCCost(enum.StrEnum):
    """Which cost the MPC minimises."""

    PETC = "petc"
    """Closed-loop paradigm around Eq. 4.18: ``sum_k rho (u_k - u_PETC(x_k'))^2`` (default)."""
    LQR = "lqr"
    """Standard tracking cost with the Riccati terminal cost (first input = LQR when unconstrained)."""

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


def petc_gain(gains: PETCGains) -> np.ndarray:
    """The PETC law Eq. 4.18 as a gain on ``x' = [x; q]``: ``u = -K_a x'`` with ``K_a = [K, -H]`` (4,)."""
    return np.r_[np.asarray(gains.K, float), -float(gains.H)]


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
        Weight on ``y^2 = (C x)^2`` (rad^-2); ``"lqr"`` cost only.
    state_weight
        Small weight on ``||x||^2`` keeping ``Q`` positive definite; ``"lqr"`` cost only.
    integral_weight
        Weight on ``q^2``; ``"lqr"`` cost only.
    input_weight
        ``R`` on ``u^2`` (``"lqr"``) or ``rho`` on the deviation ``c^2`` (``"petc"``, where it
        only scales the cost: the plan does not depend on it, the cost-rise trigger's
        ``floor`` does), rad^-2, > 0.
    bias_max
        ``|u| <= bias_max`` rad (the servo limit, Sec. 2.5: 0.5 rad), > 0.
    rate_max
        ``|u_k - u_{k-1}| <= rate_max`` rad per sample, or ``None``.
    trigger
        A trigger object with ``should_update`` (default the state-error rule, sigma 0.2).
    eps
        OSQP absolute and relative tolerance.
    cost
        :class:`MPCCost`.  ``"petc"`` (default) minimises ``sum_k input_weight * c_k^2`` with
        ``c_k = u_k + K_a x_k'`` the deviation from the PETC law Eq. 4.18 (``K_a`` of
        :func:`petc_gain`): without active bounds the first input *is* Eq. 4.18 on the
        observed state, and with the servo bound active the plan is the feasible input
        sequence closest to it (the "closed-loop paradigm" / efficient MPC of Kouvaritakis,
        Rossiter & Schuurmans, IEEE TAC 45(8), 2000).  ``"lqr"`` is the textbook tracking
        cost with ``output_weight``, ``state_weight``, ``integral_weight`` and the Riccati
        terminal cost; on the Fish2D plant it oscillates (see Notes).
    gains
        PETC gains whose ``K, H`` define the ``"petc"`` cost (default Eq. 4.20).

    Notes
    -----
    Why not the LQR cost: the identified model Eq. 4.1 under-predicts the Fish2D plant's
    turn at small biases by about a factor 2 (a 3-s bias pulse of -0.2 rad turns the
    plant 1.66 rad in 22 s, the model 0.84 rad; at -0.5 rad the ratio is 1.2) and has a
    slightly unstable heading mode (eigenvalue 1.012).  The LQR designed on it (for every
    ``input_weight`` in 0.3..1000 and ``integral_weight`` in 1e-4..0.1) is a low-gain loop
    whose complex closed-loop pair (|0.91|) has too little margin against that gain error:
    with a perfect channel and a periodic trigger the pi/4 step overshoots to 1.3-1.75 rad
    and keeps oscillating with a period of about 14 s.  The PETC gain Eq. 4.20 was tuned on
    the plant (Sec. 4.2.3) and tolerates it; the ``"petc"`` cost inherits that robustness,
    uses the same observer/integrator (Eq. 4.14, 4.17) and only adds constraint handling.
    """

    horizon: int = 20
    output_weight: float = 1.0
    state_weight: float = 1e-3
    integral_weight: float = 1e-3
    input_weight: float = 30.0
    bias_max: float = 0.5
    rate_max: float | None = None
    trigger: StateErrorTrigger | CostRiseTrigger | PeriodicTrigger = field(default_factory=lambda: StateErrorTrigger(0.2))
    eps: float = 1e-4
    cost: MPCCost = MPCCost.PETC
    gains: PETCGains = field(default_factory=PETCGains.seed)

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "cost", MPCCost(self.cost))
        except ValueError as exc:
            raise ProblemError(f"`cost` must be one of {[c.value for c in MPCCost]} (got {self.cost!r})") from exc
        if not isinstance(self.gains, PETCGains):
            raise ProblemError(f"`gains` must be PETCGains (got {self.gains!r})")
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
        """The QP ``min 1/2 w'Pw  s.t.  l - E x_0' - F u_{-1} <= A w <= u - E x_0' - F u_{-1}``.

        ``"lqr"``: sparse, ``w = [u_0..u_{N-1}, x_1'..x_N']`` with the dynamics as equality rows.
        ``"petc"``: condensed in the deviations, ``w = c = [c_0..c_{N-1}]``: with the PETC
        closed loop ``A_K = A' - B' K_a`` the plan is ``x_k' = A_K^k x_0' + sum_j A_K^{k-1-j} B' c_j``
        and ``u_k = -K_a x_k' + c_k = (T c + S x_0')_k``; the Hessian is ``2 rho I`` and the
        constraint rows are ``T`` (servo bound) and ``D T`` (rate bound), dense lower
        triangular, ``N x N`` each.  ``T, S`` and ``Phi, Gamma`` (``X = Phi x_0' + Gamma c``,
        ``X`` the stacked ``x_0'..x_N'``) decode a solution.

        Returns
        -------
        dict
            ``P`` (upper triangle, CSC), ``P_full``, ``A`` (CSC), ``l``, ``u`` (at ``x_0' = 0``,
            ``u_{-1} = 0``), ``E`` (rows x 4), ``F`` (rows,), and for ``"petc"`` ``T``, ``S``,
            ``Phi``, ``Gamma``.
        """
        N, nx = self.horizon, 4
        Aa, Ba = augmented_model()
        bmax = self.bias_max * np.ones(N)
        if self.cost is MPCCost.PETC:
            Ka = petc_gain(self.gains)
            AK = Aa - np.outer(Ba[:, 0], Ka)
            Phi = np.zeros(((N + 1) * nx, nx))
            Gamma = np.zeros(((N + 1) * nx, N))
            Phi[:nx] = np.eye(nx)
            for k in range(N):
                Phi[(k + 1) * nx:(k + 2) * nx] = AK @ Phi[k * nx:(k + 1) * nx]
                Gamma[(k + 1) * nx:(k + 2) * nx] = AK @ Gamma[k * nx:(k + 1) * nx]
                Gamma[(k + 1) * nx:(k + 2) * nx, k] = Ba[:, 0]
            Kblk = np.kron(np.eye(N), Ka[None, :])                     # (N, N*nx) picks K_a x_k'
            T = np.eye(N) - Kblk @ Gamma[:N * nx]
            S = -Kblk @ Phi[:N * nx]
            H = sp.eye(N, format="csc") * (2.0 * self.input_weight)
            rows, E, F = [T], [S], [np.zeros(N)]
            lo, hi = [-bmax], [bmax]
            if self.rate_max is not None:
                D = np.eye(N) - np.eye(N, k=-1)
                f = np.zeros(N)
                f[0] = -1.0
                rows.append(D @ T)
                E.append(D @ S)
                F.append(f)
                lo.append(-self.rate_max * np.ones(N))
                hi.append(self.rate_max * np.ones(N))
            A = sp.csc_matrix(np.vstack(rows))
            return {"P": sp.triu(H, format="csc"), "P_full": H, "A": A, "l": np.concatenate(lo),
                    "u": np.concatenate(hi), "E": np.vstack(E), "F": np.concatenate(F), "T": T, "S": S,
                    "Phi": Phi, "Gamma": Gamma}
        _, P_T = self.lqr()
        H = sp.block_diag([sp.eye(N) * self.input_weight] + [sp.csc_matrix(self.Q)] * (N - 1)
                          + [sp.csc_matrix(P_T)], format="csc") * 2.0
        Bu = sp.kron(sp.eye(N), -Ba)
        Ax = sp.eye(N * nx) - sp.kron(sp.eye(N, k=-1), Aa)
        Aeq = sp.hstack([Bu, Ax])
        Abox = sp.hstack([sp.eye(N), sp.csc_matrix((N, N * nx))])
        rows, lo, hi = [Aeq, Abox], [np.zeros(N * nx), -bmax], [np.zeros(N * nx), bmax]
        E = [np.vstack([-Aa, np.zeros(((N - 1) * nx, nx))]), np.zeros((N, nx))]
        F = [np.zeros(N * nx), np.zeros(N)]
        if self.rate_max is not None:
            D = sp.eye(N) - sp.eye(N, k=-1)
            rows.append(sp.hstack([D, sp.csc_matrix((N, N * nx))]))
            f = np.zeros(N)
            f[0] = -1.0
            E.append(np.zeros((N, nx)))
            F.append(f)
            lo.append(-self.rate_max * np.ones(N))
            hi.append(self.rate_max * np.ones(N))
        return {"P": sp.triu(H, format="csc"), "P_full": H.tocsc(), "A": sp.vstack(rows, format="csc"),
                "l": np.concatenate(lo), "u": np.concatenate(hi), "E": np.vstack(E), "F": np.concatenate(F)}

    def decode(self, m: dict, x0: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(inputs (N,), states (N+1, 4))`` of a QP solution ``w`` at ``x_0'``."""
        N, x0 = self.horizon, np.asarray(x0, float)
        if self.cost is MPCCost.PETC:
            return m["T"] @ w + m["S"] @ x0, (m["Phi"] @ x0 + m["Gamma"] @ w).reshape(N + 1, 4)
        return np.asarray(w[:N]), np.vstack([x0, np.asarray(w[N:]).reshape(N, 4)])

    def qp(self, x0: np.ndarray, u_prev: float = 0.0) -> object:
        """The QP at ``x_0'``, ``u_{-1}`` as a :class:`qpsolvers.Problem` (reference path, tests)."""
        import qpsolvers

        m = self.qp_matrices()
        l, u = self._bounds(m, np.asarray(x0, float), u_prev)
        A = m["A"].tocsr()
        eq = np.isclose(l, u)
        G = sp.vstack([A[~eq], -A[~eq]], format="csc")
        h = np.concatenate([u[~eq], -l[~eq]])
        Aeq, beq = (A[eq].tocsc(), l[eq]) if eq.any() else (None, None)
        return qpsolvers.Problem(m["P_full"], np.zeros(A.shape[1]), G, h, Aeq, beq)

    @staticmethod
    def _bounds(m: dict, x0: np.ndarray, u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        shift = m["E"] @ x0 + m["F"] * u_prev
        return m["l"] - shift, m["u"] - shift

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
        # per-step data, precomputed so that a step is one bound update + one warm-started solve
        self._E, self._F, self._l0, self._u0 = self.m["E"], self.m["F"], self.m["l"], self.m["u"]
        self._petc = problem.cost is MPCCost.PETC

    def solve(self, x: np.ndarray, u_prev: float = 0.0) -> tuple[Status, MPCPlan | None]:
        """Solve the QP at augmented state ``x`` (4,) with previous input ``u_prev`` rad.

        ``"osqp"``: in-place update of the bounds and a warm-started solve; ``"qpsolvers"``:
        the QP of :meth:`EventTriggeredMPC.qp` built and solved cold.
        """
        x = np.asarray(x, float)
        t0 = time.perf_counter()
        if self.solver == "osqp":
            shift = self._E @ x + self._F * u_prev
            self.osqp.update(l=self._l0 - shift, u=self._u0 - shift)
            res = self.osqp.solve(raise_error=False)  # failures map to a Status, never raise
            status = self._status.get(res.info.status_val, Status.SOLVER_ERROR)
            w, iters = res.x, int(res.info.iter)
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


class _PlanRobot:
    """Robot side (and its remote mirror): buffered plan, PETC predictor fallback clipped to the servo."""

    def __init__(self, gains: PETCGains, bias_max: float) -> None:
        self.pred = PredictorSide(gains)
        self.bias_max = bias_max
        self.buffer: list[float] = []
        self.last_u = 0.0

    def receive(self, packet: Packet, k: int) -> None:
        self.pred.receive(packet, k)
        self.buffer = list(packet.plan[k - packet.k:])

    def control(self) -> float:
        if self.buffer:
            return self.buffer[0]
        return min(max(self.pred.control(), -self.bias_max), self.bias_max)

    def advance(self, u: float) -> None:
        self.pred.advance(u)
        self.last_u = u
        if self.buffer:
            self.buffer.pop(0)


class EventTriggeredMPCLoop(MirroredRemote):
    """Remote observer + MPC + trigger, and the robot's plan buffer, for :func:`~fishocp.control.loop.run_loop`.

    The robot plays the buffered plan, or Eq. 4.18 on its predictor (clipped to
    ``bias_max``) when the buffer is empty.

    Parameters
    ----------
    controller
        A compiled :class:`MPCController`.
    gains
        Observer gain ``L`` and the fallback ``K, H`` (default: the MPC problem's, Eq. 4.20).
    """

    name = "MPC"

    def __init__(self, controller: MPCController, gains: PETCGains | None = None) -> None:
        self.ctrl = controller
        self.gains = gains or controller.problem.gains
        self.observer = Observer(self.gains)
        bmax = controller.problem.bias_max
        self.robot, self.mirror = _PlanRobot(self.gains, bmax), _PlanRobot(self.gains, bmax)
        self.event = (0.0, 0.0)
        self.failures, self.solve_times = 0, []

    def reset(self, k: int, y: float) -> None:
        """Task divider: observer, predictors and buffers restart (Sec. 4.2.2)."""
        x0 = straight_state(y)
        self.observer.reset(x0)
        for side in (self.robot, self.mirror):
            side.pred.reset(k, x0)
            side.buffer = []

    def remote_packet(self, k: int, y: float) -> Packet | None:
        """Solve the MPC; send the plan when the trigger fires.

        Like the PETC, a new sub-task does *not* force a first packet: the robot and the
        mirror restart at the same straight-swimming state and play Eq. 4.18 on their
        predictors, which is what an unconstrained plan would say anyway.  (Forcing it
        spends the only slot of a 0.3 Hz channel on information the robot already has;
        in Table 4.1's scenario that raised the MPC's MSE by about 25 %.)
        """
        xbar, q3 = self.observer.xbar, self.observer.q3
        x = np.append(xbar, q3)
        x_pred = np.append(self.mirror.pred.z, self.mirror.pred.q)
        buffered = np.array(self.mirror.buffer) if self.mirror.buffer else None
        res = self.ctrl.step(x, self.mirror.last_u, k * 0.5, x_pred=x_pred, buffered=buffered)
        sigma = float(getattr(self.ctrl.problem.trigger, "sigma", np.nan))
        self.event = (float(np.linalg.norm(x_pred[:3] - xbar)), sigma * float(np.linalg.norm(xbar)))
        if res.solution is None:
            self.failures += 1
            return None
        self.solve_times.append(res.solution.time)
        if not res.triggered:
            return None
        return Packet(k=k, xbar=xbar.copy(), q3=q3, y=y, plan=tuple(res.solution.inputs))

    def stats(self) -> dict[str, float]:
        """Solver failures and the median solve time of the run."""
        return {"solver_failures": self.failures,
                "median_solve_time": float(np.median(self.solve_times)) if self.solve_times else float("nan")}
