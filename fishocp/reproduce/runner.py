"""Run the items of the registry and judge each against the seed's values and its expected verdict.

A quantity *matches the seed* when its check holds against the seed's value, and
*holds its pin* when its check holds against the value fishocp is expected to give.
An item is *confirmed* when the run supports its expected verdict:

* ``reproduced``: every compared quantity matches the seed and every pin holds;
* ``differs, explained``: some compared quantity does not match the seed, every pin holds;
* ``differs, open``: always (no verdict is claimed; the numbers are reported).

An item that raises is an error, not confirmed.  :attr:`RunReport.ok` is true when every
item that ran is confirmed; ``fishocp reproduce`` exits 1 otherwise.
"""
from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fishocp.core.errors import ConfigError

from .measured import Measured
from .spec import Call, Item, ProblemFile, Quantity, Verdict

__all__ = ["QuantityResult", "ItemResult", "RunReport", "run", "select", "extract"]


@dataclass(frozen=True)
class QuantityResult:
    """fishocp's value of one quantity and how it compares.

    Attributes
    ----------
    quantity
        The registry's quantity.
    value
        fishocp's value (``None`` when the computation did not produce it).
    matches_seed
        Whether the check against the seed's value holds (``None``: not compared).
    holds_pin
        Whether the check against fishocp's pinned value holds (``None``: not pinned).
    """

    quantity: Quantity
    value: Any
    matches_seed: bool | None
    holds_pin: bool | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary."""
        q = self.quantity
        return {"key": q.key, "label": q.label, "unit": q.unit, "seed": q.seed, "where": q.where,
                "tolerance": q.check.describe() if q.check else None, "fishocp": _plain(self.value),
                "matches_seed": self.matches_seed, "expected_fishocp": q.expect, "holds_pin": self.holds_pin}


@dataclass
class ItemResult:
    """The outcome of one item.

    Attributes
    ----------
    item
        The registry's item.
    status
        ``"ran"``, ``"error"`` (the computation raised) or ``"skipped"`` (full report only).
    quantities
        One result per quantity of the item.
    verdict
        The verdict the run supports (``None`` for an error or a skipped item).
    confirmed
        Whether the run supports the expected verdict.
    figures
        File names of the figures written (relative to the report directory).
    notes
        Lines the computation added.
    error
        The error message, for ``status == "error"``.
    wall_time
        Seconds the computation took.
    """

    item: Item
    status: str
    quantities: list[QuantityResult] = field(default_factory=list)
    verdict: Verdict | None = None
    confirmed: bool = False
    figures: list[str] = field(default_factory=list)
    notes: tuple[str, ...] = ()
    error: str = ""
    wall_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary."""
        it = self.item
        return {"id": it.id, "title": it.title, "chapter": it.chapter, "seed_ref": it.seed_ref,
                "status": self.status, "expected": it.expected.value,
                "verdict": self.verdict.value if self.verdict else None, "confirmed": self.confirmed,
                "explanation": it.explanation, "command": it.command, "source": it.source,
                "quantities": [q.to_dict() for q in self.quantities], "figures": list(self.figures),
                "notes": list(self.notes), "error": self.error, "wall_time": self.wall_time}


