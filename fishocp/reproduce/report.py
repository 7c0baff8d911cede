"""Write a reproduction run as ``report.md``, ``index.html`` and ``results.json`` beside its ``figures/``.

Per item: the seed's value(s) with their place in the text, fishocp's, the tolerance,
the verdict, the explanation and the command or problem file that produced it; at the
top the mode (``--quick`` or full), the counts per verdict and the total run time.
"""
from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from .runner import ItemResult, RunReport

__all__ = ["write", "format_value", "markdown", "html_page"]


def format_value(value: Any) -> str:
    """A value as the report prints it: 4 significant digits for floats, lists bracketed, ``-`` for none."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def _mark(flag: bool | None) -> str:
    return {True: "yes", False: "no", None: "-"}[flag]


def _verdict(r: ItemResult) -> str:
    if r.status == "error":
        return "error"
    if r.status == "skipped":
        return "not run (full report only)"
    text = r.verdict.value if r.verdict else "-"
    if not r.confirmed:
        text += f" (expected: {r.item.expected.value})"
    return text


def _summary(report: RunReport) -> list[str]:
    counts = report.to_dict()["counts"]
    mode = "quick (short horizons, few Monte Carlo runs)" if report.quick else "full"
    lines = [f"fishocp {report.version}, {mode}, started {report.started}; total run time "
             f"{report.wall_time:.1f} s.",
             "Items: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + "."]
    failures = report.failures()
    if failures:
        lines.append("Not as expected: " + ", ".join(r.item.id for r in failures) + ".")
    else:
        lines.append("Every item that ran supports its expected verdict.")
    return lines


def markdown(report: RunReport) -> str:
    """The report as Markdown."""
    out = ["# fishocp: reproduction of the seed's figures and tables", "", *_summary(report), "",
           "| item | seed reference | verdict | time [s] |", "|---|---|---|---|"]
    for r in report.results:
        out.append(f"| [{r.item.id}](#{r.item.id}) {r.item.title} | {r.item.seed_ref} | {_verdict(r)} | "
                   f"{r.wall_time:.1f} |")
    for r in report.results:
        it = r.item
        out += ["", f"## {it.id}", "", f"**{it.title}** ({it.seed_ref}). Verdict: **{_verdict(r)}**.", "",
                f"Produced by `{it.command}` (computation: `{it.source}`).", ""]
        if r.status == "error":
            out += [f"Error: {r.error}", ""]
        if r.quantities:
            out += ["| quantity | seed | where | fishocp | tolerance | matches | pinned fishocp value |",
                    "|---|---|---|---|---|---|---|"]
            for q in r.quantities:
                qq = q.quantity
                unit = f" [{qq.unit}]" if qq.unit else ""
                out.append(f"| {qq.label}{unit} | {format_value(qq.seed)} | {qq.where or '-'} | "
                           f"{format_value(q.value)} | {qq.check.describe() if qq.check else 'not compared'} | "
                           f"{_mark(q.matches_seed)} | {format_value(qq.expect)} ({_mark(q.holds_pin)}) |")
            out.append("")
        out += [it.explanation, ""]
        out += [f"* {n}" for n in r.notes]
        out += [f"![{it.id}]({f})" for f in r.figures]
    return "\n".join(out).rstrip() + "\n"


_CSS = """body{font-family:system-ui,sans-serif;max-width:72rem;margin:2rem auto;padding:0 1rem;color:#222}
table{border-collapse:collapse;margin:.5rem 0}td,th{border:1px solid #ccc;padding:.2rem .5rem;text-align:left}
th{background:#f4f4f4}.reproduced{color:#106b21}.explained{color:#8a5a00}.open,.error{color:#a01010}
img{max-width:100%;border:1px solid #ddd;margin:.3rem 0}code{background:#f4f4f4;padding:0 .2rem}"""


def _css_class(r: ItemResult) -> str:
    if r.status == "error" or not r.confirmed:
        return "error"
    return {"reproduced": "reproduced", "differs, explained": "explained"}.get(r.verdict.value if r.verdict else "",
                                                                                 "open")


def html_page(report: RunReport) -> str:
    """The report as one self-contained HTML page (figures linked from ``figures/``)."""
    e = html.escape
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<title>fishocp: reproduction of the seed</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>fishocp: reproduction of the seed's figures and tables</h1>"]
    parts += [f"<p>{e(line)}</p>" for line in _summary(report)]
    parts.append("<table><tr><th>item</th><th>seed reference</th><th>verdict</th><th>time [s]</th></tr>")
    for r in report.results:
        parts.append(f"<tr><td><a href='#{e(r.item.id)}'>{e(r.item.id)}</a> {e(r.item.title)}</td>"
                     f"<td>{e(r.item.seed_ref)}</td><td class='{_css_class(r)}'>{e(_verdict(r))}</td>"
                     f"<td>{r.wall_time:.1f}</td></tr>")
    parts.append("</table>")
    for r in report.results:
        it = r.item
        parts += [f"<h2 id='{e(it.id)}'>{e(it.id)}: {e(it.title)}</h2>",
                  f"<p>{e(it.seed_ref)}. Verdict: <b class='{_css_class(r)}'>{e(_verdict(r))}</b>.</p>",
                  f"<p>Produced by <code>{e(it.command)}</code> (computation: <code>{e(it.source)}</code>).</p>"]
        if r.status == "error":
            parts.append(f"<p class='error'>Error: {e(r.error)}</p>")
        if r.quantities:
            parts.append("<table><tr><th>quantity</th><th>seed</th><th>where</th><th>fishocp</th><th>tolerance</th>"
                         "<th>matches</th><th>pinned fishocp value</th></tr>")
            for q in r.quantities:
                qq = q.quantity
                unit = f" [{qq.unit}]" if qq.unit else ""
                parts.append(f"<tr><td>{e(qq.label + unit)}</td><td>{e(format_value(qq.seed))}</td>"
                             f"<td>{e(qq.where or '-')}</td><td>{e(format_value(q.value))}</td>"
                             f"<td>{e(qq.check.describe() if qq.check else 'not compared')}</td>"
                             f"<td>{_mark(q.matches_seed)}</td>"
                             f"<td>{e(format_value(qq.expect))} ({_mark(q.holds_pin)})</td></tr>")
            parts.append("</table>")
        parts.append(f"<p>{e(it.explanation)}</p>")
        if r.notes:
            parts.append("<ul>" + "".join(f"<li>{e(n)}</li>" for n in r.notes) + "</ul>")
        parts += [f"<img src='{e(f)}' alt='{e(it.id)}'>" for f in r.figures]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write(report: RunReport, out: str | Path) -> dict[str, Path]:
    """Write ``report.md``, ``index.html`` and ``results.json`` into ``out`` (created); returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"markdown": out / "report.md", "html": out / "index.html", "json": out / "results.json"}
    paths["markdown"].write_text(markdown(report), encoding="utf-8")
    paths["html"].write_text(html_page(report), encoding="utf-8")
    paths["json"].write_text(json.dumps(report.to_dict(), indent=1, default=str) + "\n", encoding="utf-8")
    return paths
