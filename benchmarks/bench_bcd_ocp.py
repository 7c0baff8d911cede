"""Minimum-time depth change of the nonlinear BCD: fishocp's grid solve against the same OCP in rockit.

Run from the repository root::

    python benchmarks/bench_bcd_ocp.py --repeats 5

Problems: ``BCDMinTimeDepthChange(5.0, 6.0)`` and ``(5.0, 5.05)``.

fishocp
    ``problem.solve("ipopt", intervals=200, refine=False)`` (cold), the same with
    ``warm_start=`` the cold solution (warm; fishocp then also passes the grid
    multipliers and IPOPT's warm-start options), and the default
    ``problem.solve("ipopt", intervals=200)`` with switching-time refinement (reported
    on its own: rockit has no counterpart).

rockit (rockit-meco), the same OCP
    ``Ocp(T=FreeTime(time_guess))``; one 3-vector state ``[depth, velocity, gas_volume]``
    whose derivative is fishocp's own CasADi Function ``problem.model.f``; the bounds,
    boundary conditions, scales, time bounds and objective of ``problem.ocp()``;
    ``MultipleShooting(N=200, M=steps, intg='rk', expand=True)`` with ``steps`` the RK4
    sub-step count fishocp picks itself; IPOPT with fishocp's options (tol 1e-10, adaptive
    mu, acceptable_tol 1e-7, max_iter 3000, print_level 0); the initial guess is
    fishocp's guess sampled on the grid and given with ``set_initial``.

    * cold: ``problem.ocp()`` (the bounds, scales and guess, the same work fishocp's
      solve does), a fresh ``Ocp``, ``set_initial``, ``solve()``;
    * warm (set_initial): ``set_initial`` from the cold rockit solution, ``solve()``
      again (rockit keeps the transcription and the built solver);
    * warm (to_function): rockit's own way of reusing the built solver, a CasADi
      Function from ``ocp.to_function`` whose inputs (T, node states, controls) are the
      initial guess; built once after the cold solve (build time printed, not timed),
      then called with the cold rockit solution.

Scaling: rockit's ``scale=`` arguments on the state and the control; the constraints are
written divided by the same scales (rows of order one, as in fishocp).  ``FreeTime`` has
no scale argument: rockit's final time is an unscaled variable (fishocp's is
``T / time_guess``); the objective is ``T / time_guess`` in both.

A rockit cold solve or set_initial warm start takes 10-30 s here, almost all of it in
rockit's Python-side transcription and ``set_initial`` (which hashes every symbol of
the NLP for each of the N+1 nodes), so those are repeated ``--rockit-repeats`` times
(default 2); everything else ``--repeats`` times (default 5); the refined fishocp solve
``--full-repeats`` times (default 3).  Medians are reported, ratios are fishocp/rockit
(< 1: fishocp is faster).  Timings are printed, never asserted.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from rockit import FreeTime, MultipleShooting, Ocp

try:
    import fishocp
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import fishocp
from fishocp.methods.min_time import _auto_steps

INTERVALS = 200
TOL = 1e-10
# fishocp's IPOPT options for a cold solve (fishocp/solvers/nlp.py).
IPOPT = {"print_level": 0, "sb": "yes", "tol": TOL, "max_iter": 3000, "mu_strategy": "adaptive",
         "acceptable_tol": max(TOL * 1e3, 1e-8)}
PROBLEMS = ((5.0, 6.0), (5.0, 5.05))


def timed(fn: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    """Wall times of ``repeats`` calls of ``fn`` and the last result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


