"""``fishocp simulate FILE``: run a closed-loop scenario problem file.

The file's problem must implement ``simulate(runs=..., progress=...)`` returning a
:class:`~fishocp.results.simulation.SimulationSolution`.  Prints a table of its ``results``
(``--json``: one JSON object), draws a progress bar on stderr, and exits 0 on
success, 1 when a run failed (e.g. a bound was violated when the scenario
requires it not to be), 2 on bad input.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, emit_json, guard, warn
from .table import cell, print_table

__all__ = ["simulate"]


@app.command()
def simulate(
    file: Annotated[Path, typer.Argument(help="Scenario problem file (TOML)")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object instead of the table")] = False,
    plot: Annotated[Path | None, typer.Option(help="Write a figure of the traces to this file (.png, .pdf, .svg, ...)")] = None,
    runs: Annotated[int | None, typer.Option(help="Monte Carlo runs per entry (overrides the file)")] = None,
    save: Annotated[Path | None, typer.Option(help="Save the result (.npz; fishocp.load_solution reads it)")] = None,
) -> None:
    """Simulate a closed-loop scenario and report its metrics (exit 1 when its success criterion fails)."""
    from fishocp.core.errors import ConfigError, ProblemError
    from fishocp.core.files import check_output_path
    from fishocp.core.problem import Scenario
    from fishocp.core.solution import SAVE_EXTENSIONS
    from fishocp.io.problem_files import read_problem_file

    from .outputs import OutputNote, check_figure_path, no_figure, write_figure

    with guard(as_json):
        check_figure_path(plot)
        if save is not None:
            check_output_path(save, "solution", SAVE_EXTENSIONS)
        spec = read_problem_file(file)
        problem = spec.problem
        if not isinstance(problem, Scenario):
            raise ConfigError(f"{file}: kind {problem.kind!r} is not a simulation scenario (use `fishocp solve`)")
        if runs is not None and runs < 1:
            raise ProblemError(f"`--runs` must be >= 1 (got {runs})")
        from rich.console import Console
        from rich.progress import Progress

        with Progress(console=Console(stderr=True), transient=True, disable=as_json) as bar:
            task = bar.add_task("simulating", total=None)

            def progress(done: int, total: int) -> None:
                bar.update(task, completed=done, total=total)

            solution = problem.simulate(runs=runs, progress=progress)
        report = {"file": str(file), "title": spec.title, **solution.to_dict()}
    notes = []
    if plot is not None:
        if getattr(solution, "plotter", None) is None:
            notes.append(no_figure(plot, f"{plot}: the result has no traces to draw (status {solution.status.value})"))
        else:
            notes.append(write_figure(plot, solution.plot))
    if save is not None:
        note = OutputNote("solution", save)
        try:
            solution.save(save)
            note.written = True
        except Exception as exc:  # noqa: BLE001 - the report is still printed
            note.reason, note.failed = f"{save}: {exc}", True
        notes.append(note)
    if notes:
        report["outputs"] = {n.what: n.to_dict() for n in notes}
    with guard(as_json):
        if as_json:
            emit_json(report)
        else:
            _print_results(report)
    for note in notes:
        if not note.written:
            warn(note.line())
    if any(n.failed for n in notes):
        raise typer.Exit(EXIT_BAD_INPUT)
    raise typer.Exit(EXIT_OK if solution.ok else EXIT_FAILED)


def _print_results(report: dict[str, Any]) -> None:
    import sys

    results = report.get("results", [])
    units = report.get("result_units") or {}
    columns: list[str] = []
    for row in results:  # union of the scalar keys, in order of appearance
        columns += [k for k, v in row.items() if k not in columns and not isinstance(v, (dict, list))]
    if report.get("columns"):  # the result's own layout; a list-valued key is one column per element
        wanted, columns = report["columns"], []
        for c in wanted:
            size = max((len(r[c]) for r in results if isinstance(r.get(c), list)), default=0)
            columns += [f"{c}[{i + 1}]" for i in range(size)] if size else [c]

    def value(row: dict[str, Any], c: str) -> Any:
        name, _, index = c.partition("[")
        if index and isinstance(row.get(name), list):
            i = int(index[:-1]) - 1
            return row[name][i] if i < len(row[name]) else None
        return row.get(c)

    headers = [f"{c} [{units[c.partition('[')[0]]}]" if units.get(c.partition("[")[0]) else c for c in columns]
    right = [not isinstance(next((value(row, c) for row in results if value(row, c) is not None), ""), str)
             for c in columns]
    rows = [[cell(value(row, c)) for c in columns] for row in results]
    print_table(report.get("title") or str(report.get("kind", "")), headers, rows, right)
    lines = [f"status: {report['status']}  runs per entry: {report.get('runs')}  wall time [s]: {report['wall_time']:.2f}"]
    if report.get("message"):
        lines.append(report["message"])
    for line in lines:
        sys.stdout.write(str(line).replace("\n", "; ") + "\n")
    sys.stdout.flush()
