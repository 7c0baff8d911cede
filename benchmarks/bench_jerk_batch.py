"""Throughput of the vectorised closed-form jerk profiles against ruckig, one call per instance.

Run from the repository root::

    python benchmarks/bench_jerk_batch.py --n 1000000 --repeats 5

``solve_batch`` is timed on all ``n`` instances.  Calling ruckig once per instance from
Python on 10^6 instances would take long, so ruckig is timed on a random subset
(``--subset``, default 2*10^4) and its throughput is extrapolated; the durations of that
subset are compared with ``solve_batch``'s.  Timings are printed, never asserted; the
script exits with status 1 only if the durations disagree by more than 1e-9 relative.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import ruckig

try:
    from fishocp.solvers.jerk_profiles import solve_batch
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fishocp.solvers.jerk_profiles import solve_batch

RTOL = 1e-9


def make_instances(n: int, seed: int) -> dict[str, np.ndarray]:
    """Depth changes of the buoyancy device: D in 0.01..2 m, J in 1e-3..1e-2 m/s^3 (log-uniform),
    V in 0.005..0.05 m/s for half of the instances and inf for the others, A = inf."""
    rng = np.random.default_rng(seed)
    dist = 10.0 ** rng.uniform(np.log10(0.01), np.log10(2.0), n)
    start = rng.uniform(0.0, 10.0, n)
    target = start + rng.choice([-1.0, 1.0], n) * dist
    jerk = 10.0 ** rng.uniform(-3.0, -2.0, n)
    vel = np.where(rng.random(n) < 0.5, rng.uniform(0.005, 0.05, n), np.inf)
    return {"start": start, "target": target, "jerk": jerk, "acc": np.full(n, np.inf), "vel": vel}


def ruckig_durations(inst: dict[str, np.ndarray], idx: np.ndarray) -> tuple[np.ndarray, float]:
    """Durations from ruckig for the instances ``idx`` and the wall time of the loop, s.

    Ruckig needs finite limits: an inf bound is replaced by 10x the peak of the profile
    without A/V bounds (Tj = (D / 2J)^(1/3)), which no constrained optimum reaches.
    """
    dist = np.abs(inst["target"][idx] - inst["start"][idx])
    jerk = inst["jerk"][idx]
    tj = np.cbrt(dist / (2.0 * jerk))
    vel = np.where(np.isfinite(inst["vel"][idx]), inst["vel"][idx], 10.0 * jerk * tj * tj)
    acc = np.where(np.isfinite(inst["acc"][idx]), inst["acc"][idx], 10.0 * jerk * tj)
    rows = list(zip(*(a.tolist() for a in (inst["start"][idx], inst["target"][idx], jerk, acc, vel))))

    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    ok = (ruckig.Result.Working, ruckig.Result.Finished)
    out = np.empty(len(rows))
    t0 = time.perf_counter()
    for k, (p0, p1, j, a, v) in enumerate(rows):
        inp.current_position, inp.target_position = [p0], [p1]
        inp.max_jerk, inp.max_acceleration, inp.max_velocity = [j], [a], [v]
        if otg.calculate(inp, traj) not in ok:
            raise RuntimeError(f"ruckig failed on instance {idx[k]}")
        out[k] = traj.duration
    return out, time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="instances for solve_batch")
    parser.add_argument("--repeats", type=int, default=5, help="repetitions (medians are reported)")
    parser.add_argument("--subset", type=int, default=20_000, help="instances timed with ruckig")
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args()

    inst = make_instances(args.n, args.seed)
    call = (inst["start"], inst["target"], inst["jerk"], inst["acc"], inst["vel"])
    final_time, code, _ = solve_batch(*call)  # warm-up, and the reference for the check
    batch_times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        solve_batch(*call)
        batch_times.append(time.perf_counter() - t0)

    idx = np.random.default_rng(args.seed + 1).choice(args.n, size=min(args.subset, args.n), replace=False)
    ruckig_times = []
    for _ in range(args.repeats):
        durations, elapsed = ruckig_durations(inst, idx)
        ruckig_times.append(elapsed)

    batch_rate = args.n / statistics.median(batch_times)
    ruckig_rate = idx.size / statistics.median(ruckig_times)
    rel = np.abs(durations - final_time[idx]) / final_time[idx]
    counts = np.bincount(code, minlength=4)

    print(f"instances: {args.n} (structures bang-bang/bang-off-bang/acc/acc+cruise: {counts.tolist()})")
    print(f"repeats: {args.repeats}, medians reported")
    print(f"solve_batch : {statistics.median(batch_times) * 1e3:9.2f} ms for {args.n} -> {batch_rate:12.4g} instances/s")
    print(
        f"ruckig      : {statistics.median(ruckig_times) * 1e3:9.2f} ms for {idx.size} (random subset; throughput "
        f"extrapolated to {args.n}: {args.n / ruckig_rate:.2f} s) -> {ruckig_rate:12.4g} instances/s"
    )
    print(f"speed-up    : {batch_rate / ruckig_rate:.1f}x")
    print(f"max relative duration difference on the subset: {rel.max():.3e} (tolerance {RTOL:g})")
    if not rel.max() <= RTOL:
        print("MISMATCH: durations disagree with ruckig")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
