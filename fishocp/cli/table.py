"""Plain-text tables for the command line: every value printed whole, whatever the terminal width.

User text (titles, names, paths) is printed as given: there is no markup to
interpret, so ``[/x]`` in a file name is just text.  Columns are as wide as their
widest cell; a table wider than the terminal is printed transposed (one block of
``column: value`` lines per row) instead of cutting or wrapping values.
"""
from __future__ import annotations

import shutil
import sys
import unicodedata
from collections.abc import Sequence
from typing import Any

__all__ = ["render_table", "print_table", "cell", "display_width"]


def display_width(text: str) -> int:
    """Terminal columns taken by ``text`` (wide East Asian characters count 2, combining marks 0)."""
    width = 0
    for ch in text:
        if unicodedata.combining(ch):
            continue
        width += 2 if unicodedata.east_asian_width(ch) in ("W", "F") else 1
    return width


def _clean(value: Any) -> str:
    """A cell's text on one line (control characters shown escaped)."""
    text = str(value)
    if any(ch in text for ch in "\n\r\t\x1b") or any(unicodedata.category(ch) == "Cc" for ch in text):
        text = "".join(ch if unicodedata.category(ch) != "Cc" else repr(ch)[1:-1] for ch in text)
    return text


def cell(value: Any, fmt: str = ".4g") -> str:
    """Format a number (``fmt``), ``None`` as ``-``, anything else as text."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, fmt)
    return _clean(value)


def _pad(text: str, width: int, right: bool) -> str:
    fill = " " * max(0, width - display_width(text))
    return fill + text if right else text + fill


def render_table(title: str, headers: Sequence[str], rows: Sequence[Sequence[Any]],
                 right: Sequence[bool] | None = None, width: int | None = None) -> str:
    """The table as text: a title line, a header, a rule and one line per row.

    ``right[i]`` right-aligns column ``i`` (numbers).  When the table is wider than
    ``width`` (default: the terminal's, unlimited when output is not a terminal),
    each row is printed as a block of ``header: value`` lines instead.
    """
    headers = [_clean(h) for h in headers]
    body = [[_clean(c) for c in row] + [""] * (len(headers) - len(row)) for row in rows]
    right = list(right) if right is not None else [False] * len(headers)
    widths = [max([display_width(h)] + [display_width(r[i]) for r in body]) for i, h in enumerate(headers)]
    total = sum(widths) + 2 * (len(widths) - 1)
    if width is None:
        width = shutil.get_terminal_size((10**9, 24)).columns if sys.stdout.isatty() else 10**9
    lines = [_clean(title)] if title else []
    if total <= width:
        lines.append("  ".join(_pad(h, w, r) for h, w, r in zip(headers, widths, right)).rstrip())
        lines.append("  ".join("-" * w for w in widths))
        lines += ["  ".join(_pad(c, w, r) for c, w, r in zip(row, widths, right)).rstrip() for row in body]
    else:
        key = max(display_width(h) for h in headers) if headers else 0
        for n, row in enumerate(body):
            lines.append(f"-- {n + 1} --")
            lines += [f"{_pad(h, key, False)}  {c}" for h, c in zip(headers, row)]
    return "\n".join(lines) + "\n"


def print_table(title: str, headers: Sequence[str], rows: Sequence[Sequence[Any]],
                right: Sequence[bool] | None = None) -> None:
    """Write :func:`render_table` to stdout."""
    sys.stdout.write(render_table(title, headers, rows, right))
    sys.stdout.flush()
