"""Tracking the minimum-time depth plan on the nonlinear BCD (Sec. 5.2.4, Fig. 5.11-5.13).

The plan is the closed-form virtual profile of Eq. 5.25-5.37
(:meth:`BCDMinTimeDepthChange.virtual`).  The plant is Eq. 5.16 integrated by
RK4 with fine sub-steps from the model's own CasADi Function; the actuator
saturates at ``|u| <= u_max``.  Depth is measured with Gaussian noise once per
control interval; depth and velocity are estimated by a steady-state Kalman
filter whose prediction is the model's own step (gain from the double
integrator's Riccati equation).  With ``retarget_time``/``retarget_depth`` the target changes
mid-dive and the plan is re-planned from the estimated moving state
(:mod:`fishocp.applications.bcd.replan`).
"""
from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Scenario
from fishocp.core.solution import SolveStats
from fishocp.core.validation import (
    MAX_SAMPLES,
    MAX_STEPS,
    require_finite,
    require_in,
    require_int,
    require_positive,
    require_size,
)
from fishocp.models.base import rk4_step
from fishocp.models.bcd import BCD, BCDParams
from fishocp.results.simulation import EntryOutcome, SimulationSolution, all_finite, overall_status, summary_message

from .depth_change import BCDMinTimeDepthChange
from .nmpc import DepthNMPC
from .pda import PDAGains, PDATracker
from .replan import acceleration_of, reference_input, replan, splice

__all__ = ["TrackingController", "BCDTracking", "MAX_NMPC_STEPS"]

MAX_NMPC_STEPS = 200_000
"""Largest number of NMPC solves one simulation may ask for (each is an IPOPT solve of ``horizon`` intervals)."""

VELOCITY_TOL = 1e-3
"""Relative tolerance on the velocity boundary ``x2max`` before a run counts as violating it."""

_FINITE_METRICS = ("tracking_rmse", "peak_input_ratio", "peak_velocity_ratio", "final_error")

RESULT_UNITS = {"plan_time": "s", "replan_time": "s", "tracking_rmse": "m", "final_error": "m", "peak_input_ratio": "u_max",
                "peak_velocity_ratio": "x2max", "median_step_time": "s", "lost": "runs", "failed_steps": "steps"}


class PlanKind(enum.StrEnum):
    """Which jerk-limited plan is tracked."""

    VIRTUAL = "virtual"
    """The virtual plan of Eq. 5.25-5.37 (:meth:`BCDMinTimeDepthChange.virtual`)."""
    SAFE_VIRTUAL = "safe_virtual"
    """The fastest virtual plan within the input bound (:meth:`BCDMinTimeDepthChange.safe_virtual`)."""


class TrackingController(enum.StrEnum):
    """Depth-tracking controllers."""

    NMPC = "nmpc"
    """Nonlinear MPC on Eq. 5.16 (IPOPT, warm-started)."""
    PDA = "pda"
    """PD + acceleration feedforward through the inverse dynamics."""


