"""Validation helpers: each raises :class:`~fishocp.core.errors.ProblemError` naming field, value and rule."""
from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .errors import ProblemError

__all__ = ["require_finite", "require_positive", "require_nonnegative", "require_in", "require_real", "require_int",
           "require_bool", "require_multiple", "as_real_array", "require_size", "require_choice", "require_names",
           "require_mapping", "require_instance", "MAX_STEPS", "MAX_SAMPLES"]

MAX_STEPS = 50_000_000
"""Largest number of integration or control steps one solve or simulation may ask for (all runs together)."""

MAX_SAMPLES = 5_000_000
"""Largest number of stored samples (rows of a trace or a grid) one run may ask for."""


def require_real(name: str, value: Any) -> float:
    """A real number (not bool, not NaN); returns it as float."""
    if type(value) is float:  # the common case, checked first (problems validate many fields per construction)
        if value != value:
            raise ProblemError(f"`{name}` must not be NaN (got {value!r})")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ProblemError(f"`{name}` must be a real number (got {value!r})")
    try:
        v = float(value)
    except OverflowError:
        raise ProblemError(f"`{name}` is too large for a float (got an integer of {len(str(value))} digits)") from None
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


def require_nonnegative(name: str, value: Any, unit: str = "") -> float:
    """A finite real number >= 0 (``unit`` is named in the message, e.g. ``"s"``)."""
    v = require_finite(name, value)
    if v < 0:
        raise ProblemError(f"`{name}` must be >= 0{' ' + unit if unit else ''} (got {value!r})")
    return v


def require_int(name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (Python or numpy, not bool) within ``[minimum, maximum]``; returns it as int."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ProblemError(f"`{name}` must be an integer (got {value!r})")
    v = int(value)
    if minimum is not None and v < minimum:
        raise ProblemError(f"`{name}` must be an integer >= {minimum} (got {value!r})")
    if maximum is not None and v > maximum:
        raise ProblemError(f"`{name}` must be an integer <= {maximum} (got {value!r})")
    return v


def require_bool(name: str, value: Any) -> bool:
    """``True`` or ``False`` (numpy booleans accepted)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ProblemError(f"`{name}` must be true or false (got {value!r})")
    return bool(value)


def require_multiple(name: str, value: float, unit: float, unit_name: str, *, minimum: int = 1,
                     rtol: float = 1e-9) -> int:
    """``value / unit`` as a whole number >= ``minimum`` (e.g. a duration in samples of ``unit`` s).

    The tolerance ``rtol`` (relative to the quotient, at least 1) absorbs the rounding
    of decimal inputs such as 0.1 s; the message names both quantities.
    """
    v = require_nonnegative(name, value) if minimum <= 0 else require_positive(name, value)
    ratio = v / unit
    if not math.isfinite(ratio):
        raise ProblemError(f"`{name}` = {value!r} must be a whole multiple of {unit_name} = {unit!r} "
                           "(it is too large to count)")
    count = round(ratio)
    if count < minimum or abs(ratio - count) > rtol * max(1.0, ratio):
        raise ProblemError(f"`{name}` = {value!r} must be a whole multiple of {unit_name} = {unit!r}")
    return int(count)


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
    """A float array with no NaN (and no inf when ``finite``).

    Complex entries, strings, booleans given as the whole value, ragged nestings and objects
    that are not numbers are refused (numpy would drop an imaginary part with a warning and
    turn ``True`` into 1.0).
    """
    if value is None or isinstance(value, (bool, np.bool_, str, bytes)):
        raise ProblemError(f"`{name}` must be an array of real numbers (got {value!r})")
    try:
        raw = np.asarray(value)
        complex_entries = raw.dtype.kind == "c"
        arr = None if complex_entries else raw.astype(float) if raw.dtype.kind != "O" else np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ProblemError(f"`{name}` must be an array of real numbers (got {value!r})") from exc
    if arr is None:
        raise ProblemError(f"`{name}` must be real (got complex entries: {value!r})")
    if np.isnan(arr).any():
        raise ProblemError(f"`{name}` must have finite entries, not NaN" if finite else f"`{name}` must not contain NaN")
    if finite and not np.isfinite(arr).all():
        raise ProblemError(f"`{name}` must be finite")
    return arr


def require_size(name: str, count: float, limit: int, what: str = "steps") -> int:
    """Refuse work that would overflow memory or run for hours, before it starts.

    Parameters
    ----------
    name
        The field(s) that set the size, as named in the message (e.g. ``"`schedule.duration` / `dt`"``).
    count
        The size they ask for (a float is fine: ``duration / dt`` may be astronomically large).
    limit
        The largest accepted size.
    what
        What is counted (``"steps"``, ``"samples"``, ``"cells"``).

    Returns
    -------
    int
        ``count`` rounded up.
    """
    if isinstance(count, bool) or not isinstance(count, (int, float, np.integer, np.floating)) or math.isnan(count):
        raise ProblemError(f"{name}: the size they set is not a number (got {count!r})")
    if not count <= limit:
        shown = f"{count:.3g}" if isinstance(count, float) else str(count)
        raise ProblemError(f"{name} ask(s) for {shown} {what}; at most {limit} are allowed (reduce the duration, "
                           "rate or size)")
    return int(math.ceil(count))


def require_choice(name: str, value: Any, choices: Any) -> str:
    """One of the strings ``choices`` (an enum's values or a tuple); returns it.

    Anything else -- another string, a number, an array, ``None`` -- is refused with the
    allowed values in the message (``value in choices`` on an array would raise numpy's
    "truth value is ambiguous").
    """
    allowed = [getattr(c, "value", c) for c in choices]
    if not isinstance(value, str) or value not in allowed:
        raise ProblemError(f"`{name}` must be one of {allowed} (got {value!r})")
    return value


def require_names(name: str, value: Any, size: int | None = None) -> tuple[str, ...]:
    """A sequence of strings (signal names), ``size`` of them when given; returns a tuple.

    A single string is refused (it would be read as its characters).
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise ProblemError(f"`{name}` must be a list of strings (got {value!r})")
    bad = [v for v in value if not isinstance(v, str)]
    if bad:
        raise ProblemError(f"`{name}` must be a list of strings (got {bad[0]!r} among {value!r})")
    if size is not None and len(value) != size:
        raise ProblemError(f"`{name}` must have {size} entries (got {len(value)})")
    return tuple(value)


def require_mapping(name: str, value: Any) -> dict[str, Any]:
    """``None`` (empty) or a mapping with string keys (solver options by name); returns a dict copy."""
    from collections.abc import Mapping

    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ProblemError(f"`{name}` must be a mapping of option names to values (got {value!r})")
    bad = [k for k in value if not isinstance(k, str)]
    if bad:
        raise ProblemError(f"`{name}` keys must be option names (strings) (got {bad[0]!r})")
    return dict(value)


def require_instance(name: str, value: Any, kind: type | tuple[type, ...], default: Any = None) -> Any:
    """``value`` if it is a ``kind`` (``default`` when ``value`` is ``None`` and a default is given).

    For objects such as gain sets and models, where ``value or default`` would accept anything
    truthy and fail later with an AttributeError (or ask numpy for an array's truth value).
    """
    if value is None and default is not None:
        return default
    if not isinstance(value, kind):
        kinds = kind if isinstance(kind, tuple) else (kind,)
        wanted = " or ".join(k.__name__ for k in kinds)
        raise ProblemError(f"`{name}` must be a {wanted} (got {type(value).__name__}: {value!r})")
    return value
