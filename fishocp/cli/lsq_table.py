"""The table ``fishocp solve`` prints for a ``least_squares`` problem file.

One row per unknown (name, value, bounds, active side, multiplier), the objective and the KKT
residuals of every solver the file names, and the objective differences between them.
"""
from __future__ import annotations

from typing import Any

from .table import cell, print_table

__all__ = ["print_least_squares", "MAX_ROWS"]

MAX_ROWS = 30
"""Unknowns listed in the table at most (``--json`` has them all)."""

_SIDE = {-1: "lower", 1: "upper", 2: "fixed", 0: "-"}


def _bound(value: Any) -> str:
    return value if isinstance(value, str) else cell(value, ".6g")


def print_least_squares(report: dict[str, Any]) -> None:
    """Print the unknowns of the primary solution and one line per solver."""
    import sys

    title = report.get("title") or "least squares"
    x = report.get("x")
    lines: list[str] = []
    if x is not None:
        n = len(x)
        names = report.get("names") or [f"x[{i}]" for i in range(n)]
        lower, upper = report.get("lower") or ["-"] * n, report.get("upper") or ["-"] * n
        active, mult = report.get("active_bounds") or [0] * n, report.get("bound_multipliers") or [None] * n
        rows = [(names[i], cell(x[i], ".8g"), _bound(lower[i]), _bound(upper[i]), _SIDE.get(active[i], "?"),
                 cell(mult[i], ".3g")) for i in range(min(n, MAX_ROWS))]
        print_table(f"{title} ({report['solver']}, {report['status']})",
                    ("unknown", "x", "lower", "upper", "active", "multiplier"), rows,
                    (False, True, True, True, False, True))
        if n > MAX_ROWS:
            lines.append(f"... {n - MAX_ROWS} more unknowns (--json lists all {n})")
    else:
        lines.append(f"{title}: no solution ({report['solver']}, {report['status']})")
    entries = [{"problem": "self", **report}, *report.get("compare", [])]
    best = report.get("objective")
    rows = []
    for e in entries:
        kkt = e.get("kkt") or {}
        obj = e.get("objective")
        diff = None if obj is None or best is None else (obj - best) / max(abs(best), 1e-300)
        rows.append((e["solver"], e["status"] if e.get("ok") else f"{e['status']} (!)", cell(obj, ".10g"),
                     cell(diff, "+.1e"), cell(e.get("residual_norm"), ".6g"), cell(kkt.get("stationarity"), ".1e"),
                     cell(kkt.get("primal_feasibility"), ".1e"), cell(kkt.get("complementarity"), ".1e"),
                     cell(e.get("wall_time"), ".3f")))
    sys.stdout.write("\n")
    print_table("solvers", ("solver", "status", "objective", "Δobj/obj", "||W(Ax-b)||", "stationarity",
                            "feasibility", "complementarity", "wall [s]"), rows,
                (False, False, True, True, True, True, True, True, True))
    kkt_tol = (report.get("kkt") or {}).get("tolerance")
    if kkt_tol is not None:
        lines.append(f"KKT residuals (relative) computed by fishocp; optimal only when all are <= {kkt_tol:g}")
    for e in entries:
        if e.get("message"):
            lines.append(f"{e['solver']}: {e['message']}")
    for line in lines:
        sys.stdout.write(line.replace("\n", "; ") + "\n")
    sys.stdout.flush()
