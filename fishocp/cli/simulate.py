"""``fishocp simulate FILE``: run a closed-loop scenario problem file.

The file's problem must implement ``simulate(runs=..., progress=...)`` returning a
:class:`~fishocp.results.simulation.SimulationSolution`.  Prints a table of its ``results``
(``--json``: one JSON object), draws a progress bar on stderr, and exits 0 on
success, 1 when a run failed (e.g. a bound was violated when the scenario
requires it not to be), 2 on bad input.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import Progress
from rich.table import Table

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, fail

__all__ = ["simulate"]


@app.command()
def simulate(
    file: Annotated[Path, typer.Argument(help="Scenario problem file (TOML)")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object instead of the table")] = False,
    plot: Annotated[Path | None, typer.Option(help="Write a figure of the traces to this PNG")] = None,
    runs: Annotated[int | None, typer.Option(help="Monte Carlo runs per entry (overrides the file)")] = None,
) -> None:
    """Simulate a closed-loop scenario and report its metrics."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, ProblemError
    from fishocp.core.problem import Scenario
    from fishocp.io.problem_files import read_problem_file

    try:
        spec = read_problem_file(file)
        problem = spec.problem
        if not isinstance(problem, Scenario):
            raise ConfigError(f"{file}: kind {problem.kind!r} is not a simulation scenario (use `fishocp solve`)")
        if runs is not None and runs < 1:
            raise ProblemError(f"`--runs` must be >= 1 (got {runs})")
        with Progress(console=Console(stderr=True), transient=True, disable=as_json) as bar:
            task = bar.add_task("simulating", total=None)

            def progress(done: int, total: int) -> None:
                bar.update(task, completed=done, total=total)

            solution = problem.simulate(runs=runs, progress=progress)
    except (ConfigError, ProblemError, BackendUnavailable) as exc:
        fail(exc, as_json, EXIT_BAD_INPUT)
        return
    report = {"file": str(file), "title": spec.title, **solution.to_dict()}
    if plot is not None and solution.status.has_solution:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        ax = solution.plot()
        fig = np.atleast_1d(ax).ravel()[0].figure
        fig.savefig(plot, dpi=120)
        plt.close(fig)
    if as_json:
        print(json.dumps(report))
    else:
        console = Console()
        _print_results(report, console if console.is_terminal else Console(width=140))
    raise typer.Exit(EXIT_OK if solution.ok else EXIT_FAILED)


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    return format(value, ".4g") if isinstance(value, float) else str(value)


def _print_results(report: dict[str, Any], console: Console) -> None:
    results = report.get("results", [])
    table = Table(title=report.get("title") or report["kind"], title_justify="left")
    columns: list[str] = []
    for row in results:  # union of the scalar keys, in order of appearance
        columns += [k for k, v in row.items() if k not in columns and not isinstance(v, (dict, list))]
    for column in columns:
        first = next(row[column] for row in results if column in row)
        table.add_column(escape(column), justify="left" if isinstance(first, str) else "right")
    for row in results:
        table.add_row(*(escape(_cell(row.get(c))) for c in columns))
    console.print(table)
    console.print(f"status: {report['status']}  runs per entry: {report.get('runs')}  wall time: {report['wall_time']:.2f} s",
                  markup=False)
    if report.get("message"):
        console.print(report["message"], markup=False)