# --------------------------------------------------------------------------- rockit model
def rockit_ocp(o: Any, steps: int, guess: bool = True) -> tuple[Ocp, ca.MX, ca.MX]:
    """The OCP ``o`` (a fishocp ``MinTimeOCP``) in rockit; returns ``(ocp, x, u)``."""
    ts = float(o.time_guess)
    xs, us = np.asarray(o.x_scale, float), float(o.u_scale[0])
    ocp = Ocp(T=FreeTime(ts))
    x = ocp.state(o.model.nx, scale=ca.DM(xs))  # [depth, velocity, gas_volume]
    u = ocp.control(scale=us)
    ocp.set_der(x, o.model.f(x, u))  # fishocp's own dynamics Function
    ocp.subject_to(1e-6 <= (ocp.T / ts <= o.time_max / ts))  # fishocp's bounds on the scaled T
    ocp.subject_to(ocp.at_t0(x) / xs == o.x0 / xs)
    ocp.subject_to(ocp.at_tf(x) / xs == o.xf / xs)
    for i in range(o.model.nx):  # interior nodes only: the end nodes are fixed, as in fishocp
        lb, ub, e = o.x_lb[i] / xs[i], o.x_ub[i] / xs[i], x[i] / xs[i]
        if np.isfinite(lb) and np.isfinite(ub):
            ocp.subject_to(lb <= (e <= ub), include_first=False, include_last=False)
        elif np.isfinite(lb):
            ocp.subject_to(lb <= e, include_first=False, include_last=False)
        elif np.isfinite(ub):
            ocp.subject_to(e <= ub, include_first=False, include_last=False)
    ocp.subject_to(o.u_lb[0] / us <= (u / us <= o.u_ub[0] / us), include_last=False)  # one per interval
    if guess:  # fishocp's initial guess (GridTranscription.initial_guess), sampled on the grid
        xg, ug = o.guess(np.linspace(0.0, ts, INTERVALS + 1))
        ocp.set_initial(x, np.asarray(xg).T)
        ocp.set_initial(u, np.asarray(ug)[:INTERVALS, 0])
    ocp.add_objective(ocp.T / ts)
    ocp.solver("ipopt", {"ipopt": dict(IPOPT), "print_time": False, "error_on_fail": False, "record_time": True})
    ocp.method(MultipleShooting(N=INTERVALS, M=steps, intg="rk", expand=True))
    return ocp, x, u


def rockit_values(sol: Any, ocp: Ocp, x: ca.MX, u: ca.MX) -> tuple[float, np.ndarray, np.ndarray]:
    """``(T, x (N+1, nx), u (N,))`` of a rockit solution, physical units."""
    _, xv = sol.sample(x, grid="control")
    _, uv = sol.sample(u, grid="control")
    return float(sol.value(ocp.T)), np.asarray(xv).reshape(INTERVALS + 1, -1), np.asarray(uv).ravel()[:INTERVALS]


def rockit_solver_function(ocp: Ocp, x: ca.MX, u: ca.MX) -> ca.Function:
    """``ocp.to_function``: (T, X, U) initial guess -> (T, X, U) solution, in rockit's scaled variables.

    ``ocp.sample(x)`` gives ``scale * v_k`` per node; ``to_function`` needs the decision
    variables ``v_k`` themselves, which are the only symbol of each node's column.
    """
    _, X = ocp.sample(x, grid="control")
    _, U = ocp.sample(u, grid="control-")
    cols_x = [ca.symvar(X[:, k]) for k in range(X.shape[1])]
    cols_u = [ca.symvar(U[:, k]) for k in range(U.shape[1])]
    if any(len(c) != 1 for c in cols_x + cols_u):
        raise RuntimeError("rockit's sampled node values are not one decision variable each")
    v_x = ca.horzcat(*[c[0] for c in cols_x])
    v_u = ca.horzcat(*[c[0] for c in cols_u])
    T = ocp.value(ocp.T)
    return ocp.to_function("bcd_min_time", [T, v_x, v_u], [T, v_x, v_u])


# --------------------------------------------------------------------------- reporting helpers
def med(times: list[float]) -> float:
    return statistics.median(times)


def runs(times: list[float]) -> str:
    return "[" + ", ".join(f"{t:.2f}" for t in times) + "]"


def row(label: str, times: list[float], status: str, iters: Any, T: float) -> str:
    return f"  {label:52s} {med(times):8.3f} s  {status:16s} {str(iters):>5s}  T = {T:.9f} s  runs {runs(times)}"


