"""Numerical minimum-time backends on CasADi: ``ipopt`` and ``fatrop``.

A grid solve by direct multiple shooting (:mod:`.transcription`), then, unless
``refine=False``, switching-time refinement (:mod:`.refinement`).  Any problem
that describes itself by ``ocp() -> MinTimeOCP`` is supported.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.registry import register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status
from fishocp.core.validation import require_bool, require_in, require_int, require_positive
from fishocp.results.trajectory import Arc, ArcKind, TrajectorySolution, structure_name

from .flow import ShootingFlow
from .min_time_ocp import describes_min_time_ocp
from .nlp import NLPResult, solve_nlp
from .refinement import UnsupportedArcs, detect_arcs, refined_guess, transcribe_arcs
from .transcription import transcribe_grid

__all__ = ["CasadiOptions", "solve_min_time"]


@dataclass(frozen=True)
class CasadiOptions:
    """Options of the CasADi minimum-time backends.

    Attributes
    ----------
    intervals
        Shooting intervals of the grid solve.
    steps
        RK4 sub-steps per interval; ``None`` picks enough for ``h |lambda|max <= 0.25``
        from the Jacobian's eigenvalues at the start and end states.
    refine
        Re-solve with arc durations as variables after the grid solve.
    arc_tolerance
        Scaled distance to a bound under which a node counts as on it (arc detection).
    smoothing
        Weight of the input-variation penalty of the grid solve when it feeds the
        refinement (see :func:`~fishocp.methods.transcription.transcribe_grid`); the
        refined problem is pure minimum time.  Ignored with ``refine=False`` and by
        ``fatrop`` (the term couples consecutive stages).
    min_arc_intervals, max_intervals
        Before refinement the grid is doubled (warm-started) until every bang or
        boundary arc spans at least ``min_arc_intervals`` intervals (and, up to 2x
        ``intervals``, while free arcs remain), up to ``max_intervals``: short arcs
        are where structure detection goes wrong.
    tol
        NLP convergence tolerance (scaled problem).
    max_iter
        NLP iteration limit (per stage).
    warm_start
        A previous solution of a similar problem to start the grid solve from
        (its trajectory is resampled on the new grid).
    solver_options
        Raw options passed to the NLP plugin (e.g. ``{"linear_solver": "ma27"}``);
        invalid ones make the solve fail with the plugin's message.
    """

    intervals: int = 100
    steps: int | None = None
    refine: bool = True
    arc_tolerance: float = 1e-3
    smoothing: float = 1e-3
    min_arc_intervals: int = 3
    max_intervals: int = 1600
    tol: float = 1e-10
    max_iter: int = 3000
    warm_start: TrajectorySolution | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("intervals", "steps", "max_iter", "min_arc_intervals", "max_intervals"):
            value = getattr(self, name)
            if name == "steps" and value is None:
                continue
            require_int(name, value, minimum=1)
        require_positive("tol", self.tol)
        require_in("arc_tolerance", self.arc_tolerance, 0.0, 0.5, closed=(False, False))
        require_in("smoothing", self.smoothing, 0.0, 1.0, closed=(True, False))
        require_bool("refine", self.refine)
        if self.warm_start is not None and not isinstance(self.warm_start, TrajectorySolution):
            raise ProblemError(f"option `warm_start` must be a TrajectorySolution (got {type(self.warm_start).__name__})")


def solve_min_time(problem: Any, options: CasadiOptions, plugin: str) -> TrajectorySolution:
    """Grid solve, then (optionally) switching-time refinement, with CasADi plugin ``plugin``."""
    start = time.perf_counter()
    ocp = problem.ocp()
    model = ocp.model
    auto_steps = options.steps is None
    if auto_steps:
        options = dataclasses.replace(options, steps=_auto_steps(ocp, options.intervals))
    warm = None
    if options.warm_start is not None and options.warm_start.flow is not None:
        ws = options.warm_start
        lam0 = ws.stats.extras.get("grid_lam_g") if ws.stats.extras.get("grid_intervals") == options.intervals else None
        warm = (ws.final_time, ws.flow, None if lam0 is None else np.asarray(lam0))
    res, grid, t, x, u = _grid_solve(ocp, options, options.intervals, warm, plugin)
    stages: dict[str, Any] = {"grid": _stage(res)}
    if not res.status.has_solution:
        return TrajectorySolution(
            problem=problem, status=res.status, solver=plugin, message=res.message,
            stats=SolveStats(wall_time=time.perf_counter() - start, iterations=res.iterations,
                             backend_status=res.native_status, extras={"stages": stages}),
            last_iterate=(t, x, u))
    grid_flow = ShootingFlow(model, t, x, np.vstack([u, u[-1:]]), options.steps)
    plans = detect_arcs(ocp, x, u, options.arc_tolerance)
    iterations = res.iterations or 0
    # mesh refinement: double the grid until every bang/boundary arc spans a few intervals
    n = options.intervals
    while options.refine and 2 * n <= options.max_intervals and _needs_finer_grid(plans, n, options):
        n *= 2
        if auto_steps:
            options = dataclasses.replace(options, steps=max(1, -(-options.steps // 2)))
        res_n, grid_n, t_n, x_n, u_n = _grid_solve(ocp, options, n, (t[-1], grid_flow, None), plugin)
        stages[f"grid_{n}"] = _stage(res_n)
        iterations += res_n.iterations or 0
        if not res_n.status.has_solution:
            break
        res, grid, t, x, u = res_n, grid_n, t_n, x_n, u_n
        grid_flow = ShootingFlow(model, t, x, np.vstack([u, u[-1:]]), options.steps)
        plans = detect_arcs(ocp, x, u, options.arc_tolerance)
    T = float(t[-1])
    extras: dict[str, Any] = {"stages": stages, "grid_intervals": n, "grid_final_time": T,
                              "grid_lam_g": res.lam_g.tolist(), "refined": False}
    t_nodes, x_nodes, u_nodes, flow = t, x, np.vstack([u, u[-1:]]), grid_flow
    arcs = _grid_arcs(plans, t)
    status, message, native = res.status, res.message, res.native_status
    if options.refine:
        refined = _refine(ocp, plans, grid.t_scale, t, grid_flow, options, plugin)
        if refined is None:
            message += "; refinement: the arc structure has no boundary control, kept the grid solution"
        else:
            rres, rt = refined
            stages["refine"] = _stage(rres)
            iterations += rres.iterations or 0
            if rres.status.has_solution:
                t_nodes, x_nodes, u_nodes, arcs = rt.unpack(rres.w)
                laws = _interval_laws(rt)
                flow = ShootingFlow(model, t_nodes, x_nodes, u_nodes, options.steps, laws)
                status, native = _worst(status, rres.status), rres.native_status
                message = f"grid: {res.message}; refined: {rres.message}"
                extras["refined"] = True
                arcs = [a for a in arcs if a.duration > 0.0]
            else:
                message += f"; refinement failed ({rres.message}), kept the grid solution"
    direction = float(np.sign(ocp.xf[0] - ocp.x0[0]) or 1.0) * _input_sign(ocp)
    switch = np.cumsum([a.duration for a in arcs])[:-1]
    return TrajectorySolution(
        problem=problem, status=status, solver=plugin, message=message,
        stats=SolveStats(wall_time=time.perf_counter() - start, iterations=iterations, backend_status=native, extras=extras),
        t=t_nodes, x=x_nodes, u=u_nodes, state_names=model.state_names, input_names=model.input_names,
        structure=structure_name(arcs, direction), switch_times=switch, arcs=tuple(arcs),
        flow=flow)


def _needs_finer_grid(plans, n: int, options: CasadiOptions) -> bool:
    """A bang/boundary arc shorter than ``min_arc_intervals``, or a free arc while the grid is
    still under 2x the requested one (free arcs often hide short bangs on coarse grids)."""
    short = min((p.count for p in plans if p.kind is not ArcKind.FREE), default=n) < options.min_arc_intervals
    free = any(p.kind is ArcKind.FREE for p in plans) and n < 2 * options.intervals
    return short or free


def _grid_solve(ocp, options: CasadiOptions, intervals: int, warm, plugin: str):
    """One grid solve; ``warm = (T, flow, lam_g or None)`` resamples a previous trajectory."""
    # the smoothing term couples consecutive stages' inputs, which fatrop's stage structure does not allow
    smoothing = options.smoothing if options.refine and plugin == "ipopt" else 0.0
    grid = transcribe_grid(ocp, intervals, options.steps, smoothing)
    lam0 = None
    if warm is not None:
        T_w, flow_w, lam0 = warm
        x_w, u_w = flow_w(np.linspace(0.0, T_w, intervals + 1))
        w0 = grid.pack(T_w, x_w, u_w[:-1])
    else:
        w0 = grid.initial_guess()
    res = solve_nlp(grid.nlp, w0, plugin, tol=options.tol, max_iter=options.max_iter,
                    plugin_options=options.solver_options, lam_g0=lam0)
    T, x, u = grid.unpack(res.w)
    return res, grid, np.linspace(0.0, T, intervals + 1), x, u


def _refine(ocp, plans, t_scale, t_grid, grid_flow, options: CasadiOptions, plugin: str):
    try:
        rt = transcribe_arcs(ocp, plans, t_scale, options.steps, min_subintervals=1 if ocp.model.nx and _is_linear(ocp) else 4)
    except UnsupportedArcs:
        return None
    w0 = refined_guess(rt, t_grid, grid_flow)
    # fatrop needs the stage structure that only the grid NLP has; the arc NLP is small and dense.
    return solve_nlp(rt.nlp, w0, "ipopt", tol=options.tol, max_iter=options.max_iter), rt


def _input_sign(ocp) -> float:
    """Sign of the input's effect on the position's third derivative at the start.

    Structures are named by the sign of the jerk, so that the BCD (``c1 < 0``:
    more gas, upward acceleration) reads like its virtual plan.
    """
    x = ca.SX.sym("x", ocp.model.nx)
    u = ca.SX.sym("u", ocp.model.nu)
    rhs = ocp.model.f(x, u)
    deriv = x[0]
    for _ in range(ocp.model.nx):
        deriv = ca.jtimes(deriv, x, rhs)
        if ca.depends_on(deriv, u):
            gain = ca.Function("input_gain", [x, u], [ca.jacobian(deriv, u)[0]])
            return float(np.sign(float(gain(ocp.x0, np.zeros(ocp.model.nu)))) or 1.0)
    return 1.0


def _auto_steps(ocp, intervals: int) -> int:
    """RK4 sub-steps so that ``h |lambda|max <= 0.25`` on the guessed grid (the BCD is unstable)."""
    x = ca.SX.sym("x", ocp.model.nx)
    u = ca.SX.sym("u", ocp.model.nu)
    jac = ca.Function("state_jacobian", [x, u], [ca.jacobian(ocp.model.f(x, u), x)])
    rate = max(float(np.max(np.abs(np.linalg.eigvals(np.asarray(jac(xe, np.zeros(ocp.model.nu)))))))
               for xe in (ocp.x0, ocp.xf))
    h = ocp.time_guess / intervals
    return max(1, int(np.ceil(h * rate / 0.25)))


def _is_linear(ocp) -> bool:
    x = ca.SX.sym("x", ocp.model.nx)
    u = ca.SX.sym("u", ocp.model.nu)
    rhs = ocp.model.f(x, u)
    return not ca.depends_on(ca.jacobian(rhs, ca.vertcat(x, u)), ca.vertcat(x, u))


def _interval_laws(rt) -> dict[int, ca.Function]:
    laws, k = {}, 0
    for a, m in enumerate(rt.subintervals):
        for _ in range(m):
            if a in rt.laws:
                laws[k] = rt.laws[a]
            k += 1
    return laws


def _grid_arcs(plans, t: np.ndarray) -> list[Arc]:
    return [Arc(p.kind, float(t[p.first]), float(t[p.last + 1] - t[p.first])) for p in plans]


def _stage(res: NLPResult) -> dict[str, Any]:
    return {"status": res.status.value, "native_status": res.native_status, "iterations": res.iterations,
            "wall_time": res.wall_time}


_RANK = [Status.OPTIMAL, Status.OPTIMAL_INACCURATE, Status.FEASIBLE]


def _worst(a: Status, b: Status) -> Status:
    return a if _RANK.index(a) >= _RANK.index(b) else b


def _fatrop_usable() -> bool:
    return ca.has_nlpsol("fatrop")


@register_backend("ipopt", supports=describes_min_time_ocp, options=CasadiOptions,
                  requires=("casadi",), priority=10)
def _solve_ipopt(problem: Any, options: CasadiOptions) -> TrajectorySolution:
    return solve_min_time(problem, options, "ipopt")


@register_backend("fatrop", supports=describes_min_time_ocp, options=CasadiOptions,
                  requires=("casadi",), priority=5, plugin_check=_fatrop_usable)
def _solve_fatrop(problem: Any, options: CasadiOptions) -> TrajectorySolution:
    return solve_min_time(problem, options, "fatrop")
