"""``fishocp sweep FILE --out DIR``: a parameter sweep / Monte Carlo study of any problem file, on Dask, into Parquet.

The keys and values come from the file's ``[sweep]`` table (:mod:`fishocp.sweep.files`) and/or
``--set KEY=V1,V2,...`` options (which replace the file's keys).  Rows go to
``DIR/rows/part-*.parquet`` as tasks finish; running the same command again resumes.  A progress
bar (rate, ETA) runs on stderr; at the end a table per point (mean, std, quantiles of
``--metric``), or with ``--json`` exactly one JSON object.

Exit codes: 0 every row succeeded, 1 some rows have a failing status or some tasks could not
run (their rows are missing; re-running retries them), 2 bad input (file, key, value, option,
unreachable scheduler), refused before anything runs.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, fail

__all__ = ["sweep"]


def _progress_bar(disabled: bool, unit: str) -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    class Rate(TextColumn):
        def __init__(self) -> None:
            super().__init__("")

        def render(self, task: Any) -> Any:
            from rich.text import Text

            speed = task.finished_speed or task.speed
            return Text(f"{speed:,.1f} {unit}/s" if speed else f"- {unit}/s")

    return Progress(TextColumn("sweeping"), BarColumn(), MofNCompleteColumn(), Rate(), TimeElapsedColumn(),
                    TextColumn("ETA"), TimeRemainingColumn(), console=Console(stderr=True), transient=True,
                    disable=disabled)


@app.command()
def sweep(
    file: Annotated[Path, typer.Argument(help="Problem file (TOML), optionally with a [sweep] table")],
    out: Annotated[Path, typer.Option("--out", help="Output directory (Parquet part files; an existing one resumes)")],
    sets: Annotated[list[str] | None, typer.Option("--set", help="KEY=V1,V2,...: sweep a (dotted) field, e.g. controllers.0.sigma=0.1,0.2; repeatable")] = None,
    zipped: Annotated[bool, typer.Option("--zip", help="Pair the value lists element by element instead of the cartesian product")] = False,
    runs: Annotated[int | None, typer.Option(help="Monte Carlo runs per point (scenarios)")] = None,
    seeds: Annotated[str | None, typer.Option(help="common (same noise at every point) or independent (a derived seed per point)")] = None,
    workers: Annotated[int | None, typer.Option(help="Workers of the embedded Dask cluster (default: the cores available)")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Address of an existing Dask scheduler, tcp://HOST:PORT")] = None,
    chunk: Annotated[int | None, typer.Option(help="Runs per task (steering scenarios; default: a 32nd of all runs, multiple of 500, 1000-5000)")] = None,
    group: Annotated[int | None, typer.Option(help="Points per task of solved problems (warm-started along it; default 10)")] = None,
    no_warm_start: Annotated[bool, typer.Option("--no-warm-start", help="Solve every point cold")] = False,
    solver: Annotated[str | None, typer.Option(help="Backend or solver profile for solved problems (overrides the file)")] = None,
    metric: Annotated[str | None, typer.Option(help="Metric of the summary and the plot (default: by problem kind)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object (the summary) instead of the table")] = False,
    plot: Annotated[Path | None, typer.Option(help="Write a figure of the metric over the swept parameter(s) to this PNG")] = None,
) -> None:
    """Sweep a problem over parameter values (and Monte Carlo runs) on Dask; rows in Parquet."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, ProblemError
    from fishocp.sweep.files import read_sweep_file
    from fishocp.sweep.runner import _default_runs, execute, plan
    from fishocp.sweep.spec import SweepSpec, parse_set

    try:
        f = read_sweep_file(file)
        table = f.sweep
        over = dict(table.get("over", {}))
        if sets:
            over = {}
            for text in sets:
                key, values = parse_set(text)
                if key in over:
                    raise ConfigError(f"sweep key `{key}` is given twice")
                over[key] = values
        spec = SweepSpec(over, mode="zip" if zipped else table.get("mode", "product"),
                         runs=_default_runs(f.problem, runs if runs is not None else table.get("runs")),
                         seeds=seeds or table.get("seeds", "common"))
        sweep_plan = plan(f.problem, spec, solver=solver or f.solver, options=f.options if solver is None else {},
                          chunk=chunk or table.get("chunk"), group=group or table.get("group"),
                          warm_start=False if no_warm_start else table.get("warm_start", True),
                          metric=metric or table.get("metric"), source=str(file))
        if workers is not None and workers < 1:
            raise ConfigError(f"`--workers` must be >= 1 (got {workers})")
        with _progress_bar(as_json, sweep_plan.unit_name) as bar:
            task = bar.add_task("sweep", total=sweep_plan.total_units)

            def progress(done: int, total: int) -> None:
                bar.update(task, completed=done, total=total)

            result = execute(sweep_plan, out, workers=workers, scheduler=scheduler, progress=progress)
    except (ConfigError, ProblemError, BackendUnavailable) as exc:
        fail(exc, as_json, EXIT_BAD_INPUT)
        return
    report = _report(result, f.title, metric or table.get("metric"), plot, as_json)
    if as_json:
        print(json.dumps(report))
    else:
        console = Console()
        _print(report, console if console.is_terminal else Console(width=160))
    from fishocp.sweep.summary import good_status

    failed_rows = sum(v for k, v in report["status"].items() if not good_status(k))
    raise typer.Exit(EXIT_FAILED if failed_rows or result.failed else EXIT_OK)


