"""``fishocp gains FILE``: synthesise or analyse controller gains from a problem file.

Prints a table (default), ``--json`` / ``--format json`` one JSON object, ``--format yaml`` a
YAML document, or ``--format c-header`` a C header for firmware.  Exit codes as ``fishocp
solve``: 0 success, 1 the design failed (or, with ``--require-stable``, a gain set is
unstable), 2 bad input.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from fishocp.io.export_format import ExportFormat

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, guard, warn
from .table import print_table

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
    from .solve import solve_in_file

    primary = solve_in_file(f"{path} [solve]", problem, solver or spec.solver, spec.options if solver is None else {})
    report: dict[str, Any] = {"file": str(path), "title": spec.title, "source": spec.source, **primary.to_dict()}
    if primary.status.has_solution:
        report["residuals"] = primary.residuals().to_dict()
    others = []
    entries = []
    for i, item in enumerate(spec.compare):
        other = solve_in_file(f"{path} [[solve.compare]] #{i + 1}", problem.derived(item.problem), item.solver,
                              item.options)
        others.append(other)
        entries.append({"problem": item.problem, **other.to_dict()})
    report["compare"] = entries
    return jsonable(report), primary, others


def _number(v: Any, fmt: str) -> str:
    if isinstance(v, str):  # "inf" / "-inf" of the JSON-safe report
        return v
    if v is None:
        return "nan"
    return format(v, fmt)


def _fmt_matrix(value: Any) -> str:
    if value is None:
        return "-"
    rows = ["[" + ", ".join(_number(v, ".6g") for v in row) + "]" for row in value]
    return rows[0] if len(rows) == 1 else "[" + ", ".join(rows) + "]"


def _fmt_poles(value: Any) -> str:
    if value is None:
        return "-"
    out = []
    for re_, im in value:
        if isinstance(im, (int, float)) and im == 0:
            out.append(_number(re_, ".5g"))
        elif isinstance(im, (int, float)) and isinstance(re_, (int, float)):
            out.append(f"{re_:.5g}{im:+.3g}j")
        else:
            out.append(f"{_number(re_, '.5g')}{'+' if not str(im).startswith('-') else ''}{_number(im, '.3g')}j")
    return ", ".join(out)


def _fmt_rank(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value['rank']}/{value['size']} (cond {_number(value['condition'], '.3g')})"


def _num(value: Any, fmt: str = ".6g") -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return format(value, fmt) if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def _print_gain_table(title: str, sets: list[dict[str, Any]]) -> None:
    rows = [
        ("convention", lambda s: s["convention"]),
        ("K", lambda s: _fmt_matrix(s["K"])),
        ("L", lambda s: _fmt_matrix(s["L"])),
        ("H", lambda s: _fmt_matrix(s["H"])),
        ("Kd", lambda s: _fmt_matrix(s["Kd"])),
        ("closed-loop poles", lambda s: _fmt_poles(s["closed_loop_poles"])),
        ("observer poles", lambda s: _fmt_poles(s["observer_poles"])),
        ("spectral radius [-]", lambda s: _num(s["spectral_radius"])),
        ("stability margin [-]", lambda s: _num(s["stability_margin"])),
        ("stable", lambda s: "yes" if s["stable"] else "NO"),
        ("ε (Eq. 4.13) [-]", lambda s: _num(s["sigma_bound"])),
        ("P method", lambda s: "-" if s["lyapunov"] is None else s["lyapunov"]["method"]),
        ("ctrb rank", lambda s: _fmt_rank(s["controllability"])),
        ("obsv rank", lambda s: _fmt_rank(s["observability"])),
        ("ctrb rank (A', B')", lambda s: _fmt_rank(s["augmented_controllability"])),
        ("design", lambda s: s["feedback_method"] + (f" / {s['observer_method']}" if s["observer_method"] else "")),
    ]
    body = []
    for label, get in rows:
        cells = [get(s) for s in sets]
        if label == "ctrb rank (A', B')" and all(c == "-" for c in cells):
            continue
        body.append((label, *cells))
    headers = ("quantity", *[s.get("name") or "gains" for s in sets])
    print_table(title, headers, body, [False] + [True] * len(sets))


def _print_report(report: dict[str, Any]) -> None:
    title = report.get("title") or report["kind"]
    sets = report["gain_sets"] if "gain_sets" in report else [report]
    _print_gain_table(title, sets)
    residuals = report.get("residuals") or {}
    flat = residuals if "gain_sets" not in report else {f"{k}.{n}": v for k, r in residuals.items() for n, v in r.items()}
    lines = []
    if flat:
        lines.append("residuals: " + ", ".join(f"{k} {_number(v, '.2e')}" for k, v in flat.items()))
    for s in sets:
        lines += [f"warning: {line}" for line in s.get("warnings", [])]
    for entry in report.get("compare", []):
        lines.append(f"compare {entry.get('problem', 'self')} / {entry['solver']}: {entry['status']}, "
                     f"ε = {_num(entry.get('sigma_bound'))}")
    lines.append(f"solver {report['solver']}: {report['status']} — {report['message']}")
    for line in lines:
        sys.stdout.write(line.replace("\n", "; ") + "\n")
    sys.stdout.flush()


@app.command()
def gains(
    file: Annotated[Path, typer.Argument(help="Gain problem file (TOML), e.g. problems/gains_osfc_seed.toml")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object (same as --format json)")] = False,
    fmt: Annotated[ExportFormat | None, typer.Option("--format", help="Output format (default: table)")] = None,
    output: Annotated[Path | None, typer.Option("--output", "-o", help="Write the export (json, yaml, c-header) to this file instead of stdout")] = None,
    plot: Annotated[Path | None, typer.Option(help="Write the pole map to this file (.png, .pdf, .svg, ...)")] = None,
    solver: Annotated[str | None, typer.Option(help="Backend: control (default) or sdp (P maximising ε; needs the sdp extra: cvxpy, clarabel)")] = None,
    require_stable: Annotated[bool, typer.Option("--require-stable", help="Exit 1 when a gain set is not stable")] = False,
) -> None:
    """Synthesise or analyse controller gains (Sec. 4.1-4.2.1) and export them."""
    from fishocp.core.errors import ConfigError, NoSolution
    from fishocp.io.gains_export import export
    from fishocp.problems.gains import GainAnalysisSolution, GainSolution

    from .outputs import check_figure_path, no_figure, write_figure, write_text_output

    json_errors = as_json or fmt is ExportFormat.JSON
    with guard(json_errors):
        if as_json and fmt not in (None, ExportFormat.JSON):
            raise ConfigError(f"--json conflicts with --format {fmt.value}: give one of them")
        fmt = ExportFormat.JSON if as_json else (fmt or ExportFormat.TABLE)
        if output is not None and fmt is ExportFormat.TABLE:
            raise ConfigError("--output writes an export: give --format json, yaml or c-header (or --json)")
        if output is not None:
            from fishocp.core.files import check_output_path

            check_output_path(output, "export")
        check_figure_path(plot)
        report, solution, others = gains_report(file, solver)
    failed = not solution.ok or any(not o.ok for o in others)
    notes = []
    code = EXIT_OK
    with guard(json_errors):
        if fmt is ExportFormat.TABLE:
            _print_report(report)
        else:
            try:
                prefix = file.stem if isinstance(solution, GainAnalysisSolution) else ""
                text = export(solution, report, fmt, title=str(file), prefix=prefix)
            except NoSolution as exc:  # a failed design has nothing to export
                from .app import fail

                fail(exc, json_errors, EXIT_FAILED)
                return
            text = text if text.endswith("\n") else text + "\n"
            if output is None:
                sys.stdout.write(text)
                sys.stdout.flush()
            else:
                notes.append(write_text_output(output, text))
        if plot is not None:
            if hasattr(solution, "plot") and getattr(solution, "K", None) is not None:
                notes.append(write_figure(plot, solution.plot))
            elif isinstance(solution, GainAnalysisSolution) and solution.results:
                notes.append(write_figure(plot, lambda: _plot_sets(solution)))
            else:
                notes.append(no_figure(plot, f"{plot}: no gains to draw (status {solution.status.value})"))
    for note in notes:
        if not note.written:
            warn(note.line())
    if any(n.failed for n in notes):
        raise typer.Exit(EXIT_BAD_INPUT)
    unstable = isinstance(solution, (GainSolution, GainAnalysisSolution)) and not solution.stable
    if failed or (require_stable and unstable):
        if require_stable and unstable and fmt is not ExportFormat.JSON:
            warn("error: a gain set is not stable (--require-stable)")
        code = EXIT_FAILED
    raise typer.Exit(code)


def _plot_sets(solution: Any) -> Any:
    """Pole maps of every analysed gain set side by side."""
    import matplotlib.pyplot as plt

    sets = [r for r in solution.results if r.K is not None]
    _, axes = plt.subplots(1, len(sets), figsize=(4.5 * len(sets), 4.5), squeeze=False)
    for r, ax in zip(sets, axes[0]):
        r.plot(ax=ax)
    return axes
