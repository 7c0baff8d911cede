"""Closed-loop simulation results shared by the scenario problems (``fishocp simulate``).

A scenario problem (heading control, depth tracking, ...) implements

    simulate(*, runs: int | None = None, progress: Callable[[int, int], None] | None = None)
        -> SimulationSolution

``runs`` overrides the number of Monte Carlo runs of the file; ``progress(done, total)``
is called after each run so the CLI can draw a progress bar.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from fishocp.core.errors import NoSolution
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution
from fishocp.core.status import Status

__all__ = ["SimulationSolution", "EntryOutcome", "overall_status", "all_finite"]


def all_finite(*values: Any) -> bool:
    """Whether every number in ``values`` (nested lists and tuples too; ``None`` skipped) is finite."""
    for v in values:
        if v is None:
            continue
        if isinstance(v, (list, tuple)):
            if not all_finite(*v):
                return False
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            if not math.isfinite(v):
                return False
        else:
            try:
                import numpy as np

                if not np.all(np.isfinite(np.asarray(v, dtype=float))):
                    return False
            except (TypeError, ValueError):
                continue
    return True


@dataclass(frozen=True)
class EntryOutcome:
    """How the runs of one scenario entry went, counted, and the outcome they make.

    Attributes
    ----------
    runs
        Runs of the entry.
    lost
        Runs in which the device was lost (left the region where it can be controlled).
    nonfinite
        Runs whose states or metrics are not finite.
    failed_steps
        Controller solves that failed, over all runs.
    violations
        Bound name -> number of runs that violated it (e.g. ``{"servo bound": 3}``).
    """

    runs: int
    lost: int = 0
    nonfinite: int = 0
    failed_steps: int = 0
    violations: Mapping[str, int] = field(default_factory=dict)
    tolerated: frozenset[str] = frozenset()
    """Violations the scenario accepts (reported, never failing), e.g. a servo that saturates by design."""

    @property
    def status(self) -> Status:
        """``failed`` (lost, non-finite, failed solver steps, or a bound not tolerated violated in every run),
        ``completed_with_violations`` (a bound violated in some runs) or ``completed``."""
        every = any(n >= self.runs for name, n in self.violations.items() if n and name not in self.tolerated)
        if self.lost or self.nonfinite or self.failed_steps or every:
            return Status.FAILED
        if any(self.violations.values()):
            return Status.COMPLETED_WITH_VIOLATIONS
        return Status.COMPLETED

    def describe(self) -> str:
        """What went wrong, in words (empty when nothing did)."""
        parts = []
        if self.lost:
            parts.append(f"device lost in {self.lost}/{self.runs} runs")
        if self.nonfinite:
            parts.append(f"non-finite states or metrics in {self.nonfinite}/{self.runs} runs")
        if self.failed_steps:
            parts.append(f"{self.failed_steps} failed solver steps")
        parts += [f"{name} violated in {n}/{self.runs} runs" for name, n in self.violations.items() if n]
        return "; ".join(parts)

    def to_row(self) -> dict[str, Any]:
        """The ``outcome`` and ``violations`` columns of a results row."""
        return {"outcome": self.status.value, "violations": self.describe()}


def overall_status(outcomes: Iterable[EntryOutcome]) -> Status:
    """The worst entry outcome: ``failed`` > ``completed_with_violations`` > ``completed``."""
    order = [Status.COMPLETED, Status.COMPLETED_WITH_VIOLATIONS, Status.FAILED]
    return max((o.status for o in outcomes), key=order.index, default=Status.COMPLETED)


def summary_message(outcomes: Iterable[EntryOutcome], labels: Iterable[str]) -> str:
    """``"label: what went wrong"`` for every entry that did not simply complete."""
    return "; ".join(f"{label}: {o.describe()}" for o, label in zip(outcomes, labels) if o.describe())


@dataclass(frozen=True, kw_only=True)
class SimulationSolution(Solution):
    """Outcome of a closed-loop simulation study.

    Attributes
    ----------
    results
        One JSON-safe mapping of metrics per (controller, setting) entry.
    runs
        Monte Carlo runs per entry.
    result_units
        Units of the metrics in :attr:`results` (``{"mse_total": "rad^2", ...}``), shown in table headers.
    traces
        Representative time series for plotting (not exported).
    plotter
        ``plotter(solution, ax) -> axes`` drawing the traces.
    columns
        Keys of :attr:`results` a table of them shows, in order (a list-valued key is one
        column per element); empty: every scalar key.
    """

    results: tuple[Mapping[str, Any], ...] = ()
    runs: int = 1
    result_units: Mapping[str, str] = field(default_factory=dict)
    traces: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    plotter: Callable[[Any, Any], Any] | None = field(default=None, repr=False, compare=False)
    columns: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary with the ``results`` list (and ``columns`` when set)."""
        out = super().to_dict()
        out.update(runs=self.runs, results=[dict(r) for r in self.results], result_units=dict(self.result_units))
        if self.columns:
            out["columns"] = list(self.columns)
        return jsonable(out)

    def plot(self, ax: Any = None) -> Any:
        """Draw the representative traces; returns the axes."""
        if self.plotter is None:
            raise NoSolution(f"no figure: this {type(self.problem).__name__} result has no traces to draw (status {self.status.value})")
        return self.plotter(self, ax)
