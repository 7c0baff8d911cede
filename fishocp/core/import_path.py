"""Objects named by import path, ``"package.module:attribute"``, for problem files that bring their own model.

``resolve("mypackage.vehicles:cart")`` imports ``mypackage.vehicles`` and returns its
``cart``; a dotted attribute (``"pkg.mod:Class.factory"``) is followed.  A missing
module or attribute is a :class:`~fishocp.core.errors.ConfigError` naming it.  Modules
are looked up on ``sys.path`` and, when ``search`` is given (the problem file's own
folder), there first, so ``fishocp solve my_cart.toml`` finds ``my_cart_model.py`` next
to it.
"""
from __future__ import annotations

import importlib
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .errors import ConfigError

__all__ = ["resolve", "is_import_path"]


def is_import_path(value: Any) -> bool:
    """Whether ``value`` looks like ``"module.path:attribute"``."""
    if not isinstance(value, str) or value.count(":") != 1:
        return False
    module, attr = value.split(":")
    return bool(module.strip()) and bool(attr.strip()) and all(p.isidentifier() for p in module.split(".")) \
        and all(p.isidentifier() for p in attr.split("."))


def resolve(path: str, *, what: str = "object", search: Iterable[str | Path] = ()) -> Any:
    """The object named ``"package.module:attribute"``.

    Parameters
    ----------
    path
        The import path.
    what
        What is named (``"model"``, ``"path constraint"``), for messages.
    search
        Folders searched before ``sys.path`` (e.g. the problem file's folder).

    Raises
    ------
    ConfigError
        Malformed path, module not importable (its own error is kept), or no such attribute.
    """
    if not is_import_path(path):
        raise ConfigError(f"{what} {path!r} is not an import path of the form 'package.module:attribute'")
    module_name, attr = path.split(":")
    extra = [str(Path(p).resolve()) for p in search]
    added = [p for p in extra if p not in sys.path]
    sys.path[:0] = added
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            raise ConfigError(f"{what} {path!r}: no module named {exc.name!r}") from exc
        raise ConfigError(f"{what} {path!r}: importing {module_name!r} failed: {exc}") from exc
    except Exception as exc:  # an error inside the user's module: name it, do not crash
        raise ConfigError(f"{what} {path!r}: importing {module_name!r} failed: {type(exc).__name__}: {exc}") from exc
    finally:
        for p in added:
            if p in sys.path:
                sys.path.remove(p)
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ConfigError(f"{what} {path!r}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj
