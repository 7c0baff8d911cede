"""fishocp.OCP against its peers on their own examples: optimum (same discretisation) and time per solve.

Run from the repository root (peers: ``pip install -e ".[peers]"``)::

    python benchmarks/bench_ocp_peers.py --repeats 5

Cases (each written in fishocp.OCP, in rockit, and -- for CasADi's examples -- in CasADi's
``Opti`` from the example's published formulation):

* ``race_car``: CasADi's race_car.py, N = 100, RK4 one step per interval, minimum time,
  path constraint ``v <= 1 - sin(2 pi p)/2``, free final speed;
* ``vdp_ms``: CasADi's direct_multiple_shooting.py (Van der Pol, T = 10, N = 20, RK4 x 4,
  integral cost, ``x1 >= -0.25``);
* ``vdp_collocation``: CasADi's direct_collocation.py (the same OCP, Legendre degree 3);
* ``hello_world``: rockit's hello_world.py (Van der Pol, N = 10, RK4, integral + terminal cost);
* ``car``: rockit's car_example.py (minimum time with quadratic drag, N = 20, RK4).

Minimum-time cases are solved with ``refine=False`` (the same NLP as the peers'; the
refinement has no counterpart there).  IPOPT runs with fishocp's options in both tools
(tol 1e-10, adaptive mu, acceptable_tol 1e-7, no bound relaxation, print level 0).

Timings, medians of ``--repeats`` warm and ``--rockit-repeats`` cold solves, the two tools
interleaved call by call (the shared machine's load drifts):

* cold: fishocp ``OCP(...)`` + ``solve()``; rockit ``Ocp`` + transcription + ``solve()``;
* warm: fishocp ``solve(warm_start=previous)`` on the same problem object (its NLP and
  solver are kept); rockit's ``to_function`` (built once after the cold solve, not timed)
  called with the previous solution -- rockit's own way of re-solving.

Ratios are fishocp / rockit (< 1: fishocp faster).  Timings are printed, never asserted.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

try:
    import fishocp
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import fishocp

import rockit

TOL = 1e-10
IPOPT = {"print_level": 0, "sb": "yes", "tol": TOL, "max_iter": 3000, "mu_strategy": "adaptive",
         "acceptable_tol": 1e-7, "bound_relax_factor": 0.0}
INF = np.inf


def med(v: list[float]) -> float:
    return statistics.median(v)


def timed(fn: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


# ----------------------------------------------------------------------------- the cases
def race_car_f() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("f", [x, u], [ca.vertcat(x[1], u - x[1])])


def vdp_f() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("f", [x, u], [ca.vertcat((1 - x[1] ** 2) * x[0] - x[1] + u, x[0])])


def car_f() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("f", [x, u], [ca.vertcat(x[1], (u - 2 * x[1] ** 2) / 500)])


def fishocp_case(name: str) -> fishocp.OCP:
    L = lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2  # noqa: E731
    if name == "race_car":
        return fishocp.OCP(dynamics=race_car_f(), x0=[0, 0], xf=[1, None], u_bounds=(0, 1), objective="min_time",
                           intervals=100, steps=1, path=lambda x, u: x[1] - (1 - ca.sin(2 * ca.pi * x[0]) / 2))
    if name in ("vdp_ms", "vdp_collocation"):
        return fishocp.OCP(dynamics=vdp_f(), x0=[0, 1], x_bounds=([-0.25, -INF], [INF, INF]), u_bounds=(-1, 1),
                           lagrange=L, final_time=10.0, intervals=20, steps=4,
                           method="multiple_shooting" if name == "vdp_ms" else "collocation", degree=3)
    if name == "hello_world":
        return fishocp.OCP(dynamics=vdp_f(), x0=[0, 1], x_bounds=([-0.25, -INF], [INF, INF]), u_bounds=(-1, 1),
                           lagrange=L, mayer=lambda x: x[0] ** 2, final_time=10.0, intervals=10, steps=1)
    if name == "car":
        return fishocp.OCP(dynamics=car_f(), x0=[0, 0], xf=[1000, 0], x_bounds=([-INF, 0], [INF, INF]),
                           u_bounds=(-2500, 2500), objective="min_time", time_guess=1.0, intervals=20, steps=1)
    raise KeyError(name)


def rockit_case(name: str) -> tuple[Any, Any, Any, bool]:
    """``(ocp, x, u, free_time)`` of the case in rockit."""
    free = name in ("race_car", "car")
    ocp = rockit.Ocp(T=rockit.FreeTime(1.0)) if free else rockit.Ocp(t0=0, T=10)
    x, u = ocp.state(2), ocp.control()
    if name == "race_car":
        ocp.set_der(x, race_car_f()(x, u))
        ocp.add_objective(ocp.T)
        ocp.subject_to(x[1] <= 1 - ca.sin(2 * ca.pi * x[0]) / 2)
        ocp.subject_to(0 <= (u <= 1))
        ocp.subject_to(ocp.at_t0(x) == ca.vertcat(0, 0))
        ocp.subject_to(ocp.at_tf(x[0]) == 1)
        ocp.subject_to(ocp.T >= 0)
        method = rockit.MultipleShooting(N=100, M=1, intg="rk")
    elif name == "car":
        ocp.set_der(x, car_f()(x, u))
        ocp.add_objective(ocp.T)
        ocp.subject_to(-2500 <= (u <= 2500))
        ocp.subject_to(x[1] >= 0)
        ocp.subject_to(ocp.at_t0(x) == ca.vertcat(0, 0))
        ocp.subject_to(ocp.at_tf(x) == ca.vertcat(1000, 0))
        method = rockit.MultipleShooting(N=20, M=1, intg="rk")
    else:
        ocp.set_der(x, vdp_f()(x, u))
        ocp.add_objective(ocp.integral(x[0] ** 2 + x[1] ** 2 + u ** 2))
        if name == "hello_world":
            ocp.add_objective(ocp.at_tf(x[0] ** 2))
        ocp.subject_to(x[0] >= -0.25)
        ocp.subject_to(-1 <= (u <= 1))
        ocp.subject_to(ocp.at_t0(x) == ca.vertcat(0, 1))
        method = {"hello_world": rockit.MultipleShooting(N=10, M=1, intg="rk"),
                  "vdp_ms": rockit.MultipleShooting(N=20, M=4, intg="rk"),
                  "vdp_collocation": rockit.DirectCollocation(N=20, degree=3, scheme="legendre")}[name]
    ocp.solver("ipopt", {"ipopt": dict(IPOPT), "print_time": False, "error_on_fail": False, "expand": True})
    ocp.method(method)
    return ocp, x, u, free


def rockit_objective(ocp: Any, sol: Any, free: bool) -> float:
    return float(sol.value(ocp.T)) if free else float(sol.value(ocp._objective))


def rockit_function(ocp: Any, x: Any, u: Any, free: bool) -> ca.Function:
    """``ocp.to_function``: node states, controls (and T) as the initial guess -> the optimal ones."""
    _, X = ocp.sample(x, grid="control")
    _, U = ocp.sample(u, grid="control-")
    ins = ([ocp.value(ocp.T)] if free else []) + [X, U]
    return ocp.to_function("peer", ins, ins)


def opti_objective(name: str) -> float | None:
    """CasADi's own example (Opti), where the case is one of CasADi's."""
    if name not in ("race_car", "vdp_ms", "vdp_collocation"):
        return None
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import test_ocp

    if name == "race_car":
        return test_ocp._opti_race_car()
    return test_ocp._opti_vdp("ms" if name == "vdp_ms" else "collocation")


def bench(name: str, args: argparse.Namespace) -> dict[str, float]:
    """Cold and warm solves of both tools, interleaved (the machine's load drifts)."""
    f_cold_t, r_cold_t = [], []
    f_cold = r_sol = None
    for _ in range(args.rockit_repeats):
        t0 = time.perf_counter()
        f_cold = fishocp_case(name).solve("ipopt", tol=TOL, refine=False)   # the problem and its NLP built here
        f_cold_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ocp, x, u, free = rockit_case(name)
        r_sol = ocp.solve()
        r_cold_t.append(time.perf_counter() - t0)
    problem = fishocp_case(name)
    first = problem.solve("ipopt", tol=TOL, refine=False)
    problem.solve("ipopt", tol=TOL, refine=False, warm_start=first)     # builds the warm-start solver once
    fn = rockit_function(ocp, x, u, free)
    _, Xv = r_sol.sample(x, grid="control")
    _, Uv = r_sol.sample(u, grid="control")
    Uv = np.asarray(Uv).ravel()[:-1]
    guess = ([float(r_sol.value(ocp.T))] if free else []) + [np.asarray(Xv).T, np.asarray(Uv).ravel()[None, :]]
    fn(*guess)
    f_warm_t, r_warm_t = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        f_warm = problem.solve("ipopt", tol=TOL, refine=False, warm_start=first)
        f_warm_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        fn(*guess)
        r_warm_t.append(time.perf_counter() - t0)
    r_iters = fn.stats().get("iter_count")
    J_f, J_r = f_cold.objective, rockit_objective(ocp, r_sol, free)
    J_o = opti_objective(name)
    out = {"J_fishocp": J_f, "J_rockit": J_r, "rel_rockit": abs(J_f - J_r) / abs(J_r),
           "rel_casadi": abs(J_f - J_o) / abs(J_o) if J_o is not None else float("nan"),
           "cold_f": med(f_cold_t), "cold_r": med(r_cold_t), "warm_f": med(f_warm_t), "warm_r": med(r_warm_t),
           "iters_cold": f_cold.stats.iterations, "iters_warm": f_warm.stats.iterations, "iters_warm_r": r_iters}
    print(f"\n=== {name} ===")
    print(f"  objective: fishocp {J_f:.12g}, rockit {J_r:.12g} (rel {out['rel_rockit']:.1e})"
          + (f", CasADi example {J_o:.12g} (rel {out['rel_casadi']:.1e})" if J_o is not None else "")
          + f"; statuses fishocp {f_cold.status.value}/{f_warm.status.value}, rockit {r_sol.stats['return_status']}")
    print(f"  cold  fishocp {out['cold_f']:.4f} s ({out['iters_cold']} it)  rockit {out['cold_r']:.4f} s   "
          f"ratio {out['cold_f'] / out['cold_r']:.3f}   runs f {[round(t, 4) for t in f_cold_t]} "
          f"r {[round(t, 4) for t in r_cold_t]}")
    print(f"  warm  fishocp {out['warm_f']:.4f} s ({out['iters_warm']} it)  rockit to_function {out['warm_r']:.4f} s "
          f"({out['iters_warm_r']} it)"
          f"   ratio {out['warm_f'] / out['warm_r']:.3f}   runs f {[round(t, 4) for t in f_warm_t]} "
          f"r {[round(t, 4) for t in r_warm_t]}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21, help="warm solves of each tool (interleaved)")
    parser.add_argument("--rockit-repeats", type=int, default=3, help="cold solves of each tool (interleaved)")
    parser.add_argument("--cases", nargs="*", default=["race_car", "vdp_ms", "vdp_collocation", "hello_world", "car"])
    args = parser.parse_args()
    start = time.perf_counter()
    results = {name: bench(name, args) for name in args.cases}
    print("\nsummary (ratios fishocp / rockit, medians):")
    print(f"  {'case':18s} {'rel. objective vs rockit':>26s} {'vs CasADi':>10s} {'cold':>7s} {'warm':>7s}")
    for name, r in results.items():
        print(f"  {name:18s} {r['rel_rockit']:26.1e} {r['rel_casadi']:10.1e} {r['cold_f'] / r['cold_r']:7.3f} "
              f"{r['warm_f'] / r['warm_r']:7.3f}")
    print(f"total benchmark time {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
