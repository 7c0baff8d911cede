"""Transmissions vs heading MSE for PETC, the dropout-aware MPC, OSFC and PID on four channels.

On the seed's simulator (Eq. 3.29, ``plant = { preset = "seed_eq_3_29" }``) with Sec. 4.2.3's noise
read as a 3-sigma bound, Table 4.1's schedule (pi/4 for 15 s, then pi/2 for 15 s), ``--runs`` Monte
Carlo runs per point on common random numbers, the channels of

* problems/steering_table_4_1.toml (2 Hz, then 0.3 Hz),
* problems/steering_lossy_bernoulli30.toml (Bernoulli 30 % loss at 2 Hz),
* problems/steering_lossy_bursts.toml (Gilbert-Elliott, mean burst 4, 28.6 % loss),
* problems/steering_lossy_delay.toml (0.5 s = 1-sample delay),

it sweeps PETC's sigma, the MPC's input-gap floor and the OSFC/PID slot rate
(:func:`fishocp.applications.steering.tradeoff.tradeoff_points`) and prints every point, then the
peer ratio: for PETC at sigma = 0.2 (the seed's), the MPC point with the fewest transmissions at
no more MSE, and transmissions MPC / PETC.  ``--plot DIR`` writes one figure per channel.
``--paired`` adds the paired MSE difference (the runs share their noise) between the file's input-gap
MPC entry and its PETC entry, run by run; ``--no-sweep`` prints only that.

    python benchmarks/bench_steering_tradeoff.py --runs 100 --plot /tmp/tradeoff
    python benchmarks/bench_steering_tradeoff.py --runs 100 --paired --no-sweep
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from fishocp.applications.steering.batch_runs import simulate_entry
from fishocp.applications.steering.tradeoff import dominating_point, plot_tradeoff, tradeoff_points
from fishocp.io.problem_files import load

ROOT = Path(__file__).resolve().parents[1]
FILES = ("steering_table_4_1", "steering_lossy_bernoulli30", "steering_lossy_bursts", "steering_lossy_delay")


def paired(scenario, runs: int) -> str:
    """MSE of the file's input-gap MPC minus its PETC's, run by run: mean, standard error, share of runs won."""
    kinds = [(c.kind.value, c.trigger.value) for c in scenario.controllers]
    ip = next(i for i, (k, _) in enumerate(kinds) if k == "petc")
    im = next(i for i, (k, t) in enumerate(kinds) if k == "mpc" and t == "input_gap")
    a = np.asarray(simulate_entry(scenario, ip, 0, range(runs)).metrics["mse_total"])
    b = np.asarray(simulate_entry(scenario, im, 0, range(runs)).metrics["mse_total"])
    d = b - a
    return (f"paired MSE MPC - PETC: {d.mean():+.5f} +- {d.std(ddof=1) / math.sqrt(runs):.5f} (std err); "
            f"PETC {a.mean():.5f}, MPC {b.mean():.5f}; MPC lower in {int(np.sum(d < 0))}/{runs} runs")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--files", nargs="*", default=list(FILES))
    ap.add_argument("--plot", type=Path, default=None, help="directory for one PNG per channel")
    ap.add_argument("--paired", action="store_true", help="paired MSE difference MPC - PETC per file")
    ap.add_argument("--no-sweep", action="store_true", help="skip the trade-off sweep")
    args = ap.parse_args()
    for name in args.files:
        scenario = load(ROOT / "problems" / f"{name}.toml")
        if args.paired:
            print(f"\n== {name}: {paired(scenario, args.runs)}")
        if args.no_sweep:
            continue
        t0 = time.perf_counter()
        points = tradeoff_points(scenario, runs=args.runs)
        wall = time.perf_counter() - t0
        print(f"\n== {name}: {scenario.channels[0].name}, {args.runs} runs per point ({wall:.0f} s)")
        print(f"{'family':6s} {'knob':6s} {'value':>7s} {'sent':>7s} {'MSE':>8s} {'std err':>8s} {'viol/run':>8s}")
        for p in points:
            se = p.mse_std / math.sqrt(args.runs)
            print(f"{p.family:6s} {p.knob:6s} {p.value:7g} {p.transmissions:7.1f} {p.mse:8.4f} {se:8.4f} "
                  f"{p.bias_violations:8.1f}")
        petc = next(p for p in points if p.family == "PETC" and p.value == 0.2)
        best = dominating_point(points, "MPC", petc)
        if best is None:
            print(f"PETC sigma 0.2 ({petc.transmissions:.1f} sent, MSE {petc.mse:.4f}): no MPC point dominates")
        else:
            print(f"PETC sigma 0.2: {petc.transmissions:.1f} sent, MSE {petc.mse:.4f}, {petc.bias_violations:.1f} "
                  f"violations/run | MPC floor {best.value:g}: {best.transmissions:.1f} sent, MSE {best.mse:.4f}, "
                  f"{best.bias_violations:.1f} violations/run | transmissions MPC/PETC = "
                  f"{best.transmissions / petc.transmissions:.2f}")
        if args.plot is not None:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            args.plot.mkdir(parents=True, exist_ok=True)
            ax = plot_tradeoff(points, title=f"{scenario.channels[0].name}, {args.runs} runs per point")
            ax.figure.savefig(args.plot / f"{name}.png", dpi=120, bbox_inches="tight")
            plt.close(ax.figure)


if __name__ == "__main__":
    main()
