"""``fishocp solve FILE``: solve a problem file and compare the solvers it names.

``fishocp solve FILE`` solves a problem file, runs the comparisons its
``[solve]`` table names and prints a table (``--json``: exactly one JSON object
on stdout).  Exit codes: 0 success, 1 a solver did not reach a usable solution,
2 bad input (file, schema, values, unknown solver).
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, emit_json, guard, warn
from .table import print_table

__all__ = ["solve", "solve_file"]


def solve_file(path: str | Path, solver: str | None = None, *, duals: bool = False) -> tuple[dict[str, Any], list[Any]]:
    """Solve a problem file and its comparisons.

    ``duals=False`` leaves the solvers' multipliers out of the report (they are kept
    in the solutions and in :meth:`~fishocp.core.solution.Solution.save`).

    Returns
    -------
    report, solutions
        The JSON-safe report (as printed by ``--json``) and the solutions
        (primary first), for plotting.
    """
    from fishocp.core.errors import ConfigError
    from fishocp.core.problem import Scenario
    from fishocp.core.serialize import jsonable
    from fishocp.core.solution import strip_duals
    from fishocp.io.problem_files import read_problem_file
    from fishocp.results.compare import compare
    from fishocp.results.trajectory import TrajectorySolution

    spec = read_problem_file(path)
    problem = spec.problem
    if isinstance(problem, Scenario):
        raise ConfigError(f"{path}: kind {problem.kind!r} is a simulation scenario; run it with `fishocp simulate {path}`")
    primary = solve_in_file(f"{path} [solve]", problem, solver or spec.solver, spec.options if solver is None else {})
    report: dict[str, Any] = {"file": str(path), "title": spec.title, **primary.to_dict()}
    residuals = _residuals(primary)
    if residuals is not None:
        report["residuals"] = residuals
    report.update(problem.report(primary))
    solutions = [primary]
    entries = []
    for i, item in enumerate(spec.compare):
        other_problem = problem.derived(item.problem)
        other = solve_in_file(f"{path} [[solve.compare]] #{i + 1}", other_problem, item.solver, item.options)
        solutions.append(other)
        entry = {"problem": item.problem, **other.to_dict()}
        entry.update(problem.report(other))
        if (isinstance(primary, TrajectorySolution) and isinstance(other, TrajectorySolution)
                and primary.status.has_solution and other.status.has_solution):
            entry["comparison"] = compare(primary, other).to_dict()
        entries.append(entry)
    report["compare"] = entries
    report = jsonable(report)
    if not duals:
        report = strip_duals(report)
    return report, solutions


def solve_in_file(where: str, problem: Any, solver: Any, options: Any) -> Any:
    """``problem.solve(solver, **options)``; a bad solver or option names the file and table it came from."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, ProblemError

    try:
        return problem.solve(solver, **options)
    except (ConfigError, ProblemError, BackendUnavailable) as exc:
        text = str(exc)
        if where.split(" ")[0] in text:
            raise
        try:
            new = type(exc)(f"{where}: {text}")
        except TypeError:  # an error class with another signature
            raise exc from None
        raise new from exc


def _residuals(solution: Any) -> dict[str, Any] | None:
    if not solution.status.has_solution or not hasattr(solution, "residuals"):
        return None
    return solution.residuals().to_dict()


def _status_cell(entry: dict[str, Any]) -> str:
    return entry["status"] if entry.get("ok") else f"{entry['status']} (!)"


def _print_table(report: dict[str, Any]) -> None:
    if report.get("kind") == "least_squares":
        from .lsq_table import print_least_squares

        print_least_squares(report)
        return
    if "final_time" not in report:
        _print_scalars(report)
        return
    title = report.get("title") or report["kind"]
    headers = ("problem", "solver", "status", "T [s]", "structure", "wall [s]", "ΔT/T [-]", "u/umax [-]",
               "ż/x2max [-]")
    rows = []
    for entry in [{"problem": "self", **report}] + list(report["compare"]):
        feas = entry.get("feasibility", {})
        comp = entry.get("comparison", {})
        rows.append((
            entry.get("problem", "self"), entry["solver"], _status_cell(entry),
            _num(entry.get("final_time"), ".4f"), entry.get("structure") or "-", _num(entry.get("wall_time"), ".3f"),
            _num(comp.get("relative_final_time_difference"), "+.1e"),
            _num(feas.get("peak_input_ratio"), ".3f"), _num(feas.get("peak_velocity_ratio"), ".3f"),
        ))
    print_table(title, headers, rows, [h not in ("problem", "solver", "status", "structure") for h in headers])
    lines = []
    if "feasibility" in report:
        lines.append("ΔT/T: final time relative to the first row; u/umax, ż/x2max: peaks the nonlinear BCD needs")
    if report.get("switch_times") is not None:
        lines.append("switch times [s]: " + ", ".join(f"{t:.6f}" for t in report["switch_times"]))
    if "residuals" in report:
        r = report["residuals"]
        lines.append("residuals: " + ", ".join(f"{k} {_num(v, '.2e')}" for k, v in r.items()))
    if report.get("message"):
        lines.append(f"solver message: {report['message']}")
    feas = report.get("feasibility")
    if feas is not None:
        lines.append(f"limits: |u| <= {feas['input_limit_ratio']:g} u_max, |ż| <= {feas['velocity_limit_ratio']:g} x2max "
                     "(peaks above them are unsafe on the nonlinear BCD)")
    for entry in report["compare"]:
        if not entry.get("ok"):
            lines.append(f"compare {entry.get('problem', 'self')} / {entry['solver']}: {entry['status']}: "
                         f"{entry.get('message', '')}")
    _print_lines(lines)


