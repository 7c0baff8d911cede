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


def _path(path: Any) -> Path:
    if isinstance(path, Path):
        return path
    if isinstance(path, str) and path:
        return Path(path)
    raise ConfigError(f"a problem file path must be a non-empty string or a Path (got {type(path).__name__} {path!r:.60})")


def _solver_name(value: Any, where: str) -> str | None:
    if value is None or isinstance(value, str):
        return value
    raise ConfigError(f"{where}: `solver` must be a string, a backend name or a profile path (got {type(value).__name__})")


def _options(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: `options` must be a table of name = value (got {type(value).__name__} {value!r:.60})")
    return dict(value)


def _text(data: Mapping[str, Any], key: str, where: str) -> str:
    value = data.get(key, "")
    if not isinstance(value, str):
        raise ConfigError(f"{where}: `{key}` must be a string (got {type(value).__name__})")
    return value


def read_problem_file(path: str | Path) -> ProblemFile:
    """Read a problem file with its ``[solve]`` table.

    Raises
    ------
    ConfigError
        The file cannot be read or parsed, or a key is unknown or of the wrong type.
    ProblemError
        A value breaks the problem's rules.
    """
    path = _path(path)
    data = read_toml(path)
    _import_problem_packages()
    cls = problem_kind(data.get("kind"), where=str(path))
    title, source = _text(data, "title", str(path)), _text(data, "source", str(path))
    _text(data, "description", str(path))
    solve_table = data.get("solve", {})
    if not isinstance(solve_table, Mapping):
        raise ConfigError(f"{path}: `solve` must be a table (got {type(solve_table).__name__})")
    where = f"{path} [solve]"
    check_keys(solve_table, {"solver", "options", "compare"}, where)
    solver = _solver_name(solve_table.get("solver"), where)
    options = _options(solve_table.get("options", {}), where)
    entries = solve_table.get("compare", [])
    if not isinstance(entries, list):
        raise ConfigError(f"{where}: `compare` must be an array of tables ([[solve.compare]]), got {type(entries).__name__}")
    problem = cls.from_table(data, where=str(path))
    compare = []
    for i, entry in enumerate(entries):
        where = f"{path} [[solve.compare]] #{i + 1}"
        if not isinstance(entry, Mapping) or "solver" not in entry:
            raise ConfigError(f"{where}: each compare entry is a table with a 'solver' key")
        check_keys(entry, {"solver", "problem", "options"}, where)
        name = entry.get("problem", "self")
        if not isinstance(name, str):
            raise ConfigError(f"{where}: `problem` must be a string, 'self' or a derived problem (got {type(name).__name__})")
        if name != "self" and name not in getattr(cls, "derived_problems", ()):
            raise ConfigError(f"{where}: unknown derived problem {name!r}; allowed: {['self', *cls.derived_problems]}")
        compare.append(CompareSpec(_solver_name(entry["solver"], where), name, _options(entry.get("options", {}), where)))
    return ProblemFile(path=path, problem=problem, title=title, source=source, solver=solver, options=options,
                       compare=tuple(compare))
