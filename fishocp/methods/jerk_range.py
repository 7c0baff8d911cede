"""The float64 range of the closed-form jerk profiles: which moves cannot be written in float64.

The minimum time of a move is at least ``|pf - p0| / max(vmax, -vmin)`` (the fastest allowed
speed), and the closed forms start from ``|pf - p0| / 2J`` (Eq. 5.33).  When the distance or
either quotient overflows, or the second falls below the smallest normal float (its cube root
would lose its digits, or be 0), no profile can be written in float64 whatever the states.
"""
from __future__ import annotations

import math
import sys

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["float_range_reason", "out_of_float_range"]

_PLAIN = frozenset((float, int, np.float64))


def float_range_reason(p0: float, pf: float, J: float, vmax: float, vmin: float,
                       names: dict | None = None) -> str | None:
    """Why the duration of a move from ``p0`` to ``pf`` cannot be computed in float64 (the module's
    rule, :func:`out_of_float_range`), naming the fields by ``names``; None when it can."""
    if not out_of_float_range(p0, pf, J, vmax, vmin):
        return None
    nm = (names or {}).get
    span = abs(pf - p0)
    fastest = max(vmax, -vmin)
    over = not (math.isfinite(span) and math.isfinite(span / fastest) and math.isfinite(span / (2.0 * J)))
    return (f"the move from `{nm('p0', 'p0')}` = {p0!r} m to `{nm('pf', 'pf')}` = {pf!r} m cannot be timed in float64: "
            f"with |pf - p0| = {span!r} m, the fastest allowed speed {fastest!r} m/s and "
            f"`{nm('jerk_max', 'jerk_max')}` = {J!r} m/s^3 the closed form {'overflows' if over else 'underflows'} "
            "the float range; rescale the units")


def out_of_float_range(p0: ArrayLike, pf: ArrayLike, J: ArrayLike, vmax: ArrayLike, vmin: ArrayLike
                       ) -> np.ndarray | bool:
    """True where no profile can be written in float64 (the module's rule), for one problem on Python
    floats or elementwise on arrays."""
    if {type(p0), type(pf), type(J), type(vmax), type(vmin)} <= _PLAIN:  # one problem: on Python floats
        try:
            span = abs(float(pf) - float(p0))
            ratio = span / (2.0 * float(J))
            return not (math.isfinite(span) and math.isfinite(span / max(float(vmax), -float(vmin)))
                        and math.isfinite(ratio) and (span == 0.0 or ratio >= sys.float_info.min))
        except OverflowError:  # an int beyond the float range
            return True
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        span = np.abs(np.subtract(pf, p0))
        ratio = span / (2.0 * np.asarray(J, float))
        return ~(np.isfinite(span) & np.isfinite(span / np.maximum(vmax, np.negative(vmin))) & np.isfinite(ratio)
                 & ((span == 0.0) | (ratio >= sys.float_info.min)))
