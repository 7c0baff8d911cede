"""Start-up time: ``import fishocp`` and ``fishocp --help`` against ``import casadi, numpy``.

Each command runs in a fresh interpreter ``--repeats`` times (interleaved, so that load
on the shared machine hits all of them alike); the table gives median wall time, median
CPU time of the child (user + system, which other load on the machine inflates much less)
and the wall-time ratio to the casadi + numpy import.  Targets: ``import fishocp`` <= 1.5x,
``fishocp --help`` <= 1 s.

    python benchmarks/bench_startup.py --repeats 5
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _time(cmd: list[str]) -> tuple[float, float]:
    """``(wall, cpu)`` seconds of one run of ``cmd`` (cpu: user + system of the child)."""
    before = os.times()
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = os.times()
    return wall, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    script = shutil.which("fishocp") or str(Path(sys.executable).parent / "fishocp")
    commands = {
        "python -c 'import casadi, numpy'": [sys.executable, "-c", "import casadi, numpy"],
        "python -c 'import fishocp'": [sys.executable, "-c", "import fishocp"],
        "python -c 'import fishocp; fishocp.MinTimeJerk'": [sys.executable, "-c", "import fishocp; fishocp.MinTimeJerk"],
        "fishocp --help": [script, "--help"],
    }
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
    for name, cmd in commands.items():  # warm the file cache once
        _time(cmd)
    for _ in range(args.repeats):
        for name, cmd in commands.items():
            times[name].append(_time(cmd))
    base = statistics.median(w for w, _ in times["python -c 'import casadi, numpy'"])
    print(f"load average (1 min) after the runs: {os.getloadavg()[0]:.2f}")
    print(f"{'command':<50} {'wall [s]':>9} {'cpu [s]':>8} {'ratio':>7}")
    for name, values in times.items():
        wall = statistics.median(w for w, _ in values)
        cpu = statistics.median(c for _, c in values)
        print(f"{name:<50} {wall:>9.3f} {cpu:>8.3f} {wall / base:>6.2f}x")


if __name__ == "__main__":
    main()
