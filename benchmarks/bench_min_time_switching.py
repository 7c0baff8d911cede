"""Switching times of minimum-time problems with a closed form: fishocp's refinement against rockit's grid.

Run from the repository root (rockit: ``pip install -e ".[peers]"``)::

    python benchmarks/bench_min_time_switching.py

Problems (rest to rest):

* double integrator ``p'' = u``, ``|u| <= 1``, distance 1: bang-bang, ``T = 2``, switch at 1
  (``T = 2 sqrt(d / a)``);
* triple integrator with a velocity bound: ``p''' = j``, ``|j| <= 1``, ``|p'| <= 0.5``,
  distance 1: bang-off-bang, the closed form of Eq. 5.37 (fishocp's analytic backend);
* a car with quadratic drag (rockit's car example): ``v' = (u - 2 v^2) / 500``,
  ``|u| <= 2500``, 1000 m: full thrust then full brake; the closed form of
  ``tests/test_ocp.py::car_with_drag_closed_form``;
* CasADi's race car: ``p' = v, v' = u - v``, ``0 <= u <= 1``, ``v <= 1 - sin(2 pi p) / 2``,
  ``p(T) = 1`` with free speed: full throttle, a boundary arc on the speed limit, full throttle
  (closed form ``tests/test_ocp.py::_race_car_exact``).

For each ``N`` in ``--intervals``: rockit's ``MultipleShooting(N, M=1, intg='rk')`` with
``FreeTime`` (its switching times are grid points: grid nodes), and fishocp's ``OCP(...).solve("ipopt")`` (grid, mesh doubling, refinement; RK4 x
``steps`` per interval, 8 for the car whose flow RK4 does not integrate exactly).  The
table gives the errors of the final time and of the switching times against the closed
form.  Nothing is asserted.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import casadi as ca
import numpy as np

try:
    import fishocp
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import fishocp

import rockit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_ocp import _race_car_exact, car_with_drag_closed_form  # noqa: E402

IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 3000, "bound_relax_factor": 0.0}


def cases() -> dict[str, dict]:
    x2, u1 = ca.SX.sym("x", 2), ca.SX.sym("u")
    x3 = ca.SX.sym("x", 3)
    t1, T = car_with_drag_closed_form()
    race = _race_car_exact()
    jerk = fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=0.5).solve("analytic")
    return {
        "double integrator": dict(f=ca.Function("f", [x2, u1], [ca.vertcat(x2[1], u1)]), x0=[0, 0], xf=[1, 0],
                                  x_bounds=None, u=1.0, T=2.0, switches=[1.0], steps=1, guess=1.0),
        "triple integrator |v| <= 0.5": dict(f=ca.Function("f", [x3, u1], [ca.vertcat(x3[1], x3[2], u1)]),
                                             x0=[0, 0, 0], xf=[1, 0, 0],
                                             x_bounds=([-np.inf, -0.5, -np.inf], [np.inf, 0.5, np.inf]), u=1.0,
                                             T=jerk.final_time, switches=list(jerk.switch_times), steps=1, guess=3.0),
        "car with drag": dict(f=ca.Function("f", [x2, u1], [ca.vertcat(x2[1], (u1 - 2 * x2[1] ** 2) / 500)]),
                              x0=[0, 0], xf=[1000, 0], x_bounds=([-np.inf, 0], [np.inf, np.inf]), u=2500.0, T=T,
                              switches=[t1], steps=8, guess=30.0),
        # CasADi's race car: 0 <= u <= 1, free final speed, speed limit 1 - sin(2 pi p) / 2 (a boundary arc)
        "race car (speed limit)": dict(f=ca.Function("f", [x2, u1], [ca.vertcat(x2[1], u1 - x2[1])]), x0=[0, 0],
                                       xf=[1, None], x_bounds=None, u=1.0, u_lb=0.0, T=race[2],
                                       switches=list(race[:2]), steps=1, guess=1.0,
                                       path=lambda x, u: x[1] - (1 - ca.sin(2 * ca.pi * x[0]) / 2)),
    }


def rockit_solve(c: dict, N: int) -> tuple[float, np.ndarray]:
    nx = c["f"].size1_in(0)
    ocp = rockit.Ocp(T=rockit.FreeTime(c["guess"]))
    x, u = ocp.state(nx), ocp.control()
    ocp.set_der(x, c["f"](x, u))
    ocp.add_objective(ocp.T)
    ocp.subject_to(c.get("u_lb", -c["u"]) <= (u <= c["u"]))
    if c.get("path") is not None:
        ocp.subject_to(c["path"](x, u) <= 0)
    if c["x_bounds"] is not None:
        lb, ub = c["x_bounds"]
        for i in range(nx):
            if np.isfinite(lb[i]):
                ocp.subject_to(x[i] >= lb[i])
            if np.isfinite(ub[i]):
                ocp.subject_to(x[i] <= ub[i])
    ocp.subject_to(ocp.at_t0(x) == ca.DM(c["x0"]))
    for i, value in enumerate(c["xf"]):
        if value is not None:
            ocp.subject_to(ocp.at_tf(x[i]) == value)
    ocp.solver("ipopt", {"ipopt": IPOPT, "print_time": False, "error_on_fail": False})
    ocp.method(rockit.MultipleShooting(N=N, M=1, intg="rk"))
    sol = ocp.solve()
    T = float(sol.value(ocp.T))
    t, uv = sol.sample(u, grid="control")
    uv = np.asarray(uv).ravel()[:-1]
    lo = c.get("u_lb", -c["u"])
    mid, half = 0.5 * (c["u"] + lo), 0.25 * (c["u"] - lo)
    level = np.where(uv > mid + half, 1, np.where(uv < mid - half, -1, 0))   # an interval holding a switch
    # takes the sign of the arc it mostly belongs to
    switch = [float(t[k + 1]) for k in range(len(level) - 1) if level[k + 1] != level[k]]
    return T, np.asarray(switch)


def switch_error(found: np.ndarray, exact: list[float]) -> float:
    if len(found) != len(exact):
        return float("nan")
    return float(np.max(np.abs(np.asarray(found) - np.asarray(exact)))) if exact else 0.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, nargs="*", default=[21, 51, 101])  # odd: no switch on a node
    args = parser.parse_args()
    print(f"{'problem':30s} {'N':>4s} {'rockit |dT| s':>14s} {'rockit h = T/N':>15s} {'fishocp |dT| s':>15s} "
          f"{'fishocp |dts| s':>16s}  fishocp status / structure")
    for name, c in cases().items():
        for N in args.intervals:
            T_r, _ = rockit_solve(c, N)
            ocp = fishocp.OCP(dynamics=c["f"], x0=c["x0"], xf=c["xf"], x_bounds=c["x_bounds"],
                              u_bounds=(c.get("u_lb", -c["u"]), c["u"]), objective="min_time", time_guess=c["guess"],
                              intervals=N, steps=c["steps"], path=c.get("path"))
            sol = ocp.solve("ipopt", tol=1e-12)
            sw_f = sol.switch_times if sol.switch_times is not None else np.zeros(0)
            print(f"{name:30s} {N:4d} {abs(T_r - c['T']):14.2e} {T_r / N:15.2e} "
                  f"{abs(sol.final_time - c['T']):15.2e} {switch_error(sw_f, c['switches']):16.2e}  "
                  f"{sol.status.value} / {sol.structure}")
    print("|dts|: largest switching-time error against the closed form (nan: another number of switches).  rockit's "
          "switches are grid nodes: resolved to h = T/N at best, and its grid solution puts intermediate inputs in "
          "the switching intervals")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
