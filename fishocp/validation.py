"""Validation helpers: each raises :class:`~fishocp.errors.ProblemError` naming field, value and rule."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ProblemError

__all__ = ["require_finite", "require_positive", "require_in", "require_real", "as_real_array"]


def require_real(name: str, value: Any) -> float:
    """A real number (not bool, not NaN); returns it as float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ProblemError(f"`{name}` must be a real number (got {value!r})")
    v = float(value)
    if math.isnan(v):
        raise ProblemError(f"`{name}` must not be NaN (got {value!r})")
    return v


def require_finite(name: str, value: Any) -> float:
    """A finite real number."""
    v = require_real(name, value)
    if not math.isfinite(v):
        raise ProblemError(f"`{name}` must be finite (got {value!r})")
    return v


def require_positive(name: str, value: Any, *, allow_inf: bool = False) -> float:
    """A real number > 0 (``inf`` allowed only when ``allow_inf``)."""
    v = require_real(name, value)
    if math.isinf(v) and not (allow_inf and v > 0):
        raise ProblemError(f"`{name}` must be finite and > 0 (got {value!r})")
    if not v > 0:
        raise ProblemError(f"`{name}` must be > 0 (got {value!r})")
    return v


def require_in(name: str, value: Any, low: float, high: float, *, closed: tuple[bool, bool] = (False, True)) -> float:
    """A real number in the interval (low, high], by default; ``closed`` picks the ends."""
    v = require_finite(name, value)
    lo_ok = v >= low if closed[0] else v > low
    hi_ok = v <= high if closed[1] else v < high
    if not (lo_ok and hi_ok):
        left = "[" if closed[0] else "("
        right = "]" if closed[1] else ")"
        raise ProblemError(f"`{name}` must be in {left}{low:g}, {high:g}{right} (got {value!r})")
    return v


def as_real_array(name: str, value: Any, *, finite: bool = True) -> np.ndarray:
    """A float array with no NaN (and no inf when ``finite``)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"`{name}` must be an array of real numbers (got {value!r})") from exc
    if np.isnan(arr).any():
        raise ProblemError(f"`{name}` must not contain NaN")
    if finite and not np.isfinite(arr).all():
        raise ProblemError(f"`{name}` must be finite")
    return arr
