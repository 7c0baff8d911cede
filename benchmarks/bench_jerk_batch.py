"""Throughput of the vectorised closed-form jerk profiles against ruckig, one call per instance.

Run from the repository root::

    python benchmarks/bench_jerk_batch.py --n 1000000 --repeats 5

``solve_batch`` is timed on all ``n`` instances.  Ruckig is called once per instance from
Python in the fastest honest loop found: one ``Ruckig``/``InputParameter``/``Trajectory``
reused, the one-element input lists built beforehand (as ``solve_batch`` gets its input
arrays built beforehand), the result code checked and the duration read for every
instance.  A pilot run on ``--subset`` instances estimates ruckig's time for all ``n``;
if that is at most ``--ruckig-budget`` seconds ruckig is timed on all ``n`` instances,
otherwise on the random subset only and its throughput is extrapolated (the output says
which).  The durations of every instance ruckig solved are compared with
``solve_batch``'s.  Timings are printed, never asserted; the script exits with status 1
only if the durations disagree by more than 1e-9 relative.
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
    from fishocp.methods.jerk_profiles import solve_batch
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fishocp.methods.jerk_profiles import solve_batch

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


def ruckig_inputs(inst: dict[str, np.ndarray], idx: np.ndarray) -> list[tuple[list[float], ...]]:
    """Per-instance ruckig inputs ``([p0], [p1], [J], [A], [V])`` for the instances ``idx``.

    Ruckig needs finite limits: an inf bound is replaced by 10x the peak of the profile
    without A/V bounds (Tj = (D / 2J)^(1/3)), which no constrained optimum reaches.
    """
    dist = np.abs(inst["target"][idx] - inst["start"][idx])
    jerk = inst["jerk"][idx]
    tj = np.cbrt(dist / (2.0 * jerk))
    vel = np.where(np.isfinite(inst["vel"][idx]), inst["vel"][idx], 10.0 * jerk * tj * tj)
    acc = np.where(np.isfinite(inst["acc"][idx]), inst["acc"][idx], 10.0 * jerk * tj)
    columns = [[[x] for x in a.tolist()] for a in (inst["start"][idx], inst["target"][idx], jerk, acc, vel)]
    return list(zip(*columns))


def ruckig_durations(rows: list[tuple[list[float], ...]]) -> tuple[np.ndarray, float]:
    """Ruckig's durations for ``rows`` (see :func:`ruckig_inputs`) and the wall time of the loop, s."""
    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    calculate, working, finished = otg.calculate, ruckig.Result.Working, ruckig.Result.Finished
    out: list[float] = []
    append = out.append
    t0 = time.perf_counter()
    for p0, p1, j, a, v in rows:
        inp.current_position = p0
        inp.target_position = p1
        inp.max_jerk = j
        inp.max_acceleration = a
        inp.max_velocity = v
        result = calculate(inp, traj)
        if result != working and result != finished:
            raise RuntimeError(f"ruckig failed on instance {len(out)}")
        append(traj.duration)
    elapsed = time.perf_counter() - t0
    return np.array(out), elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="instances")
    parser.add_argument("--repeats", type=int, default=5, help="repetitions (medians are reported)")
    parser.add_argument("--subset", type=int, default=20_000,
                        help="instances of ruckig's pilot run (and fallback subset)")
    parser.add_argument("--ruckig-budget", type=float, default=10.0,
                        help="time ruckig on all instances if one pass is estimated to take at most this, s")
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

    pilot_idx = np.random.default_rng(args.seed + 1).choice(args.n, size=min(args.subset, args.n), replace=False)
    _, pilot = ruckig_durations(ruckig_inputs(inst, pilot_idx))
    estimate = pilot / pilot_idx.size * args.n
    full = estimate <= args.ruckig_budget
    idx = np.arange(args.n) if full else pilot_idx
    rows = ruckig_inputs(inst, idx)
    ruckig_times = []
    for _ in range(args.repeats):
        durations, elapsed = ruckig_durations(rows)
        ruckig_times.append(elapsed)

    t_batch, t_ruckig = statistics.median(batch_times), statistics.median(ruckig_times)
    batch_rate = args.n / t_batch
    ruckig_rate = idx.size / t_ruckig
    rel = np.abs(durations - final_time[idx]) / final_time[idx]
    counts = np.bincount(code, minlength=4)

    print(f"instances: {args.n} (structures bang-bang/bang-off-bang/acc/acc+cruise: {counts.tolist()})")
    print(f"repeats: {args.repeats}, medians reported")
    print(f"solve_batch : {t_batch * 1e3:9.2f} ms for {args.n} ({t_batch / args.n * 1e9:7.1f} ns/instance) "
          f"-> {batch_rate:10.4g} instances/s  [all runs, ms: {', '.join(f'{t * 1e3:.1f}' for t in batch_times)}]")
    if full:
        scope = f"all {args.n} instances (pilot estimate {estimate:.2f} s <= budget {args.ruckig_budget:g} s)"
    else:
        scope = (f"random subset of {idx.size} (pilot estimate for all {args.n}: {estimate:.2f} s > budget "
                 f"{args.ruckig_budget:g} s), throughput extrapolated to {args.n / ruckig_rate:.2f} s for all")
    print(f"ruckig      : {t_ruckig * 1e3:9.2f} ms for {scope}")
    print(f"              {t_ruckig / idx.size * 1e6:7.3f} us/instance -> {ruckig_rate:10.4g} instances/s  "
          f"[all runs, s: {', '.join(f'{t:.3f}' for t in ruckig_times)}]")
    print(f"speed-up    : {batch_rate / ruckig_rate:.1f}x (solve_batch throughput / ruckig per-instance throughput)")
    print(f"max relative duration difference on the {idx.size} instances ruckig solved: {rel.max():.3e} "
          f"(tolerance {RTOL:g})")
    if not rel.max() <= RTOL:
        print("MISMATCH: durations disagree with ruckig")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
