"""One place that calls CasADi's NLP solvers and maps their return codes to :class:`Status`."""
from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from fishocp.core.errors import ConfigError
from fishocp.core.status import Status, map_status

__all__ = ["NLP", "NLPResult", "solve_nlp", "ipopt_options", "nlp_status", "IPOPT_STATUS", "FATROP_STATUS",
           "SQPMETHOD_STATUS", "PLUGINS"]

IPOPT_STATUS: dict[str, Status] = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.OPTIMAL_INACCURATE,
    "Feasible_Point_Found": Status.FEASIBLE,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
    "Search_Direction_Becomes_Too_Small": Status.OPTIMAL_INACCURATE,
    "Diverging_Iterates": Status.SOLVER_ERROR,
    "Restoration_Failed": Status.SOLVER_ERROR,
    "Error_In_Step_Computation": Status.SOLVER_ERROR,
    "Invalid_Number_Detected": Status.SOLVER_ERROR,
    "Not_Enough_Degrees_Of_Freedom": Status.SOLVER_ERROR,
    "Invalid_Option": Status.SOLVER_ERROR,
    "User_Requested_Stop": Status.SOLVER_ERROR,
}
"""IPOPT ``return_status`` (as CasADi reports it) -> Status."""

FATROP_STATUS: dict[str, Status] = {
    # fatrop's own return flags as CasADi reports them (the order of fatrop's IpSolverReturnFlag);
    # 0 and 1 are checked by the test suite on a solve that converges and one stopped at max_iter
    "0": Status.OPTIMAL,                 # Success
    "1": Status.ITERATION_LIMIT,         # MaxIterExceeded
    "2": Status.OPTIMAL_INACCURATE,      # StopAtTinyStep
    "3": Status.OPTIMAL_INACCURATE,      # StopAtAcceptablePoint
    "4": Status.INFEASIBLE,              # LocalInfeasibility
    "5": Status.FEASIBLE,                # FeasiblePointFound
    "Solve_Succeeded": Status.OPTIMAL,
    "Acceptable": Status.OPTIMAL_INACCURATE,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
}
"""fatrop ``return_status`` -> Status (others: solver error)."""

SQPMETHOD_STATUS: dict[str, Status] = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Search_Direction_Becomes_Too_Small": Status.OPTIMAL_INACCURATE,
    "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
    "User_Requested_Stop": Status.SOLVER_ERROR,
}
"""CasADi ``sqpmethod`` ``return_status`` -> Status (others, e.g. a failed QP: solver error)."""

_TABLES = {"ipopt": IPOPT_STATUS, "fatrop": FATROP_STATUS, "sqpmethod": SQPMETHOD_STATUS}
PLUGINS = tuple(_TABLES)
"""The CasADi NLP plugins fishocp drives."""


def nlp_status(plugin: str, native: str) -> Status:
    """Map the ``return_status`` of CasADi plugin ``plugin`` through its table."""
    return map_status(_TABLES[plugin], native)


def ipopt_options(tol: float, max_iter: int, *, warm_start: bool = False, bound_push: float = 1e-9,
                  mu_init: float = 1e-6, **extra: Any) -> dict[str, Any]:
    """The ``nlpsol`` options fishocp runs IPOPT with (quiet, no exception on failure).

    ``bound_relax_factor = 0``: IPOPT's default relaxes every bound by 1e-8, and the
    returned inputs would overshoot their bounds by that much (seen on the BCD, where
    1e-8 of the scaled bound is still 3e-15 m^3/s too much); with the NLP scaled so that
    bounds are O(1), convergence is unaffected.  ``warm_start`` starts from a given
    primal-dual point (``warm_start_init_point`` with small bound pushes and ``mu_init``).
    ``extra`` entries override IPOPT options by name.
    """
    inner: dict[str, Any] = {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter,
                             "mu_strategy": "adaptive", "acceptable_tol": max(tol * 1e3, 1e-8),
                             "bound_relax_factor": 0.0}
    if warm_start:
        inner.update(warm_start_init_point="yes", warm_start_bound_push=bound_push,
                     warm_start_mult_bound_push=bound_push, mu_init=mu_init)
    inner.update(extra)
    return {"ipopt": inner, "print_time": False, "error_on_fail": False}


@dataclass(frozen=True, eq=False)
class NLP:
    """A scaled NLP ``min f(w) s.t. lbg <= g(w) <= ubg, lbw <= w <= ubw`` (CasADi SX or MX)."""

    w: ca.SX | ca.MX
    f: ca.SX | ca.MX
    g: ca.SX | ca.MX
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


@dataclass(frozen=True)
class NLPResult:
    """Outcome of one NLP solve: optimum (or last iterate), status and solver statistics."""

    w: np.ndarray
    lam_g: np.ndarray
    status: Status
    native_status: str
    iterations: int | None
    wall_time: float
    message: str
    objective: float = float("nan")


DEFAULT_TIME_LIMIT = 300.0
"""Default wall-time limit of one NLP solve, s (raise it with the ``time_limit`` option)."""

INFEASIBLE_POINT = 1e-2
"""Largest constraint violation (of the scaled NLP, bounds and ``g``) a point reported with a solution
may have: IPOPT's default ``acceptable_constr_viol_tol``.  Beyond it the status says no solution,
whatever the solver returned (sqpmethod stops with ``Search_Direction_Becomes_Too_Small`` at points
that violate the dynamics by 0.1)."""


