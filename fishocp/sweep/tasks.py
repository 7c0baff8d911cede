"""The units of work of a sweep and the rows they produce.

A task is a batch, never a single run: a chunk of Monte Carlo runs of one steering-scenario
point (all its controller x channel entries, through the batched closed loop), one point of
another scenario (its own Monte Carlo), or a group of consecutive points of a problem that is
solved, each warm-started from the previous point's solution when the backend takes a
``warm_start`` option (the points of a product grid are consecutive along the last key).

:func:`run_task` runs anywhere -- in the caller, a Dask worker thread or a worker process on
another machine -- and returns one pyarrow table with one row per run or point:

``point``, ``entry``, ``run``
    where the row belongs (``entry`` numbers the (controller, channel) entries of a steering
    scenario, or the result entries of another scenario; 0 for a solve);
the swept keys
    one column each, named by the key;
``seed``
    the seed the point's runs start from (null for problems without a seed);
``status``, ``message``
    a :class:`~fishocp.core.status.Status` value, or ``"error"`` when the point raised (the
    message then holds the exception); a failing point is a row, never a crashed sweep;
metrics
    numbers (float64), flags (bool) and labels (string) of the run or point; nested values
    are flattened as ``name.sub`` and short lists as ``name.0``, ``name.1``, ...;
``wall_time``, ``fishocp_version``
    seconds spent on the row (a batch's time shared equally by its runs), and the version.
"""
from __future__ import annotations

import dataclasses
import math
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .spec import SweepPoint, apply_overrides

__all__ = ["Job", "Task", "run_task", "RESERVED", "LIST_LIMIT", "task_rows"]

RESERVED = ("point", "entry", "run", "seed", "controller", "channel", "status", "message", "wall_time",
            "fishocp_version")
"""Columns every row has (``controller`` and ``channel`` for steering scenarios only)."""

LIST_LIMIT = 16
"""Lists longer than this are left out of the rows (trajectories); shorter ones become columns."""

ERROR = "error"
"""Status of a point that raised instead of returning a solution."""


@dataclass(frozen=True)
class Job:
    """What every task of a sweep shares (sent to the workers once).

    Attributes
    ----------
    problem
        The base problem.
    keys
        The swept keys, in column order.
    runs
        Monte Carlo runs per point (scenarios).
    solver, options
        Backend and options of solved problems.
    warm_start
        Warm-start each solve of a group from the previous one where the backend allows it.
    version
        fishocp's version, written in every row.
    text_keys
        Swept keys whose values are of mixed kinds (numbers and strings): written as text.
    """

    problem: Any
    keys: tuple[str, ...]
    runs: int = 1
    solver: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    warm_start: bool = True
    version: str = ""
    text_keys: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Task:
    """One unit of work.

    Attributes
    ----------
    key
        Unique, deterministic name (the part file's stem); the same sweep always makes the same tasks.
    kind
        ``"steering"`` (a run chunk of one point), ``"scenario"`` (one point) or ``"solve"`` (a group of points).
    points
        The points.
    first_run, last_run
        Run range ``[first_run, last_run)`` of a steering chunk.
    """

    key: str
    kind: str
    points: tuple[SweepPoint, ...]
    first_run: int = 0
    last_run: int = 1

    @property
    def rows(self) -> int:
        """Rows the task is expected to write per entry (runs of a chunk, or points)."""
        return self.last_run - self.first_run if self.kind == "steering" else len(self.points)


def run_task(job: Job, task: Task) -> Any:
    """Run ``task`` and return its rows as a :class:`pyarrow.Table`."""
    if task.kind == "steering":
        return _steering_table(job, task)
    return _table(task_rows(job, task))


def task_rows(job: Job, task: Task) -> dict[str, list[Any]]:
    """Run ``task``; its rows as columns ``{name: values}`` (every column as long as the others)."""
    if task.kind == "steering":
        return _steering_rows(job, task)
    cols: _Columns = _Columns()
    if task.kind == "scenario":
        for point in task.points:
            _scenario_rows(job, point, cols)
    else:
        _solve_rows(job, task.points, cols)
    return cols.data


# --------------------------------------------------------------------------------------------
# columns


