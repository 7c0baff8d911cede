"""Files: problem files <-> problem objects, gain exports (YAML, JSON, C header), C code generation.

The names below are imported on first use.
"""
from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {"load": "problem_files", "read_problem_file": "problem_files", "ProblemFile": "problem_files",
            "CompareSpec": "problem_files", "ExportFormat": "export_format", "export": "gains_export",
            "to_c_header": "gains_export", "to_json": "gains_export", "to_yaml": "gains_export",
            "export_c": "fishocp.io.codegen", "GeneratedLibrary": "fishocp.io.codegen",
            # the schema and kind registry live in fishocp.core; these names stay importable from here
            "read_toml": "fishocp.core.schema", "from_mapping": "fishocp.core.schema",
            "register_kind": "fishocp.core.registry", "problem_kinds": "fishocp.core.registry"}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = _EXPORTS[name]
        return getattr(importlib.import_module(module if "." in module else f"fishocp.io.{module}"), name)
    raise AttributeError(f"module 'fishocp.io' has no attribute {name!r}")
