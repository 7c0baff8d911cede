"""What a sweep varies: keys (dotted paths into a problem), value lists, cartesian product or zip.

A key names a field of the problem, or a field of a nested dataclass through dotted steps:
``sigma`` is not a field of :class:`~fishocp.applications.steering.scenario.SteeringScenario`,
``controllers.0.sigma`` is (entry 0 of the ``controllers`` tuple, its ``sigma``);
``channels.1.burst.loss_bad`` reaches a field of an optional nested table.  A value is converted
by the field's type as in a problem file (:func:`fishocp.core.schema.from_mapping`: integers
where floats are expected, strings for enums) and validated by the dataclass itself, so a bad
value is refused with the same rule a problem file would report -- before anything runs.
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import itertools
import json
import math
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.schema import from_mapping

__all__ = ["SweepSpec", "SweepPoint", "Mode", "SeedMode", "apply_overrides", "parse_set", "derived_seed"]


class Mode(enum.StrEnum):
    """How the value lists of several keys combine."""

    PRODUCT = "product"
    """Every combination (the last key varies fastest)."""
    ZIP = "zip"
    """Element by element; every list has the same length."""


class SeedMode(enum.StrEnum):
    """Which seed each point's runs start from."""

    COMMON = "common"
    """Every point uses the problem's own seed: run ``r`` sees the same noise at every point
    (common random numbers, so differences between points are not sampling noise)."""
    INDEPENDENT = "independent"
    """Point ``i`` uses :func:`derived_seed` ``(seed, i)``."""


def derived_seed(base: int, point: int) -> int:
    """The seed of point ``point`` under :attr:`SeedMode.INDEPENDENT`: ``SeedSequence([base, point])``'s first 63-bit word."""
    import numpy as np

    word = np.random.SeedSequence([int(base), int(point)]).generate_state(1, np.uint64)[0]
    return int(word >> np.uint64(1))


@dataclass(frozen=True)
class SweepPoint:
    """One point: its index, the value of every key, and the seed its runs start from (``None``: no seed field)."""

    index: int
    values: Mapping[str, Any]
    seed: int | None = None


