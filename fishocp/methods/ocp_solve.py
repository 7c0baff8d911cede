"""Solving a general OCP: one grid solve, or -- for minimum time -- grid, mesh doubling and refinement.

:func:`solve_spec` is the one code path of every numerical OCP in fishocp: the
user's :class:`fishocp.OCP`, the numerical :class:`~fishocp.MinTimeJerk` and the
nonlinear BCD depth change all end here.

Minimum-time problems whose only constraints are boxes (fixed initial state, fixed
or boxed final state, no other cost) are refined: the arc structure is read off the
grid solution (:func:`~fishocp.methods.refinement.detect_arcs`), the grid is doubled
(warm-started) until every bang or boundary arc spans a few intervals, and the arcs
are re-solved with their durations as variables.  The status is ``optimal`` only when
the refined NLP converged, no detected arc collapsed (a collapsed arc means the
structure differs from the detected one: the refinement is repeated once without it),
the refined final time is no longer than the grid's and the refined trajectory
re-integrates within tolerance; otherwise the grid solution is kept with status
``feasible`` and the reason in the message.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.status import Status
from fishocp.models.base import Model
from fishocp.results.trajectory import Arc, ArcKind, TrajectorySolution, structure_name

from .flow import CollocationFlow, DiscreteFlow, IntegratorFlow, ShootingFlow
from .min_time_ocp import MinTimeOCP
from .nlp import DEFAULT_TIME_LIMIT, NLPResult, solve_nlp
from .ocp_spec import OCPSpec
from .ocp_transcription import Transcription, transcribe
from .refinement import ArcPlan, UnsupportedArcs, dense_violation, detect_arcs, refined_guess, transcribe_arcs

__all__ = ["SolveSettings", "OCPResult", "solve_spec", "refinable", "min_time_description", "residual_check",
           "auto_steps"]


@dataclass(frozen=True)
class SolveSettings:
    """What the engine needs from a backend's options (validated there)."""

    intervals: int
    method: str = "multiple_shooting"
    integrator: str = "rk4"
    steps: int | None = None
    degree: int = 3
    scheme: str = "legendre"
    refine: bool = True
    arc_tolerance: float = 1e-3
    smoothing: float = 1e-3
    min_arc_intervals: int = 3
    max_intervals: int = 1600
    tol: float = 1e-10
    max_iter: int = 3000
    time_limit: float = DEFAULT_TIME_LIMIT
    warm_start: Any = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)


@dataclass
class OCPResult:
    """The engine's answer, turned into a :class:`TrajectorySolution` by :meth:`solution`."""

    status: Status
    message: str
    native: str
    iterations: int
    extras: dict[str, Any]
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    u: np.ndarray | None = None
    p: np.ndarray | None = None
    objective: float | None = None
    flow: Any = None
    arcs: tuple[Arc, ...] = ()
    structure: str | None = None
    switch_times: np.ndarray | None = None
    last_iterate: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    check: Any = None

    def solution(self, problem: Any, solver: str, wall_time: float, state_names: tuple[str, ...],
                 input_names: tuple[str, ...]) -> TrajectorySolution:
        """The frozen solution of ``problem`` (arrays only when the status has a solution)."""
        from fishocp.core.solution import SolveStats

        stats = SolveStats(wall_time=wall_time, iterations=self.iterations, backend_status=self.native,
                           extras=self.extras)
        if not self.status.has_solution:
            return TrajectorySolution(problem=problem, status=self.status, solver=solver, message=self.message,
                                      stats=stats, last_iterate=self.last_iterate, state_names=state_names,
                                      input_names=input_names)
        return TrajectorySolution(
            problem=problem, status=self.status, solver=solver, message=self.message, stats=stats,
            t=self.t, x=self.x, u=self.u, state_names=state_names, input_names=input_names,
            structure=self.structure, switch_times=self.switch_times, arcs=self.arcs, flow=self.flow,
            parameters=self.p, objective=self.objective, check=self.check)


