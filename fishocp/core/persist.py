"""Saving results to one ``.npz`` file and reading them back exactly.

The file is a NumPy archive: every array of the object is one entry, and the entry
``__fishocp__`` holds a JSON description of the object that refers to them.  The
description records each dataclass, enum and fishocp object by its import path,
so reading back rebuilds the same types with the same values (bit for bit for
arrays and floats) without running any validation again.  Nothing is pickled:
reading a file never executes code from it, and only classes and functions of
fishocp (and the few library types below) can be named in it.

Library types written by value: python-control ``StateSpace`` (A, B, C, D, dt,
names), CasADi ``Function`` (its own serialisation) and SciPy sparse matrices.
"""
from __future__ import annotations

import dataclasses
import enum
import importlib
import io
import json
import math
import types
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["FORMAT", "VERSION", "encode", "decode", "save_object", "load_object"]

FORMAT = "fishocp-result"
VERSION = 1
_META = "__fishocp__"
_ALLOWED_ROOTS = ("fishocp",)


class _Encoder:
    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}
        self._memo: dict[int, Any] = {}
        self._alive: list[Any] = []

    def array(self, arr: np.ndarray) -> dict[str, Any]:
        key = f"a{len(self.arrays)}"
        self.arrays[key] = np.ascontiguousarray(arr)
        return {"$array": key, "writeable": bool(arr.flags.writeable)}

    def remember(self, value: Any) -> int:
        self._memo[id(value)] = len(self._memo)
        self._alive.append(value)  # keeps ids unique while encoding
        return self._memo[id(value)]

    def key(self, k: Any) -> Any:
        """A dict key; an int that is the ``id()`` of an object already written is written as a reference to it."""
        if type(k) is int and k in self._memo:
            return {"$idof": self._memo[k]}
        return self(k)

    def __call__(self, value: Any) -> Any:  # noqa: C901 - one branch per kind of value
        if isinstance(value, enum.Enum):
            return {"$enum": _path_of(type(value)), "name": value.name}
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, int) and not isinstance(value, enum.Enum):
            return value if type(value) is int else {"$int": _path_of(type(value)), "value": int(value)}
        if isinstance(value, float) and type(value) is float:
            return value if math.isfinite(value) else {"$float": repr(value)}
        if isinstance(value, complex):
            return {"$complex": [self(value.real), self(value.imag)]}
        if isinstance(value, np.generic):
            return {"$scalar": self.array(np.asarray(value))}
        if isinstance(value, np.ndarray):
            if value.dtype.hasobject:
                return {"$objects": [self(v) for v in value.ravel()], "shape": list(value.shape),
                        "writeable": bool(value.flags.writeable)}
            return self.array(value)
        if isinstance(value, tuple) and not hasattr(value, "_fields"):
            return {"$tuple": [self(v) for v in value]}
        if isinstance(value, list):
            return [self(v) for v in value]
        if isinstance(value, (dict, types.MappingProxyType)):
            return {"$dict": [[self.key(k), self(v)] for k, v in value.items()],
                    "proxy": isinstance(value, types.MappingProxyType)}
        if isinstance(value, (set, frozenset)):
            return {"$set": [self(v) for v in value], "frozen": isinstance(value, frozenset)}
        if isinstance(value, (types.FunctionType, type)) and not _is_local(value):
            return {"$ref": _path_of(value)}
        if isinstance(value, types.MethodType):
            return {"$method": value.__func__.__name__, "self": self(value.__self__)}
        if id(value) in self._memo:
            return {"$same": self._memo[id(value)]}
        special = _encode_library(value, self)
        if special is not None:
            return special
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            ident = self.remember(value)
            state = {f.name: self(getattr(value, f.name)) for f in dataclasses.fields(value)
                     if hasattr(value, f.name)}
            return {"$dataclass": _path_of(type(value)), "id": ident, "fields": state}
        if hasattr(value, "__dict__") and type(value).__module__.split(".")[0] in _ALLOWED_ROOTS:
            ident = self.remember(value)
            return {"$object": _path_of(type(value)), "id": ident,
                    "state": {k: self(v) for k, v in vars(value).items()}}
        raise ConfigError(f"cannot save a value of type {type(value).__module__}.{type(value).__qualname__} "
                          f"({'a local function' if isinstance(value, types.FunctionType) else 'unknown to the format'})")