def _jsonish(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, (list, tuple)):
        return [_jsonish(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _jsonish(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


@dataclass(frozen=True)
class SweepSpec:
    """The keys, their values and how they combine.

    Parameters
    ----------
    over
        ``{key: [values...]}`` (insertion order is the order of the grid axes).
    mode
        :class:`Mode`.
    runs
        Monte Carlo runs per point (scenarios), >= 1.
    seeds
        :class:`SeedMode`.

    Raises
    ------
    ConfigError
        No key, a key that is not a string, a value list that is empty or not a list, zipped lists
        of different lengths, ``runs`` not an integer >= 1, an unknown mode.
    """

    over: Mapping[str, tuple[Any, ...]]
    mode: Mode = Mode.PRODUCT
    runs: int = 1
    seeds: SeedMode = SeedMode.COMMON

    def __post_init__(self) -> None:
        if not isinstance(self.over, Mapping) or not self.over:
            raise ConfigError(f"a sweep needs at least one key with a list of values (got {self.over!r})")
        over: dict[str, tuple[Any, ...]] = {}
        for key, values in self.over.items():
            if not isinstance(key, str) or not key:
                raise ConfigError(f"sweep keys are dotted field paths such as 'controllers.0.sigma' (got {key!r})")
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
                raise ConfigError(f"sweep key `{key}`: the values must be a list (got {values!r})")
            if len(values) == 0:
                raise ConfigError(f"sweep key `{key}`: the value list is empty")
            over[key] = tuple(values)
        object.__setattr__(self, "over", over)
        try:
            object.__setattr__(self, "mode", Mode(self.mode))
        except ValueError:
            raise ConfigError(f"sweep `mode` must be one of {[m.value for m in Mode]} (got {self.mode!r})") from None
        try:
            object.__setattr__(self, "seeds", SeedMode(self.seeds))
        except ValueError:
            raise ConfigError(f"sweep `seeds` must be one of {[m.value for m in SeedMode]} (got {self.seeds!r})") from None
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ConfigError(f"sweep `runs` must be an integer >= 1 (got {self.runs!r})")
        if self.mode is Mode.ZIP:
            lengths = {k: len(v) for k, v in over.items()}
            if len(set(lengths.values())) > 1:
                raise ConfigError(f"zipped sweep keys need value lists of one length (got {lengths})")

    @property
    def keys(self) -> tuple[str, ...]:
        """The swept keys, in axis order."""
        return tuple(self.over)

    def combinations(self) -> list[dict[str, Any]]:
        """The value of every key at every point, in point order."""
        keys = self.keys
        lists = [self.over[k] for k in keys]
        rows = zip(*lists) if self.mode is Mode.ZIP else itertools.product(*lists)
        return [dict(zip(keys, row)) for row in rows]

    def points(self, base_seed: int | None) -> list[SweepPoint]:
        """The points; ``base_seed`` is the problem's seed after the overrides (``None`` without a seed field)."""
        out = []
        for i, values in enumerate(self.combinations()):
            seed = values.get("seed", base_seed)
            if seed is not None and self.seeds is SeedMode.INDEPENDENT and "seed" not in values:
                seed = derived_seed(seed, i)
            out.append(SweepPoint(i, values, seed))
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe description (for the output's manifest)."""
        return {"over": {k: _jsonish(list(v)) for k, v in self.over.items()}, "mode": self.mode.value,
                "runs": self.runs, "seeds": self.seeds.value}

    def fingerprint(self, problem: Any, extra: Mapping[str, Any] | None = None) -> str:
        """A hash of the base problem, the spec and ``extra`` (what makes two sweeps the same sweep)."""
        text = repr(problem) + json.dumps({**self.to_dict(), **_jsonish(dict(extra or {}))}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------------------------
# applying a point to a problem


def _field_types(obj: Any) -> Mapping[str, Any]:
    """The resolved field types of ``obj``'s class (resolved once per class: the string annotations are costly)."""
    return _class_field_types(type(obj))


@functools.cache
def _class_field_types(cls: type) -> Mapping[str, Any]:
    return types.MappingProxyType(typing.get_type_hints(cls))


@functools.cache
def _holder(cls: type, name: str) -> type:
    """A one-field dataclass with the type of field ``name`` of ``cls`` (made once per class and field)."""
    return dataclasses.make_dataclass("SweepValue", [(name, _class_field_types(cls)[name])])


def _unwrap_optional(tp: Any) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _set(obj: Any, parts: list[str], value: Any, key: str) -> Any:
    """A copy of dataclass ``obj`` with the field at ``parts`` set to ``value`` (converted and validated)."""
    if not dataclasses.is_dataclass(obj):
        raise ConfigError(f"unknown sweep key `{key}`: {'.'.join(parts)!r} is below {obj!r}, which has no fields")
    name, rest = parts[0], parts[1:]
    fields = {f.name: f for f in dataclasses.fields(obj) if f.init}
    if name not in fields:
        raise ConfigError(f"unknown sweep key `{key}`: {type(obj).__name__} has no field {name!r}; "
                          f"fields: {sorted(fields)}")
    where = f"sweep key `{key}` = {value!r}"
    if not rest:
        return _relabel(obj, _replace(obj, name, _convert(obj, name, value, where), where), name)
    current = getattr(obj, name)
    tp = _unwrap_optional(_field_types(obj)[name])
    if isinstance(current, tuple):
        step = rest[0]
        try:
            i = int(step)
        except ValueError:
            raise ConfigError(f"unknown sweep key `{key}`: `{name}` is a list; the next step must be an index "
                              f"(got {step!r})") from None
        if not -len(current) <= i < len(current):
            raise ConfigError(f"unknown sweep key `{key}`: `{name}` has {len(current)} entries (index {i})")
        items = list(current)
        if rest[1:]:
            items[i] = _set(items[i], rest[1:], value, key)
            return _replace(obj, name, tuple(items), where)
        items[i] = value
        return _replace(obj, name, _convert(obj, name, [_jsonish(v) for v in items], where), where)
    if current is None and isinstance(tp, type) and dataclasses.is_dataclass(tp):
        current = tp.seed() if callable(getattr(tp, "seed", None)) else tp()
    return _replace(obj, name, _set(current, rest, value, key), where)


def _convert(obj: Any, name: str, value: Any, where: str) -> Any:
    """``value`` converted by the type of field ``name`` of ``obj``, as a problem file's value would be.

    The conversion runs on a one-field dataclass of that type, so that only the value's own
    rules apply here; the owner's rules apply when it is rebuilt (:func:`_replace`).
    """
    return getattr(from_mapping(_holder(type(obj), name), {name: value}, where=where), name)


def _replace(obj: Any, name: str, value: Any, where: str) -> Any:
    """``obj`` with field ``name`` set, validated; through the class's own ``replace`` when it has one
    (a problem that derives fields, such as a tomography problem's trajectories, says there how)."""
    own = getattr(type(obj), "replace", None)
    try:
        return own(obj, **{name: value}) if callable(own) else dataclasses.replace(obj, **{name: value})
    except ProblemError as exc:
        raise ProblemError(f"{where}: {exc}") from exc


def _set_together(obj: Any, values: Mapping[str, Any]) -> Any:
    """``obj`` with several of its own fields set in one validated rebuild."""
    fields = {f.name for f in dataclasses.fields(obj) if f.init}
    converted = {}
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(f"unknown sweep key `{key}`: {type(obj).__name__} has no field {key!r}; "
                              f"fields: {sorted(fields)}")
        converted[key] = _convert(obj, key, value, f"sweep key `{key}` = {value!r}")
    where = "sweep point " + ", ".join(f"`{k}` = {v!r}" for k, v in values.items())
    own = getattr(type(obj), "replace", None)
    try:
        new = own(obj, **converted) if callable(own) else dataclasses.replace(obj, **converted)
    except ProblemError as exc:
        raise ProblemError(f"{where}: {exc}") from exc
    for key in converted:
        new = _relabel(obj, new, key)
    return new


def _relabel(old: Any, new: Any, changed: str) -> Any:
    """Keep a label derived from the fields derived: ``ControllerSpec(kind="petc", sigma=0.2).name`` is
    "PETC σ=0.2", so after ``sigma = 0.5`` it must read "PETC σ=0.5" (a label the user wrote stays)."""
    if changed == "name" or "name" not in {f.name for f in dataclasses.fields(old)}:
        return new
    try:
        if dataclasses.replace(old, name="").name != old.name:
            return new
        return dataclasses.replace(new, name="")
    except (ProblemError, ConfigError, TypeError):  # a class that refuses an empty name derives none
        return new


def apply_overrides(problem: Any, values: Mapping[str, Any], seed: int | None = None) -> Any:
    """``problem`` with every ``key = value`` of ``values`` set, and its ``seed`` field set to ``seed``.

    Raises
    ------
    ConfigError
        A key is not a (dotted) field path of the problem; a value has the wrong type.
    ProblemError
        A value breaks the field's rule (the message names key, value and rule).
    """
    out = problem
    top = {k: v for k, v in values.items() if "." not in k}
    if len(top) > 1:  # set together: a start and target swept jointly are checked as a pair, not one at a time
        out = _set_together(out, top)
    for key, value in values.items():
        if key in top and len(top) > 1:
            continue
        try:
            out = _set(out, key.split("."), value, key)
        except ProblemError as exc:
            if f"`{key}`" in str(exc):
                raise
            raise ProblemError(f"sweep key `{key}` = {value!r}: {exc}") from exc
    if seed is not None and "seed" not in values and "seed" in {f.name for f in dataclasses.fields(out)}:
        out = dataclasses.replace(out, seed=seed)
    return out


def parse_set(text: str) -> tuple[str, list[Any]]:
    """``"key=v1,v2,..."`` (a ``--set`` option) -> ``(key, [v1, v2, ...])``.

    Each value is read as a TOML value (``0.1``, ``3``, ``true``, ``"text"``, ``inf``) and, when it
    is not one, kept as a string (``petc``, ``seed_calibrated``).

    Raises
    ------
    ConfigError
        No ``=``, an empty key, or no values.
    """
    if "=" not in text:
        raise ConfigError(f"--set expects KEY=V1,V2,... (got {text!r})")
    key, _, rest = text.partition("=")
    key = key.strip()
    if not key:
        raise ConfigError(f"--set expects KEY=V1,V2,... with a key (got {text!r})")
    items = [v.strip() for v in rest.split(",")] if rest.strip() else []
    if not items or any(v == "" for v in items):
        raise ConfigError(f"sweep key `{key}`: the value list is empty or has an empty entry (got {rest!r})")
    values = []
    for item in items:
        try:
            values.append(tomllib.loads(f"v = {item}")["v"])
        except tomllib.TOMLDecodeError:
            values.append(item)
    return key, values