def bench_problem(start: float, target: float, args: argparse.Namespace) -> None:
    problem = fishocp.BCDMinTimeDepthChange(start, target)
    t0 = time.perf_counter()
    o = problem.ocp()
    t_ocp = time.perf_counter() - t0
    steps = _auto_steps(o, INTERVALS)
    print(f"\n=== BCDMinTimeDepthChange({start}, {target}): {INTERVALS} intervals, RK4 x {steps} sub-steps "
          f"(fishocp's automatic choice), IPOPT tol {TOL:g} ===")
    print(f"  {'':52s} {'median':>8s}    {'status':16s} {'iter':>5s}")

    # ---- fishocp
    f_cold_t, f_cold = timed(lambda: problem.solve("ipopt", intervals=INTERVALS, refine=False), args.repeats)
    f_warm_t, f_warm = timed(lambda: problem.solve("ipopt", intervals=INTERVALS, refine=False, warm_start=f_cold),
                             args.repeats)
    f_full_t, f_full = timed(lambda: problem.solve("ipopt", intervals=INTERVALS), args.full_repeats)

    # ---- rockit cold: fresh objects every repetition
    r_parts: list[tuple[float, float, float]] = []

    def rockit_cold() -> tuple[Ocp, ca.MX, ca.MX, Any]:
        a = time.perf_counter()
        oo = problem.ocp()  # the bounds, scales and guess: the work fishocp's solve does for its guess
        b = time.perf_counter()
        ocp, x, u = rockit_ocp(oo, steps)
        sol = ocp.solve()
        c = time.perf_counter()
        r_parts.append((b - a, c - b, float(sol.stats.get("t_wall_total", np.nan))))
        return ocp, x, u, sol

    r_cold_t, (ocp, x, u, r_cold) = timed(rockit_cold, args.rockit_repeats)
    T_r, x_r, u_r = rockit_values(r_cold, ocp, x, u)

    # ---- rockit warm 1: set_initial from the cold rockit solution, solve() again
    def rockit_warm_set_initial() -> Any:
        ocp.set_initial(x, x_r.T)
        ocp.set_initial(u, u_r)
        ocp.set_initial(ocp.T, T_r)
        return ocp.solve()

    r_warm_t, r_warm = timed(rockit_warm_set_initial, args.rockit_repeats)

    # ---- rockit warm 2: to_function (built once, not timed), called with the cold solution
    t0 = time.perf_counter()
    solver_fn = rockit_solver_function(ocp, x, u)
    t_build_fn = time.perf_counter() - t0
    guess_scaled = (T_r, (x_r / o.x_scale).T, u_r / o.u_scale[0])
    r_fn_t, r_fn = timed(lambda: solver_fn(*guess_scaled), args.repeats)
    fn_stats = solver_fn.stats()
    T_fn = float(r_fn[0])

    # ---- print
    def f_row(label: str, times: list[float], sol: Any) -> str:
        return row(label, times, sol.status.value, sol.stats.iterations, sol.final_time)

    def r_row(label: str, times: list[float], sol: Any) -> str:
        return row(label, times, sol.stats["return_status"], sol.stats["iter_count"], float(sol.value(ocp.T)))

    print(f_row("fishocp cold  solve(refine=False)", f_cold_t, f_cold))
    print(r_row("rockit  cold  problem.ocp()+Ocp+set_initial+solve", r_cold_t, r_cold))
    print(f"  {'-> ratio fishocp/rockit':52s} {med(f_cold_t) / med(r_cold_t):8.3f}")
    print(f_row("fishocp warm  solve(refine=False, warm_start=)", f_warm_t, f_warm))
    print(r_row("rockit  warm  set_initial + solve()", r_warm_t, r_warm))
    print(f"  {'-> ratio fishocp/rockit':52s} {med(f_warm_t) / med(r_warm_t):8.3f}")
    print(row("rockit  warm  to_function call", r_fn_t, str(fn_stats["return_status"]), fn_stats["iter_count"], T_fn))
    print(f"  {'-> ratio fishocp/rockit':52s} {med(f_warm_t) / med(r_fn_t):8.3f}")
    stages = ", ".join(f"{k} {v['iterations']}" for k, v in f_full.stats.extras["stages"].items())
    print(f_row("fishocp full  solve() (grid + refinement)", f_full_t, f_full)
          + f"  (iterations summed over the stages: {stages})")

    # ---- breakdown and agreement
    g_cold = f_cold.stats.extras["stages"]["grid"]
    g_warm = f_warm.stats.extras["stages"]["grid"]
    guess_t = med([p[0] for p in r_parts])
    print("  breakdown (medians):")
    print(f"    problem.ocp() (bounds, scales, guess from the bisected safe virtual plan): {t_ocp:.3f} s once, "
          f"{guess_t:.3f} s in rockit's cold runs; fishocp's solve() calls it too, cold and warm")
    print(f"    fishocp IPOPT call (nlpsol built before): cold {g_cold['wall_time']:.3f} s, "
          f"warm {g_warm['wall_time']:.3f} s")
    print(f"    rockit  Ocp + transcription + set_initial + solve, cold: {med([p[1] for p in r_parts]):.3f} s, "
          f"of which IPOPT {med([p[2] for p in r_parts]):.3f} s; warm set_initial IPOPT "
          f"{float(r_warm.stats.get('t_wall_total', np.nan)):.3f} s; to_function IPOPT "
          f"{float(fn_stats.get('t_wall_total', np.nan)):.3f} s (to_function built in {t_build_fn:.2f} s)")
    T_f = f_cold.final_time
    x_f = np.asarray(f_cold.x)
    dx = np.max(np.abs(x_f - x_r) / o.x_scale)
    print("  agreement:")
    print(f"    final time: fishocp {T_f:.12f} s, rockit {T_r:.12f} s, relative difference "
          f"{abs(T_f - T_r) / T_f:.2e}; rockit warm starts {abs(float(r_warm.value(ocp.T)) - T_r) / T_r:.1e} "
          f"and {abs(T_fn - T_r) / T_r:.1e} from its cold T")
    print(f"    max node-state difference / x_scale: {dx:.2e}; peak |u| / input bound: fishocp "
          f"{np.max(np.abs(f_cold.u)) / o.u_ub[0]:.10f}, rockit {np.max(np.abs(u_r)) / o.u_ub[0]:.10f}")
    ok_f = all(s.status.value == "optimal" for s in (f_cold, f_warm, f_full))
    ok_r = all(s == "Solve_Succeeded" for s in (r_cold.stats["return_status"], r_warm.stats["return_status"],
                                                 str(fn_stats["return_status"])))
    print(f"    all fishocp solves optimal: {ok_f}; all rockit solves Solve_Succeeded: {ok_r}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5,
                        help="repetitions of the fishocp cold/warm solves and of rockit's to_function warm call")
    parser.add_argument("--rockit-repeats", type=int, default=2,
                        help="repetitions of rockit's cold solve and set_initial warm start (10-30 s each)")
    parser.add_argument("--full-repeats", type=int, default=3, help="repetitions of fishocp's refined default solve")
    args = parser.parse_args()
    warnings.simplefilter("ignore", fishocp.FishocpWarning)
    print(f"fishocp {fishocp.__version__}, casadi {ca.__version__}, rockit-meco {_rockit_version()}; "
          f"repeats: fishocp cold/warm and rockit to_function {args.repeats}, rockit cold and set_initial "
          f"{args.rockit_repeats}, fishocp refined {args.full_repeats}; wall-clock medians")
    t0 = time.perf_counter()
    for start, target in PROBLEMS:
        bench_problem(start, target, args)
    print(f"\ntotal benchmark time {time.perf_counter() - t0:.0f} s")
    return 0


def _rockit_version() -> str:
    try:
        from importlib.metadata import version
        return version("rockit-meco")
    except Exception:  # pragma: no cover - metadata missing
        return "?"


if __name__ == "__main__":
    raise SystemExit(main())