def _is_local(obj: Any) -> bool:
    return "<locals>" in getattr(obj, "__qualname__", "<locals>") or "<lambda>" in getattr(obj, "__qualname__", "")


def _path_of(obj: Any) -> str:
    module, qualname = obj.__module__, obj.__qualname__
    if module.split(".")[0] not in _ALLOWED_ROOTS and module not in ("builtins", "numpy"):
        raise ConfigError(f"cannot save a reference to {module}.{qualname}: only fishocp's own types and functions")
    return f"{module}:{qualname}"


def _resolve(path: str) -> Any:
    module, _, qualname = path.partition(":")
    if module.split(".")[0] not in _ALLOWED_ROOTS and module not in ("builtins", "numpy"):
        raise ConfigError(f"the file names {module}.{qualname}, which is not one of fishocp's types")
    try:
        obj: Any = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"the file names {module}.{qualname}, which this fishocp does not have ({exc})") from None
    return obj


def _encode_library(value: Any, enc: _Encoder) -> dict[str, Any] | None:
    module = type(value).__module__.split(".")[0]
    if module == "control" and type(value).__name__ == "StateSpace":
        return {"$statespace": {k: enc(np.asarray(getattr(value, k))) for k in ("A", "B", "C", "D")},
                "dt": enc(value.dt), "name": value.name,
                "inputs": list(value.input_labels), "outputs": list(value.output_labels),
                "states": list(value.state_labels)}
    if module == "casadi" and type(value).__name__ == "Function":
        return {"$casadi_function": value.serialize(), "id": enc.remember(value)}
    if module == "casadi" and type(value).__name__ == "DM":
        return {"$casadi_dm": enc(np.asarray(value))}
    if module == "scipy" and hasattr(value, "tocoo") and hasattr(value, "format"):
        coo = value.tocoo()
        return {"$sparse": value.format, "shape": list(value.shape), "data": enc(coo.data), "row": enc(coo.row),
                "col": enc(coo.col)}
    return None


class _Decoder:
    def __init__(self, arrays: Mapping[str, np.ndarray]) -> None:
        self.arrays = arrays
        self._memo: dict[int, Any] = {}

    def array(self, spec: Mapping[str, Any]) -> np.ndarray:
        try:
            arr = np.array(self.arrays[spec["$array"]])
        except KeyError:
            raise ConfigError(f"the file refers to a missing array {spec['$array']!r}") from None
        arr.flags.writeable = bool(spec.get("writeable", True))
        return arr

    def __call__(self, value: Any) -> Any:  # noqa: C901
        if not isinstance(value, (dict, list)):
            return value
        if isinstance(value, list):
            return [self(v) for v in value]
        if "$array" in value:
            return self.array(value)
        if "$float" in value:
            return float(value["$float"])
        if "$int" in value:
            return _resolve(value["$int"])(value["value"])
        if "$complex" in value:
            re_, im = value["$complex"]
            return complex(self(re_), self(im))
        if "$scalar" in value:
            return self.array(value["$scalar"])[()]
        if "$objects" in value:
            items = [self(v) for v in value["$objects"]]
            arr = np.empty(len(items), dtype=object)
            arr[:] = items
            arr = arr.reshape(value["shape"])
            arr.flags.writeable = bool(value.get("writeable", True))
            return arr
        if "$enum" in value:
            return _resolve(value["$enum"])[value["name"]]
        if "$tuple" in value:
            return tuple(self(v) for v in value["$tuple"])
        if "$idof" in value:
            return id(self._memo[value["$idof"]])
        if "$dict" in value:
            out = {_hashable(self(k)): self(v) for k, v in value["$dict"]}
            return types.MappingProxyType(out) if value.get("proxy") else out
        if "$set" in value:
            items = (_hashable(self(v)) for v in value["$set"])
            return frozenset(items) if value.get("frozen") else set(items)
        if "$ref" in value:
            return _resolve(value["$ref"])
        if "$method" in value:
            return getattr(self(value["self"]), value["$method"])
        if "$same" in value:
            return self._memo[value["$same"]]
        if "$dataclass" in value or "$object" in value:
            cls = _resolve(value.get("$dataclass") or value["$object"])
            if not isinstance(cls, type):
                raise ConfigError(f"the file names {value.get('$dataclass') or value['$object']}, which is not a class")
            obj = cls.__new__(cls)
            self._memo[value["id"]] = obj
            state = value.get("fields") if "$dataclass" in value else value.get("state")
            for name, item in state.items():
                object.__setattr__(obj, name, self(item))
            return obj
        if "$statespace" in value:
            import control

            m = {k: self(v) for k, v in value["$statespace"].items()}
            return control.ss(m["A"], m["B"], m["C"], m["D"], self(value["dt"]), name=value.get("name"),
                              inputs=value.get("inputs"), outputs=value.get("outputs"), states=value.get("states"))
        if "$casadi_function" in value:
            import casadi

            fn = casadi.Function.deserialize(value["$casadi_function"])
            self._memo[value["id"]] = fn
            return fn
        if "$casadi_dm" in value:
            import casadi

            return casadi.DM(self(value["$casadi_dm"]))
        if "$sparse" in value:
            import scipy.sparse as sp

            coo = sp.coo_matrix((self(value["data"]), (self(value["row"]), self(value["col"]))),
                                shape=tuple(value["shape"]))
            return coo.asformat(value["$sparse"])
        raise ConfigError(f"unknown entry in the file: keys {sorted(value)[:5]}")