@dataclass(frozen=True)
class BCDTracking(Scenario):
    """Closed-loop tracking of the virtual minimum-time plan by the nonlinear BCD.

    Parameters
    ----------
    start, target
        Depths of the move, m (>= 0).
    params
        Device parameters (Table 5.2 by default; ``[params]`` overrides in files).
    plan_safety, velocity_safety
        ``K_s`` of the plan's jerk bound (Eq. 5.27) and the fraction of ``x2max``
        it may reach (Eq. 5.36); see :class:`BCDMinTimeDepthChange`.
    plans
        Which plans to track: the seed's virtual plan and/or the safe one.
    controllers
        Which controllers to run.
    dt
        Control (and measurement) interval, s.
    horizon
        NMPC horizon, intervals.
    depth_noise
        Standard deviation of the depth sensor, m.
    settle_time
        Simulated time after the plan ends, s.
    runs
        Monte Carlo runs (sensor-noise realisations) per controller.
    seed
        Seed of the noise.
    pda
        Gains of the PDA baseline.
    retarget_time, retarget_depth
        The target changes to ``retarget_depth`` (m) at ``retarget_time`` (s, > 0, rounded to the
        control interval): the plan is then re-planned from the estimated depth, velocity and
        acceleration (a :class:`~fishocp.MinTimeJerk` with a moving start) and the run continues on
        the new plan.  Both or neither.
    """

    kind: ClassVar[str] = "bcd_tracking"

    start: float
    target: float
    params: BCDParams = field(default_factory=BCDParams.seed)
    plan_safety: float = 0.3
    velocity_safety: float = 1.0
    plans: tuple[PlanKind, ...] = (PlanKind.VIRTUAL, PlanKind.SAFE_VIRTUAL)
    controllers: tuple[TrackingController, ...] = (TrackingController.NMPC, TrackingController.PDA)
    dt: float = 0.2
    horizon: int = 50
    depth_noise: float = 1e-3
    settle_time: float = 20.0
    runs: int = 1
    seed: int = 0
    pda: PDAGains = field(default_factory=PDAGains)
    retarget_time: float | None = None
    retarget_depth: float | None = None

    def __post_init__(self) -> None:
        # the move itself is validated by the planning problem
        BCDMinTimeDepthChange(self.start, self.target, self.params, self.plan_safety, self.velocity_safety)
        if not self.controllers:
            raise ProblemError("`controllers` must name at least one controller (nmpc, pda)")
        for name, enum_type in (("controllers", TrackingController), ("plans", PlanKind)):
            try:  # names are accepted as well as members
                object.__setattr__(self, name, tuple(enum_type(c) for c in getattr(self, name)))
            except ValueError as exc:
                raise ProblemError(f"`{name}`: {exc}; allowed: {[m.value for m in enum_type]}") from exc
        if not self.plans:
            raise ProblemError("`plans` must name at least one plan (virtual, safe_virtual)")
        require_positive("dt", self.dt)
        require_int('horizon', self.horizon, minimum=1)
        require_finite("depth_noise", self.depth_noise)
        if self.depth_noise < 0:
            raise ProblemError(f"`depth_noise` must be >= 0 m (got {self.depth_noise!r})")
        require_in("settle_time", self.settle_time, 0.0, 1e6, closed=(True, True))
        require_int('runs', self.runs, minimum=1)
        require_int('seed', self.seed, minimum=0)
        require_size("`settle_time` / `dt`", self.settle_time / self.dt, MAX_SAMPLES, "control steps per run")
        require_size("`horizon`", self.horizon, 10_000, "NMPC intervals")
        if (self.retarget_time is None) != (self.retarget_depth is None):
            raise ProblemError("`retarget_time` and `retarget_depth` go together: give both or neither "
                               f"(got {self.retarget_time!r} and {self.retarget_depth!r})")
        if self.retarget_time is not None:
            require_positive("retarget_time", self.retarget_time)
            require_size("`retarget_time` / `dt`", self.retarget_time / self.dt, MAX_SAMPLES, "control steps")
            require_finite("retarget_depth", self.retarget_depth)
            if self.retarget_depth < 0:
                raise ProblemError(f"`retarget_depth` must be >= 0 m (got {self.retarget_depth!r})")

    @property
    def final_target(self) -> float:
        """The depth the run ends at, m: ``retarget_depth`` when the target changes, else ``target``."""
        return self.target if self.retarget_depth is None else float(self.retarget_depth)

    @property
    def planning_problem(self) -> BCDMinTimeDepthChange:
        """The depth-change problem whose virtual plan is tracked."""
        return BCDMinTimeDepthChange(self.start, self.target, self.params, self.plan_safety, self.velocity_safety)

    def simulate(self, *, runs: int | None = None, progress: Callable[[int, int], None] | None = None) -> SimulationSolution:
        """Run every (plan, controller) pair ``runs`` times; metrics per pair, traces of the first run.

        A run stops early when the device is lost: deeper than 2 m past the move,
        above the surface, or faster than 3 ``x2max`` (past the velocity boundary
        the electrolyser cannot arrest the dive, Sec. 5.2.2).
        """
        runs = self.runs if runs is None else runs
        require_int("runs", runs, minimum=1)
        start = time.perf_counter()
        planning = self.planning_problem
        model = planning.model
        x2max = model.max_descent_velocity()
        plans = {kind: getattr(planning, kind.value)().solve("analytic").raise_for_status() for kind in self.plans}
        steps = {kind: (plan.final_time + self.settle_time) / self.dt for kind, plan in plans.items()}
        for kind, count in steps.items():
            require_size(f"the {kind.value} plan ({plans[kind].final_time:.4g} s) + `settle_time` at `dt`", count,
                         MAX_SAMPLES, "control steps per run")
        require_size("`runs` x plans x controllers x control steps", sum(steps.values()) * runs * len(self.controllers),
                     MAX_STEPS, "control steps")
        if TrackingController.NMPC in self.controllers:
            require_size("`runs` x plans x NMPC steps", sum(steps.values()) * runs, MAX_NMPC_STEPS, "NMPC solves")
        plant = _plant_step(model, self.dt, substeps=10)
        results, traces, done, outcomes = [], {}, 0, []
        total = len(self.plans) * len(self.controllers) * runs
        lost_runs = 0
        for plan_kind in self.plans:
            plan = plans[plan_kind]
            plan_index = list(PlanKind).index(plan_kind)
            n_steps = int(np.ceil(steps[plan_kind]))
            t = np.arange(n_steps + self.horizon + 1) * self.dt
            ref = plan.sample(t)
            _, u_ref = model.inverse_dynamics_many(ref.position, ref.velocity, ref.acceleration, ref.jerk)
            ends = (self.start, self.target, self.final_target)
            limits = (min(ends) - 2.0, max(ends) + 2.0, 3 * x2max)
            retarget = None if self.retarget_time is None else _Retarget(
                int(round(self.retarget_time / self.dt)), planning, getattr(planning, plan_kind.value)(),
                self.final_target, self.settle_time, acceleration_of(model))
            for controller in self.controllers:
                make = self._controller(controller, model, x2max)
                metrics = []
                for r in range(runs):
                    # one noise stream per (plan, run), shared by the controllers (common random numbers),
                    # whatever other entries the file lists
                    rng = np.random.default_rng([self.seed, plan_index, r])
                    noise = rng.normal(0.0, self.depth_noise, n_steps + 1)
                    run = _run(make(), controller, model, plant, ref, u_ref, noise, n_steps, self.horizon, self.dt,
                               limits, self.depth_noise, retarget, rng)
                    metrics.append(_metrics(run, run["reference"], model, x2max, self.final_target))
                    lost_runs += run["lost"]
                    if r == 0:
                        traces[f"{plan_kind.value}/{controller.value}"] = dict(
                            run, t=np.arange(len(run["x"])) * self.dt)
                    done += 1
                    if progress is not None:
                        progress(done, total)
                results.append(_summary(plan_kind, plan, controller, metrics))
                if retarget is not None:
                    results[-1]["replan_time"] = float(np.median([m["replan_time"] for m in metrics]))
                outcome = EntryOutcome(
                    runs=runs, lost=sum(int(m["lost"]) for m in metrics),
                    nonfinite=sum(not all_finite([m[k] for k in _FINITE_METRICS]) for m in metrics),
                    failed_steps=int(sum(m["failed_steps"] for m in metrics)),
                    violations={"velocity boundary x2max": sum(m["peak_velocity_ratio"] > 1 + VELOCITY_TOL
                                                               for m in metrics if not m["lost"])})
                outcomes.append(outcome)
                results[-1].update(outcome.to_row())
        message = "actuator saturates at |u| <= u_max"
        if lost_runs:
            message += f"; the device was lost (sank past the velocity boundary) in {lost_runs} run(s)"
        problems = summary_message(outcomes, [f"{r['plan']} / {r['controller']}" for r in results])
        if problems:
            message += f"; {problems}"
        return SimulationSolution(
            problem=self, status=overall_status(outcomes), solver="+".join(c.value for c in self.controllers),
            message=message, stats=SolveStats(wall_time=time.perf_counter() - start), results=tuple(results),
            runs=runs, result_units=RESULT_UNITS, traces={"x2max": x2max, "u_max": self.params.u_max, "runs": traces},
            plotter=_plot)

    def _controller(self, controller: TrackingController, model: BCD, x2max: float):
        u_max = self.params.u_max
        if controller is TrackingController.NMPC:
            nmpc = DepthNMPC(model, self.dt, self.horizon, u_max, self.velocity_safety * x2max)

            def fresh():
                nmpc.reset()
                return nmpc
            return fresh
        return lambda: PDATracker(model, self.pda, u_max)


