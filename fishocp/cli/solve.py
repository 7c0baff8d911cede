"""``fishocp solve FILE``: solve a problem file and compare the solvers it names.

``fishocp solve FILE`` solves a problem file, runs the comparisons its
``[solve]`` table names and prints a table (``--json``: exactly one JSON object
on stdout).  Exit codes: 0 success, 1 a solver did not reach a usable solution,
2 bad input (file, schema, values, unknown solver).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, fail

__all__ = ["solve", "solve_file"]


def solve_file(path: str | Path, solver: str | None = None) -> tuple[dict[str, Any], list[Any]]:
    """Solve a problem file and its comparisons.

    Returns
    -------
    report, solutions
        The JSON-safe report (as printed by ``--json``) and the solutions
        (primary first), for plotting.
    """
    from fishocp.core.errors import ConfigError
    from fishocp.core.problem import Scenario
    from fishocp.core.serialize import jsonable
    from fishocp.io.problem_files import read_problem_file
    from fishocp.results.compare import compare
    from fishocp.results.trajectory import TrajectorySolution

    spec = read_problem_file(path)
    problem = spec.problem
    if isinstance(problem, Scenario):
        raise ConfigError(f"{path}: kind {problem.kind!r} is a simulation scenario; run it with `fishocp simulate {path}`")
    primary = problem.solve(solver or spec.solver, **(spec.options if solver is None else {}))
    report: dict[str, Any] = {"file": str(path), "title": spec.title, **primary.to_dict()}
    residuals = _residuals(primary)
    if residuals is not None:
        report["residuals"] = residuals
    report.update(problem.report(primary))
    solutions = [primary]
    entries = []
    for item in spec.compare:
        other_problem = problem.derived(item.problem)
        other = other_problem.solve(item.solver, **item.options)
        solutions.append(other)
        entry = {"problem": item.problem, **other.to_dict()}
        entry.update(problem.report(other))
        if (isinstance(primary, TrajectorySolution) and isinstance(other, TrajectorySolution)
                and primary.status.has_solution and other.status.has_solution):
            entry["comparison"] = compare(primary, other).to_dict()
        entries.append(entry)
    report["compare"] = entries
    return jsonable(report), solutions


def _residuals(solution: Any) -> dict[str, Any] | None:
    if not solution.status.has_solution or not hasattr(solution, "residuals"):
        return None
    return solution.residuals().to_dict()


def _print_table(report: dict[str, Any], console: Console) -> None:
    if "final_time" not in report:
        _print_scalars(report, console)
        return
    title = report.get("title") or report["kind"]
    table = Table(title=title, title_justify="left")
    for column in ("problem", "solver", "status", "T [s]", "structure", "wall [s]", "ΔT/T", "u/umax", "ż/x2max"):
        table.add_column(escape(column), justify="left" if column in ("problem", "solver", "status", "structure") else "right")
    rows = [{"problem": "self", **report}] + list(report["compare"])
    for entry in rows:
        feas = entry.get("feasibility", {})
        comp = entry.get("comparison", {})
        table.add_row(
            entry.get("problem", "self"), entry["solver"],
            f"[green]{entry['status']}[/]" if entry["ok"] else f"[red]{entry['status']}[/]",
            _num(entry.get("final_time"), ".4f"), entry.get("structure") or "-", _num(entry.get("wall_time"), ".3f"),
            _num(comp.get("relative_final_time_difference"), "+.1e"),
            _num(feas.get("peak_input_ratio"), ".3f"), _num(feas.get("peak_velocity_ratio"), ".3f"),
        )
    console.print(table)
    if "feasibility" in report:
        console.print("ΔT/T: final time relative to the first row; u/umax, ż/x2max: peaks the nonlinear BCD needs", markup=False)
    if report.get("switch_times") is not None:
        console.print("switch times [s]: " + ", ".join(f"{t:.6f}" for t in report["switch_times"]), markup=False)
    if "residuals" in report:
        r = report["residuals"]
        console.print("residuals: " + ", ".join(f"{k} {v:.2e}" for k, v in r.items()), markup=False)
    if report.get("message"):
        console.print(f"solver message: {report['message']}", markup=False)
    feas = report.get("feasibility")
    if feas is not None:
        console.print(f"limits: |u| <= {feas['input_limit_ratio']:g} u_max, |ż| <= {feas['velocity_limit_ratio']:g} x2max "
                      "(peaks above them are unsafe on the nonlinear BCD)", markup=False)


def _print_scalars(report: dict[str, Any], console: Console) -> None:
    """Generic table for solutions that are not trajectories: every scalar entry of the report."""
    table = Table(title=report.get("title") or report["kind"], title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in report.items():
        if key in ("title", "compare", "stats") or isinstance(value, (dict, list)):
            continue
        table.add_row(escape(key), escape(format(value, ".6g") if isinstance(value, float) else str(value)))
    console.print(table)
    for entry in report.get("compare", []):
        console.print(f"compare: {entry.get('problem', 'self')} / {entry['solver']}: {entry['status']}", markup=False)


def _num(value: Any, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


@app.command()
def solve(
    file: Annotated[Path, typer.Argument(help="Problem file (TOML), e.g. problems/bcd_dive_5m_to_6m.toml")],
    solver: Annotated[str | None, typer.Option(help="Backend name or solver profile (solvers/NAME.toml); overrides the file")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object instead of the table")] = False,
    plot: Annotated[Path | None, typer.Option(help="Write a figure of the solutions to this PNG")] = None,
) -> None:
    """Solve a problem file and compare the solvers it names."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, ProblemError

    try:
        report, solutions = solve_file(file, solver)
    except (ConfigError, ProblemError, BackendUnavailable) as exc:
        fail(exc, as_json, EXIT_BAD_INPUT)
        return
    if plot is not None:
        _write_plot(solutions, report, plot)
    if as_json:
        print(json.dumps(report))
    else:
        console = Console()
        _print_table(report, console if console.is_terminal else Console(width=120))
    failed = [s for s in solutions if not s.status.has_solution]
    raise typer.Exit(EXIT_FAILED if failed else EXIT_OK)


def _write_plot(solutions: list[Any], report: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from fishocp.plot.trajectory import plot_kinematics

    names = ["self"] + [e.get("problem", "self") for e in report["compare"]]
    pairs = [(s, n) for s, n in zip(solutions, names) if s.status.has_solution]
    if not pairs or not hasattr(pairs[0][0], "kinematics"):
        if hasattr(solutions[0], "plot") and solutions[0].status.has_solution:
            ax = solutions[0].plot()
            fig = np.atleast_1d(ax).ravel()[0].figure
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return
    usable = [s for s, _ in pairs]
    labels = [f"{n} / {s.solver}" for s, n in pairs]
    bound = getattr(solutions[0].problem, "velocity_bound", getattr(solutions[0].problem, "velocity_max", None))
    ax = plot_kinematics(usable, labels, velocity_bound=bound, title=report.get("title", ""))
    ax[0].figure.savefig(path, dpi=120)
    plt.close(ax[0].figure)
