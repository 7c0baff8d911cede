"""Start-up time: ``import fishocp`` and ``fishocp --help`` against ``import casadi, numpy``.

Each command runs in a fresh interpreter ``--repeats`` times (interleaved, so that load
on the shared machine hits all three alike); the table gives medians and the ratios to
the casadi + numpy import.  Targets: ``import fishocp`` <= 1.5x, ``fishocp --help`` <= 1 s.

    python benchmarks/bench_startup.py --repeats 5
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _time(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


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
    times: dict[str, list[float]] = {name: [] for name in commands}
    for name, cmd in commands.items():  # warm the file cache once
        _time(cmd)
    for _ in range(args.repeats):
        for name, cmd in commands.items():
            times[name].append(_time(cmd))
    base = statistics.median(times["python -c 'import casadi, numpy'"])
    print(f"{'command':<50} {'median [s]':>11} {'min [s]':>9} {'ratio':>7}")
    for name, values in times.items():
        med = statistics.median(values)
        print(f"{name:<50} {med:>11.3f} {min(values):>9.3f} {med / base:>6.2f}x")


if __name__ == "__main__":
    main()
