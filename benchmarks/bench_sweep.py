"""``fishocp.sweep`` of 10,000 steering runs over a sigma x loss grid: Dask overhead and parallel efficiency.

The PETC step of Fig. 4.4 (problems/steering_petc_step.toml, 25 s), swept over
``controllers.0.sigma`` x ``channels.0.loss`` (5 x 4 points) with ``--runs`` runs per point
(default 500: 10,000 runs).  In one run, interleaved, medians of ``--repeats``:

* direct: the same batches (one per point, the sweep's chunks) through
  ``batch_runs.simulate_entry`` in a plain loop, no Dask, no Parquet;
* sweep, 1 worker: ``fishocp.sweep(..., client=c1)`` on the embedded one-worker cluster
  (:func:`fishocp.sweep.execute.local_cluster`, the cluster ``fishocp.sweep(workers=1)`` starts)
  started beforehand (rows built and written to Parquet included);
* sweep, 2 workers: the same on ``local_cluster(2)``, two worker processes, started beforehand;
* the cluster start-up times, and one complete ``fishocp.sweep(..., workers=1)`` call including it;
* afterwards, with those clusters closed: the one-worker sweep on a LocalCluster with Dask's
  default settings (a client a user starts himself: profiler and diagnostics on), interleaved
  with the direct loop, medians of ``--default-repeats``.

Overhead = sweep(1 worker) / direct - 1, in wall time and in CPU time of this process (the
one-worker cluster is a thread of it, so its CPU time counts the sweep's work and its
bookkeeping, less disturbed by other load than wall time).  On a shared machine the CPU time of
the same batches varies by 10-20 % between repetitions, more than the overhead itself, so the
script also separates the bookkeeping: the CPU time spent inside ``simulate_entry`` (thread CPU
time, summed over the batches) is subtracted from the process CPU time of the direct loop and of
the sweep; what remains is the bookkeeping of each (the direct loop: building the point's
problem, its plant settings and controller factory, as the task does; the sweep: that and
Dask, rows, Parquet), and their difference is the sweep's own cost.  Parallel efficiency =
T(1 worker) / (2 T(2 workers)).  Because the machine is shared, the script also measures what two
cores give right now: the direct batches of half the grid in one plain process, then both halves
in two processes at once (no Dask) -- the speed-up a perfect scheduler could reach.

    python benchmarks/bench_sweep.py
"""
from __future__ import annotations

import argparse
import logging
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

import fishocp
from fishocp.applications.steering import batch_runs
from fishocp.applications.steering.batch_runs import simulate_entry
from fishocp.sweep.execute import local_cluster
from fishocp.sweep.spec import apply_overrides

ROOT = Path(__file__).resolve().parents[1]
SIGMAS = [0.05, 0.1, 0.2, 0.3, 0.5]
LOSSES = [0.0, 0.1, 0.2, 0.3]


_SIM_CPU = [0.0]
"""Thread CPU time spent inside ``simulate_entry`` (direct loop and one-worker sweep, this process)."""


def _timed_simulate_entry(*args, **kwargs):
    c0 = time.thread_time()
    try:
        return simulate_entry(*args, **kwargs)
    finally:
        _SIM_CPU[0] += time.thread_time() - c0


def _half(runs: int, half: int) -> None:
    p = fishocp.load(ROOT / "problems" / "steering_petc_step.toml")
    for i, s in enumerate(SIGMAS):
        for j, loss in enumerate(LOSSES):
            if (i * len(LOSSES) + j) % 2 == half:
                q = apply_overrides(p, {"controllers.0.sigma": s, "channels.0.loss": loss})
                simulate_entry(q, 0, 0, range(runs))


