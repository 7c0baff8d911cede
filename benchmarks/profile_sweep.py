"""Where the one-worker ``fishocp.sweep`` of bench_sweep.py spends its CPU time besides the batches.

The grid of ``bench_sweep.py`` (20 points x ``--runs`` runs of problems/steering_petc_step.toml),
interleaved with the direct loop, medians of ``--repeats``.  Each stage is timed in thread CPU
time by a wrapper (``simulate_entry``, the plant ``settings()``, ``apply_overrides``, the task,
``plan()``, the Parquet writes, ``read_rows``, the main thread's ``run_all``), and the CPU time
of every thread of the process is read from the kernel (psutil) before and after each sweep:
the one-worker cluster's event loop (scheduler, worker and client share it) is a thread of its
own.  ``--cluster default`` runs on a LocalCluster with Dask's default settings,
``--cluster fishocp`` on :func:`fishocp.sweep.execute.local_cluster` (what
``fishocp.sweep(workers=1)`` starts).  To profile an older version, put its source first on
the path (``PYTHONPATH=/path/to/old/checkout python benchmarks/profile_sweep.py``).

    python benchmarks/profile_sweep.py --cluster fishocp
"""
from __future__ import annotations

import argparse
import importlib
import logging
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

import fishocp
from fishocp.applications.steering import batch_runs
from fishocp.applications.steering.scenario import SteeringScenario
from fishocp.sweep import runner, store, tasks
from fishocp.sweep.spec import apply_overrides

ROOT = Path(__file__).resolve().parents[1]
SIGMAS = [0.05, 0.1, 0.2, 0.3, 0.5]
LOSSES = [0.0, 0.1, 0.2, 0.3]
_ACC: dict[str, float] = {}
"""Thread CPU seconds per stage of the current measurement."""


def _timed(name: str, fn):
    def wrapper(*args, **kwargs):
        import sys as _sys
        import time as _time

        acc = _sys.modules["__main__"]._ACC  # the live dict even where Dask pickles this wrapper by value
        c0 = _time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[name] = acc.get(name, 0.0) + _time.thread_time() - c0
    return wrapper


def _threads() -> dict[str, float]:
    names = {t.native_id: t.name for t in threading.enumerate()}
    return {names.get(t.id, "other"): t.user_time + t.system_time for t in psutil.Process().threads()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=500, help="runs per point (20 points)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cluster", choices=("default", "fishocp"), default="fishocp")
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    execute = importlib.import_module("fishocp.sweep.execute")
    logging.getLogger("distributed").setLevel(logging.ERROR)
    batch_runs.simulate_entry = _timed("simulate_entry", batch_runs.simulate_entry)
    SteeringScenario.settings = _timed("settings", SteeringScenario.settings)
    execute.run_task = _timed("run_task", execute.run_task)
    tasks.apply_overrides = _timed("task apply_overrides", tasks.apply_overrides)
    runner.plan = _timed("plan", runner.plan)
    store.Store.write = _timed("Store.write", store.Store.write)
    store.read_rows = _timed("read_rows", store.read_rows)
    execute.run_all = _timed("run_all", execute.run_all)
    if args.cluster == "fishocp" and hasattr(execute, "local_cluster"):
        client = Client(execute.local_cluster(1))
    else:
        client = Client(LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"))
    p = fishocp.load(ROOT / "problems" / "steering_petc_step.toml")
    over = {"controllers.0.sigma": SIGMAS, "channels.0.loss": LOSSES}
    tmp = Path(tempfile.mkdtemp(prefix="profile-sweep-"))

    def direct() -> np.ndarray:
        return np.concatenate([batch_runs.simulate_entry(apply_overrides(p, {"controllers.0.sigma": s,
                                                                             "channels.0.loss": loss}),
                                                         0, 0, range(args.runs)).metrics["mse_total"]
                               for s in SIGMAS for loss in LOSSES])

    reference = direct()
    fishocp.sweep(p, over=over, runs=args.runs, client=client, out=tmp / "warm")
    totals: dict[str, list[tuple[float, float]]] = {"direct": [], "sweep1": []}
    stages: list[dict[str, float]] = []
    per_thread: list[dict[str, float]] = []
    for rep in range(args.repeats):
        for name in ("direct", "sweep1"):
            _ACC.clear()
            before, c0, t0 = _threads(), time.process_time(), time.perf_counter()
            if name == "direct":
                values = direct()
            else:
                values = fishocp.sweep(p, over=over, runs=args.runs, client=client, out=tmp / f"s{rep}")["mse_total"]
            totals[name].append((time.perf_counter() - t0, time.process_time() - c0))
            after = _threads()
            assert np.array_equal(np.asarray(values), reference)
            if name == "sweep1":
                stages.append(dict(_ACC))
                per_thread.append({k: v - before.get(k, 0.0) for k, v in after.items()})
    print(f"fishocp at {fishocp.__file__}; cluster {args.cluster}; load average {psutil.getloadavg()[0]:.2f}")
    for name, values in totals.items():
        arr = np.array(values)
        print(f"{name:7s} median wall {np.median(arr[:, 0]):.3f} s  CPU {np.median(arr[:, 1]):.3f} s   "
              f"reps CPU {np.round(arr[:, 1], 2).tolist()}")
    st = {k: float(np.median([d.get(k, 0.0) for d in stages])) for k in stages[0]}
    rows = st["run_task"] - st["simulate_entry"] - st["settings"] - st.get("task apply_overrides", 0.0)
    print("sweep1 stages, thread CPU s (median of reps):")
    for label, value in (("simulate_entry (worker; the direct loop's work)", st["simulate_entry"]),
                         ("settings() (worker; the direct loop does it inside simulate_entry)", st["settings"]),
                         ("apply_overrides in the task (the direct loop does it too)", st.get("task apply_overrides", 0.0)),
                         ("row and table building in the task", rows), ("plan() (main)", st["plan"]),
                         ("Parquet writes of the part files (main)", st["Store.write"]),
                         ("read_rows (main)", st["read_rows"]),
                         ("run_all in the main thread (scatter, submit, as_completed, writes)", st["run_all"])):
        print(f"   {label:72s} {value:7.3f}")
    print("sweep1 CPU by thread (median of reps):")
    for name in per_thread[0]:
        values = [d.get(name, 0.0) for d in per_thread]
        if max(values) > 0.005:
            print(f"   {name:40s} {np.median(values):.3f} s")
    client.close()


if __name__ == "__main__":
    sys.exit(main())