def _report(result: Any, title: str, metric: str | None, plot: Path | None, as_json: bool) -> dict[str, Any]:
    from fishocp.core.errors import ConfigError
    from fishocp.core.serialize import jsonable
    from fishocp.sweep.store import read_rows
    from fishocp.sweep.summary import default_metric, plot_summary, status_counts, summarise

    start = time.perf_counter()
    frame = read_rows(result.out)
    keys = list(result.plan.spec.keys)
    chosen = metric or (default_metric(frame, keys) if len(frame) else "wall_time")
    try:
        records = summarise(frame, keys, chosen) if len(frame) else []
    except ConfigError as exc:
        records, chosen = [], f"{chosen} ({exc})"
    report: dict[str, Any] = {
        "kind": result.plan.manifest["kind"], "file": result.plan.manifest["file"], "title": title,
        "out": str(result.out), "keys": keys, "mode": result.plan.spec.mode.value, "runs": result.plan.spec.runs,
        "points": len(result.plan.points), "rows": int(len(frame)), "tasks": len(result.plan.tasks),
        "tasks_run": result.tasks_run, "tasks_skipped": result.tasks_skipped, "tasks_failed": result.failed,
        "status": status_counts(frame) if len(frame) else {}, "metric": chosen, "summary": records,
        "wall_time": result.wall_time, "fishocp_version": result.plan.job.version,
    }
    if "warm_start" in frame.columns:
        report["warm_start"] = {str(k): int(v) for k, v in frame["warm_start"].value_counts().items()}
    if plot is not None and records:
        plot_summary(records, keys, chosen, plot, title=title)
        report["plot"] = str(plot)
    report["summary_time"] = time.perf_counter() - start
    report = jsonable(report)
    (result.out / "summary.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    return format(value, ".4g") if isinstance(value, float) else str(value)


def _print(report: dict[str, Any], console: Console) -> None:
    records = report["summary"]
    table = Table(title=f"{report.get('title') or report['kind']}: {report['metric']}", title_justify="left")
    columns = list(records[0]) if records else []
    for c in columns:
        table.add_column(escape(c), justify="left" if c in ("controller", "channel") else "right")
    for rec in records[:200]:
        table.add_row(*(escape(_cell(rec.get(c))) for c in columns))
    console.print(table)
    if len(records) > 200:
        console.print(f"... {len(records) - 200} more points in {report['out']}/summary.json", markup=False)
    status = ", ".join(f"{k} {v}" for k, v in report["status"].items())
    console.print(f"rows {report['rows']} ({status}); points {report['points']}; tasks {report['tasks']} "
                  f"(run {report['tasks_run']}, already done {report['tasks_skipped']}, could not run "
                  f"{len(report['tasks_failed'])}); wall time {report['wall_time']:.2f} s; rows in {report['out']}",
                  markup=False, highlight=False)
    for key, message in list(report["tasks_failed"].items())[:5]:
        console.print(f"task {key} could not run: {message}", markup=False, highlight=False)
