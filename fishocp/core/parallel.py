"""Row ranges of a batch spread over threads, for compiled kernels that release the GIL.

A kernel that fills preallocated output arrays row by row, independently per row, gives the
same numbers on any split of the rows; :func:`run_ranges` calls it on contiguous ranges in a
thread pool.  Only kernels that release the GIL gain from it (numpy's own loops do for large
arrays, Python code does not).
"""
from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

from .validation import require_int

__all__ = ["available_cores", "resolve_workers", "run_ranges"]


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system reports one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def resolve_workers(workers: object, name: str = "workers") -> int:
    """Threads to use: an integer >= 1, or -1 for every available core.

    Raises
    ------
    ProblemError
        Anything else, naming the field.
    """
    n = require_int(name, workers, minimum=-1)
    if n == 0:
        require_int(name, workers, minimum=1)  # raises, with the rule of the positive counts
    return available_cores() if n == -1 else n


def run_ranges(fn: Callable[[int, int], object], n: int, workers: int, *, min_rows: int = 2048) -> list:
    """``fn(lo, hi)`` over contiguous ranges covering ``range(n)``, in up to ``workers`` threads.

    The ranges are ``workers`` near-equal parts, fewer when a part would hold less than
    ``min_rows`` rows (a thread costs more than it saves on a few rows); one part runs in the
    calling thread, without a pool.  Returns the results in the order of the ranges; the first
    exception raised by a range is raised again.
    """
    parts = max(1, min(workers, n // max(min_rows, 1)))
    if parts == 1:
        return [fn(0, n)]
    bounds = [n * k // parts for k in range(parts + 1)]
    with ThreadPoolExecutor(max_workers=parts, thread_name_prefix="fishocp-rows") as pool:
        futures = [pool.submit(fn, lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:])]
        return [f.result() for f in futures]
