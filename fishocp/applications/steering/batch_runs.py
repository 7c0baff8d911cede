"""Monte Carlo runs of one (controller, channel) entry of a :class:`SteeringScenario`, batched.

Run ``r`` of channel ``c`` uses the generator ``default_rng([seed, c, r])`` -- the one
:meth:`SteeringScenario.run` and the per-run ``simulate`` give it -- built in bulk by
:func:`fishocp.sim.rng.generators`.  The runs go through
:func:`~fishocp.applications.steering.batch_loop.run_loop_batch` in chunks, so memory stays
bounded (about 15 kB per run for a 25-s scenario) and any subset of run indices (a sweep's
task) gives the same numbers as the full batch.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from fishocp.core.validation import require_int
from fishocp.sim.rng import generators

from .batch_loop import draw_noise_blocks, run_loop_batch
from .batch_metrics import batch_metrics
from .loop import LoopSettings, RunTrace, SubTaskWindow

if TYPE_CHECKING:
    from .scenario import SteeringScenario

__all__ = ["EntryRuns", "simulate_entry", "DEFAULT_CHUNK"]

DEFAULT_CHUNK = 10_000
"""Runs per batch: large enough to amortise numpy's per-call cost (about 190 ufunc calls per camera
period whatever the batch size), small enough for memory (about 150 MB at 10,000 runs of 25 s)."""


@dataclass(frozen=True)
class EntryRuns:
    """Per-run results of one entry over the run indices ``runs``.

    Attributes
    ----------
    runs
        The run indices, (R,).
    metrics
        :func:`~fishocp.applications.steering.batch_metrics.batch_metrics` arrays, plus
        ``solver_failures`` (R,) int (MPC QP failures; 0 for the other controllers).
    first
        The trace of ``runs[0]``, when asked for.
    """

    runs: np.ndarray
    metrics: dict[str, np.ndarray]
    first: RunTrace | None


def simulate_entry(problem: SteeringScenario, controller: int, channel: int, runs: Sequence[int] | range, *,
                   chunk: int = DEFAULT_CHUNK, make: Callable[[], Any] | None = None,
                   settings: LoopSettings | None = None, windows: Sequence[SubTaskWindow] | None = None,
                   keep_first: bool = False, progress: Callable[[int], None] | None = None) -> EntryRuns:
    """Simulate runs ``runs`` of entry (``controller``, ``channel``) in batches of ``chunk``.

    Parameters
    ----------
    problem
        The scenario.
    controller, channel
        Indices into ``problem.controllers`` and ``problem.channels``.
    runs
        Run indices (each in ``[0, 2**32)``); run ``r`` is seeded ``[problem.seed, channel, r]``.
    chunk
        Runs per batch (>= 1).
    make, settings, windows
        The entry's controller factory, the plant settings and the sub-task windows, when the
        caller has them already (else built from ``problem``).
    keep_first
        Return the trace of ``runs[0]``.
    progress
        Called with the number of runs finished after each batch.

    Returns
    -------
    EntryRuns
    """
    require_int("chunk", chunk, minimum=1)
    runs = np.asarray(list(runs) if not isinstance(runs, np.ndarray) else runs, dtype=np.int64)
    settings = settings or problem.settings()
    windows = list(windows or problem.windows())
    make = make or problem.controllers[controller].factory()
    chan = problem.channels[channel]
    samples = int(round(windows[-1].end / problem.sample_time))
    per = settings.camera_per_sample
    random_channel = chan.loss > 0 or chan.burst is not None
    parts: list[dict[str, np.ndarray]] = []
    first = None
    for lo in range(0, len(runs), chunk):
        idx = runs[lo:lo + chunk]
        gens = generators([problem.seed, channel], idx)
        blocks = None if random_channel else draw_noise_blocks(gens, samples, per, settings.noise)
        record = 1 if keep_first and lo == 0 else 0
        trace = run_loop_batch(make, settings, windows, chan, gens, record_xy=record, noise_blocks=blocks)
        m = batch_metrics(trace, len(windows), problem.sample_time, problem.bias_max, problem.steady_after,
                          problem.settle_band)
        m["solver_failures"] = np.asarray(trace.extras.get("solver_failures", np.zeros(len(idx), int)))
        parts.append(m)
        if record:
            first = trace.run(0)
        if progress is not None:
            progress(len(idx))
    if parts:
        metrics = {k: np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}
    else:
        metrics = {}
    return EntryRuns(runs=runs, metrics=metrics, first=first)
