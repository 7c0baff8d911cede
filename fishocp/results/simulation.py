"""Closed-loop simulation results shared by the scenario problems (``fishocp simulate``).

A scenario problem (heading control, depth tracking, ...) implements

    simulate(*, runs: int | None = None, progress: Callable[[int, int], None] | None = None)
        -> SimulationSolution

``runs`` overrides the number of Monte Carlo runs of the file; ``progress(done, total)``
is called after each run so the CLI can draw a progress bar.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from fishocp.core.errors import NoSolution
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution

__all__ = ["SimulationSolution"]


@dataclass(frozen=True, kw_only=True)
class SimulationSolution(Solution):
    """Outcome of a closed-loop simulation study.

    Attributes
    ----------
    results
        One JSON-safe mapping of metrics per (controller, setting) entry.
    runs
        Monte Carlo runs per entry.
    traces
        Representative time series for plotting (not exported).
    plotter
        ``plotter(solution, ax) -> axes`` drawing the traces.
    """

    results: tuple[Mapping[str, Any], ...] = ()
    runs: int = 1
    traces: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    plotter: Callable[[Any, Any], Any] | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary with the ``results`` list."""
        out = super().to_dict()
        out.update(runs=self.runs, results=[dict(r) for r in self.results])
        return jsonable(out)

    def plot(self, ax: Any = None) -> Any:
        """Draw the representative traces; returns the axes."""
        if self.plotter is None:
            raise NoSolution(f"no figure: this {type(self.problem).__name__} result has no traces to draw (status {self.status.value})")
        return self.plotter(self, ax)
