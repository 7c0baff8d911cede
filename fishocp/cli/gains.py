"""``fishocp gains FILE``: synthesise or analyse controller gains from a problem file.

Prints a table (default), ``--json`` / ``--format json`` one JSON object, ``--format yaml`` a
YAML document, or ``--format c-header`` a C header for firmware.  Exit codes as ``fishocp
solve``: 0 success, 1 the design failed (or, with ``--require-stable``, a gain set is
unstable), 2 bad input.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from fishocp.io.export_format import ExportFormat

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, fail

__all__ = ["gains", "gains_report"]


def gains_report(path: str | Path, solver: str | None = None) -> tuple[dict[str, Any], Any, list[Any]]:
    """Solve a gain problem file and its ``[[solve.compare]]`` entries.

    Returns
    -------
    report, solution, others
        The JSON-safe report, the primary solution and the comparison solutions.

    Raises
    ------
    ConfigError
        Not a gain problem (``kind`` other than ``gain_synthesis`` / ``gain_analysis``), bad keys.
    """
    from fishocp.core.errors import ConfigError
    from fishocp.core.serialize import jsonable
    from fishocp.io.problem_files import read_problem_file
    from fishocp.problems.gains import GainAnalysis, GainSynthesis

    spec = read_problem_file(path)
    problem = spec.problem
    if not isinstance(problem, (GainSynthesis, GainAnalysis)):
        raise ConfigError(f"{path}: kind {problem.kind!r} is not a gain problem; use `fishocp solve`")
    primary = problem.solve(solver or spec.solver, **(spec.options if solver is None else {}))
    report: dict[str, Any] = {"file": str(path), "title": spec.title, "source": spec.source, **primary.to_dict()}
    if primary.status.has_solution:
        report["residuals"] = primary.residuals().to_dict()
    others = []
    entries = []
    for item in spec.compare:
        other = problem.derived(item.problem).solve(item.solver, **item.options)
        others.append(other)
        entries.append({"problem": item.problem, **other.to_dict()})
    report["compare"] = entries
    return jsonable(report), primary, others


def _fmt_matrix(value: Any) -> str:
    if value is None:
        return "-"
    rows = ["[" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in value]
    return rows[0] if len(rows) == 1 else "[" + ", ".join(rows) + "]"


def _fmt_poles(value: Any) -> str:
    if value is None:
        return "-"
    return ", ".join(f"{re_:.5g}" if im == 0 else f"{re_:.5g}{im:+.3g}j" for re_, im in value)


def _fmt_rank(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value['rank']}/{value['size']} (cond {value['condition']:.3g})"


def _num(value: Any, fmt: str = ".6g") -> str:
    if value is None:
        return "-"
    return format(value, fmt) if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def _print_gain_table(title: str, sets: list[dict[str, Any]], console: Console) -> None:
    table = Table(title=title, title_justify="left")
    table.add_column("quantity")
    for s in sets:
        table.add_column(escape(s.get("name") or "gains"), justify="right")
    rows = [
        ("convention", lambda s: s["convention"]),
        ("K", lambda s: _fmt_matrix(s["K"])),
        ("L", lambda s: _fmt_matrix(s["L"])),
        ("H", lambda s: _fmt_matrix(s["H"])),
        ("Kd", lambda s: _fmt_matrix(s["Kd"])),
        ("closed-loop poles", lambda s: _fmt_poles(s["closed_loop_poles"])),
        ("observer poles", lambda s: _fmt_poles(s["observer_poles"])),
        ("spectral radius", lambda s: _num(s["spectral_radius"])),
        ("stability margin", lambda s: _num(s["stability_margin"])),
        ("stable", lambda s: "[green]yes[/]" if s["stable"] else "[bold red]NO[/]"),
        ("ε (Eq. 4.13)", lambda s: _num(s["sigma_bound"])),
        ("P method", lambda s: "-" if s["lyapunov"] is None else s["lyapunov"]["method"]),
        ("ctrb rank", lambda s: _fmt_rank(s["controllability"])),
        ("obsv rank", lambda s: _fmt_rank(s["observability"])),
        ("ctrb rank (A', B')", lambda s: _fmt_rank(s["augmented_controllability"])),
        ("design", lambda s: s["feedback_method"] + (f" / {s['observer_method']}" if s["observer_method"] else "")),
    ]
    for label, get in rows:
        cells = [get(s) for s in sets]
        if label == "ctrb rank (A', B')" and all(c == "-" for c in cells):
            continue
        table.add_row(escape(label), *[c if label == "stable" else escape(c) for c in cells])
    console.print(table)


def _print_report(report: dict[str, Any], console: Console) -> None:
    title = report.get("title") or report["kind"]
    sets = report["gain_sets"] if "gain_sets" in report else [report]
    _print_gain_table(title, sets, console)
    residuals = report.get("residuals") or {}
    flat = residuals if "gain_sets" not in report else {f"{k}.{n}": v for k, r in residuals.items() for n, v in r.items()}
    if flat:
        console.print("residuals: " + ", ".join(f"{k} {v:.2e}" for k, v in flat.items()), markup=False)
    for s in sets:
        for line in s.get("warnings", []):
            console.print(f"[bold red]warning:[/] {escape(line)}")
    for entry in report.get("compare", []):
        console.print(f"compare {entry.get('problem', 'self')} / {entry['solver']}: {entry['status']}, "
                      f"ε = {_num(entry.get('sigma_bound'))}", markup=False)
    console.print(f"solver {report['solver']}: {report['status']} — {report['message']}", markup=False, highlight=False)


@app.command()
def gains(
    file: Annotated[Path, typer.Argument(help="Gain problem file (TOML), e.g. problems/gains_osfc_seed.toml")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object (same as --format json)")] = False,
    fmt: Annotated[ExportFormat, typer.Option("--format", help="Output format")] = ExportFormat.TABLE,
    output: Annotated[Path | None, typer.Option("--output", "-o", help="Write the export to this file instead of stdout")] = None,
    solver: Annotated[str | None, typer.Option(help="Backend: control (default) or sdp (P maximising ε; needs the sdp extra: cvxpy, clarabel)")] = None,
    require_stable: Annotated[bool, typer.Option("--require-stable", help="Exit 1 when a gain set is not stable")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the pole maps and step responses to this file (.png, .pdf, .svg)")] = None,
) -> None:
    """Synthesise or analyse controller gains (Sec. 4.1-4.2.1) and export them."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, NoSolution, ProblemError
    from fishocp.io.gains_export import export
    from fishocp.problems.gains import GainAnalysisSolution, GainSolution

    if as_json:
        fmt = ExportFormat.JSON
    json_errors = fmt is ExportFormat.JSON
    try:
        report, solution, others = gains_report(file, solver)
    except (ConfigError, ProblemError, BackendUnavailable) as exc:
        fail(exc, json_errors, EXIT_BAD_INPUT)
        return
    failed = not solution.status.has_solution or any(not o.status.has_solution for o in others)
    if fmt is ExportFormat.TABLE:
        console = Console()
        _print_report(report, console if console.is_terminal else Console(width=140))
    else:
        try:
            prefix = file.stem if isinstance(solution, GainAnalysisSolution) else ""
            text = export(solution, report, fmt, title=str(file), prefix=prefix)
        except NoSolution as exc:  # a failed design has nothing to export
            fail(exc, json_errors, EXIT_FAILED)
            return
        if output is None:
            print(text, end="" if text.endswith("\n") else "\n")
        else:
            output.write_text(text if text.endswith("\n") else text + "\n")
    if plot is not None:
        _write_plot(solution, plot)
    unstable = isinstance(solution, (GainSolution, GainAnalysisSolution)) and not solution.stable
    if failed or (require_stable and unstable):
        if require_stable and unstable and fmt is not ExportFormat.JSON:
            Console(stderr=True).print("[red]error[/]: a gain set is not stable (--require-stable)", highlight=False)
        raise typer.Exit(EXIT_FAILED)
    raise typer.Exit(EXIT_OK)


def _write_plot(solution: Any, path: Path) -> None:
    """Save ``solution.plot()`` (pole maps and step responses) at ``path``; say on stderr when there is none."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from fishocp.core.errors import NoSolution

    try:
        drawn = solution.plot()
    except NoSolution as exc:
        Console(stderr=True).print(f"no figure written: {escape(str(exc))}", highlight=False)
        return
    first = np.atleast_1d(np.asarray(drawn, dtype=object)).ravel()[0]
    figure = first.figure
    figure.savefig(path, dpi=120)
    plt.close(figure)