def _plant_step(model: BCD, dt: float, substeps: int) -> ca.Function:
    x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu)
    return ca.Function("plant", [x, u], [rk4_step(model.f, x, u, dt, substeps)])


def _kalman_gain(model: BCD, depth: float, dt: float, noise: float) -> np.ndarray:
    """Steady-state Kalman gain for (depth, velocity) of the BCD linearised at neutral rest at ``depth``.

    The plant is unstable (eigenvalue ``+sqrt(c2/P)``, Eq. 5.18): a gain designed for
    a double integrator leaves the estimation error unstable, so the gain comes from
    the model's own linearisation, discretised exactly.
    """
    from scipy.linalg import expm, solve_discrete_are

    x_eq, u_eq = model.equilibrium(depth)
    a = expm(np.asarray(model.linearize(x_eq, u_eq).A)[:2, :2] * dt)
    c = np.array([[1.0, 0.0]])
    q = np.diag([1e-10, 1e-8])  # unmodelled effects: ~1e-4 m/s^2 per step
    r = np.array([[max(noise, 1e-6) ** 2]])
    try:
        p = solve_discrete_are(a.T, c.T, q, r)
        gain = (p @ c.T @ np.linalg.inv(c @ p @ c.T + r)).ravel()
    except (np.linalg.LinAlgError, ValueError) as exc:
        gain = np.full(2, np.nan)
        reason = f" ({exc})"
    else:
        reason = ""
    if not np.isfinite(gain).all():
        rate = float(np.max(np.abs(np.linalg.eigvals(a))))
        raise ProblemError(f"`dt` = {dt!r} s is too long for the depth estimator: over one step the BCD linearised at "
                           f"{float(depth)!r} m grows by a factor {rate:.4g} (Eq. 5.18), and its steady-state Kalman gain has "
                           f"no stabilising solution{reason}; use a shorter `dt`")
    return gain


