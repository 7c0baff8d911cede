"""The summary of a sweep's rows: per point (and entry) mean, std and quantiles of a metric; status counts; a figure."""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fishocp.core.errors import ConfigError
from fishocp.core.status import Status

from .tasks import RESERVED

__all__ = ["default_metric", "summarise", "good_status", "status_counts", "plot_summary", "QUANTILES"]

QUANTILES = (0.05, 0.5, 0.95)

_PREFERRED = ("mse_total", "final_time", "tracking_rmse", "rmse", "spectral_radius", "cost")


def default_metric(frame: Any, keys: Sequence[str]) -> str:
    """The metric to summarise when none is named: a known one if present, else the first numeric column."""
    for name in _PREFERRED:
        if name in frame.columns:
            return name
    skip = set(RESERVED) | set(keys)
    for name in frame.columns:
        if name not in skip and str(frame[name].dtype) == "float64":
            return name
    return "wall_time"


def _group_columns(frame: Any, keys: Sequence[str]) -> list[str]:
    cols = ["point", *[k for k in keys if k in frame.columns and k != "point"]]
    for extra in ("controller", "channel"):
        if extra in frame.columns and frame[extra].notna().any():
            cols.append(extra)
    if "entry" in frame.columns and frame["entry"].nunique() > 1:
        cols.append("entry")
    return cols


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):
        value = value.item()
        if isinstance(value, float) and not math.isfinite(value):
            return None
    return value


def summarise(frame: Any, keys: Sequence[str], metric: str) -> list[dict[str, Any]]:
    """One record per point (and entry): the swept values, ``count``, ``mean``, ``std``, quantiles, ``failed``.

    Rows whose status is not ok (:func:`good_status`: anything but ``optimal``, ``completed`` and
    ``completed_with_violations``; ``"error"`` too) count as ``failed`` and are left out of the
    statistics, as are non-finite values of the metric.

    Raises
    ------
    ConfigError
        ``metric`` is not a numeric column of the rows.
    """
    import numpy as np

    if metric not in frame.columns:
        numeric = [c for c in frame.columns if str(frame[c].dtype) == "float64"]
        raise ConfigError(f"metric {metric!r} is not a column of the rows; numeric columns: {numeric}")
    ok = frame["status"].map(good_status).astype(bool)
    out = []
    for group, rows in frame.groupby(_group_columns(frame, keys), sort=True, dropna=False):
        names = _group_columns(frame, keys)
        group = group if isinstance(group, tuple) else (group,)
        record: dict[str, Any] = {n: _clean(v) for n, v in zip(names, group)}
        good = rows[ok.loc[rows.index]]
        values = good[metric].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        record.update({"rows": int(len(rows)), "failed": int(len(rows) - len(good)), "count": int(values.size),
                       "mean": float(values.mean()) if values.size else None,
                       "std": float(values.std(ddof=1)) if values.size > 1 else None})
        for q in QUANTILES:
            record[f"q{int(round(q * 100)):02d}"] = float(np.quantile(values, q)) if values.size else None
        out.append(record)
    return out


def good_status(name: Any) -> bool:
    """Whether a row's ``status`` is a success: :attr:`Status.ok <fishocp.core.status.Status.ok>`
    (``optimal``, ``completed``, ``completed_with_violations``); ``"error"`` and unknown names are not."""
    try:
        return Status(str(name)).ok
    except ValueError:
        return False


def status_counts(frame: Any) -> dict[str, int]:
    """Rows per status."""
    return {str(k): int(v) for k, v in frame["status"].value_counts().sort_index().items()}


def plot_summary(records: Sequence[dict[str, Any]], keys: Sequence[str], metric: str, path: str | Path,
                 title: str = "") -> None:
    """The metric's mean (bars: std) over the first swept key, one line per value of the other keys (and entry)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not records:
        raise ConfigError("nothing to plot: the sweep has no rows")
    x_key = keys[0]
    series: dict[tuple, list[dict[str, Any]]] = {}
    others = [k for k in records[0] if k not in (x_key, "point", "rows", "failed", "count", "mean", "std")
              and not k.startswith("q")]
    for rec in records:
        series.setdefault(tuple(rec.get(k) for k in others), []).append(rec)
    xs_all = [rec[x_key] for rec in records]
    numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs_all)
    categories = sorted({str(x) for x in xs_all}) if not numeric else []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, recs in series.items():
        recs = sorted(recs, key=lambda r: r[x_key] if numeric else categories.index(str(r[x_key])))
        xs = [r[x_key] if numeric else categories.index(str(r[x_key])) for r in recs]
        ys = [r["mean"] if r["mean"] is not None else float("nan") for r in recs]
        es = [r["std"] if r["std"] is not None else 0.0 for r in recs]
        name = ", ".join(f"{k}={v}" for k, v in zip(others, label)) or metric
        ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=name)
    if not numeric:
        ax.set_xticks(range(len(categories)), categories)
    ax.set(xlabel=x_key, ylabel=f"{metric} (mean ± std)", title=title)
    if len(series) > 1 or others:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