def _print_lines(lines: list[str]) -> None:
    import sys

    for line in lines:
        sys.stdout.write(line.replace("\n", "; ") + "\n")
    sys.stdout.flush()


def _scalar_text(value: Any) -> str:
    if isinstance(value, float):
        return format(value, ".6g")
    return str(value)


def _print_scalars(report: dict[str, Any]) -> None:
    """Generic table for solutions that are not trajectories: every scalar entry of the report."""
    units = report.get("units") or {}
    rows = []
    for key, value in report.items():
        if key in ("title", "compare", "stats", "units") or isinstance(value, (dict, list)):
            continue
        label = f"{key} [{units[key]}]" if units.get(key) else key
        rows.append((label, "-" if value is None else _scalar_text(value)))
    print_table(report.get("title") or str(report.get("kind", "")), ("quantity", "value"), rows, (False, False))
    _print_lines([f"compare: {entry.get('problem', 'self')} / {entry['solver']}: {entry['status']}"
                  for entry in report.get("compare", [])])


def _num(value: Any, fmt: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):  # "inf" from the JSON-safe report
        return value
    return format(value, fmt)


@app.command()
def solve(
    file: Annotated[Path, typer.Argument(help="Problem file (TOML), e.g. problems/bcd_dive_5m_to_6m.toml")],
    solver: Annotated[str | None, typer.Option(help="Backend name or solver profile (solvers/NAME.toml); overrides the file")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object instead of the table")] = False,
    plot: Annotated[Path | None, typer.Option(help="Write a figure of the solutions to this file (.png, .pdf, .svg, ...)")] = None,
    trajectory: Annotated[Path | None, typer.Option(help="Write the primary solution's trajectory (.csv, .npz, .parquet)")] = None,
    save: Annotated[Path | None, typer.Option(help="Save the primary solution (.npz; fishocp.load_solution reads it)")] = None,
    duals: Annotated[bool, typer.Option("--duals", help="Keep the solvers' multipliers in --json")] = False,
) -> None:
    """Solve a problem file and compare the solvers it names."""
    from fishocp.core.solution import SAVE_EXTENSIONS

    from .outputs import check_figure_path, check_trajectory_path

    with guard(as_json):
        from fishocp.core.files import check_output_path

        check_figure_path(plot)
        check_trajectory_path(trajectory)
        if save is not None:
            check_output_path(save, "solution", SAVE_EXTENSIONS)
        report, solutions = solve_file(file, solver, duals=duals)
    notes = _write_outputs(solutions, report, plot, trajectory, save)
    if notes:
        report["outputs"] = {n.what: n.to_dict() for n in notes}
    if as_json:
        emit_json(report)
    else:
        _print_table(report)
    for note in notes:
        if not note.written:
            warn(note.line())
    if any(n.failed for n in notes):
        raise typer.Exit(EXIT_BAD_INPUT)
    raise typer.Exit(EXIT_OK if all(s.ok for s in solutions) else EXIT_FAILED)


def _write_outputs(solutions: list[Any], report: dict[str, Any], plot: Path | None, trajectory: Path | None,
                   save: Path | None) -> list[Any]:
    from .outputs import OutputNote, no_figure, write_figure, write_trajectory

    notes = []
    if plot is not None:
        draw = _drawing(solutions, report)
        if draw is None:
            notes.append(no_figure(plot, f"{plot}: no solution to draw (status {solutions[0].status.value}); "
                                         "an existing file there is left as it was"))
        else:
            notes.append(write_figure(plot, draw))
    if trajectory is not None:
        notes.append(write_trajectory(trajectory, solutions[0]))
    if save is not None:
        note = OutputNote("solution", save)
        try:
            solutions[0].save(save)
            note.written = True
        except Exception as exc:  # noqa: BLE001 - the report is still printed
            note.reason, note.failed = f"{save}: {exc}", True
        notes.append(note)
    return notes


def _drawing(solutions: list[Any], report: dict[str, Any]) -> Any:
    """A function drawing the figure of the solutions, or None when none of them can be drawn."""
    names = ["self"] + [e.get("problem", "self") for e in report["compare"]]
    pairs = [(s, n) for s, n in zip(solutions, names) if s.status.has_solution]
    if pairs and hasattr(pairs[0][0], "kinematics") and getattr(pairs[0][0], "flow", None) is not None:
        def draw() -> Any:
            from fishocp.plot.trajectory import plot_kinematics

            usable = [s for s, _ in pairs]
            labels = [f"{n} / {s.solver}" for s, n in pairs]
            problem = solutions[0].problem
            bound = getattr(problem, "velocity_bound", getattr(problem, "velocity_max", None))
            return plot_kinematics(usable, labels, velocity_bound=bound, title=report.get("title", ""))
        return draw
    primary = solutions[0]
    if hasattr(primary, "plot") and primary.status.has_solution:
        return primary.plot
    return None
