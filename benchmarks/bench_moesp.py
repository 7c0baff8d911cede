"""fishocp.moesp vs SIPPY's MOESP (sippy-unipi) and nfoursid on the same 100-s steering record.

The record is the seed's identification run (Sec. 3.4: bias +-0.3 rad held 0.5 s, heading
from 10-Hz positions with 1 cm noise), order 3, 8 block rows for all three.  Fit: mean
validation MSE (rad^2) of each model on the same 50 fresh 20-s runs, and the poles.
Time: median over repetitions; ratio = peer time / fishocp time.

    pip install sippy-unipi nfoursid
    python benchmarks/bench_moesp.py
"""
from __future__ import annotations

import statistics
import time

import control
import numpy as np

from fishocp.applications.steering.identification import SteeringIdentification, simulate_mse
from fishocp.methods.subspace import moesp

HORIZON, REPEATS = 8, 20


def fishocp_fit(u: np.ndarray, y: np.ndarray) -> control.StateSpace:
    return moesp(u, y, 3, 0.5, horizon=HORIZON)


def sippy_fit(u: np.ndarray, y: np.ndarray) -> control.StateSpace:
    from sippy_unipi import system_identification

    m = system_identification(y[None, :], u[None, :], "MOESP", SS_fixed_order=3, SS_f=HORIZON, tsample=0.5)
    return control.ss(m.A, m.B, m.C, m.D, 0.5)


def nfoursid_fit(u: np.ndarray, y: np.ndarray) -> control.StateSpace:
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    n4 = NFourSID(pd.DataFrame({"u": u, "y": y}), output_columns=["y"], input_columns=["u"], num_block_rows=HORIZON)
    n4.subspace_identification()
    ss, _ = n4.system_identification(rank=3)
    return control.ss(ss.a, ss.b, ss.c, ss.d, 0.5)


def main() -> None:
    problem = SteeringIdentification()
    rng = np.random.default_rng(0)
    u_id, y_id = problem.runs(1, problem.duration, rng)
    u_val, y_val = problem.runs(50, problem.validation_duration, rng)
    u, y = u_id[0], y_id[0]
    rows = {}
    for name, fit in (("fishocp.moesp", fishocp_fit), ("sippy MOESP", sippy_fit), ("nfoursid", nfoursid_fit)):
        try:
            sys = fit(u, y)
        except ImportError as exc:
            print(f"{name}: not installed ({exc})")
            continue
        times = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            fit(u, y)
            times.append(time.perf_counter() - start)
        poles = np.linalg.eigvals(np.asarray(sys.A))
        rows[name] = (statistics.median(times), float(simulate_mse(sys, u_val, y_val).mean()), poles)
    base = rows["fishocp.moesp"][0]
    print(f"100-s record ({u.size} samples at 0.5 s), order 3, {HORIZON} block rows; median of {REPEATS}")
    for name, (t, mse, poles) in rows.items():
        pz = ", ".join(f"{p.real:.4f}{p.imag:+.4f}j" for p in sorted(poles, key=lambda p: -abs(p)))
        print(f"  {name:14s} {1e3 * t:8.2f} ms  x{t / base:6.1f}  validation MSE {mse:.4f} rad^2  poles {pz}")


if __name__ == "__main__":
    main()
