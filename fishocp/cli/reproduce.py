"""``fishocp reproduce [--out DIR] [--only ID,...] [--quick]``: regenerate the seed's figures and tables in one report.

Runs the items of :data:`fishocp.reproduce.ITEMS` and writes ``DIR/index.html``,
``DIR/report.md``, ``DIR/results.json`` and the figures as PNG into ``DIR/figures``.
Prints one line per item (``--json``: one JSON object).  Exit codes: 0 every item that
ran supports its expected verdict, 1 some item did not (a reproduced number that no
longer reproduces, a pinned value that moved, or a computation that failed), 2 bad
input (an unknown item id, an output directory that cannot be written).
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .app import EXIT_FAILED, EXIT_OK, app, emit_json, guard

__all__ = ["reproduce"]


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option("--out", help="Report directory (index.html, report.md, figures/)")] = Path(
        "reproduction"),
    only: Annotated[list[str] | None, typer.Option(
        "--only", help="Comma-separated item ids (fig_5_12,table_4_1,...); repeatable")] = None,
    quick: Annotated[bool, typer.Option("--quick", help="Short horizons and few Monte Carlo runs")] = False,
    list_items: Annotated[bool, typer.Option("--list", help="List the item ids and exit")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object instead of the lines")] = False,
) -> None:
    """Reproduce the seed's figures and tables and write the report (exit 1 when an item is not as expected)."""
    from fishocp.core.errors import ConfigError
    from fishocp.reproduce import ITEMS, run, select, write

    with guard(as_json):
        ids = [part for entry in (only or []) for part in entry.split(",")] if only else None
        items = select(ITEMS, ids)
        if list_items:
            if as_json:
                emit_json({"items": [{"id": it.id, "title": it.title, "seed_ref": it.seed_ref,
                                      "expected": it.expected.value} for it in items]})
            else:
                for it in items:
                    print(f"{it.id:24s} {it.expected.value:20s} {it.seed_ref}: {it.title}")
            raise typer.Exit(EXIT_OK)
        if out.exists() and not out.is_dir():
            raise ConfigError(f"{out}: exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        from rich.console import Console
        from rich.progress import Progress

        with Progress(console=Console(stderr=True), transient=True, disable=as_json) as bar:
            task = bar.add_task("reproducing", total=len(items))

            def progress(done: int, total: int, item: object) -> None:
                bar.update(task, completed=done, description=getattr(item, "id", "done"))

            report = run(items, quick=quick, out=out, progress=progress)
        paths = write(report, out)
    if as_json:
        emit_json({**report.to_dict(), "report": {k: str(v) for k, v in paths.items()}})
    else:
        for r in report.results:
            verdict = r.verdict.value if r.verdict else r.status
            flag = "" if r.confirmed or r.status == "skipped" else f"  <- expected {r.item.expected.value}"
            if r.status == "error":
                flag = f"  <- error: {r.error}"
            print(f"{r.item.id:24s} {verdict:20s} {r.wall_time:6.1f} s{flag}")
        mode = "quick" if quick else "full"
        print(f"{len(report.results)} items ({mode}) in {report.wall_time:.1f} s; report: {paths['html']}, "
              f"{paths['markdown']}")
    raise typer.Exit(EXIT_OK if report.ok else EXIT_FAILED)
