"""Planning and running a sweep: points, tasks, resume, rows; :func:`sweep` from Python.

Everything that can be refused is refused in :func:`plan`, before a worker starts: every key,
every value (each point's problem is built and validated), the options.  Then the tasks whose
part files are missing run on Dask and their rows are written as they finish.
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fishocp.core.errors import ConfigError
from fishocp.core.problem import Scenario

from .spec import Mode, SeedMode, SweepPoint, SweepSpec, apply_overrides
from .tasks import Job, Task

__all__ = ["SweepPlan", "SweepRun", "plan", "execute", "sweep", "DEFAULT_CHUNK", "DEFAULT_GROUP",
           "MAX_DEFAULT_CHUNK", "TARGET_TASKS", "default_chunk"]

DEFAULT_CHUNK = 1000
"""Fewest runs per task of a steering scenario when no ``chunk`` is given (a batch of the batched closed loop)."""
MAX_DEFAULT_CHUNK = 5000
"""Most runs per task when no ``chunk`` is given (about 75 MB of batch arrays for a 25-s scenario)."""
TARGET_TASKS = 32
"""Tasks a steering sweep without a given ``chunk`` is cut into, at least (progress in steps of ~3 %, work for
up to 32 workers), as long as tasks stay within [:data:`DEFAULT_CHUNK`, :data:`MAX_DEFAULT_CHUNK`] runs."""
DEFAULT_GROUP = 10
"""Points per task of a solved problem (warm-started one from the next)."""


def default_chunk(points: int, runs: int) -> int:
    """Runs per task of a steering sweep of ``points`` points x ``runs`` runs when no ``chunk`` is given.

    The batched closed loop has a cost per batch (about 0.1 s for the 25-s PETC step: numpy's
    per-call cost of the plant kernel and controllers, whatever the batch size) besides its cost per
    run, and a task adds Dask's and the part file's (about 20 ms), so larger tasks are cheaper per run
    (benchmarks/RESULTS.md, sweep section: 1000 -> 2000 -> 5000 runs per task).  The default is
    ``points * runs / TARGET_TASKS`` rounded down to a multiple of 500, within
    [:data:`DEFAULT_CHUNK`, :data:`MAX_DEFAULT_CHUNK`]: small sweeps keep tasks of 1000 runs (the
    previous fixed default) and at least :data:`TARGET_TASKS` tasks where tasks of 1000 give as many.
    """
    per = math.floor(points * runs / TARGET_TASKS / 500) * 500
    return min(MAX_DEFAULT_CHUNK, max(DEFAULT_CHUNK, per))


def _is_steering(problem: Any) -> bool:
    return getattr(type(problem), "kind", "") == "steering_scenario"


@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: the job every task shares, the points, the tasks and the manifest."""

    job: Job
    spec: SweepSpec
    points: tuple[SweepPoint, ...]
    tasks: tuple[Task, ...]
    units: Mapping[str, int]
    unit_name: str
    manifest: Mapping[str, Any]
    metric: str | None = None

    @property
    def total_units(self) -> int:
        """Runs (steering) or points (others) in the whole sweep."""
        return sum(self.units.values())


@dataclass
class SweepRun:
    """What :func:`execute` did."""

    plan: SweepPlan
    out: Path
    tasks_run: int = 0
    tasks_skipped: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    wall_time: float = 0.0


def _text_keys(spec: SweepSpec) -> frozenset[str]:
    out = set()
    for key, values in spec.over.items():
        kinds = {"bool" if isinstance(v, bool) else "number" if isinstance(v, (int, float)) else "text"
                 for v in values}
        if len(kinds) > 1:
            out.add(key)
    return frozenset(out)