class _Columns:
    """Columns being filled row by row; a column a row does not set is null there."""

    def __init__(self) -> None:
        self.data: dict[str, list[Any]] = {}
        self.n = 0

    def add(self, row: Mapping[str, Any]) -> None:
        for name, value in row.items():
            col = self.data.get(name)
            if col is None:
                col = self.data[name] = [None] * self.n
            col.append(value)
        self.n += 1
        for col in self.data.values():
            if len(col) < self.n:
                col.append(None)


def _flatten(value: Any, prefix: str, out: dict[str, Any]) -> None:
    """Scalars of ``value`` under ``prefix``: numbers as float, bools, strings; nested dicts and short lists expanded."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(value, (list, tuple, np.ndarray)):
        items = list(value)
        if len(items) <= LIST_LIMIT and all(v is None or isinstance(v, (int, float, bool, str, np.generic)) for v in items):
            for i, v in enumerate(items):
                _flatten(v, f"{prefix}.{i}", out)
    elif value is None:
        out[prefix] = None
    elif isinstance(value, (bool, np.bool_)):
        out[prefix] = bool(value)
    elif isinstance(value, (int, float, np.integer, np.floating)):
        out[prefix] = float(value)
    elif isinstance(value, str):
        out[prefix] = value
    elif hasattr(value, "value") and isinstance(value.value, str):  # enums
        out[prefix] = value.value


def _base(job: Job, point: SweepPoint, problem: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"point": point.index}
    row.update({k: _param(job, k, point.values[k]) for k in job.keys if k != "seed"})
    row["seed"] = getattr(problem, "seed", None) if problem is not None else point.seed
    return row


def _param(job: Job, key: str, value: Any) -> Any:
    """The column value of a swept key: its text when the key's values are of mixed kinds (one type per column)."""
    if job.text_keys and key in job.text_keys:
        return value if isinstance(value, str) else _text(value)
    if isinstance(value, (list, tuple, Mapping)):
        return _text(value)
    return value


def _error_message(exc: BaseException) -> str:
    tail = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return tail[:2000]


# --------------------------------------------------------------------------------------------
# steering scenarios: a chunk of runs of one point, batched


def _steering_rows(job: Job, task: Task) -> dict[str, list[Any]]:
    """The rows of a steering chunk as columns of Python values (:func:`_steering_table`'s values)."""
    return _steering_table(job, task).to_pydict()


def _steering_table(job: Job, task: Task) -> Any:
    """Run a steering chunk: one table, built column by column from the batch's metric arrays.

    Each (controller, channel) entry of the point is one batch of the chunk's runs and one block
    of rows; the blocks follow one another in entry order, and a column a block lacks (the
    metrics of an entry that raised) is null there.
    """
    import pyarrow as pa

    from fishocp.applications.steering.batch_runs import simulate_entry

    (point,) = task.points
    runs = range(task.first_run, task.last_run)
    n = len(runs)
    try:
        problem = apply_overrides(job.problem, point.values, point.seed)
        settings, windows = problem.settings(), problem.windows()
    except Exception as exc:  # validated before the sweep started; kept as a row all the same
        return _table(_error_rows(job, point, runs, exc))
    run_col = pa.array(np.arange(task.first_run, task.last_run, dtype=np.int64))
    point_col = _repeat(point.index, n, pa.int64())
    keys = {k: _param(job, k, point.values[k]) for k in job.keys if k != "seed"}
    key_cols = {k: pa.repeat(_infer([v])[0], n) for k, v in keys.items()}  # the column types of _table
    seed_col = _repeat(problem.seed, n, pa.int64())
    version_col = _repeat(job.version, n, pa.string())
    blocks: list[Any] = []
    for ci, cspec in enumerate(problem.controllers):
        make = None
        for hi, chan in enumerate(problem.channels):
            start = time.perf_counter()
            try:
                make = make or cspec.factory()
                out = simulate_entry(problem, ci, hi, runs, make=make, settings=settings, windows=windows)
                m = out.metrics
                status, message = _run_statuses(m, tolerated=problem.allow_saturation)
            except Exception as exc:
                m = None
                status, message = _repeat(ERROR, n, pa.string()), _repeat(_error_message(exc), n, pa.string())
            share = (time.perf_counter() - start) / n
            cols: dict[str, Any] = {"point": point_col, "entry": _repeat(len(blocks), n, pa.int64()), "run": run_col,
                                    **key_cols, "seed": seed_col, "controller": _repeat(cspec.name, n, pa.string()),
                                    "channel": _repeat(chan.name, n, pa.string()),
                                    "status": status, "message": message}
            if m is not None:
                cols.update({k: pa.array(v) for k, v in _steering_metric_arrays(m).items()})
            cols.update({"wall_time": _repeat(share, n, pa.float64()), "fishocp_version": version_col})
            blocks.append(pa.table(list(cols.values()), names=list(cols)))
    if len(blocks) == 1:
        return blocks[0]
    return pa.concat_tables(blocks, promote_options="default").combine_chunks()


