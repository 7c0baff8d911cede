"""The core every other layer builds on: errors, statuses, validation, registries, problem and solution bases.

Nothing here knows a model, a method or an application.  The names below are
imported on first use (``fishocp.core.errors`` alone costs nothing).
"""
from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    **dict.fromkeys(("FishocpError", "ProblemError", "ConfigError", "SolverNotFound", "BackendUnavailable",
                     "SolveFailed", "NoSolution", "FishocpWarning"), "errors"),
    "Status": "status", "Solution": "solution", "SolveStats": "solution", "Problem": "problem", "Scenario": "problem",
    **dict.fromkeys(("Backend", "Profile", "backends_for", "kinds", "problem_kinds", "register_backend", "resolve"),
                    "registry"),
    "jsonable": "serialize",
    **dict.fromkeys(("register_exporter", "exporter", "exporters"), "exporters"),
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"fishocp.core.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'fishocp.core' has no attribute {name!r}")
