"""Helpers of the code generation tests: compile a generated library once, load it with ctypes, compare."""
from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fishocp.io.codegen import export_c
from fishocp.io.codegen.build import build_shared, find_c_compiler

RTOL = {"float64": 1e-12, "float32": 1e-5}
"""Acceptance: error relative to the scale of the compared quantity (see :func:`scaled_error`)."""


def need_compiler() -> str:
    cc = find_c_compiler()
    if cc is None:
        pytest.skip("no C compiler on PATH ($CC, cc, gcc or clang): the generated C cannot be compiled here")
    return cc


def compile_library(obj: Any, tmp: Path, precision: str, prefix: str | None = None, **options: Any) -> tuple[Any, ctypes.CDLL]:
    """Generate, compile with ``-std=c99 -Wall -Wextra -Werror`` and load; returns ``(library, cdll)``."""
    cc = need_compiler()
    lib = export_c(obj, tmp / f"{precision}_src", precision=precision, prefix=prefix, **options)
    so = build_shared(lib, tmp / f"{precision}_lib.so", cc=cc)
    return lib, ctypes.CDLL(str(so))


def real(precision: str) -> type:
    return ctypes.c_double if precision == "float64" else ctypes.c_float


def scaled_error(c: np.ndarray, p: np.ndarray, scale: float | None = None) -> float:
    """``max |c - p| / scale`` over a whole run; ``scale`` defaults to ``max |p|`` (norm-wise relative error)."""
    c, p = np.asarray(c, float), np.asarray(p, float)
    s = float(np.max(np.abs(p))) if scale is None else float(scale)
    err = float(np.max(np.abs(c - p))) / max(s, 1e-300)
    print(f"scaled error {err:.3g}")  # shown with pytest -s: the numbers the report quotes
    return err


def arr(ctype: type, values: Any) -> Any:
    values = np.atleast_1d(np.asarray(values, float))
    return (ctype * values.size)(*values.tolist())