@dataclass(frozen=True)
class _Retarget:
    """When and how a run re-plans: at step ``step`` to ``depth`` with ``plan``'s bounds."""

    step: int
    planning: BCDMinTimeDepthChange
    plan: Any
    depth: float
    settle_time: float
    acceleration: Any


def _run(ctrl, kind, model, plant, ref, u_ref, noise, n_steps, horizon, dt, limits, depth_noise, retarget=None,
         rng=None) -> dict[str, Any]:
    x = model.equilibrium(ref.position[0])[0]
    est = x[:2].copy()
    gain = _kalman_gain(model, ref.position[0], dt, depth_noise)
    xs, us, ests, step_times, failed, lost = [x.copy()], [], [], [], 0, False
    replan_time = float("nan")
    k = -1
    while k + 1 < n_steps:
        k += 1
        if k >= noise.size:  # a re-planned run is longer: more of the same noise stream
            noise = np.concatenate((noise, rng.normal(0.0, depth_noise, noise.size)))
        z_meas = x[0] + noise[k]
        est = est + gain * (z_meas - est[0])
        ests.append(est.copy())
        if retarget is not None and k == retarget.step:
            # the target changes: re-plan from the estimated moving state after this step's measurement
            # (depth, velocity; the acceleration of Eq. 5.16 at the estimate and the known gas volume)
            acc = float(retarget.acceleration(np.array([est[0], est[1], x[2]])))
            new = replan(retarget.planning, retarget.plan, est, acc, retarget.depth)
            replan_time = new.final_time
            steps = int(np.ceil((new.final_time + retarget.settle_time) / dt))
            ref = splice(ref, k, new, steps + horizon + 1, dt)
            u_ref = reference_input(model, ref)
            n_steps = k + steps
        if kind is TrackingController.NMPC:
            res = ctrl.step(np.array([est[0], est[1], x[2]]), ref.position[k:k + horizon + 1],
                            ref.velocity[k:k + horizon + 1], u_ref[k:k + horizon])
            step_times.append(res.solve_time)
            if res.status.has_solution:
                u = res.u
            else:  # keep the plan's feedforward for this step, count the failure
                failed += 1
                u = float(np.clip(u_ref[k], -ctrl.u_bound, ctrl.u_bound))
        else:
            u = ctrl.step(est[0], est[1], x[2], ref.position[k], ref.velocity[k], ref.acceleration[k], u_ref[k])
        # predict with the plant model itself (the gas volume is known: it integrates the commanded rate)
        est = np.asarray(plant(np.array([est[0], est[1], x[2]]), u)).ravel()[:2]
        x = np.asarray(plant(x, u)).ravel()
        xs.append(x.copy())
        us.append(u)
        if not (limits[0] <= x[0] <= limits[1] and x[0] >= 0.0 and abs(x[1]) <= limits[2]):
            lost = True
            break
    return {"x": np.asarray(xs), "u": np.asarray(us), "estimate": np.asarray(ests), "step_times": np.asarray(step_times), "failed_steps": failed,
            "lost": lost, "reference": ref, "replan_time": replan_time}