# ---------------------------------------------------------------------------- helpers
def refinable(spec: OCPSpec) -> str:
    """Why switching-time refinement does not apply to ``spec`` (``""`` when it does)."""
    if not spec.min_time:
        return "not a minimum-time problem"
    reasons = [(spec.lagrange is not None or spec.mayer is not None or spec.input_rate_weight > 0,
                "the objective has terms besides the final time"),
               (spec.path is not None and spec.nu != 1, "path constraints are refined for single-input models only"),
               (spec.path is not None and _path_time_varying(spec), "the path constraints depend on time"),
               (spec.terminal is not None, "the problem has terminal constraints beyond boxes"),
               (not spec.x0_fixed, "the initial state is not fixed"),
               (spec.discrete, "the dynamics are discrete"),
               (not spec.p_fixed, "the parameters are decision variables"),
               # the arc transcription has no lower bound on T: a prescribed minimum duration stays on the grid
               (spec.T_lb > 1e-6 * spec.time_guess * (1 + 1e-12), "the final time has a lower bound")]
    return next((why for bad, why in reasons if bad), "")


def _path_time_varying(spec: OCPSpec) -> bool:
    x, u = ca.SX.sym("x", spec.nx), ca.SX.sym("u", spec.nu)
    p, t = ca.SX.sym("p", spec.np), ca.SX.sym("t")
    return bool(ca.depends_on(spec.path(x, u, p, t), t))


def min_time_description(spec: OCPSpec, p: np.ndarray | None = None) -> MinTimeOCP:
    """The minimum-time description the refinement works on (boxes and time-invariant path constraints)."""
    p_value = spec.p_lb if p is None else p
    model = spec.with_parameters(p_value)
    xf = np.where(spec.xf_fixed, spec.xf_lb, np.nan)
    path = None
    if spec.path is not None:
        x, u = ca.SX.sym("x", spec.nx), ca.SX.sym("u", spec.nu)
        path = ca.Function("path", [x, u], [spec.path(x, u, ca.DM(np.asarray(p_value, float)), 0.0)])
    return MinTimeOCP(model=model, x0=spec.x0_lb.copy(), xf=xf, u_lb=spec.u_lb, u_ub=spec.u_ub, x_lb=spec.x_lb,
                      x_ub=spec.x_ub, x_scale=spec.x_scale, u_scale=spec.u_scale, time_guess=spec.time_guess,
                      guess=spec.guess, time_max=spec.T_ub, x_offset=spec.x_offset, xf_lb=spec.xf_lb,
                      xf_ub=spec.xf_ub, path=path, path_lb=None if path is None else np.asarray(spec.lbg, float),
                      path_ub=None if path is None else np.asarray(spec.ubg, float))


@dataclass(frozen=True, eq=False)
class _Check:
    """What :meth:`TrajectorySolution.residuals` checks a general OCP's trajectory against."""

    model: Any
    x0: np.ndarray
    xf: np.ndarray
    u_lb: np.ndarray
    u_ub: np.ndarray
    x_lb: np.ndarray
    x_ub: np.ndarray
    x_scale: np.ndarray
    x_offset: np.ndarray
    path: Any = None
    lbg: np.ndarray | None = None
    ubg: np.ndarray | None = None
    path_at_end: bool = True


def residual_check(spec: OCPSpec, p: np.ndarray) -> _Check:
    """The residual description of ``spec`` with parameters ``p`` (free boundary entries: NaN)."""
    model = spec.with_parameters(p)
    x0 = np.where(spec.x0_lb == spec.x0_ub, spec.x0_lb, np.nan)
    xf = np.where(spec.xf_fixed, spec.xf_lb, np.nan)
    path = None
    at_end = True
    if spec.path is not None:
        x, u, t = ca.SX.sym("x", spec.nx), ca.SX.sym("u", spec.nu), ca.SX.sym("t")
        g = spec.path(x, u, ca.DM(p), t)
        path = ca.Function("path_check", [x, u, t], [g])
        at_end = not ca.depends_on(g, u)
    return _Check(model, x0, xf, spec.u_lb, spec.u_ub, spec.x_lb, spec.x_ub, spec.x_scale, spec.x_offset,
                  path, spec.lbg, spec.ubg, at_end)


