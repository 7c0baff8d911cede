"""Per-run cost of a one-worker ``fishocp.sweep`` against the direct loop, with the task size (``chunk``) as a parameter.

The PETC step of Fig. 4.4 (problems/steering_petc_step.toml, 25 s) over ``controllers.0.sigma`` x
``channels.0.loss`` (``--sigmas`` x ``--losses``), ``--runs`` runs per point, cut into tasks of
``chunk`` runs for each chunk of ``--chunks``.  In one run, interleaved, medians of ``--repeats``:

* direct(chunk): the sweep's batches in a plain loop -- per task the point's problem
  (``apply_overrides``), its ``settings()``, ``windows()`` and controller factory, then
  ``batch_runs.simulate_entry`` over the task's runs; no Dask, no rows, no Parquet;
* sweep(chunk): ``fishocp.sweep(..., chunk=chunk, client=c1)`` on the embedded one-worker cluster
  (:func:`fishocp.sweep.execute.local_cluster`, a thread of this process) started beforehand;
  rows built, written to Parquet and read back included.

CPU times of this process (the one-worker cluster is a thread of it).  The CPU spent inside
``simulate_entry`` (thread CPU time) is subtracted on both sides: what remains is each side's
bookkeeping, and sweep minus direct is the sweep's own cost (Dask, rows, Parquet), per run and in
% of the direct loop's CPU at that chunk.  The ratio sweep / direct(largest chunk) is the price
of the task size against the plain loop's best batching.  Every repetition checks that the
per-run ``mse_total`` of the sweep equals the direct loop's bit for bit.  To measure an older
version, put its source first on the path (``PYTHONPATH=/path/to/old/checkout``).

    python benchmarks/bench_sweep_tasks.py --runs 2000 --chunks 250,500,1000,2000 --sigmas 0.1,0.3 --losses 0,0.2
"""
from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import fishocp
from fishocp.applications.steering import batch_runs
from fishocp.sweep.execute import local_cluster
from fishocp.sweep.spec import apply_overrides

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import _SIM_CPU, _timed_simulate_entry  # noqa: E402  (the CPU inside simulate_entry, timed alike)


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=2000, help="runs per point")
    ap.add_argument("--chunks", default="250,500,1000,2000", help="task sizes (runs per task), comma-separated")
    ap.add_argument("--sigmas", default="0.1,0.3", help="controllers.0.sigma values")
    ap.add_argument("--losses", default="0,0.2", help="channels.0.loss values")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    from dask.distributed import Client

    logging.getLogger("distributed").setLevel(logging.ERROR)
    sigmas, losses = _floats(args.sigmas), _floats(args.losses)
    chunks = [int(c) for c in args.chunks.split(",")]
    p = fishocp.load(ROOT / "problems" / "steering_petc_step.toml")
    over = {"controllers.0.sigma": sigmas, "channels.0.loss": losses}
    total = len(sigmas) * len(losses) * args.runs
    print(f"fishocp {fishocp.__version__} at {Path(fishocp.__file__).parent}; {len(sigmas)} x {len(losses)} points x "
          f"{args.runs} runs = {total} runs; chunks {chunks}; cores {len(os.sched_getaffinity(0))}; "
          f"load average {os.getloadavg()[0]:.2f}")
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-tasks-"))

    def direct(chunk: int) -> np.ndarray:
        parts = []
        for s in sigmas:
            for loss in losses:
                for lo in range(0, args.runs, chunk):
                    q = apply_overrides(p, {"controllers.0.sigma": s, "channels.0.loss": loss})
                    out = batch_runs.simulate_entry(q, 0, 0, range(lo, min(lo + chunk, args.runs)),
                                                    make=q.controllers[0].factory(), settings=q.settings(),
                                                    windows=q.windows())
                    parts.append(out.metrics["mse_total"])
        return np.concatenate(parts)

    batch_runs.simulate_entry = _timed_simulate_entry          # the sweep's tasks look it up when they run
    c1 = Client(local_cluster(1))

    def swept(chunk: int, rep: int) -> np.ndarray:
        frame = fishocp.sweep(p, over=over, runs=args.runs, chunk=chunk, client=c1, out=tmp / f"c{chunk}-{rep}")
        return frame["mse_total"].to_numpy()                      # sorted by point, then run: direct()'s order

    reference = direct(chunks[-1])                               # warm-up (kernel, imports)
    swept(chunks[0], -1)
    cpu = {(side, c): [] for side in ("direct", "sweep") for c in chunks}
    sim = {key: [] for key in cpu}
    same = True
    for rep in range(args.repeats):
        for c in chunks:
            for side, fn in (("direct", lambda: direct(c)), ("sweep", lambda: swept(c, rep))):
                c0, s0 = time.process_time(), _SIM_CPU[0]
                values = fn()
                cpu[(side, c)].append(time.process_time() - c0)
                sim[(side, c)].append(_SIM_CPU[0] - s0)
                same = same and np.array_equal(values, reference)
    med = {k: float(np.median(v)) for k, v in cpu.items()}
    rest = {k: float(np.median([a - b for a, b in zip(cpu[k], sim[k])])) for k in cpu}
    best = med[("direct", chunks[-1])]
    print(f"per-run mse_total identical (every chunk, direct and sweep, every repetition): {same}")
    print(f"CPU medians of {args.repeats}, ms per run; 'own' = sweep's CPU outside simulate_entry minus direct's")
    print("chunk tasks   direct  (outside)    sweep  (outside)     own   own/direct  sweep/direct(best)")
    for c in chunks:
        tasks = len(sigmas) * len(losses) * -(-args.runs // c)
        d, s = med[("direct", c)], med[("sweep", c)]
        own = rest[("sweep", c)] - rest[("direct", c)]
        print(f"{c:5d} {tasks:5d}  {1e3 * d / total:7.4f}  ({1e3 * rest[('direct', c)] / total:.4f})  "
              f"{1e3 * s / total:7.4f}  ({1e3 * rest[('sweep', c)] / total:.4f})  {1e3 * own / total:7.4f}  "
              f"{100 * own / d:8.1f} %  {s / best:10.3f}")
    print("reps of the sweep's CPU per chunk, s: " + "; ".join(f"{c}: {[round(v, 2) for v in cpu[('sweep', c)]]}"
                                                              for c in chunks))
    print("reps of the direct CPU per chunk, s: " + "; ".join(f"{c}: {[round(v, 2) for v in cpu[('direct', c)]]}"
                                                             for c in chunks))
    cluster = c1.cluster
    c1.close()
    cluster.close()
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