def _run_statuses(m: Mapping[str, np.ndarray], *, tolerated: bool) -> tuple[Any, Any]:
    """The ``status`` and ``message`` columns of a steering batch: each run's own simulation outcome.

    A row is one run, so its status is the :class:`~fishocp.results.simulation.EntryOutcome` of
    that run alone -- what ``fishocp simulate`` reports for a one-run entry, with the scenario's
    rule: ``failed`` when its metrics are not finite, a controller solve failed, or it violated
    the servo bound (unless the scenario tolerates saturation, ``allow_saturation``), else
    ``completed_with_violations`` (a tolerated violation) or ``completed``.
    """
    import pyarrow as pa

    from fishocp.results.simulation import EntryOutcome

    mse = np.asarray(m["mse"], dtype=float)
    finite = (np.isfinite(np.asarray(m["mse_total"], dtype=float)) & np.isfinite(mse.reshape(len(mse), -1)).all(axis=1)
              & np.isfinite(np.asarray(m["max_abs_bias"], dtype=float)))
    failures = np.asarray(m["solver_failures"], dtype=np.int64)
    violating = np.asarray(m["bias_violations"], dtype=float) > 0
    accepted = frozenset({"servo bound"} if tolerated else ())
    outcomes = [EntryOutcome(runs=1, nonfinite=int(not f), failed_steps=int(k), violations={"servo bound": int(v)},
                             tolerated=accepted) for f, k, v in zip(finite, failures, violating)]
    return (pa.array([o.status.value for o in outcomes], type=pa.string()),
            pa.array([o.describe() for o in outcomes], type=pa.string()))


def _repeat(value: Any, n: int, type_: Any) -> Any:
    """``n`` copies of ``value`` as one arrow array of type ``type_`` (``None``: nulls)."""
    import pyarrow as pa

    return pa.repeat(pa.scalar(value, type=type_), n)