def auto_steps(spec: OCPSpec, intervals: int, T: float | None = None) -> int:
    """RK4 sub-steps so that ``h |lambda|max <= 0.25`` at the boundary states (1 for a discrete model)."""
    if spec.discrete:
        return 1
    x, u, p = ca.SX.sym("x", spec.nx), ca.SX.sym("u", spec.nu), ca.SX.sym("p", spec.np)
    jac = ca.Function("state_jacobian", [x, u, p], [ca.jacobian(spec.f(x, u, p), x)])
    u0 = np.clip(np.zeros(spec.nu), spec.u_lb, spec.u_ub)
    p0 = spec.p_guess if spec.np else np.zeros(0)
    points = [np.where(np.isfinite(spec.x0_lb), spec.x0_lb, 0.0)]
    if np.all(spec.xf_fixed):
        points.append(spec.xf_lb)
    rate = 0.0
    for xe in points:
        try:
            eig = np.linalg.eigvals(np.asarray(jac(xe, u0, p0), float))
            rate = max(rate, float(np.max(np.abs(eig))) if eig.size else 0.0)
        except (np.linalg.LinAlgError, RuntimeError):
            continue
    if not np.isfinite(rate):
        return 1
    T_guess = spec.time_guess if T is None else T
    steps = max(1, int(np.ceil(T_guess / intervals * rate / 0.25)))
    if steps > MAX_AUTO_STEPS:
        raise ProblemError(
            f"the time guess {T_guess:.3g} s over {intervals} intervals needs {steps} RK4 sub-steps per interval "
            f"for the model's fastest rate {rate:.3g} 1/s (more than {MAX_AUTO_STEPS}): give `steps` or more "
            f"`intervals`, or check the bounds (a tiny input bound makes a move this slow)")
    return steps


MAX_AUTO_STEPS = 1000
"""Most RK4 sub-steps per interval :func:`auto_steps` chooses; beyond, the problem is refused."""


def _stage(res: NLPResult) -> dict[str, Any]:
    return {"status": res.status.value, "native_status": res.native_status, "iterations": res.iterations,
            "wall_time": res.wall_time}


_RANK = [Status.OPTIMAL, Status.OPTIMAL_INACCURATE, Status.FEASIBLE]


def _worst(a: Status, b: Status) -> Status:
    return a if _RANK.index(a) >= _RANK.index(b) else b


def _uncertified(status: Status) -> Status:
    """The status of a trajectory whose optimality is not certified: ``feasible`` when the solve it came
    from converged (its constraints hold), else that solve's own (inaccurate) status -- an
    ``optimal_inaccurate`` grid solution is not known to be feasible."""
    return Status.FEASIBLE if status is Status.OPTIMAL else _worst(status, Status.OPTIMAL_INACCURATE)


# ---------------------------------------------------------------------------- grid solve
EXPAND_LIMIT = 20_000
"""Largest transcription (stage instructions x intervals) solved as an expanded SX NLP.

Expanding makes every IPOPT iteration cheaper but costs time once, growing faster than
the NLP: worth it for small and medium problems (the race car: 4.7e3), not for the BCD's
fine grids (6e4-1e5, where building the expanded NLP took longer than solving it)."""

@dataclass
class _Grid:
    res: NLPResult
    tr: Transcription
    T: float
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    p: np.ndarray
    xc: np.ndarray | None


def _transcription(spec: OCPSpec, st: SolveSettings, intervals: int, steps: int, smoothing: float
                   ) -> tuple[Transcription, dict]:
    """The transcription of ``spec`` on this grid, and the solver cache that goes with it (kept on the spec)."""
    key = (intervals, st.method, st.integrator, steps, st.degree, st.scheme, smoothing)
    store = spec.cache.setdefault("transcriptions", {})
    if key not in store:
        if len(store) >= 8:                      # a sweep of grids: keep the cache bounded
            store.pop(next(iter(store)))
        store[key] = (transcribe(spec, intervals, method=st.method, integrator=st.integrator, steps=steps,
                                 degree=st.degree, scheme=st.scheme, smoothing=smoothing), {})
    return store[key]