def plan(problem: Any, spec: SweepSpec, *, solver: str | None = None, options: Mapping[str, Any] | None = None,
         chunk: int | None = None, group: int | None = None, warm_start: bool = True, metric: str | None = None,
         source: str = "") -> SweepPlan:
    """Validate a sweep and cut it into tasks.

    Parameters
    ----------
    problem
        The base problem.
    spec
        Keys, values, combination, runs, seeds.
    solver, options
        Backend and options of a solved problem (default: the problem's best backend).
    chunk
        Runs per task of a steering scenario (default :func:`default_chunk`: 1000 to 5000 runs,
        about :data:`TARGET_TASKS` tasks).
    group
        Points per task of a solved problem (default :data:`DEFAULT_GROUP`).
    warm_start
        Warm-start the solves of a group from the previous point where the backend allows it.
    metric
        The metric to summarise (checked once rows exist).
    source
        The file the sweep came from (for the manifest).

    Raises
    ------
    ConfigError
        An unknown key, a wrong type, ``runs > 1`` for a problem that is solved, bad ``chunk``/``group``.
    ProblemError
        A value breaks its field's rule (the message names key and value).
    """
    __version__ = _version()
    for name, value in (("chunk", chunk), ("group", group)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ConfigError(f"sweep `{name}` must be an integer >= 1 (got {value!r})")
    is_scenario = isinstance(problem, Scenario)
    if spec.runs > 1 and not is_scenario:
        raise ConfigError(f"`runs` = {spec.runs}: Monte Carlo runs apply to scenarios; {type(problem).__name__} is "
                          "solved once per point")
    base_seed = getattr(problem, "seed", None) if "seed" in {f.name for f in dataclasses.fields(problem)} else None
    points = spec.points(base_seed if isinstance(base_seed, int) else None)
    problems = [apply_overrides(problem, p.values, p.seed) for p in points]  # every value validated here
    if solver is not None and not is_scenario:
        from fishocp.core.registry import parse_options, resolve

        backend, profile = resolve(problems[0], solver)
        parse_options(backend.options, {**profile, **(options or {})}, where=f"solver {backend.name!r}")
    elif is_scenario and (solver not in (None, "simulate") or options):
        raise ConfigError(f"{type(problem).__name__} is a scenario: it takes no solver or solver options")
    chunk = chunk or default_chunk(len(points), spec.runs)
    group = group or DEFAULT_GROUP
    tasks: list[Task] = []
    units: dict[str, int] = {}
    if _is_steering(problem):
        unit_name = "runs"
        for p, q in zip(points, problems):
            entries = len(q.controllers) * len(q.channels)
            for lo in range(0, spec.runs, chunk):
                hi = min(lo + chunk, spec.runs)
                t = Task(f"p{p.index:06d}-r{lo:09d}", "steering", (p,), lo, hi)
                tasks.append(t)
                units[t.key] = (hi - lo) * entries
    elif is_scenario:
        unit_name = "points"
        for p in points:
            t = Task(f"p{p.index:06d}", "scenario", (p,))
            tasks.append(t)
            units[t.key] = 1
    else:
        unit_name = "points"
        for lo in range(0, len(points), group):
            members = tuple(points[lo:lo + group])
            t = Task(f"g{members[0].index:06d}-{members[-1].index:06d}", "solve", members)
            tasks.append(t)
            units[t.key] = len(members)
    runs = spec.runs if is_scenario else 1
    job = Job(problem=problem, keys=spec.keys, runs=runs, solver=solver, options=dict(options or {}),
              warm_start=bool(warm_start), version=__version__, text_keys=_text_keys(spec))
    extra = {"solver": solver, "options": dict(options or {}), "chunk": chunk, "group": group,
             "warm_start": bool(warm_start)}
    manifest = {"format": 1, "kind": getattr(problem, "kind", type(problem).__name__), "file": source,
                "fingerprint": spec.fingerprint(problem, extra), "spec": spec.to_dict(), **extra,
                "points": len(points), "tasks": len(tasks), "units": unit_name, "fishocp_version": __version__}
    return SweepPlan(job, spec, tuple(points), tuple(tasks), units, unit_name, manifest, metric)


def execute(sweep_plan: SweepPlan, out: str | Path, *, client: Any = None, workers: int | None = None,
            scheduler: str | None = None, progress: Callable[[int, int], None] | None = None) -> SweepRun:
    """Run the tasks of ``sweep_plan`` that ``out`` does not hold yet, writing a part file per task.

    Parameters
    ----------
    sweep_plan
        From :func:`plan`.
    out
        Output directory (created; an existing one of the same sweep is resumed).
    client, workers, scheduler
        Where to run: see :func:`fishocp.sweep.execute.cluster_client`.
    progress
        ``progress(done, total)`` in :attr:`SweepPlan.unit_name`, once for what is already done and
        after every task.

    Raises
    ------
    ConfigError
        ``out`` holds another sweep or other files, or the scheduler cannot be reached.
    """
    from .execute import cluster_client, probe_scheduler, run_all
    from .store import Store

    start = time.perf_counter()
    if scheduler is not None and client is None:
        probe_scheduler(scheduler)  # before the output directory is touched
    run = SweepRun(sweep_plan, Path(out))
    with Store(out, sweep_plan.manifest) as store:
        finished = store.finished()
        todo = [t for t in sweep_plan.tasks if t.key not in finished]
        run.tasks_skipped = len(sweep_plan.tasks) - len(todo)
        total = sweep_plan.total_units
        done = [total - sum(sweep_plan.units[t.key] for t in todo)]
        if progress is not None:
            progress(done[0], total)

        def on_done(task: Task, table: Any) -> None:
            store.write(task.key, table)
            run.tasks_run += 1
            done[0] += sweep_plan.units[task.key]
            if progress is not None:
                progress(done[0], total)

        def on_error(task: Task, exc: BaseException) -> None:
            run.failed[task.key] = f"{type(exc).__name__}: {exc}"

        if todo:
            with cluster_client(workers, scheduler, client) as c:
                run_all(c, sweep_plan.job, todo, on_done, on_error)
    run.wall_time = time.perf_counter() - start
    return run


def sweep(problem: Any, over: Mapping[str, Sequence[Any]] | None = None, *, runs: int | None = None,
          mode: str | Mode = "product", seeds: str | SeedMode = "common", client: Any = None, out: str | Path | None = None,
          workers: int | None = None, scheduler: str | None = None, chunk: int | None = None, group: int | None = None,
          solver: str | None = None, options: Mapping[str, Any] | None = None, warm_start: bool = True,
          lazy: bool = False, progress: Callable[[int, int], None] | None = None) -> Any:
    """Sweep a problem over parameter values, Monte Carlo runs per point, on Dask; the rows as a DataFrame.

    Parameters
    ----------
    problem
        A problem object, or the path of a problem file (whose ``[sweep]`` table gives the defaults
        of ``over``, ``runs``, ``mode``, ``seeds``, ``chunk``, ``group``, ``warm_start`` and whose
        ``[solve]`` table gives ``solver`` and ``options``).
    over
        ``{key: [values]}``; keys are dotted field paths such as ``"controllers.0.sigma"``.
    runs
        Monte Carlo runs per point (scenarios; default the problem's ``runs``).
    mode
        ``"product"`` (every combination) or ``"zip"``.
    seeds
        ``"common"`` (every point starts from the problem's seed: common random numbers) or
        ``"independent"`` (point ``i`` from :func:`~fishocp.sweep.spec.derived_seed` ``(seed, i)``).
    client
        A :class:`distributed.Client` to run on (default: an embedded LocalCluster, or ``scheduler``).
    out
        Output directory of the Parquet part files (default: a temporary one, deleted afterwards);
        an existing output of the same sweep is resumed.
    workers, scheduler, chunk, group, solver, options, warm_start
        See :func:`plan` and :func:`execute`.
    lazy
        Return a :class:`pyarrow.dataset.Dataset` over the part files instead of a DataFrame
        (needs ``out``).
    progress
        ``progress(done, total)``.

    Returns
    -------
    pandas.DataFrame or pyarrow.dataset.Dataset
        One row per run (steering scenarios) or per point and result entry (see
        :mod:`fishocp.sweep.tasks`), sorted by point, entry and run.

    Raises
    ------
    ConfigError, ProblemError
        Bad input, refused before anything runs; an unreachable scheduler.
    """
    import tempfile

    from .store import read_rows

    source = ""
    table: Mapping[str, Any] = {}
    if isinstance(problem, (str, Path)):
        from .files import read_sweep_file

        f = read_sweep_file(problem)
        source, problem, table = str(f.path), f.problem, f.sweep
        solver = solver if solver is not None else f.solver
        options = options if options is not None else f.options
    spec = SweepSpec(over if over is not None else table.get("over", {}), mode=table.get("mode", mode) if over is None else mode,
                     runs=_default_runs(problem, runs if runs is not None else table.get("runs")),
                     seeds=table.get("seeds", seeds) if over is None else seeds)
    p = plan(problem, spec, solver=solver, options=options, chunk=chunk or table.get("chunk"),
             group=group or table.get("group"), warm_start=table.get("warm_start", warm_start) if over is None else warm_start,
             source=source)
    if lazy and out is None:
        raise ConfigError("`lazy=True` reads the part files where they stay: give `out`")
    if out is None:
        with tempfile.TemporaryDirectory(prefix="fishocp-sweep-") as tmp:
            result = execute(p, Path(tmp) / "out", client=client, workers=workers, scheduler=scheduler, progress=progress)
            _raise_failed(result)
            return read_rows(result.out)
    result = execute(p, out, client=client, workers=workers, scheduler=scheduler, progress=progress)
    _raise_failed(result)
    return read_rows(result.out, lazy=lazy)


def _version() -> str:
    """fishocp's installed version (read without importing the root package, which sits above every layer)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fishocp")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree without installing
        return "unknown"


def _default_runs(problem: Any, runs: Any) -> int:
    if runs is not None:
        return runs
    value = getattr(problem, "runs", 1) if isinstance(problem, Scenario) else 1
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 1 else 1


def _raise_failed(result: SweepRun) -> None:
    if result.failed:
        from fishocp.core.errors import SolveFailed

        first = next(iter(result.failed.items()))
        raise SolveFailed(f"{len(result.failed)} task(s) could not run (e.g. {first[0]}: {first[1]}); "
                          f"the other rows are in {result.out}; re-run with the same out to retry them")