def _hashable(key: Any) -> Any:
    return tuple(key) if isinstance(key, list) else key


def encode(value: Any) -> tuple[Any, dict[str, np.ndarray]]:
    """The JSON description of ``value`` and the arrays it refers to."""
    enc = _Encoder()
    return enc(value), enc.arrays


def decode(meta: Any, arrays: Mapping[str, np.ndarray]) -> Any:
    """Inverse of :func:`encode`."""
    return _Decoder(arrays)(meta)


def save_object(value: Any, path: str | Path, summary: Mapping[str, Any] | None = None) -> Path:
    """Write ``value`` to ``path`` (``.npz``), atomically; ``summary`` is stored beside it for people and tools.

    Raises
    ------
    ConfigError
        A value that the format cannot hold, or a path that cannot be written.
    """
    from .files import write_atomic

    description, arrays = encode(value)
    meta = {"format": FORMAT, "version": VERSION, "object": description, "summary": summary or {}}
    text = json.dumps(meta, allow_nan=False)

    def write(fh: Any) -> None:
        np.savez_compressed(fh, **{_META: np.array(text)}, **arrays)

    return write_atomic(path, write, "solution", ("npz",))


def load_object(path: str | Path) -> Any:
    """Read what :func:`save_object` wrote.

    Raises
    ------
    ConfigError
        Missing or unreadable file, not a fishocp result file, or one naming types this fishocp lacks.
    """
    from .files import describe_os_error

    path = Path(path) if isinstance(path, (str, Path)) else path
    if not isinstance(path, Path):
        raise ConfigError(f"a result path must be a string or a Path (got {type(path).__name__})")
    try:
        with np.load(path, allow_pickle=False) as archive:
            if _META not in archive.files:
                raise ConfigError(f"{path}: not a fishocp result file (no {_META} entry)")
            meta = json.loads(str(archive[_META][()]))
            arrays = {k: archive[k] for k in archive.files if k != _META}
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a result file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the result file: {describe_os_error(exc)}") from None
    except (ValueError, zipfile.BadZipFile, EOFError, json.JSONDecodeError, io.UnsupportedOperation) as exc:
        raise ConfigError(f"{path}: not a fishocp result file ({type(exc).__name__}: {exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ConfigError(f"{path}: not a fishocp result file")
    if meta.get("version") != VERSION:
        raise ConfigError(f"{path}: result format version {meta.get('version')!r}; this fishocp reads {VERSION}")
    return decode(meta["object"], arrays)