def _grid_solve(spec: OCPSpec, st: SolveSettings, intervals: int, steps: int, plugin: str, smoothing: float,
                warm: tuple[float, Any, np.ndarray | None, np.ndarray | None] | None) -> _Grid:
    tr, solvers = _transcription(spec, st, intervals, steps, smoothing)
    lam0 = None
    same = warm is not None and len(warm) == 5 and warm[4] is not None and warm[4][0] is tr
    if same:  # a solution of this very NLP: start from its own primal-dual point
        w0, lam0 = warm[4][1], warm[4][2]
    elif warm is not None:
        T_w, flow_w, p_w, lam0 = warm[:4]
        T_w = float(T_w) if spec.free_time else tr._fixed_T()
        t = np.linspace(0.0, T_w, intervals + 1)
        x_w, u_w = flow_w(t)
        xc = None
        if tr.n_colloc:
            tc = t[:-1, None] + (T_w / intervals) * tr.tau[None, 1:]
            xc = flow_w(tc.ravel())[0].reshape(intervals, tr.degree, spec.nx)
        w0 = tr.pack(T_w, x_w, u_w[:-1], p_w, xc)
        if lam0 is not None and len(lam0) != tr.nlp.g.shape[0]:
            lam0 = None
    else:
        w0 = tr.initial_guess()
    res = solve_nlp(tr.nlp, w0, plugin, tol=st.tol, max_iter=st.max_iter, plugin_options=st.solver_options,
                    lam_g0=lam0, time_limit=st.time_limit, cache=solvers,
                    expand=0 < tr.size <= EXPAND_LIMIT)
    parts = tr.unpack(res.w)
    T = float(parts["T"])
    return _Grid(res, tr, T, np.linspace(0.0, T, intervals + 1), parts["x"], parts["u"], parts["p"], parts["xc"])


def _flow(spec: OCPSpec, g: _Grid, steps: int):
    model = spec.with_parameters(g.p if spec.np else np.zeros(0))
    u_ext = np.vstack([g.u, g.u[-1:]])
    if spec.discrete:
        return DiscreteFlow(g.t, g.x, u_ext)
    if g.tr.method == "collocation":
        return CollocationFlow(g.t, g.x, g.xc, u_ext, g.tr.tau)
    if g.tr.integrator == "cvodes":
        return IntegratorFlow(model, g.t, g.x, u_ext)
    key = ("flow_step", steps, tuple(np.round(g.p, 15)) if spec.np else ())
    step = spec.cache.get(key)
    if step is None:
        step = spec.cache[key] = ShootingFlow.step_function(model, steps)
    return ShootingFlow(model, g.t, g.x, u_ext, steps, step=step)


def _objective(g: _Grid) -> float:
    return g.res.objective * g.tr.objective_scale


def _warm_from(spec: OCPSpec, ws: Any, intervals: int):
    if ws is None or getattr(ws, "flow", None) is None:
        return None
    lam0 = ws.stats.extras.get("grid_lam_g") if ws.stats.extras.get("grid_intervals") == intervals else None
    p = ws.parameters if getattr(ws, "parameters", None) is not None and len(ws.parameters) == spec.np else None
    point = getattr(ws.flow, "nlp_point", None)   # (transcription, w, lam_g) of the grid solve that made it
    return ws.final_time, ws.flow, p, None if lam0 is None else np.asarray(lam0), point


