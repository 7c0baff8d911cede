"""Minimum-time BCD depth changes (Sec. 5.2.3, Table 5.2) over a start x target grid: warm-started groups vs cold.

``fishocp.sweep`` of ``BCDMinTimeDepthChange`` (problems/bcd_dive_5m_to_6m.toml) over ``start`` x
``target`` (default 25 x 40 = 1000 OCPs; starts 4.0, 4.1, ... m, targets 4.05, 4.15, ... m, so no
point is a zero move), IPOPT with ``--intervals`` shooting intervals and no switching-time
refinement, in groups of ``--group`` consecutive targets; each solve of a group is warm-started
from the previous point's solution (``warm_start=True``) or not (``False``), on the same
``--workers`` worker processes.  The machine is shared, so the two modes alternate: the starts
are cut into blocks of ``--block``, and each block is swept warm and cold, in alternating order.
Prints both wall times (summed over the blocks), their ratio, every status counted,
how many solves were warm / cold / retried cold, and the median IPOPT iterations and per-solve
wall time (the part a warm start can shorten is IPOPT's; ``problem.ocp()`` -- bounds, scales and
the guess from the bisected safe virtual plan -- is built for every new start/target either way).

    python benchmarks/bench_sweep_bcd.py [--starts 25 --targets 40 --workers 2]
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

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--starts", type=int, default=25)
    ap.add_argument("--targets", type=int, default=40)
    ap.add_argument("--intervals", type=int, default=100)
    ap.add_argument("--group", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--block", type=int, default=2, help="starts per block of the warm/cold alternation")
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)
    p = fishocp.load(ROOT / "problems" / "bcd_dive_5m_to_6m.toml")
    over = {"start": [round(4.0 + 0.1 * i, 3) for i in range(args.starts)],
            "target": [round(4.05 + 0.1 * j, 3) for j in range(args.targets)]}
    n = args.starts * args.targets
    print(f"fishocp {fishocp.__version__}; {args.starts} starts x {args.targets} targets = {n} OCPs; IPOPT, "
          f"{args.intervals} intervals, refine off; groups of {args.group}; {args.workers} worker processes; "
          f"load average {os.getloadavg()[0]:.2f}")
    tmp = Path(tempfile.mkdtemp(prefix="bench-bcd-"))
    options = {"intervals": args.intervals, "refine": False}
    import pandas as pd

    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        client.wait_for_workers(args.workers)
        walls = {True: 0.0, False: 0.0}
        frames: dict[bool, list] = {True: [], False: []}
        for b, lo in enumerate(range(0, args.starts, args.block)):
            block = {"start": over["start"][lo:lo + args.block], "target": over["target"]}
            for warm in ((True, False) if b % 2 == 0 else (False, True)):
                t0 = time.perf_counter()
                frame = fishocp.sweep(p, over=block, solver="ipopt", options=options, group=args.group,
                                      warm_start=warm, client=client, out=tmp / f"{'warm' if warm else 'cold'}-{b}")
                walls[warm] += time.perf_counter() - t0
                frames[warm].append(frame)
        out = {w: (walls[w], pd.concat(frames[w], ignore_index=True)) for w in (True, False)}
    for warm in (True, False):
        wall, frame = out[warm]
        status = frame["status"].value_counts().to_dict()
        modes = frame["warm_start"].value_counts().to_dict()
        iters = frame["stats.iterations"]
        print(f"{'warm-started' if warm else 'cold        '}  wall {wall:8.1f} s  ({n / wall:5.2f} OCPs/s)  status {status}  "
              f"solves {modes}  IPOPT iterations median {iters.median():.0f} mean {iters.mean():.2f} total "
              f"{int(iters.sum())}  median solve wall {frame['wall_time'].median():.3f} s")
    (tw, fw), (tc, fc) = out[True], out[False]
    fw = fw.sort_values(["start", "target"]).reset_index(drop=True)
    fc = fc.sort_values(["start", "target"]).reset_index(drop=True)
    both = (fw["status"] == "optimal") & (fc["status"] == "optimal")
    dt = np.abs(fw.loc[both, "final_time"].to_numpy() - fc.loc[both, "final_time"].to_numpy())
    rel = dt / fc.loc[both, "final_time"].to_numpy()
    print(f"time ratio warm / cold: {tw / tc:.3f}; points optimal in both: {int(both.sum())}; "
          f"largest relative final-time difference between them: {rel.max() if rel.size else float('nan'):.2e}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
