"""Files the commands write beside their report: figures (``--plot``), trajectories (``--trajectory``), exports (``-o``).

Every path is checked before the work starts (folder exists, not a folder or a
device, a known extension) and written exactly as given, atomically (a temporary
file in the same folder renamed over it).  When writing fails after the work is
done, the report is still printed and the failure is said in one line:
``no figure written: ...``.
"""
from __future__ import annotations

import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fishocp.core.errors import ConfigError
from fishocp.core.files import check_output_path, write_atomic

__all__ = ["figure_extensions", "check_figure_path", "write_figure", "TRAJECTORY_EXTENSIONS", "check_trajectory_path",
           "write_trajectory", "write_text_output", "OutputNote"]

TRAJECTORY_EXTENSIONS = ("csv", "npz", "parquet")


class OutputNote:
    """What happened to one requested output file (for the report and the exit code)."""

    def __init__(self, what: str, path: Path) -> None:
        self.what, self.path = what, path
        self.written = False
        self.reason = ""
        self.failed = False  # the write itself failed (exit 2), as opposed to "nothing to write"

    def to_dict(self) -> dict[str, Any]:
        """``{"path": ..., "written": ..., "reason": ...}`` for ``--json``."""
        return {"path": str(self.path), "written": self.written, "reason": self.reason or None}

    def line(self) -> str:
        """The sentence printed on stderr when the file was not written."""
        return f"no {self.what} written: {self.reason}"


def figure_extensions() -> tuple[str, ...]:
    """The file types matplotlib writes (``png``, ``pdf``, ``svg``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(FigureCanvasBase.get_supported_filetypes()))


def check_figure_path(path: Path | None) -> Path | None:
    """Refuse a ``--plot`` path that cannot be written (before any solve)."""
    return None if path is None else check_output_path(path, "figure", figure_extensions())


def _figure(drawn: Any) -> Any:
    """The matplotlib figure of what a ``plot()`` returned (axes, an array of axes or a figure)."""
    if hasattr(drawn, "savefig"):
        return drawn
    first = np.atleast_1d(np.asarray(drawn, dtype=object)).ravel()[0]
    return first.figure


def write_figure(path: Path, draw: Callable[[], Any]) -> OutputNote:
    """Draw with ``draw()`` and save the figure exactly at ``path``; never raises, says what happened."""
    note = OutputNote("figure", path)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = None
    try:
        fig = _figure(draw())
        fmt = path.suffix.lower().lstrip(".")
        write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, dpi=120), "figure", figure_extensions())
        note.written = True
    except ConfigError as exc:
        note.reason, note.failed = str(exc), True
    except Exception as exc:  # noqa: BLE001 - drawing failed; the computed result is still reported
        note.reason, note.failed = f"{path}: drawing failed ({type(exc).__name__}: {exc})", True
    finally:
        if fig is not None:
            plt.close(fig)
        else:
            plt.close("all")
    return note


def no_figure(path: Path, reason: str) -> OutputNote:
    """A note for a figure that was not drawn because there is nothing to draw."""
    note = OutputNote("figure", path)
    note.reason = reason
    return note


def check_trajectory_path(path: Path | None) -> Path | None:
    """Refuse a ``--trajectory`` path that cannot be written (and parquet without pyarrow)."""
    if path is None:
        return None
    path = check_output_path(path, "trajectory", TRAJECTORY_EXTENSIONS)
    if path.suffix.lower() == ".parquet" and importlib.util.find_spec("pyarrow") is None:
        raise ConfigError(f"{path}: writing parquet needs pyarrow, which is not installed "
                          "(pip install pyarrow, or use .csv / .npz)")
    return path


def trajectory_columns(solution: Any) -> dict[str, np.ndarray]:
    """The sampled trajectory at its nodes: ``t`` then states, inputs and derived quantities."""
    samples = solution.sample(solution.t)
    columns = {"t": np.asarray(samples.t, float)}
    for name in samples.names:
        columns[name] = np.asarray(samples[name], float).ravel()
    return columns


def write_trajectory(path: Path, solution: Any, units: dict[str, str] | None = None) -> OutputNote:
    """Write the sampled trajectory of ``solution`` as CSV, NPZ or parquet; never raises."""
    note = OutputNote("trajectory", path)
    if getattr(solution, "t", None) is None or not hasattr(solution, "sample"):
        note.reason = (f"the result has no trajectory (status {solution.status.value})" if hasattr(solution, "status")
                       else "the result has no trajectory")
        return note
    try:
        columns = trajectory_columns(solution)
        units = units or {}
        suffix = path.suffix.lower()
        if suffix == ".csv":
            header = ",".join(f"{k} [{units[k]}]" if units.get(k) else k for k in columns)
            data = np.column_stack(list(columns.values()))

            def write(fh: Any) -> None:
                np.savetxt(fh, data, delimiter=",", header=header, comments="", fmt="%.17g")
        elif suffix == ".npz":
            def write(fh: Any) -> None:
                np.savez(fh, **columns, units=np.array([f"{k}={units.get(k, '')}" for k in columns]))
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            fields = [pa.field(k, pa.float64(), metadata={"unit": units.get(k, "")}) for k in columns]
            table = pa.Table.from_arrays([pa.array(v) for v in columns.values()], schema=pa.schema(fields))

            def write(fh: Any) -> None:
                pq.write_table(table, fh)
        write_atomic(path, write, "trajectory", TRAJECTORY_EXTENSIONS)
        note.written = True
    except ConfigError as exc:
        note.reason, note.failed = str(exc), True
    except Exception as exc:  # noqa: BLE001
        note.reason, note.failed = f"{path}: {type(exc).__name__}: {exc}", True
    return note


def write_text_output(path: Path, text: str, what: str = "export") -> OutputNote:
    """Write ``text`` (UTF-8) exactly at ``path``, atomically; never raises."""
    note = OutputNote(what, path)
    try:
        write_atomic(path, lambda fh: fh.write(text.encode("utf-8")), what)
        note.written = True
    except ConfigError as exc:
        note.reason, note.failed = str(exc), True
    return note