# ---------------------------------------------------------------------------- the engine
def solve_spec(spec: OCPSpec, st: SolveSettings, plugin: str) -> OCPResult:
    """Solve ``spec`` with NLP plugin ``plugin`` (``"ipopt"``, ``"fatrop"``, ``"sqpmethod"``)."""
    steps = st.steps if st.steps is not None else auto_steps(spec, st.intervals)
    auto = st.steps is None
    why_not = refinable(spec)
    refine = st.refine and not why_not
    # the smoothing term couples consecutive stages' inputs, which fatrop's stage structure does not allow
    smoothing = st.smoothing if refine and plugin == "ipopt" else 0.0
    g = _grid_solve(spec, st, st.intervals, steps, plugin, smoothing, _warm_from(spec, st.warm_start, st.intervals))
    stages: dict[str, Any] = {"grid": _stage(g.res)}
    iterations = g.res.iterations or 0
    if not g.res.status.has_solution:
        return OCPResult(g.res.status, g.res.message, g.res.native_status, iterations, {"stages": stages},
                         last_iterate=(g.t, g.x, g.u))
    flow = _flow(spec, g, steps)
    flow.nlp_point = (g.tr, g.res.w, g.res.lam_g)
    extras: dict[str, Any] = {"stages": stages, "refined": False}
    base = dict(t=g.t, x=g.x, u=np.vstack([g.u, g.u[-1:]]), p=g.p, flow=flow, check=residual_check(spec, g.p))
    if not spec.min_time or not st.refine or why_not:
        if spec.min_time and st.refine and why_not:
            msg = f"{g.res.message}; switching times are grid-bound (refinement does not apply: {why_not})"
        else:
            msg = g.res.message
        extras.update(grid_intervals=st.intervals, grid_lam_g=g.res.lam_g.tolist())
        return OCPResult(g.res.status, msg, g.res.native_status, iterations, extras, objective=_objective(g), **base)
    return _refine_min_time(spec, st, plugin, g, steps, auto, smoothing, stages, iterations)


