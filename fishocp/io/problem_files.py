"""Problem files <-> problem objects.

A problem file is TOML with a top-level ``kind`` naming a registered problem
class, the problem's own fields (the schema is derived from the dataclass, not
written twice), optional metadata (``title``, ``source``) and an optional
``[solve]`` table::

    kind = "bcd_min_time_depth_change"
    title = "Fig. 5.12: dive from 5 m to 6 m"
    start = 5.0
    target = 6.0

    [solve]
    solver = "ipopt"                 # primary solver (default: the problem's best)
    options = { intervals = 200 }
    [[solve.compare]]                # further solves reported side by side
    problem = "virtual"              # "self" (default) or a derived problem
    solver = "analytic"

Unknown keys anywhere raise :class:`~fishocp.core.errors.ConfigError` naming the
file, the table and the key.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fishocp.core.errors import ConfigError
from fishocp.core.registry import problem_kind
from fishocp.core.schema import check_keys, read_toml

__all__ = ["load", "read_problem_file", "ProblemFile", "CompareSpec"]

@dataclass(frozen=True)
class CompareSpec:
    """One further solve to report beside the primary one.

    Attributes
    ----------
    solver
        Backend name or profile path.
    problem
        ``"self"`` or the name of a derived-problem method of the primary problem
        (e.g. ``"virtual"`` for :meth:`BCDMinTimeDepthChange.virtual`).
    options
        Backend options.
    """

    solver: str
    problem: str = "self"
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ProblemFile:
    """A problem file: the problem plus how to solve and compare it."""

    path: Path
    problem: Any
    title: str = ""
    source: str = ""
    solver: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    compare: tuple[CompareSpec, ...] = ()


def _import_problem_packages() -> None:
    """Import the packages whose modules define (and thereby register) every problem kind."""
    import fishocp.applications  # noqa: F401
    import fishocp.control.mpc_scenarios  # noqa: F401  (kinds "linear_mpc", "nonlinear_mpc")
    import fishocp.problems  # noqa: F401


def load(path: str | Path) -> Any:
    """Load the problem object described by a problem file.

    Raises
    ------
    ConfigError
        Missing/malformed file, unknown kind or unknown key.
    ProblemError
        A value breaks the problem's rules.
    """
    return read_problem_file(path).problem


def read_problem_file(path: str | Path) -> ProblemFile:
    """Read a problem file with its ``[solve]`` table."""
    path = Path(path)
    data = read_toml(path)
    _import_problem_packages()
    cls = problem_kind(data.get("kind"), where=str(path))
    solve_table = data.get("solve", {})
    problem = cls.from_table(data, where=str(path))
    if not isinstance(solve_table, Mapping):
        raise ConfigError(f"{path}: 'solve' must be a table")
    check_keys(solve_table, {"solver", "options", "compare"}, f"{path} [solve]")
    compare = []
    for i, entry in enumerate(solve_table.get("compare", [])):
        where = f"{path} [[solve.compare]] #{i + 1}"
        if not isinstance(entry, Mapping) or "solver" not in entry:
            raise ConfigError(f"{where}: each compare entry is a table with a 'solver' key")
        check_keys(entry, {"solver", "problem", "options"}, where)
        compare.append(CompareSpec(entry["solver"], entry.get("problem", "self"), dict(entry.get("options", {}))))
    return ProblemFile(
        path=path,
        problem=problem,
        title=str(data.get("title", "")),
        source=str(data.get("source", "")),
        solver=solve_table.get("solver"),
        options=dict(solve_table.get("options", {})),
        compare=tuple(compare),
    )


