"""Sweep files: a problem file with a ``[sweep]`` table.

::

    kind = "steering_scenario"
    ...                                  # the problem's own fields, as in any problem file

    [sweep]
    mode = "product"                     # or "zip"
    runs = 100                           # Monte Carlo runs per point (scenarios)
    seeds = "common"                     # or "independent"
    metric = "mse_total"                 # summarised and plotted
    chunk = 2000                         # runs per task (steering scenarios; default 1000-5000, ~32 tasks)
    group = 10                           # points per task (solved problems, warm-started along it)
    warm_start = true

    [sweep.over]
    "controllers.0.sigma" = [0.1, 0.2, 0.3]
    "channels.0.loss" = [0.0, 0.1, 0.2]

Without a ``[sweep]`` table the file is an ordinary problem file, swept by ``--set`` options.
The ``[solve]`` table gives the solver and options of solved problems; its ``compare`` entries
are not swept.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fishocp.core.errors import ConfigError
from fishocp.core.registry import problem_kind
from fishocp.core.schema import check_keys, read_toml

__all__ = ["SweepFile", "read_sweep_file", "SWEEP_KEYS"]

SWEEP_KEYS = {"over", "mode", "runs", "seeds", "metric", "chunk", "group", "warm_start"}


@dataclass(frozen=True)
class SweepFile:
    """A problem file with its ``[sweep]`` and ``[solve]`` tables."""

    path: Path
    problem: Any
    title: str = ""
    sweep: Mapping[str, Any] = field(default_factory=dict)
    solver: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)


def read_sweep_file(path: str | Path) -> SweepFile:
    """Read a problem file and its optional ``[sweep]`` table.

    Raises
    ------
    ConfigError
        Missing or malformed file, unknown kind, unknown key (in the problem or the ``[sweep]`` table).
    ProblemError
        A value of the problem breaks its rules.
    """
    import fishocp.applications  # noqa: F401  (register every problem kind)
    import fishocp.problems  # noqa: F401

    path = Path(path)
    data = read_toml(path)
    table = data.pop("sweep", {})
    if not isinstance(table, Mapping):
        raise ConfigError(f"{path}: 'sweep' must be a table")
    check_keys(table, SWEEP_KEYS, f"{path} [sweep]")
    over = table.get("over", {})
    if not isinstance(over, Mapping):
        raise ConfigError(f"{path} [sweep]: 'over' must be a table of key = [values]")
    cls = problem_kind(data.get("kind"), where=str(path))
    problem = cls.from_table(data, where=str(path))
    solve = data.get("solve", {})
    if not isinstance(solve, Mapping):
        raise ConfigError(f"{path}: 'solve' must be a table")
    check_keys(solve, {"solver", "options", "compare"}, f"{path} [solve]")
    options = solve.get("options", {})
    if not isinstance(options, Mapping):
        raise ConfigError(f"{path} [solve]: 'options' must be a table")
    return SweepFile(path=path, problem=problem, title=str(data.get("title", "")), sweep=dict(table),
                     solver=solve.get("solver"), options=dict(options))