def _refine_min_time(spec: OCPSpec, st: SolveSettings, plugin: str, g: _Grid, steps: int, auto: bool,
                     smoothing: float, stages: dict[str, Any], iterations: int) -> OCPResult:
    mt = min_time_description(spec, g.p)
    model = mt.model
    grid_flow = _flow(spec, g, steps)
    plans = detect_arcs(mt, g.x, g.u, st.arc_tolerance)
    n = st.intervals
    while 2 * n <= st.max_intervals and _needs_finer_grid(plans, n, st):
        n *= 2
        if auto:
            steps = max(1, -(-steps // 2))
        g_n = _grid_solve(spec, st, n, steps, plugin, smoothing, (g.T, grid_flow, g.p, None))
        stages[f"grid_{n}"] = _stage(g_n.res)
        iterations += g_n.res.iterations or 0
        if not g_n.res.status.has_solution:
            break
        g = g_n
        grid_flow = _flow(spec, g, steps)
        plans = detect_arcs(mt, g.x, g.u, st.arc_tolerance)
    extras: dict[str, Any] = {"stages": stages, "grid_intervals": n, "grid_final_time": g.T,
                              "grid_lam_g": g.res.lam_g.tolist(), "refined": False}
    t_nodes, x_nodes, u_nodes, flow = g.t, g.x, np.vstack([g.u, g.u[-1:]]), grid_flow
    arcs = [Arc(p.kind, float(g.t[p.first]), float(g.t[p.last + 1] - g.t[p.first])) for p in plans]
    status, message, native = g.res.status, g.res.message, g.res.native_status
    verdict, refined = _refine(mt, plans, g, steps, st)
    for key, stage in refined.get("stages", {}).items():
        stages[key] = stage
        iterations += stage["iterations"] or 0
    if verdict == "ok":
        rres, rt = refined["result"], refined["transcription"]
        t_nodes, x_nodes, u_nodes, arcs = rt.unpack(rres.w)
        laws = _interval_laws(rt)
        flow = ShootingFlow(model, t_nodes, x_nodes, u_nodes, steps, laws)
        status, native = _worst(status, rres.status), rres.native_status
        message = f"grid: {g.res.message}; refined: {rres.message}"
        if refined.get("note"):
            message += f" ({refined['note']})"
        extras["refined"] = True
        arcs = [a for a in arcs if a.duration > 0.0]
    else:
        status = _uncertified(g.res.status)
        message = f"{g.res.message}; refinement {verdict}: kept the grid solution (switching times grid-bound)"
    xf_ref = np.where(np.isnan(mt.xf), mt.xf_lb, mt.xf)
    direction = float(np.sign(np.nan_to_num(xf_ref[0] - mt.x0[0])) or 1.0) * _input_sign(mt)
    switch = np.cumsum([a.duration for a in arcs])[:-1]
    T = float(t_nodes[-1])
    if verdict == "ok" and not _verified(spec, mt, refined["result"], refined["transcription"], t_nodes, u_nodes,
                                         _interval_laws(refined["transcription"])):
        status = _uncertified(status)
        message += "; the refined trajectory does not re-integrate within 1e-4 (scaled): not certified"
    elif verdict == "ok" and (cut := dense_violation(mt, flow, t_nodes)) > 1e-6:
        status = _uncertified(status)
        message += f"; the refined trajectory violates a constraint between nodes by {cut:.2g} (scaled): not certified"
    return OCPResult(status, message, native, iterations, extras, t=t_nodes, x=x_nodes, u=u_nodes, p=g.p,
                     objective=spec.time_weight * T, flow=flow, arcs=tuple(arcs),
                     structure=structure_name(arcs, direction), switch_times=switch,
                     check=residual_check(spec, g.p))


def _needs_finer_grid(plans: list[ArcPlan], n: int, st: SolveSettings) -> bool:
    """A bang/boundary arc shorter than ``min_arc_intervals``, or a free arc while the grid is
    still under 2x the requested one (free arcs often hide short bangs on coarse grids)."""
    short = min((p.count for p in plans if p.kind is not ArcKind.FREE), default=n) < st.min_arc_intervals
    free = any(p.kind is ArcKind.FREE for p in plans) and n < 2 * st.intervals
    return short or free


def _refine(mt: MinTimeOCP, plans: list[ArcPlan], g: _Grid, steps: int, st: SolveSettings
            ) -> tuple[str, dict[str, Any]]:
    """Refine; ``("ok", info)`` or ``(reason, info)``.  A collapsed arc triggers one retry without it."""
    info: dict[str, Any] = {"stages": {}}
    linear = _is_linear(mt)
    attempt, notes = plans, []
    for round_ in range(2):
        try:
            rt = transcribe_arcs(mt, attempt, g.tr.t_scale, steps, min_subintervals=1 if linear else 4)
        except UnsupportedArcs as exc:
            return f"not possible ({exc})", info
        w0 = refined_guess(rt, g.t, _GridFlowAdapter(g, steps, mt))
        # fatrop needs the stage structure that only the grid NLP has; the arc NLP is small and dense.
        rres = solve_nlp(rt.nlp, w0, "ipopt", tol=st.tol, max_iter=st.max_iter, time_limit=st.time_limit,
                         expand=sum(rt.subintervals) * steps * 50 <= EXPAND_LIMIT)
        info["stages"]["refine" if round_ == 0 else "refine_retry"] = _stage(rres)
        if not rres.status.has_solution:
            return f"failed ({rres.message})", info
        durations = rres.w[rt.index["tau"][0]] * rt.t_scale
        T_ref = float(np.sum(durations))
        collapsed = [a for a, d in enumerate(durations) if d <= 1e-9 * T_ref]
        if T_ref > g.T * (1 + 1e-8):
            # the grid's time bounds the optimum only if its trajectory is admissible between the nodes too; one
            # that cuts a constraint by a fraction c gains time of that order, not more than 10 c of its duration
            cut = dense_violation(mt, _GridFlowAdapter(g, steps, mt), g.t)
            if cut <= 1e-9 or T_ref > g.T * (1 + 10 * cut):
                return f"found a slower trajectory than the grid's ({T_ref:.9g} s > {g.T:.9g} s): wrong structure", info
            notes.append(f"the grid solution cuts a constraint between nodes by {cut:.2g} (scaled), so its "
                         f"{g.T:.9g} s is no bound on the refined {T_ref:.9g} s")
        if not collapsed:
            info.update(result=rres, transcription=rt, note="; ".join(notes))
            return "ok", info
        if round_ == 1:
            return "found a different structure than the one detected (arcs collapsed twice)", info
        keep = [p for a, p in enumerate(attempt) if a not in collapsed]
        attempt = _merge_plans(keep)
        notes.append(f"{len(collapsed)} detected arc(s) collapsed; re-solved without them")
    return "failed", info  # pragma: no cover - the loop returns


def _merge_plans(plans: list[ArcPlan]) -> list[ArcPlan]:
    out: list[ArcPlan] = []
    for p in plans:
        if out and out[-1].key == p.key:
            out[-1] = dataclasses.replace(out[-1], last=p.last)
        elif out and p.first > out[-1].last + 1:
            out.append(dataclasses.replace(p, first=out[-1].last + 1))
        else:
            out.append(p)
    if out:
        out[0] = dataclasses.replace(out[0], first=0)
    return out


class _GridFlowAdapter:
    """The grid flow, as the refinement's initial guess reads it."""

    def __init__(self, g: _Grid, steps: int, mt: MinTimeOCP) -> None:
        self._flow = ShootingFlow(mt.model, g.t, g.x, np.vstack([g.u, g.u[-1:]]), steps) \
            if g.tr.method != "collocation" else CollocationFlow(g.t, g.x, g.xc, np.vstack([g.u, g.u[-1:]]), g.tr.tau)

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._flow(t)


class _ScaledModel(Model):
    """``x_s' = f(off + S x_s, u) / S``: the refined NLP's own coordinates (exact for a small move far out)."""

    def __init__(self, model: Model, off: np.ndarray, scale: np.ndarray) -> None:
        self.state_names, self.input_names = model.state_names, model.input_names
        self._m, self._off, self._scale = model, off, scale

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return self._m.f(ca.DM(self._off) + x * ca.DM(self._scale), u) / ca.DM(self._scale)


def _verified(spec: OCPSpec, mt: MinTimeOCP, rres: NLPResult, rt: Any, t: np.ndarray, u: np.ndarray,
              laws: dict[int, ca.Function]) -> bool:
    """Re-integrate the refined nodes by CVODES in the NLP's scaled states: defects within 1e-4, bounds held."""
    off, S = mt.x_offset, mt.x_scale
    xs = np.array([rres.w[sl] for sl in rt.index["x"]])
    model = _ScaledModel(mt.model, off, S)
    laws_s = {k: ca.Function("law_scaled", [xx := ca.SX.sym("x", mt.model.nx)], [law(ca.DM(off) + xx * ca.DM(S))])
              for k, law in laws.items()}
    check = _Check(model, (mt.x0 - off) / S, (mt.xf - off) / S, mt.u_lb, mt.u_ub, (mt.x_lb - off) / S,
                   (mt.x_ub - off) / S, np.ones_like(S), np.zeros_like(S))
    flow = ShootingFlow(model, t, xs, u, rt.steps, laws_s)
    sol = TrajectorySolution(problem=None, status=Status.OPTIMAL, solver="", t=t, x=xs, u=u, flow=flow, check=check)
    try:
        res = sol.residuals()
    except RuntimeError:
        return False
    span = np.maximum(np.abs(spec.u_ub - spec.u_lb), 1e-300)
    return (res.dynamics_defect <= 1e-4 and res.boundary_defect <= 1e-6
            and res.input_violation <= 1e-9 * float(np.max(span)) and res.state_violation <= 1e-9)


def _input_sign(ocp: MinTimeOCP) -> float:
    """Sign of the input's effect on the first state's lowest derivative that depends on it, at the start.

    Structures are named by the sign of that derivative (the jerk for a depth move), so
    that the BCD (``c1 < 0``: more gas, upward acceleration) reads like its virtual plan.
    """
    x = ca.SX.sym("x", ocp.model.nx)
    u = ca.SX.sym("u", ocp.model.nu)
    rhs = ocp.model.f(x, u)
    deriv = x[0]
    for _ in range(ocp.model.nx):
        deriv = ca.jtimes(deriv, x, rhs)
        if ca.depends_on(deriv, u):
            gain = ca.Function("input_gain", [x, u], [ca.jacobian(deriv, u)[0]])
            value = float(gain(ocp.x0, np.zeros(ocp.model.nu)))
            return float(np.sign(value) or 1.0) if np.isfinite(value) else 1.0
    return 1.0


def _is_linear(ocp: MinTimeOCP) -> bool:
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


def replace_settings(st: SolveSettings, **changes: Any) -> SolveSettings:
    """A copy of ``st`` with some settings changed."""
    return dataclasses.replace(st, **changes)

