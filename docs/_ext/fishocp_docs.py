"""Sphinx helpers of the fishocp docs: the gallery's PNG scraper and the pages generated from the reproduction registry.

* :func:`png_scraper`: the examples write their figures as PNG files into
  ``examples/out/`` and close them; after each example this scraper picks up the PNGs
  it wrote (new or changed since the previous look) and puts them on the example's page.
* On ``builder-inited`` the reproduction and discrepancy tables are written from
  :data:`fishocp.reproduce.ITEMS` into ``docs/_generated/`` (the pages include them), so
  the docs, ``fishocp reproduce`` and the tests read the same list.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "examples" / "out"
GENERATED = Path(__file__).resolve().parents[1] / "_generated"

_seen: dict[Path, int] = {}


def _snapshot() -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in sorted(OUT.glob("*.png"))} if OUT.is_dir() else {}


def png_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """Copy the PNGs an example wrote into ``examples/out`` to the gallery and return their reST."""
    from sphinx_gallery.scrapers import figure_rst

    now = _snapshot()
    written = [p for p, mtime in now.items() if _seen.get(p) != mtime]
    _seen.update(now)
    images = []
    for path, target in zip(written, block_vars["image_path_iterator"]):
        shutil.copyfile(path, target)
        images.append(target)
    return figure_rst(images, gallery_conf["src_dir"])


def _esc(text: str) -> str:
    """Registry prose as reST text: ``|``, ``*``, ``_`` and backquotes are literal characters, not markup."""
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("`", "\\`").replace("_", "\\_")


def _cell(value: Any) -> str:
    from fishocp.reproduce.report import format_value

    return _esc(format_value(value))


_PIPE = re.compile(r"(``.*?``|`[^`]*`)|(?<!\\)\|")


def escape_pipes(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """Docstrings write norms as ``|x|``; outside literals that is reST substitution syntax, so escape it."""
    for i, line in enumerate(lines):
        if "|" in line and not line.lstrip().startswith(("|", "+")):
            lines[i] = _PIPE.sub(lambda m: m.group(1) or "\\|", line)


def _table(header: list[str], rows: list[list[str]], widths: str | None = None) -> list[str]:
    out = [".. list-table::", "   :header-rows: 1", "   :class: fishocp-table"]
    if widths:
        out.append(f"   :widths: {widths}")
    out.append("")
    for row in [header, *rows]:
        out.append(f"   * - {row[0]}")
        out += [f"     - {c}" for c in row[1:]]
    return out + [""]


def _lit(text: str) -> str:
    return f"``{text}``" if text else "-"


def reproduction_rst() -> str:
    """The registry as reST: a summary table and, per item, its quantities, command and explanation."""
    from fishocp.reproduce import ITEMS

    lines = _table(["item", "seed reference", "expected verdict"],
                   [[f":ref:`{it.id} <repro-{it.id}>`", _esc(it.seed_ref), it.expected.value] for it in ITEMS],
                   "30 45 25")
    chapter = None
    for it in ITEMS:
        if it.chapter != chapter:
            chapter = it.chapter
            title = f"Chapter {chapter}"
            lines += [title, "-" * len(title), ""]
        title = f"{it.id}: {_esc(it.title)}"
        lines += [f".. _repro-{it.id}:", "", title, "~" * len(title), "",
                  f"**Seed:** {_esc(it.seed_ref)}.  **Expected verdict:** {it.expected.value}.  "
                  f"**Command:** {_lit(it.command)}.  **Computation:** {_lit(it.source)}.", ""]
        rows = []
        for q in it.quantities:
            unit = f" [{q.unit}]" if q.unit else ""
            rows.append([_esc(f"{q.label}{unit}"), _cell(q.seed), _esc(q.where) or "-",
                         q.check.describe() if q.check else "not compared", _cell(q.expect)])
        lines += _table(["quantity", "seed", "where", "tolerance", "fishocp (pinned)"], rows, "34 12 26 14 14")
        lines += [_esc(it.explanation), ""]
    return "\n".join(lines) + "\n"


def discrepancy_rst() -> str:
    """The registry's items that differ from the seed, with their reasons."""
    from fishocp.reproduce import ITEMS, Verdict

    def numbers(it: Any) -> str:
        pairs = [f"{_esc(q.label)}: {_cell(q.seed)} against {_cell(q.expect)}{' ' + _esc(q.unit) if q.unit else ''}"
                 for q in it.quantities if q.seed is not None and q.expect is not None]
        return "; ".join(pairs) or "-"

    rows = [[f":ref:`{it.id} <repro-{it.id}>`", _esc(it.seed_ref), it.expected.value, numbers(it), _esc(it.explanation)]
            for it in ITEMS if it.expected is not Verdict.REPRODUCED]
    return "\n".join(_table(["item", "seed", "verdict", "seed against fishocp", "reason"], rows,
                            "12 14 10 24 40")) + "\n"


def _check_api(app: Any) -> None:
    """Warn (an error under ``-W``) when ``api.rst`` does not list exactly the names of ``fishocp.__all__``."""
    from sphinx.util import logging

    import fishocp

    text = (Path(app.srcdir) / "api.rst").read_text(encoding="utf-8")
    block = text.split("Top-level names", 1)[1].split("Subpackages", 1)[0]
    listed = re.findall(r"^   ([A-Za-z_][A-Za-z0-9_]*)$", block, flags=re.M)
    public = [n for n in fishocp.__all__ if n != "__version__"]
    if sorted(listed) != sorted(public):
        missing, extra = sorted(set(public) - set(listed)), sorted(set(listed) - set(public))
        logging.getLogger(__name__).warning(
            f"api.rst is out of date with fishocp.__all__: missing {missing}, not public {extra}")


def _generate(app: Any) -> None:
    GENERATED.mkdir(exist_ok=True)
    for name, text in (("reproduction_items.rst", reproduction_rst()), ("discrepancy_items.rst", discrepancy_rst())):
        path = GENERATED / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
    _seen.update(_snapshot())
    _check_api(app)


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", _generate, priority=100)
    app.connect("autodoc-process-docstring", escape_pipes)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
