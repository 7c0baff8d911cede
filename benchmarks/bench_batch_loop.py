"""Batched closed loop vs the per-run loop on the 25-s PETC scenario of Fig. 4.4 (problems/steering_petc_step.toml).

Prints, in one run, medians of ``--repeats`` repetitions (wall clock and CPU time):

* per-run loop: ``SteeringScenario.simulate(runs=--loop-runs, engine="loop")`` -> runs/s;
* batched: ``simulate(runs=R, engine="batch")`` for R in ``--sizes`` (seeding, noise, loop, metrics and
  aggregation included) -> runs/s and the ratio to the per-run loop;
* exactness: the largest difference over every trace field and per-run metric between ``run_loop``
  runs 0..--compare-1 and the same runs of one batch, and whether the two engines' ``results`` are equal;
* the event-triggered MPC of Table 4.1 (30 s, N = 20): both engines, runs/s, and whether they agree.

Run on one core:

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_batch_loop.py
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

import fishocp
from fishocp.applications.steering.batch_loop import run_loop_batch
from fishocp.applications.steering.batch_metrics import batch_metrics, metrics_of_run
from fishocp.applications.steering.loop import run_loop
from fishocp.applications.steering.metrics import run_metrics

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("t", "psi", "psi_meas", "psi_d", "u_cmd", "u", "sent", "received", "event", "subtask", "mirror_gap", "xy")


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _diff(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return math.inf
    return float(np.nanmax(np.abs(a - b))) if a.size and np.isfinite(a).any() else 0.0


def timed(fn, reps: int):
    wall, cpu, out = [], [], None
    for _ in range(reps):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu)), wall, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problem", default=str(ROOT / "problems" / "steering_petc_step.toml"))
    ap.add_argument("--loop-runs", type=int, default=100)
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--compare", type=int, default=100)
    ap.add_argument("--mpc-runs", type=int, default=50)
    ap.add_argument("--mpc-loop-runs", type=int, default=5)
    args = ap.parse_args()
    p = fishocp.load(args.problem)
    print(f"fishocp {fishocp.__version__}; numpy {np.__version__}; python {platform.python_version()}; "
          f"affinity {sorted(os.sched_getaffinity(0))}; load average {os.getloadavg()[0]:.2f}")
    p.simulate(runs=2, engine="loop")
    p.simulate(runs=20)                          # warm-up: imports, Function and kernel construction

    lw, lc, lwall, a = timed(lambda: p.simulate(runs=args.loop_runs, engine="loop"), args.repeats)
    loop_rate, loop_cpu = args.loop_runs / lw, args.loop_runs / lc
    print(f"per-run loop  simulate(runs={args.loop_runs:>6}, engine='loop'):  median {lw:7.3f} s -> {loop_rate:8.1f} runs/s "
          f"(CPU {loop_cpu:8.1f} runs/s)  reps {[round(t, 2) for t in lwall]}")
    b = p.simulate(runs=args.loop_runs)
    same = all(_same(x[k], y[k]) for x, y in zip(a.results, b.results) for k in x)
    for R in args.sizes:
        bw, bc, bwall, _ = timed(lambda: p.simulate(runs=R), args.repeats)
        print(f"batched       simulate(runs={R:>6}, engine='batch'): median {bw:7.3f} s -> {R / bw:8.1f} runs/s "
              f"(CPU {R / bc:8.1f} runs/s)  ratio {R / bw / loop_rate:6.1f}x (CPU {R / bc / loop_cpu:6.1f}x)  "
              f"reps {[round(t, 2) for t in bwall]}")

    settings, windows = p.settings(), p.windows()
    make, chan = p.controllers[0].factory(), p.channels[0]
    Rb = max(1000, args.compare)
    bt = run_loop_batch(make, settings, windows, chan, [np.random.default_rng([p.seed, 0, r]) for r in range(Rb)],
                        record_xy=True)
    bm = batch_metrics(bt, len(windows), p.sample_time, p.bias_max, p.steady_after, p.settle_band)
    worst, worst_m = 0.0, 0.0
    for r in range(args.compare):
        tr = run_loop(make(), settings, windows, chan, np.random.default_rng([p.seed, 0, r]))
        worst = max(worst, *(_diff(getattr(tr, f), getattr(bt.run(r), f)) for f in FIELDS))
        m1 = run_metrics(tr, len(windows), p.sample_time, p.bias_max, p.steady_after, p.settle_band)
        m2 = metrics_of_run(bm, r)
        worst_m = max(worst_m, *(_diff(getattr(m1, f), getattr(m2, f)) for f in m1.__dataclass_fields__))
    print(f"exactness     runs 0..{args.compare - 1} of a batch of {Rb}: max abs diff traces {worst:.3g}, metrics "
          f"{worst_m:.3g}; simulate(runs={args.loop_runs}) results equal across engines: {same}")

    if args.mpc_runs:
        q = fishocp.load(ROOT / "problems" / "steering_table_4_1.toml")
        q = q.replace(controllers=tuple(c for c in q.controllers if c.kind.value == "mpc"))
        mw, _, _, ma = timed(lambda: q.simulate(runs=args.mpc_loop_runs, engine="loop"), args.repeats)
        bw, _, _, _ = timed(lambda: q.simulate(runs=args.mpc_runs), args.repeats)
        mb = q.simulate(runs=args.mpc_loop_runs)
        agree = all(_same(x[k], y[k]) for x, y in zip(ma.results, mb.results) for k in x)
        print(f"MPC (Table 4.1, 30 s, N=20): per-run loop {args.mpc_loop_runs / mw:.1f} runs/s; batched (per-run QP) "
              f"{args.mpc_runs / bw:.1f} runs/s; ratio {args.mpc_runs / bw / (args.mpc_loop_runs / mw):.1f}x; "
              f"results equal across engines: {agree}; mse_total {mb.results[0]['mse_total']!r}")


if __name__ == "__main__":
    main()
