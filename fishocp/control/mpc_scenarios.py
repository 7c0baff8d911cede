"""Closed-loop scenarios of the generic MPCs, for problem files: ``kind = "linear_mpc"`` and ``"nonlinear_mpc"``.

Each runs the controller against its own model (the nominal plant; a continuous
nonlinear model is integrated by RK4 with ``plant_steps`` sub-steps per control
interval) from ``x0`` towards ``reference`` for ``steps`` control intervals and reports
the final error, the peak input, solver failures, step times and the count of each step status
(``step_statuses``).  A closed loop is a simulation: ``completed`` when every step is ok,
``not_certified`` when some step returned an input without its certificate, ``failed`` when a
step returned none or the trajectory is not finite (see :func:`_outcome`).  The model may be a
user's, by import path (``model = "package.module:attribute"``, looked up next to the
file first)::

    kind = "nonlinear_mpc"
    model = "cart:cart"
    dt = 0.1
    horizon = 20
    Q = [10.0, 1.0]
    R = 0.01
    u_bounds = [[-1.0], [1.0]]
    x0 = [0.0, 0.0]
    reference = [1.0, 0.0]
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.import_path import is_import_path, resolve
from fishocp.core.problem import FILE_META_KEYS, Scenario
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status
from fishocp.core.validation import as_real_array, require_int
from fishocp.results.simulation import SimulationSolution

__all__ = ["LinearMPCScenario", "NonlinearMPCScenario"]


def _table(cls: type, data: Mapping[str, Any], where: str) -> Any:
    body = {k: v for k, v in data.items() if k not in FILE_META_KEYS}
    allowed = {f.name for f in dataclasses.fields(cls) if f.init} - {"search_path"}
    unknown = sorted(set(body) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    body = {k: (tuple(v) if isinstance(v, list) and k.endswith("bounds") else v) for k, v in body.items()}
    for k, v in list(body.items()):
        if isinstance(v, str) and v in ("inf", "-inf"):
            body[k] = float(v)
    try:
        return cls(**body, search_path=(str(Path(where).resolve().parent),))
    except ProblemError as exc:
        raise ProblemError(f"{where}: {exc}") from exc
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def _outcome(step_statuses: Mapping[str, int], steps: int, finite: bool) -> tuple[Status, str]:
    """The simulation status of a closed loop from the statuses of its controller steps.

    ``completed`` only when every step is ok (its solver's certificate holds) and the states
    and inputs stay finite; ``failed`` when a step returned no input (the previous one was
    held) or the trajectory is not finite; ``not_certified`` when every step returned an input
    but some without their certificate (``feasible``, ``optimal_inaccurate``, ...).  A closed
    loop is never ``optimal``: it is a simulation, not a solve.
    """
    counts = ", ".join(f"{name} {n}" for name, n in step_statuses.items())
    held = sum(n for name, n in step_statuses.items() if not Status(name).has_solution)
    uncertified = sum(n for name, n in step_statuses.items() if Status(name).has_solution and not Status(name).ok)
    if not finite:
        return Status.FAILED, f"the closed-loop states or inputs are not finite (step statuses: {counts})"
    if held:
        return Status.FAILED, (f"{held} of {steps} controller steps returned no input (the previous input was held); "
                               f"step statuses: {counts}")
    if uncertified:
        return Status.NOT_CERTIFIED, (f"{uncertified} of {steps} controller steps returned an input without its "
                                      f"solver's certificate; step statuses: {counts}")
    return Status.COMPLETED, f"every one of the {steps} controller steps is certified ({counts})"


def _count(statuses: list[Status]) -> dict[str, int]:
    """Step status -> number of steps, in the order of :class:`Status`."""
    return {s.value: statuses.count(s) for s in Status if s in statuses}


def _plot(solution: SimulationSolution, ax: Any = None) -> Any:
    import matplotlib.pyplot as plt

    tr = solution.traces
    x, u, t = tr["x"], tr["u"], tr["t"]
    if ax is None:
        _, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5), layout="constrained")
    for i in range(x.shape[1]):
        ax[0].plot(t, x[:, i], label=f"x{i}")
    for i in range(u.shape[1]):
        ax[1].step(t[:-1], u[:, i], where="post", label=f"u{i}")
    ax[0].set_ylabel("state")
    ax[1].set_ylabel("input")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize="x-small")
    return ax


@dataclass(frozen=True)
class LinearMPCScenario(Scenario):
    """:class:`~fishocp.control.linear_mpc.LinearMPC` in closed loop with its own discrete LTI model.

    Parameters
    ----------
    model
        Preset name (``"steering_seed"``), a table of ``A, B, C, dt``, or an import path to a
        ``control.StateSpace`` / DiscreteLTI (or a factory returning one).
    horizon, Q, R, P, u_bounds, du_bounds, x_bounds, soft_weight, soft_quadratic_weight, formulation, eps
        As :class:`~fishocp.control.linear_mpc.LinearMPC`.
    x0
        Initial state.
    reference
        Constant state reference (default 0).
    steps
        Number of control intervals simulated.
    """

    kind: ClassVar[str] = "linear_mpc"

    model: Any
    x0: tuple[float, ...]
    horizon: int = 20
    Q: Any = 1.0
    R: Any = 1.0
    P: Any = "dare"
    u_bounds: Any = None
    du_bounds: Any = None
    x_bounds: Any = None
    soft_weight: float = 1e4
    soft_quadratic_weight: float | None = None
    formulation: str = "sparse"
    eps: float = 1e-6
    reference: tuple[float, ...] | None = None
    steps: int = 50
    search_path: tuple[str, ...] = dataclasses.field(default=(), repr=False)

    def __post_init__(self) -> None:
        require_int("steps", self.steps, minimum=1, maximum=1_000_000)
        self.controller()  # validates everything

    def _model(self) -> Any:
        m = self.model
        if isinstance(m, str) and is_import_path(m):
            m = resolve(m, what="model", search=self.search_path)
            m = m() if callable(m) and not hasattr(m, "A") else m
        return m

    def controller(self) -> Any:
        """A fresh :class:`LinearMPC` of this scenario."""
        from .linear_mpc import LinearMPC

        return LinearMPC(self._model(), self.horizon, self.Q, self.R, P=self.P, u_bounds=self.u_bounds,
                         du_bounds=self.du_bounds, x_bounds=self.x_bounds, soft_weight=self.soft_weight,
                         soft_quadratic_weight=self.soft_quadratic_weight, formulation=self.formulation, eps=self.eps)

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> Self:
        """From a problem file (``model`` may be an import path, looked up next to the file)."""
        return _table(cls, data, where)

    def simulate(self, *, runs: int | None = None, progress: Callable[[int, int], None] | None = None
                 ) -> SimulationSolution:
        """Run the closed loop once (it is deterministic; ``runs`` is accepted and ignored beyond 1)."""
        start = time.perf_counter()
        mpc = self.controller()
        A, B = mpc.A, mpc.B
        x = as_real_array("x0", self.x0)
        if x.shape != (mpc.nx,):
            raise ProblemError(f"`x0` must have {mpc.nx} entries (got {x.shape})")
        r = None if self.reference is None else as_real_array("reference", self.reference)
        xs, us, times, iters, failed, statuses = [x.copy()], [], [], [], 0, []
        u_prev = np.zeros(mpc.nu)
        for k in range(self.steps):
            s = mpc.step(x, r, u_prev=u_prev)
            statuses.append(s.status)
            if s.status.has_solution:
                u = s.u
            else:
                failed += 1
                u = u_prev
            times.append(s.time)
            iters.append(s.iterations)
            x = A @ x + B @ u
            u_prev = u
            xs.append(x.copy())
            us.append(np.array(u, float))
            if progress is not None and k == self.steps - 1:
                progress(1, 1)
        X, U = np.asarray(xs), np.asarray(us)
        counts = _count(statuses)
        status, message = _outcome(counts, self.steps, bool(np.isfinite(X).all() and np.isfinite(U).all()))
        ref = np.zeros(mpc.nx) if r is None else r
        result = {"controller": "linear_mpc", "steps": self.steps, "final_error": float(np.linalg.norm(X[-1] - ref)),
                  "peak_input": float(np.max(np.abs(U))), "failed_steps": failed,
                  "median_step_time": float(np.median(times)), "median_iterations": float(np.median(iters)),
                  "step_statuses": counts}
        return SimulationSolution(problem=self, status=status, solver="osqp", message=message,
                                  stats=SolveStats(wall_time=time.perf_counter() - start), results=(result,), runs=1,
                                  traces={"x": X, "u": U, "t": np.arange(self.steps + 1) * mpc.model.dt},
                                  plotter=_plot)


@dataclass(frozen=True)
class NonlinearMPCScenario(Scenario):
    """:class:`~fishocp.control.nonlinear_mpc.NonlinearMPC` in closed loop with its own model.

    Parameters
    ----------
    model
        Import path to a CasADi Function ``f(x, u)`` or a fishocp Model (or a factory of one).
    dt, horizon, Q, R, P, R_rate, u_bounds, x_bounds, soft_x_bounds, rti, discrete, mpc_steps
        As :class:`~fishocp.control.nonlinear_mpc.NonlinearMPC` (``mpc_steps``: its RK4 sub-steps).
    x0, reference, input_reference
        Initial state and constant references.
    steps
        Number of control intervals simulated.
    plant_steps
        RK4 sub-steps of the simulated plant per interval.
    """

    kind: ClassVar[str] = "nonlinear_mpc"

    model: Any
    dt: float
    x0: tuple[float, ...]
    u_bounds: Any
    horizon: int = 20
    Q: Any = None
    R: Any = None
    P: Any = None
    R_rate: Any = None
    x_bounds: Any = None
    soft_x_bounds: Any = None
    rti: bool = False
    discrete: bool = False
    mpc_steps: int = 2
    reference: tuple[float, ...] | None = None
    input_reference: tuple[float, ...] | None = None
    steps: int = 50
    plant_steps: int = 10
    search_path: tuple[str, ...] = dataclasses.field(default=(), repr=False)

    def __post_init__(self) -> None:
        require_int("steps", self.steps, minimum=1, maximum=1_000_000)
        require_int("plant_steps", self.plant_steps, minimum=1, maximum=10_000)
        self.controller()

    def _dynamics(self) -> Any:
        from fishocp.problems.ocp_inputs import resolve_model

        return resolve_model(self.model, self.search_path)

    def controller(self) -> Any:
        """A fresh :class:`NonlinearMPC` of this scenario."""
        from .nonlinear_mpc import NonlinearMPC

        return NonlinearMPC(self._dynamics(), self.dt, self.horizon, Q=self.Q, R=self.R, P=self.P, R_rate=self.R_rate,
                            u_bounds=self.u_bounds, x_bounds=self.x_bounds, soft_x_bounds=self.soft_x_bounds,
                            steps=self.mpc_steps, discrete=self.discrete, rti=self.rti)

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> Self:
        """From a problem file (``model`` is an import path, looked up next to the file)."""
        return _table(cls, data, where)

    def simulate(self, *, runs: int | None = None, progress: Callable[[int, int], None] | None = None
                 ) -> SimulationSolution:
        """Run the closed loop once (deterministic)."""
        import casadi as ca

        from fishocp.models.base import rk4_step

        start = time.perf_counter()
        mpc = self.controller()
        F = mpc.dynamics.F
        xs_, us_ = ca.SX.sym("x", mpc.nx), ca.SX.sym("u", mpc.nu)
        f2 = ca.Function("f", [xs_, us_], [F(xs_, us_, ca.DM.zeros(0))])
        plant = ca.Function("plant", [xs_, us_], [f2(xs_, us_) if self.discrete
                                                  else rk4_step(f2, xs_, us_, self.dt, self.plant_steps)])
        x = as_real_array("x0", self.x0)
        if x.shape != (mpc.nx,):
            raise ProblemError(f"`x0` must have {mpc.nx} entries (got {x.shape})")
        r = None if self.reference is None else as_real_array("reference", self.reference)
        ur = None if self.input_reference is None else as_real_array("input_reference", self.input_reference)
        xs, us, times, failed, statuses = [x.copy()], [], [], 0, []
        u_prev = np.clip(np.zeros(mpc.nu), mpc.u_lb, mpc.u_ub)
        for k in range(self.steps):
            s = mpc.step(x, r, ur)
            statuses.append(s.status)
            if s.status.has_solution:
                u = s.u
            else:
                failed += 1
                u = u_prev
            times.append(s.time)
            x = np.asarray(plant(x, u), float).ravel()
            u_prev = u
            xs.append(x.copy())
            us.append(np.array(u, float))
            if progress is not None and k == self.steps - 1:
                progress(1, 1)
        X, U = np.asarray(xs), np.asarray(us)
        counts = _count(statuses)
        status, message = _outcome(counts, self.steps, bool(np.isfinite(X).all() and np.isfinite(U).all()))
        ref = np.zeros(mpc.nx) if r is None else r
        result = {"controller": "nonlinear_mpc" + ("_rti" if self.rti else ""), "steps": self.steps,
                  "final_error": float(np.linalg.norm(X[-1] - ref)), "peak_input": float(np.max(np.abs(U))),
                  "failed_steps": failed, "median_step_time": float(np.median(times)), "step_statuses": counts}
        return SimulationSolution(problem=self, status=status, solver="sqpmethod" if self.rti else "ipopt",
                                  message=message, stats=SolveStats(wall_time=time.perf_counter() - start),
                                  results=(result,), runs=1,
                                  traces={"x": X, "u": U, "t": np.arange(self.steps + 1) * self.dt}, plotter=_plot)