def _plain(runs: int, processes: int) -> float:
    """Wall time of half the grid in one process (``processes=1``) or of both halves in two at once."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_half, args=(runs, h)) for h in range(processes)]
    t0 = time.perf_counter()
    for pr in procs:
        pr.start()
    for pr in procs:
        pr.join()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=500, help="runs per point (20 points)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--default-repeats", type=int, default=3, help="repetitions on a default-settings cluster (0: none)")
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)
    p = fishocp.load(ROOT / "problems" / "steering_petc_step.toml")
    over = {"controllers.0.sigma": SIGMAS, "channels.0.loss": LOSSES}
    total = len(SIGMAS) * len(LOSSES) * args.runs
    print(f"fishocp {fishocp.__version__}; {len(SIGMAS)} x {len(LOSSES)} points x {args.runs} runs = {total} runs; "
          f"cores {len(os.sched_getaffinity(0))}; load average {os.getloadavg()[0]:.2f}")
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))

    def direct() -> np.ndarray:
        parts = []
        for s in SIGMAS:
            for loss in LOSSES:
                q = apply_overrides(p, {"controllers.0.sigma": s, "channels.0.loss": loss})
                out = batch_runs.simulate_entry(q, 0, 0, range(args.runs), make=q.controllers[0].factory(),
                                                settings=q.settings(), windows=q.windows())
                parts.append(out.metrics["mse_total"])
        return np.concatenate(parts)

    batch_runs.simulate_entry = _timed_simulate_entry          # the sweep's tasks look it up when they run

    t0 = time.perf_counter()
    c1 = Client(local_cluster(1))
    start1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    c2 = Client(local_cluster(2))
    c2.wait_for_workers(2)
    start2 = time.perf_counter() - t0
    print(f"start-up: 1-worker cluster (thread) {start1:.2f} s; 2-worker cluster (processes) {start2:.2f} s")

    def swept(client, tag: str, rep: int) -> np.ndarray:
        frame = fishocp.sweep(p, over=over, runs=args.runs, client=client, out=tmp / f"{tag}-{rep}")
        return frame["mse_total"].to_numpy()                      # sorted by point, then run: direct()'s order

    direct()                                                     # warm-up (kernel, imports)
    swept(c1, "warm1", 0)
    swept(c2, "warm2", 0)
    times: dict[str, list[float]] = {"direct": [], "sweep1": [], "sweep2": [], "plain1": [], "plain2": []}
    cpu: dict[str, list[float]] = {"direct": [], "sweep1": []}
    sim: dict[str, list[float]] = {"direct": [], "sweep1": []}
    means = {}
    for rep in range(args.repeats):
        for name, fn in (("direct", direct), ("sweep1", lambda: swept(c1, "s1", rep)),
                         ("sweep2", lambda: swept(c2, "s2", rep))):
            t0, c0, s0 = time.perf_counter(), time.process_time(), _SIM_CPU[0]
            means[name] = fn()
            times[name].append(time.perf_counter() - t0)
            if name in cpu:
                cpu[name].append(time.process_time() - c0)
                sim[name].append(_SIM_CPU[0] - s0)
        times["plain1"].append(_plain(args.runs, 1))
        times["plain2"].append(_plain(args.runs, 2))
    med = {k: float(np.median(v)) for k, v in times.items()}
    cmed = {k: float(np.median(v)) for k, v in cpu.items()}
    for k in ("direct", "sweep1", "sweep2"):
        extra = f"  CPU median {cmed[k]:6.2f} s" if k in cmed else ""
        print(f"{k:8s} median {med[k]:7.2f} s  -> {total / med[k]:8.1f} runs/s{extra}   reps {[round(t, 2) for t in times[k]]}")
    same = np.array_equal(means["direct"], means["sweep1"]) and np.array_equal(means["direct"], means["sweep2"])
    print(f"per-run mse_total of all {total} runs identical (direct, 1 worker, 2 workers): {same}; "
          f"mean {means['direct'].mean():.6g} rad^2")
    print(f"Dask + Parquet overhead (1 worker vs direct): wall {100 * (med['sweep1'] / med['direct'] - 1):+.1f} %, "
          f"CPU {100 * (cmed['sweep1'] / cmed['direct'] - 1):+.1f} %")
    rest = {k: [c - m for c, m in zip(cpu[k], sim[k])] for k in cpu}
    rmed = {k: float(np.median(v)) for k, v in rest.items()}
    print(f"CPU inside simulate_entry: direct median {np.median(sim['direct']):.3f} s, sweep1 {np.median(sim['sweep1']):.3f} s; "
          f"CPU outside it: direct {rmed['direct']:.3f} s {[round(v, 3) for v in rest['direct']]}, sweep1 "
          f"{rmed['sweep1']:.3f} s {[round(v, 3) for v in rest['sweep1']]}")
    own = rmed["sweep1"] - rmed["direct"]
    print(f"the sweep's own CPU (outside minus direct's outside): {own:.3f} s = {1e3 * own / total:.3f} ms per run = "
          f"{100 * own / cmed['direct']:.1f} % of the direct CPU median")
    print(f"parallel efficiency (2 workers): {med['sweep1'] / (2 * med['sweep2']):.2f} "
          f"(speed-up {med['sweep1'] / med['sweep2']:.2f}x)")
    print(f"what two cores gave (plain processes, half the grid each, no Dask): speed-up "
          f"{2 * med['plain1'] / med['plain2']:.2f}x (one half alone {med['plain1']:.2f} s, both at once "
          f"{med['plain2']:.2f} s; reps {[round(t, 2) for t in times['plain2']]})")
    for c in (c1, c2):
        cluster = c.cluster
        c.close()
        cluster.close()
    t0 = time.perf_counter()
    fishocp.sweep(p, over=over, runs=args.runs, workers=1, out=tmp / "whole")
    print(f"complete fishocp.sweep(workers=1) incl. cluster start-up and shut-down: {time.perf_counter() - t0:.2f} s")
    if args.default_repeats > 0:
        cd = Client(LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"))
        swept(cd, "warmd", 0)
        dt: dict[str, list[float]] = {"direct": [], "sweep1": []}
        dc: dict[str, list[float]] = {"direct": [], "sweep1": []}
        for rep in range(args.default_repeats):
            for name, fn in (("direct", direct), ("sweep1", lambda: swept(cd, "d1", rep))):
                t0, c0 = time.perf_counter(), time.process_time()
                fn()
                dt[name].append(time.perf_counter() - t0)
                dc[name].append(time.process_time() - c0)
        dm = {k: float(np.median(v)) for k, v in dt.items()}
        dcm = {k: float(np.median(v)) for k, v in dc.items()}
        print(f"on a default-settings LocalCluster (1 thread worker), medians of {args.default_repeats}: direct "
              f"{dm['direct']:.2f} s (CPU {dcm['direct']:.2f} s), sweep1 {dm['sweep1']:.2f} s (CPU {dcm['sweep1']:.2f} s): "
              f"overhead wall {100 * (dm['sweep1'] / dm['direct'] - 1):+.1f} %, CPU {100 * (dcm['sweep1'] / dcm['direct'] - 1):+.1f} %")
        cluster = cd.cluster
        cd.close()
        cluster.close()
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
