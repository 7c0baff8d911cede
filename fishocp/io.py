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

Unknown keys anywhere raise :class:`~fishocp.errors.ConfigError` naming the
file, the table and the key.
"""
from __future__ import annotations

import dataclasses
import enum
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError, ProblemError

__all__ = ["load", "read_problem_file", "read_toml", "ProblemFile", "CompareSpec", "register_kind", "from_mapping", "problem_kinds"]

_KINDS: dict[str, type] = {}
_META_KEYS = {"kind", "title", "source", "description"}


def register_kind(cls: type) -> type:
    """Class decorator: make a problem dataclass loadable from files by its ``kind``."""
    _KINDS[cls.kind] = cls
    return cls


def problem_kinds() -> dict[str, type]:
    """The registered problem kinds."""
    return dict(_KINDS)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing or malformed file is a ConfigError."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: no such file") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML: {exc}") from exc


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
    kind = data.get("kind")
    if kind not in _KINDS:
        raise ConfigError(f"{path}: unknown or missing 'kind' {kind!r}; known kinds: {sorted(_KINDS)}")
    cls = _KINDS[kind]
    solve_table = data.get("solve", {})
    body = {k: v for k, v in data.items() if k not in _META_KEYS | {"solve"}}
    problem = from_mapping(cls, body, where=f"{path}")
    if not isinstance(solve_table, Mapping):
        raise ConfigError(f"{path}: 'solve' must be a table")
    _check_keys(solve_table, {"solver", "options", "compare"}, f"{path} [solve]")
    compare = []
    for i, entry in enumerate(solve_table.get("compare", [])):
        where = f"{path} [[solve.compare]] #{i + 1}"
        if not isinstance(entry, Mapping) or "solver" not in entry:
            raise ConfigError(f"{where}: each compare entry is a table with a 'solver' key")
        _check_keys(entry, {"solver", "problem", "options"}, where)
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


def _check_keys(table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")


def from_mapping(cls: type, data: Mapping[str, Any], where: str, base: Any = None) -> Any:
    """Build dataclass ``cls`` from a mapping, deriving the schema from its fields.

    Floats accept TOML integers and ``inf``; tuples are arrays; enums take their
    value.  A nested dataclass is a table of overrides of the field's own default
    (e.g. ``Fish2DParams.seed_calibrated()`` where the field says so), or of the
    class's ``seed()`` preset when the field has no default.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a table for {cls.__name__} (got {data!r})")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    _check_keys(data, set(fields), where)
    hints = typing.get_type_hints(cls)
    kwargs = {name: _convert(hints[name], value, f"{where}: `{name}`", _default(fields[name]))
              for name, value in data.items()}
    if base is None and hasattr(cls, "seed") and callable(cls.seed):
        base = cls.seed()
    if base is not None:
        try:
            return dataclasses.replace(base, **kwargs)
        except ProblemError as exc:
            raise ProblemError(f"{where}: {exc}") from exc
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a required field is missing
        raise ConfigError(f"{where}: {exc}") from exc


def _default(f: dataclasses.Field) -> Any:
    """The field's default value (calling its factory), or None."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def _convert(tp: Any, value: Any, where: str, default: Any = None) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return _convert(args[0], value, where, default)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number (got {value!r})")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer (got {value!r})")
        return value
    if tp is bool or tp is str:
        if not isinstance(value, tp):
            raise ConfigError(f"{where} must be a {tp.__name__} (got {value!r})")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError as exc:
            raise ConfigError(f"{where}: {value!r} is not one of {[m.value for m in tp]}") from exc
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, where, default if isinstance(default, tp) else None)
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be an array (got {value!r})")
        args = typing.get_args(tp)
        item = args[0] if args else Any
        return tuple(_convert(item, v, where) for v in value)
    return value


def finite_or_inf(value: float) -> float | str:
    """A float for TOML/JSON output, with infinities written as strings."""
    return value if math.isfinite(value) else ("inf" if value > 0 else "-inf")
