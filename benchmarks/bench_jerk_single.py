"""Latency of one re-plan between moving states: ``MinTimeJerk`` one problem at a time against ruckig.

Run from the repository root::

    python benchmarks/bench_jerk_single.py --n 2000 --repeats 5

The rows are the mixed set of ``bench_jerk_moving.py`` (random moving start and target states,
asymmetric bounds over two decades), kept where ruckig solves them.  Each row is one re-plan, as
a tracking loop does it when the target changes: the problem is built from the measured state
and solved, one row per call, in a Python loop.  Timed per row, interleaved repetition by
repetition (the machine is shared), medians of ``--repeats`` runs:

* ``MinTimeJerk(...).profile()``: build the problem (its validation included) and get the
  closed-form profile (arcs, jerks, structure) -- the re-plan;
* ``MinTimeJerk(...).solve()``: the same, returning the full ``TrajectorySolution`` (status,
  exact nodes, arcs, sampling) -- on ``--n-solve`` rows;
* ``solve_general(floats)``: the method layer alone, without the problem object;
* ruckig: ``Ruckig(1).calculate`` on one reused ``InputParameter``/``Trajectory`` with all eleven
  inputs set per row (the loop of ``bench_jerk_moving.py``);
* sampling one instant of a plan sampled before (its knots computed): ``profile.evaluate(t)``
  against ruckig's ``trajectory.at_time(t)``.

Ratios are fishocp / ruckig (> 1: fishocp slower).  Timings are never asserted; exit status 1
only if a duration disagrees with ruckig by more than 1e-9 relative.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import ruckig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_jerk_moving import mixed_set, ruckig_inputs, ruckig_loop, ruckig_rows  # noqa: E402

try:
    from fishocp import MinTimeJerk
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fishocp import MinTimeJerk
from fishocp.methods import jerk_general  # noqa: E402

RTOL = 1e-9


def problems(rows: list[tuple[float, ...]]) -> list[dict]:
    return [dict(start=p0, target=pf, jerk_max=J, velocity_max=vmax, acceleration_max=amax, start_velocity=v0,
                 start_acceleration=a0, target_velocity=vf, target_acceleration=af, velocity_min=vmin,
                 acceleration_min=amin) for p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin in rows]


def time_loop(fn, items) -> tuple[list, float]:
    out = []
    append = out.append
    t0 = time.perf_counter()
    for it in items:
        append(fn(it))
    return out, time.perf_counter() - t0


def ruckig_sampling(rows, t_rel: np.ndarray) -> float:
    """ruckig: calculate each row (inputs as one-element lists), then time ``at_time`` at one instant
    per row; returns seconds."""
    otg = ruckig.Ruckig(1)
    trajs = []
    for inp in ruckig_inputs(rows):
        traj = ruckig.Trajectory(1)
        otg.calculate(inp, traj)
        trajs.append(traj)
    instants = [float(r) * tr.duration for r, tr in zip(t_rel, trajs)]
    t0 = time.perf_counter()
    for tr, t in zip(trajs, instants):
        tr.at_time(t)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="random rows drawn (those ruckig solves are kept)")
    ap.add_argument("--n-solve", type=int, default=300, help="rows for MinTimeJerk(...).solve()")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()

    c = mixed_set(a.n, a.seed)
    everything = np.arange(a.n)
    durations, _ = ruckig_loop(ruckig_rows(c, everything))
    keep = np.flatnonzero(np.isfinite(durations))
    rows = [tuple(x[0] for x in r) for r in ruckig_rows(c, keep)]
    rows_r = ruckig_rows(c, keep)
    kws = problems(rows)
    n, ns = len(rows), min(a.n_solve, len(rows))
    built = [MinTimeJerk(**kw) for kw in kws]
    t_rel = np.random.default_rng(a.seed + 1).uniform(0.0, 1.0, n)
    instants = [float(r) * p.profile().final_time for r, p in zip(t_rel, built)]
    profs = [p.profile() for p in built]
    for prof in profs:  # knots are computed on a profile's first sampling: time the sampling of a known plan
        prof.evaluate(0.0)
    print(f"{n} rows kept of {a.n} (ruckig solves them); MinTimeJerk.solve() on {ns}; "
          f"compiled one-row kernel: {getattr(jerk_general, '_solve_one', None) is not None}; repeats {a.repeats}")

    timings: dict[str, list[float]] = {k: [] for k in (
        "ruckig", "replan", "profile", "method", "solve", "evaluate", "ruckig_at")}
    for _ in range(a.repeats):
        d_r, t = ruckig_loop(rows_r)
        timings["ruckig"].append(t / n)
        got, t = time_loop(lambda kw: MinTimeJerk(**kw).profile(), kws)
        timings["replan"].append(t / n)
        _, t = time_loop(lambda p: p.profile(), built)
        timings["profile"].append(t / n)
        _, t = time_loop(lambda r: jerk_general.solve_general(*r), rows)
        timings["method"].append(t / n)
        _, t = time_loop(lambda kw: MinTimeJerk(**kw).solve(), kws[:ns])
        timings["solve"].append(t / ns)
        _, t = time_loop(lambda pt: pt[0].evaluate(pt[1]), list(zip(profs, instants)))
        timings["evaluate"].append(t / n)
        timings["ruckig_at"].append(ruckig_sampling(rows_r, t_rel) / n)

    ours = np.array([p.final_time for p in got])
    rel = np.abs(ours - d_r) / d_r
    med = {k: statistics.median(v) for k, v in timings.items()}
    runs = lambda k: ", ".join(f"{x * 1e6:.1f}" for x in timings[k])  # noqa: E731
    r = med["ruckig"]
    print(f"  {'ruckig calculate (inputs set per row)':<44}: {r * 1e6:8.2f} us/row  [runs, us: {runs('ruckig')}]")
    for key, label in (("replan", "MinTimeJerk(...).profile()"), ("profile", "problem.profile() (problem built)"),
                       ("method", "solve_general(floats)"), ("solve", "MinTimeJerk(...).solve()")):
        print(f"  {label:<44}: {med[key] * 1e6:8.2f} us/row  ratio to ruckig {med[key] / r:6.2f}  "
              f"[runs, us: {runs(key)}]")
    print(f"  {'profile.evaluate(t), one instant':<44}: {med['evaluate'] * 1e6:8.2f} us  "
          f"ratio to ruckig at_time ({med['ruckig_at'] * 1e6:.2f} us) {med['evaluate'] / med['ruckig_at']:6.2f}")
    print(f"  durations vs ruckig: max relative difference {np.max(rel):.2e}, rows > {RTOL:g}: {int(np.sum(rel > RTOL))}")
    return 1 if np.any(rel > RTOL) else 0


if __name__ == "__main__":
    raise SystemExit(main())
