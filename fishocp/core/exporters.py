"""Registry of exporters: ``solution.export_c(...)`` without the lower layers importing :mod:`fishocp.io`.

A solution or controller lives below the io layer, which writes files, so it may not
import it.  Exporters are registered here by name with either the function itself or a
``"module:function"`` path; a path is imported on first use (like a backend's
``requires``, nothing is imported when the registry is filled).  The package root
declares the exporters fishocp ships (``"c"``: :func:`fishocp.io.codegen.export_c`);
:class:`CExport` gives a class the ``export_c`` method that goes through the registry.
"""
from __future__ import annotations

import importlib
import importlib.util
import os
from collections.abc import Callable
from typing import Any

from .errors import ConfigError

__all__ = ["register_exporter", "exporter", "exporters", "export", "CExport"]

_TARGETS: dict[str, str | Callable[..., Any]] = {}


def register_exporter(name: str, target: str | Callable[..., Any], *, replace: bool = False) -> None:
    """Register ``target`` as exporter ``name``.

    Parameters
    ----------
    name
        Exporter name (``"c"``).
    target
        The function ``target(obj, directory, **options)``, or its ``"module:function"`` path,
        imported when the exporter is first used.
    replace
        Allow replacing an exporter of the same name registered with another target.

    Raises
    ------
    ConfigError
        ``name`` is taken by another target (without ``replace``), or ``target`` is a
        string that is not a ``"module:function"`` path.
    """
    if isinstance(target, str):
        module, _, attr = target.partition(":")
        if not module or not attr:
            raise ConfigError(f"exporter {name!r}: target must be 'module:function' (got {target!r})")
    elif not callable(target):
        raise ConfigError(f"exporter {name!r}: target must be a function or a 'module:function' path "
                          f"(got {type(target).__name__})")
    other = _TARGETS.get(name)
    if other is not None and other != target and not replace:
        raise ConfigError(f"exporter {name!r} is already registered ({other!r})")
    _TARGETS[name] = target


def exporters() -> dict[str, str]:
    """Registered exporter names and their targets (paths, or the qualified function names)."""
    return {k: v if isinstance(v, str) else f"{v.__module__}:{v.__qualname__}" for k, v in _TARGETS.items()}


def exporter(name: str) -> Callable[..., Any]:
    """The function of exporter ``name``, importing its module on first use.

    Raises
    ------
    ConfigError
        No exporter of that name, or its module cannot be imported or lacks the function.
    """
    target = _TARGETS.get(name)
    if target is None:
        raise ConfigError(f"no exporter {name!r}; registered: {sorted(_TARGETS)}")
    if isinstance(target, str):
        module, _, attr = target.partition(":")
        if importlib.util.find_spec(module) is None:
            raise ConfigError(f"exporter {name!r} needs the module {module}, which is not installed")
        fn = getattr(importlib.import_module(module), attr, None)
        if not callable(fn):
            raise ConfigError(f"exporter {name!r}: {module} has no function {attr!r}")
        _TARGETS[name] = target = fn
    return target


def export(name: str, obj: Any, *args: Any, **kwargs: Any) -> Any:
    """Run exporter ``name`` on ``obj`` (``exporter(name)(obj, *args, **kwargs)``)."""
    return exporter(name)(obj, *args, **kwargs)


class CExport:
    """Mixin: ``obj.export_c(directory, precision=..., prefix=...)`` through the ``"c"`` exporter."""

    __slots__ = ()

    def export_c(self, directory: str | os.PathLike[str], *, precision: str = "float64", prefix: str | None = None,
                 force: bool = False, **options: Any) -> Any:
        """Write the self-contained C99 library of this object into ``directory``.

        The same as :func:`fishocp.export_c` ``(self, directory, ...)``: see there and the
        guide "Code generation: running it on the robot" for the generated API.

        Parameters
        ----------
        directory
            Output directory, written atomically.
        precision
            ``"float64"`` or ``"float32"``.
        prefix
            Prefix of every C name (default: the kind, or the gain set's name).
        force
            Replace an existing ``directory``.
        **options
            Per kind (``u_max``, ``anti_windup``, ``history``, ``transform``, ...).

        Returns
        -------
        fishocp.GeneratedLibrary

        Raises
        ------
        NoSolution
            A gain solution that failed.
        ProblemError
            A kind that cannot be generated, a bad option, or ``directory`` exists without ``force``.
        """
        return export("c", self, directory, precision=precision, prefix=prefix, force=force, **options)
