"""The file schema of a problem, derived from its dataclass fields.

``from_mapping(cls, table, where)`` builds a dataclass from a TOML table: the
field types say how each value is checked and converted, so the schema is never
written twice.  ``read_toml`` parses a file and reports a missing or malformed
one as a :class:`~fishocp.core.errors.ConfigError`.
"""
from __future__ import annotations

import dataclasses
import enum
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import ConfigError, ProblemError

__all__ = ["read_toml", "from_mapping", "check_keys", "build"]


def read_toml(path: str | Path, what: str = "problem file") -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable, binary or malformed file is a ConfigError naming it."""
    from .files import read_text

    path = Path(path)
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed TOML: tables or arrays nested too deeply") from None



def check_keys(table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    """Refuse keys of ``table`` outside ``allowed``, naming them, the place and what is allowed."""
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
        raise ConfigError(f"{where}: expected a table for {cls.__name__} (got {_short(data)})")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    check_keys(data, set(fields), where)
    hints = typing.get_type_hints(cls)
    kwargs = {name: _convert(hints[name], value, f"{where}: `{name}`", _default(fields[name]))
              for name, value in data.items()}
    if base is None and hasattr(cls, "seed") and callable(cls.seed):
        base = cls.seed()
    if base is not None:
        return build(lambda: dataclasses.replace(base, **kwargs), where)
    return build(lambda: cls(**kwargs), where)


def build(make: Any, where: str) -> Any:
    """Call ``make()``; whatever it raises becomes a fishocp error naming ``where``.

    A :class:`ProblemError` is prefixed with ``where``; a ``TypeError`` (a missing
    or misplaced field) becomes a :class:`ConfigError`; any other builtin error
    raised while validating values (``ValueError``, ``OverflowError``, ...) becomes
    a :class:`ProblemError`, so no raw builtin exception leaves a file load.
    """
    try:
        return make()
    except ConfigError:
        raise
    except ProblemError as exc:
        text = str(exc)
        raise ProblemError(text if text.startswith(where) else f"{where}: {text}") from exc
    except TypeError as exc:  # a required field is missing, or a value of the wrong type reached the code
        raise ConfigError(f"{where}: {exc}") from exc
    except MemoryError as exc:
        raise ProblemError(f"{where}: the values ask for more memory than there is") from exc
    except RecursionError as exc:
        raise ProblemError(f"{where}: the values are nested too deeply") from exc
    except (ValueError, ArithmeticError, LookupError, AttributeError) as exc:
        raise ProblemError(f"{where}: invalid value ({type(exc).__name__}: {exc})") from exc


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
            raise ConfigError(f"{where} must be a number (got {_short(value)})")
        try:
            return float(value)
        except OverflowError:
            raise ProblemError(f"{where} = {_short(value)} is too large for a float") from None
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer (got {_short(value)})")
        return value
    if tp is bool or tp is str:
        if not isinstance(value, tp):
            raise ConfigError(f"{where} must be a {tp.__name__} (got {_short(value)})")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"{where}: {_short(value)} is not one of {[m.value for m in tp]}") from exc
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, where, default if isinstance(default, tp) else None)
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be an array (got {_short(value)})")
        args = typing.get_args(tp)
        item = args[0] if args else Any
        return tuple(_convert(item, v, where) for v in value)
    return value


def _short(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (a hostile file may hold megabytes in one value)."""
    try:
        text = repr(value)
    except RecursionError:
        text = f"<{type(value).__name__} nested too deeply>"
    return text if len(text) <= limit else text[:limit - 3] + "..."
