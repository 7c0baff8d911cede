"""1000 planar fish simulated for 25 s in one batched call vs a plain per-run Python RK2 loop.

Same model (Fish2D, seed_calibrated), same CasADi Function, RK2 at dt = 0.05 s, random
bias held 0.5 s.  Prints runs/s for the batched engines (numpy on the generated
function; CasADi map + mapaccum) and for the per-run loop, and their ratios
(medians of several repetitions; the per-run loop is timed on a subset of runs).

    python benchmarks/bench_fish_sim.py
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from fishocp.models.fish2d import Fish2D, Fish2DParams
from fishocp.sim import Method, simulate_batch

RUNS, DURATION, DT, HOLD, REPEATS, LOOP_RUNS = 1000, 25.0, 0.05, 0.5, 3, 10


def inputs(rng: np.random.Generator, runs: int) -> np.ndarray:
    steps, per_hold = round(DURATION / DT), round(HOLD / DT)
    bias = np.repeat(rng.uniform(-0.3, 0.3, (runs, steps // per_hold)), per_hold, axis=1)
    return np.stack([np.full_like(bias, 2.0), bias], axis=-1)


def python_loop(fish: Fish2D, x0: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Plain RK2 (Heun) per run and per step, calling the model's CasADi f numerically."""
    out = np.empty((u.shape[0], u.shape[1] + 1, 6))
    for k in range(u.shape[0]):
        x = x0[k].copy()
        out[k, 0] = x
        for j in range(u.shape[1]):
            k1 = fish.rhs(x, u[k, j])
            k2 = fish.rhs(x + DT * k1, u[k, j])
            x = x + DT / 2 * (k1 + k2)
            out[k, j + 1] = x
    return out


def main() -> None:
    fish = Fish2D(Fish2DParams.seed_calibrated())
    rng = np.random.default_rng(0)
    u = inputs(rng, RUNS)
    x0 = np.zeros((RUNS, 6))
    x0[:, 1] = fish.steady_speed(2.0)
    simulate_batch(fish, x0[:2], u[:2], DT, Method.RK2)  # build once (Function construction is not timed below)
    results: dict[str, float] = {}
    batch_x = {}
    for engine in ("numpy", "casadi"):
        times = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            batch_x[engine] = simulate_batch(fish, x0, u, DT, Method.RK2, engine=engine).x
            times.append(time.perf_counter() - start)
        results[f"batched ({engine})"] = RUNS / statistics.median(times)
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        loop_x = python_loop(fish, x0[:LOOP_RUNS], u[:LOOP_RUNS])
        times.append(time.perf_counter() - start)
    results["per-run python RK2 loop"] = LOOP_RUNS / statistics.median(times)
    diff = max(np.abs(loop_x - batch_x["numpy"][:LOOP_RUNS]).max(), np.abs(batch_x["casadi"] - batch_x["numpy"]).max())
    loop_rate = results["per-run python RK2 loop"]
    print(f"{RUNS} fish x {DURATION:g} s, RK2 dt {DT} s ({round(DURATION / DT)} steps), median of {REPEATS}")
    for name, rate in results.items():
        print(f"  {name:28s} {rate:10.1f} runs/s   x{rate / loop_rate:8.1f} vs per-run loop")
    print(f"  largest difference between engines and the loop: {diff:.2e}")


if __name__ == "__main__":
    main()