def _metrics(run, ref, model, x2max, target) -> dict[str, float]:
    z = run["x"][:, 0]
    err = z - ref.position[: len(z)]
    return {"tracking_rmse": float(np.sqrt(np.mean(err**2))),
            "peak_input_ratio": float(np.max(np.abs(run["u"])) / model.params.u_max),
            "peak_velocity_ratio": float(np.max(np.abs(run["x"][:, 1])) / x2max),
            "final_error": float(abs(z[-1] - target)),
            "failed_steps": float(run["failed_steps"]), "lost": float(run["lost"]), "replan_time": run["replan_time"],
            "median_step_time": float(np.median(run["step_times"])) if run["step_times"].size else float("nan")}


def _summary(plan_kind: PlanKind, plan: Any, controller: TrackingController, metrics: list[dict[str, float]]) -> dict[str, Any]:
    kept = [m for m in metrics if not m["lost"]]
    out: dict[str, Any] = {"plan": plan_kind.value, "controller": controller.value, "runs": len(metrics),
                           "plan_time": plan.final_time, "lost": int(sum(m["lost"] for m in metrics))}
    for key in ("tracking_rmse", "final_error"):  # over the runs that kept the device
        out[key] = float(np.mean([m[key] for m in kept])) if kept else None
    for key in ("peak_input_ratio", "peak_velocity_ratio"):
        out[key] = float(max(m[key] for m in metrics))
    out["failed_steps"] = int(sum(m["failed_steps"] for m in metrics))
    if controller is TrackingController.NMPC:
        out["median_step_time"] = float(np.median([m["median_step_time"] for m in metrics]))
    return out


def _plot(solution: SimulationSolution, ax: Any = None) -> Any:
    import matplotlib.pyplot as plt

    tr = solution.traces
    if ax is None:
        _, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7.5), layout="constrained")
    drawn_refs = set()
    for name, run in tr["runs"].items():
        plan = name.split("/")[0]
        t = run["t"]
        if plan not in drawn_refs:
            full_t = np.arange(len(run["reference"].position)) * solution.problem.dt
            keep = full_t <= t[-1] + 1e-9 if len(t) else slice(None)
            ax[0].plot(full_t[keep], run["reference"].position[keep], "--", color="gray", label=f"{plan} plan")
            ax[1].plot(full_t[keep], run["reference"].velocity[keep], "--", color="gray")
            drawn_refs.add(plan)
        label = name + (" (lost)" if run["lost"] else "")
        ax[0].plot(t, run["x"][:, 0], label=label)
        ax[1].plot(t, run["x"][:, 1], label=label)
        ax[2].step(t[:-1], run["u"] / tr["u_max"], where="post", label=label)
    for sign in (1, -1):
        ax[1].axhline(sign * tr["x2max"], color="red", linestyle="--", linewidth=1)
        ax[2].axhline(sign, color="red", linestyle="--", linewidth=1)
    ax[0].invert_yaxis()
    for axis, label in zip(ax, ("depth [m]", "velocity [m/s]", "u / u_max")):
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    ax[0].legend(fontsize="x-small")
    ax[2].set_xlabel("time [s]")
    return ax