def constraint_violation(nlp: NLP, w: np.ndarray, g: np.ndarray) -> float:
    """Largest violation of ``lbw <= w <= ubw`` and ``lbg <= g <= ubg`` (0 when all hold; inf for NaN)."""
    parts = [np.maximum(nlp.lbw - w, 0.0), np.maximum(w - nlp.ubw, 0.0), np.maximum(nlp.lbg - g, 0.0),
             np.maximum(g - nlp.ubg, 0.0)]
    values = np.concatenate([np.ravel(v) for v in parts])
    if np.isnan(values).any() or np.isnan(w).any() or np.isnan(g).any():
        return math.inf
    return float(values.max(initial=0.0))


def solve_nlp(nlp: NLP, w0: np.ndarray, plugin: str, *, tol: float, max_iter: int,
              plugin_options: Mapping[str, Any] | None = None, lam_g0: np.ndarray | None = None,
              time_limit: float = DEFAULT_TIME_LIMIT, cache: dict | None = None, expand: bool = False) -> NLPResult:
    """Build and solve ``nlp`` with CasADi plugin ``plugin`` (``"ipopt"``, ``"fatrop"`` or ``"sqpmethod"``).

    IPOPT runs with :func:`ipopt_options` (warm-started when ``lam_g0`` is given) and
    ``max_wall_time = time_limit`` (status ``time_limit`` when reached); fatrop has no
    wall-time option and is bounded by ``max_iter`` only; sqpmethod uses the ``qrqp``
    QP solver.  ``plugin_options`` override the plugin's options by name.  ``cache`` (a
    dict kept with the NLP) keeps the built solver per option set, so a repeated or
    warm-started solve of the same NLP does not build it again.  ``expand`` turns an MX
    NLP into SX before solving (much faster evaluation; only for NLPs without integrators).
    """
    extra = dict(plugin_options or {})
    if plugin == "ipopt":
        if np.isfinite(time_limit):
            extra.setdefault("max_wall_time", float(time_limit))
        opts: dict[str, Any] = ipopt_options(tol, max_iter, warm_start=lam_g0 is not None, **extra)
    elif plugin == "fatrop":
        inner = {"print_level": 0, "tol": tol, "max_iter": max_iter}
        inner.update(extra)
        opts = {"fatrop": inner, "structure_detection": "auto", "print_time": False, "error_on_fail": False,
                "expand": True, "equality": [bool(lo == hi) for lo, hi in zip(nlp.lbg, nlp.ubg)]}
    elif plugin == "sqpmethod":
        opts = {"qpsol": "qrqp", "max_iter": max_iter, "tol_pr": tol, "tol_du": tol, "print_header": False,
                "print_iteration": False, "print_status": False, "print_time": False, "error_on_fail": False,
                "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                  "error_on_fail": False}}
        opts.update(extra)
    else:  # pragma: no cover - guarded by the registry
        raise ConfigError(f"unknown NLP plugin {plugin!r}")
    if expand and plugin != "fatrop":
        opts["expand"] = True
    key = (plugin, tol, max_iter, lam_g0 is not None, time_limit, expand, repr(sorted(extra.items())))
    solver = cache.get(key) if cache is not None else None
    if solver is None:
        problem = {"x": nlp.w, "f": nlp.f, "g": nlp.g}
        try:
            solver = ca.nlpsol("fishocp_nlp", plugin, problem, opts)
        except RuntimeError as exc:
            given = f" with `solver_options` {sorted(plugin_options)}" if plugin_options else ""
            raise ConfigError(f"{plugin}: could not build the solver{given}: {exc}") from exc
        if cache is not None:
            cache[key] = solver
    args: dict[str, Any] = dict(x0=w0, lbx=nlp.lbw, ubx=nlp.ubw, lbg=nlp.lbg, ubg=nlp.ubg)
    if lam_g0 is not None:
        args["lam_g0"] = lam_g0
    start = time.perf_counter()
    try:
        out = solver(**args)
    except RuntimeError as exc:
        text = str(exc)
        if plugin_options and ("option not supported" in text or "type mismatch" in text):
            # fatrop reads its options on the first call, not when it is built: a refused user option
            # is the same configuration mistake IPOPT reports at build time
            raise ConfigError(f"`solver_options` {sorted(plugin_options)} were refused by {plugin}: "
                              f"{text.splitlines()[-1]}") from None
        return NLPResult(np.asarray(w0, float), np.zeros(nlp.g.shape[0]), Status.SOLVER_ERROR, "exception",
                         None, time.perf_counter() - start, text)
    wall = time.perf_counter() - start
    stats = solver.stats()
    native = str(stats.get("return_status", "unknown"))
    status = nlp_status(plugin, native)
    iterations = stats.get("iter_count")
    w = np.asarray(out["x"], float).ravel()
    message = _describe(plugin, native)
    if status.has_solution:
        violation = constraint_violation(nlp, w, np.asarray(out["g"], float).ravel())
        if not violation <= INFEASIBLE_POINT:
            status = Status.SOLVER_ERROR
            message += (f"; the point returned violates the constraints by {violation:.3g} (scaled), more than "
                        f"{INFEASIBLE_POINT:g}: it is no solution")
    return NLPResult(w, np.asarray(out["lam_g"], float).ravel(), status, native,
                     int(iterations) if iterations is not None else None, wall, message, float(out["f"]))


def _describe(plugin: str, native: str) -> str:
    if native.isdigit():
        return f"{plugin} return code {native}"
    return native.replace("_", " ")
