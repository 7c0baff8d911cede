"""The generated C MPC on a soft state box that must be violated: the cost of the active-set polish.

The case of ``tests/test_linear_mpc_soft.py`` (double integrator, horizon 20, ``|u| <= 1``, soft
velocity box ``|x_2| <= 0.5``, ``soft_weight = 1e4``), its 200 fixed-seed starts solved one after
the other (warm-started) by the generated float64 C with the polish, by the same C without it
(``polish=False``) and by Python's ``LinearMPC.step`` (the peer the C is compared with).  Each solve
is timed from Python (``ctypes`` call, about 1 µs of overhead against milliseconds); repetitions
reset the workspace; medians over steps, then the median over the repetitions.

Run: ``python benchmarks/bench_codegen_polish.py [--reps 3]``.
"""
from __future__ import annotations

import argparse
import ctypes
import tempfile
import time
from pathlib import Path

import numpy as np
import osqp

from fishocp import LinearMPC
from fishocp.io.codegen import export_c
from fishocp.io.codegen.build import build_shared

_DI = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}
SOLVED = next(int(s.value) for s in osqp.SolverStatus if s.name == "OSQP_SOLVED")


def _mpc(formulation: str) -> LinearMPC:
    return LinearMPC(_DI, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]),
                     formulation=formulation)


def _c_run(so, states) -> tuple[list[float], list[bool], int]:
    R = ctypes.c_double
    so.soft_init()
    times, polished, solved = [], [], 0
    last = getattr(so, "soft_last_polished", None)
    for x in states:
        p = (R * 5)(*np.r_[x, 0.0, 0.0, 0.0].tolist())
        out = (R * 20)()
        t0 = time.perf_counter()
        st = so.soft_solve(p, out, None)
        times.append(time.perf_counter() - t0)
        solved += st == SOLVED
        polished.append(bool(last and last()))
    return times, polished, solved


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()
    states = np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(200, 2))
    tmp = Path(tempfile.mkdtemp(prefix="fishocp-bench-polish-"))
    for formulation in ("sparse", "condensed"):
        libs = {}
        for polish in (True, False):
            lib = export_c(_mpc(formulation), tmp / f"{formulation}_{polish}", prefix="soft", polish=polish)
            libs[polish] = ctypes.CDLL(str(build_shared(lib, tmp / f"{formulation}_{polish}.so")))
        rows: dict[str, list[tuple[float, float, int, int]]] = {"C polish": [], "C OSQP alone": [], "Python step": []}
        for _ in range(args.reps):
            for name, polish in (("C polish", True), ("C OSQP alone", False)):
                t, pol, solved = _c_run(libs[polish], states)
                tp = [ti for ti, pi in zip(t, pol, strict=True) if pi]
                rows[name].append((float(np.median(t)), float(np.median(tp)) if tp else float("nan"), solved, len(tp)))
            mpc, t, tp, solved = _mpc(formulation), [], [], 0
            for x in states:
                t0 = time.perf_counter()
                step = mpc.step(x)
                t.append(time.perf_counter() - t0)
                solved += step.status.value == "optimal"
            rows["Python step"].append((float(np.median(t)), float("nan"), solved, 0))
        py = np.median([r[0] for r in rows["Python step"]])
        print(f"{formulation} (200 starts, {args.reps} repetitions)")
        for name, reps in rows.items():
            med = float(np.median([r[0] for r in reps]))
            medp = float(np.median([r[1] for r in reps]))
            print(f"  {name:13s} median {med * 1e3:7.3f} ms/step  (polished steps {medp * 1e3:7.3f} ms)  "
                  f"solved {reps[0][2]:3d}/200  polished {reps[0][3]:3d}  Python/this {py / med:5.1f}x  "
                  f"reps {[round(r[0] * 1e3, 3) for r in reps]}")


if __name__ == "__main__":
    main()