@dataclass
class RunReport:
    """Every item's result, the mode and the total run time."""

    results: list[ItemResult]
    quick: bool
    wall_time: float
    started: str
    version: str

    @property
    def ok(self) -> bool:
        """Every item that ran supports its expected verdict."""
        return all(r.confirmed for r in self.results if r.status != "skipped")

    def failures(self) -> list[ItemResult]:
        """The items that errored or did not support their expected verdict."""
        return [r for r in self.results if r.status != "skipped" and not r.confirmed]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary."""
        counts: dict[str, int] = {}
        for r in self.results:
            key = r.verdict.value if r.verdict else r.status
            counts[key] = counts.get(key, 0) + 1
        return {"kind": "reproduce", "ok": self.ok, "quick": self.quick, "wall_time": self.wall_time,
                "started": self.started, "fishocp_version": self.version, "counts": counts,
                "failures": [r.item.id for r in self.failures()], "items": [r.to_dict() for r in self.results]}


def select(items: Sequence[Item], only: Iterable[str] | None) -> list[Item]:
    """The items named by ``only`` (ids, in registry order), or all.

    Raises
    ------
    ConfigError
        An id that is not in the registry.
    """
    if only is None:
        return list(items)
    wanted = [w.strip() for w in only if w.strip()]
    known = {it.id for it in items}
    unknown = [w for w in wanted if w not in known]
    if unknown:
        raise ConfigError(f"no reproduction item {', '.join(repr(u) for u in unknown)}; "
                          f"known: {', '.join(it.id for it in items)}")
    if not wanted:
        raise ConfigError("`--only` names no item")
    return [it for it in items if it.id in wanted]


def extract(data: Any, path: str) -> Any:
    """The value at a dotted ``path`` of nested dicts and lists; ``fn:path`` applies ``max``, ``min``, ``len``, ``sorted``.

    A path element that is a number indexes a list; ``*`` maps the rest of the path over a list.
    """
    reducers: dict[str, Callable[[Any], Any]] = {"max": max, "min": min, "len": len, "sorted": sorted}
    if ":" in path:
        name, rest = path.split(":", 1)
        if name not in reducers:
            raise ConfigError(f"unknown reducer {name!r} in metric path {path!r}")
        return reducers[name](extract(data, rest))
    parts = path.split(".")
    for i, part in enumerate(parts):
        if part == "*":
            rest = ".".join(parts[i + 1:])
            return [extract(x, rest) if rest else x for x in data]
        data = data[int(part)] if isinstance(data, (list, tuple)) else data[part]
    return data


def _plain(value: Any) -> Any:
    """Numbers as floats, sequences as lists (JSON-safe, non-finite as strings)."""
    try:
        import numpy as np

        if isinstance(value, np.generic):
            value = value.item()
        elif isinstance(value, np.ndarray):
            value = value.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _run_problem_file(spec: ProblemFile, quick: bool) -> Measured:
    from fishocp.core.problem import Scenario
    from fishocp.core.serialize import jsonable
    from fishocp.io.problem_files import read_problem_file

    from .paths import project_root

    file = read_problem_file(project_root() / spec.path)
    problem = file.problem
    if quick and spec.quick_fields:
        problem = problem.replace(**dict(spec.quick_fields))
    if isinstance(problem, Scenario):
        runs = spec.quick_runs if quick and spec.quick_runs is not None else spec.runs
        solution = problem.simulate(runs=runs)
        data = jsonable(solution.to_dict())
        notes = (f"{data.get('runs')} run(s) per entry",)
    else:
        options = spec.quick_options if quick and spec.quick_options is not None else spec.options
        solution = problem.solve(file.solver, **(dict(file.options) if options is None else dict(options)))
        data = jsonable({**solution.to_dict(), **problem.report(solution)})
        notes = ()
    values = {key: extract(data, path) for key, path in spec.metrics.items()}
    figures = {}
    if getattr(solution, "plotter", None) is not None or hasattr(solution, "plot"):
        try:
            axes = solution.plot()
            import numpy as np

            figures["result"] = np.ravel(axes)[0].figure
        except Exception:  # noqa: BLE001 - a result without a figure is still a result
            pass
    return Measured(values, figures, notes)


def _compute(item: Item, quick: bool) -> Measured:
    spec = item.compute
    if isinstance(spec, ProblemFile):
        return _run_problem_file(spec, quick)
    if isinstance(spec, Call):
        module, _, name = spec.target.partition(":")
        return getattr(importlib.import_module(module), name)(quick)
    raise ConfigError(f"item {item.id!r}: unknown computation {spec!r}")


def _judge(item: Item, measured: Measured) -> tuple[list[QuantityResult], Verdict, bool]:
    results = []
    for q in item.quantities:
        value = _plain(measured.values.get(q.key))
        seed_ok = q.check.holds(value, q.seed) if q.compared and value is not None else (False if q.compared else None)
        pin_ok = q.expect_check.holds(value, q.expect) if q.pinned and value is not None else (
            False if q.pinned else None)
        results.append(QuantityResult(q, value, seed_ok, pin_ok))
    all_match = all(r.matches_seed for r in results if r.matches_seed is not None)
    pins = all(r.holds_pin for r in results if r.holds_pin is not None)
    if item.expected is Verdict.OPEN:
        return results, Verdict.OPEN, True
    if item.expected is Verdict.REPRODUCED:
        confirmed = all_match and pins
        return results, Verdict.REPRODUCED if confirmed else Verdict.OPEN, confirmed
    confirmed = (not all_match) and pins
    if confirmed:
        return results, Verdict.EXPLAINED, True
    return results, Verdict.REPRODUCED if all_match and pins else Verdict.OPEN, False


def _save_figures(item: Item, measured: Measured, out: Path | None) -> list[str]:
    names = []
    if not measured.figures:
        return names
    import matplotlib.pyplot as plt

    for name, fig in measured.figures.items():
        if out is not None:
            (out / "figures").mkdir(parents=True, exist_ok=True)
            rel = f"figures/{item.id}_{name}.png"
            fig.savefig(out / rel, dpi=90)
            names.append(rel)
        plt.close(fig)
    return names


def run(items: Sequence[Item], *, quick: bool = False, out: str | Path | None = None,
        progress: Callable[[int, int, Item], None] | None = None) -> RunReport:
    """Compute ``items`` and judge each; write the figures into ``out/figures`` (``None``: no files).

    Parameters
    ----------
    items
        The items to run (see :func:`select`).
    quick
        Short horizons and few Monte Carlo runs; items marked full-only are skipped.
    out
        Report directory for the figures (the report itself: :func:`fishocp.reproduce.report.write`).
    progress
        Called as ``progress(done, total, item)`` before each item.
    """
    import os

    os.environ.setdefault("MPLBACKEND", "Agg")

    out_dir = Path(out) if out is not None else None
    started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    t0 = time.perf_counter()
    results = []
    for i, item in enumerate(items):
        if progress is not None:
            progress(i, len(items), item)
        if quick and item.full_only:
            results.append(ItemResult(item, "skipped", notes=("full report only (not run with --quick)",),
                                      confirmed=True))
            continue
        t = time.perf_counter()
        try:
            measured = _compute(item, quick)
            quantities, verdict, confirmed = _judge(item, measured)
            figures = _save_figures(item, measured, out_dir)
            results.append(ItemResult(item, "ran", quantities, verdict, confirmed, figures, tuple(measured.notes),
                                      wall_time=time.perf_counter() - t))
        except Exception as exc:  # noqa: BLE001 - one failing item does not stop the report
            message = " ".join((str(exc) or type(exc).__name__).split())
            results.append(ItemResult(item, "error", error=f"{type(exc).__name__}: {message}",
                                      wall_time=time.perf_counter() - t))
    if progress is not None:
        progress(len(items), len(items), items[-1] if items else None)  # type: ignore[arg-type]
    return RunReport(results, quick, time.perf_counter() - t0, started, _version())


def _version() -> str:
    """fishocp's installed version (read without importing the root package, which sits above every layer)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fishocp")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree without installing
        return "unknown"