def _steering_metric_arrays(m: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The per-run metric columns of a batch (float64, one value per run), in column order."""
    out: dict[str, np.ndarray] = {}
    f64 = np.float64
    out["triggers"] = np.asarray(m["triggers"].sum(axis=1), dtype=f64)
    for name in ("transmissions", "mse_total", "max_abs_bias", "bias_violations", "solver_failures"):
        out[name] = np.asarray(m[name], dtype=f64)
    for name in ("triggers", "mse", "settling", "overshoot"):
        arr = np.asarray(m[name], dtype=f64)
        for i in range(arr.shape[1]):
            out[f"{name}.{i}"] = np.ascontiguousarray(arr[:, i])
    return out


def _error_rows(job: Job, point: SweepPoint, runs: Sequence[int], exc: BaseException) -> dict[str, list[Any]]:
    cols = _Columns()
    for r in runs:
        row = _base(job, point, None)
        row.update({"entry": 0, "run": r, "status": ERROR, "message": _error_message(exc), "wall_time": 0.0,
                    "fishocp_version": job.version})
        cols.add(row)
    return cols.data


# --------------------------------------------------------------------------------------------
# other scenarios: one point, its own Monte Carlo


def _scenario_rows(job: Job, point: SweepPoint, cols: _Columns) -> None:
    start = time.perf_counter()
    problem = None
    try:
        problem = apply_overrides(job.problem, point.values, point.seed)
        solution = problem.simulate(runs=job.runs) if job.runs > 1 else problem.simulate()
    except Exception as exc:
        row = _base(job, point, problem)
        row.update({"entry": 0, "run": -1, "status": ERROR, "message": _error_message(exc),
                    "wall_time": time.perf_counter() - start, "fishocp_version": job.version})
        cols.add(row)
        return
    results = list(getattr(solution, "results", ()) or [{}])
    share = (time.perf_counter() - start) / len(results)
    for i, result in enumerate(results):
        row = _base(job, point, problem)
        row.update({"entry": i, "run": -1, "status": _entry_status(result, solution.status), "message": solution.message})
        flat: dict[str, Any] = {}
        _flatten(result, "", flat)
        row.update({k: v for k, v in flat.items() if k not in RESERVED or k in ("controller", "channel")})
        row.update({"wall_time": share, "fishocp_version": job.version})
        cols.add(row)


def _entry_status(result: Mapping[str, Any], overall: Any) -> str:
    """The status of one result entry: its own ``outcome`` (an :class:`~fishocp.results.simulation.EntryOutcome`
    row of a scenario) when it has one, else the scenario's overall status."""
    from fishocp.core.status import Status

    outcome = result.get("outcome")
    if isinstance(outcome, str) and outcome in {s.value for s in Status}:
        return outcome
    return str(overall.value)


# --------------------------------------------------------------------------------------------
# solved problems: a group of points, warm-started along the group


def _takes_warm_start(problem: Any, solver: str | None) -> bool:
    """Whether the backend has a ``warm_start`` option that takes a previous solution (not a flag)."""
    import typing

    from fishocp.core.registry import resolve
    from fishocp.core.solution import Solution

    try:
        backend, _ = resolve(problem, solver)
        if "warm_start" not in {f.name for f in dataclasses.fields(backend.options)}:
            return False
        tp = typing.get_type_hints(backend.options)["warm_start"]
    except Exception:
        return False
    candidates = typing.get_args(tp) or (tp,)
    return any(isinstance(c, type) and issubclass(c, Solution) for c in candidates)


def _solve_rows(job: Job, points: Sequence[SweepPoint], cols: _Columns) -> None:
    previous = None
    for point in points:
        start = time.perf_counter()
        problem = None
        mode = "cold"
        try:
            problem = apply_overrides(job.problem, point.values, point.seed)
            options = dict(job.options)
            warm = job.warm_start and previous is not None and _takes_warm_start(problem, job.solver)
            if warm:
                mode = "neighbour"
                solution = problem.solve(job.solver, **options, warm_start=previous)
                if not solution.status.has_solution:  # a far neighbour can mislead the solver: retry cold
                    mode = "cold_retry"
                    solution = problem.solve(job.solver, **options)
            else:
                solution = problem.solve(job.solver, **options)
        except Exception as exc:
            row = _base(job, point, problem)
            row.update({"entry": 0, "run": -1, "status": ERROR, "message": _error_message(exc), "warm_start": mode,
                        "wall_time": time.perf_counter() - start, "fishocp_version": job.version})
            cols.add(row)
            continue
        if solution.status.has_solution:
            previous = solution
        row = _base(job, point, problem)
        row.update({"entry": 0, "run": -1, "status": str(solution.status.value), "message": solution.message})
        flat: dict[str, Any] = {}
        _flatten({k: v for k, v in solution.to_dict().items() if k not in ("kind", "arcs")}, "", flat)
        try:
            _flatten(problem.report(solution), "", flat)
        except Exception:  # a report of a failed solve may not exist
            pass
        row.update({k: v for k, v in flat.items() if k not in RESERVED})
        row.update({"warm_start": mode, "wall_time": time.perf_counter() - start, "fishocp_version": job.version})
        cols.add(row)


# --------------------------------------------------------------------------------------------
# arrow


_INT_COLUMNS = ("point", "entry", "run", "seed")


def _table(cols: Mapping[str, list[Any]]) -> Any:
    import pyarrow as pa

    arrays, names = [], []
    for name, values in cols.items():
        if name in _INT_COLUMNS:
            arr = pa.array(values, type=pa.int64())
        else:
            arr = _infer(values)
        arrays.append(arr)
        names.append(name)
    return pa.table(arrays, names=names)


def _infer(values: list[Any]) -> Any:
    """One arrow type per column: bool, float64 (any number), or string (anything else as its text)."""
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, (bool, np.bool_)) for v in present):
        return pa.array(values, type=pa.bool_())
    if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) for v in present):
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    return pa.array([None if v is None else (v if isinstance(v, str) else _text(v)) for v in values], type=pa.string())


def _text(value: Any) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if hasattr(value, "value") and isinstance(value.value, str):
        return value.value
    return repr(value) if not isinstance(value, (list, tuple)) else repr(list(value))
