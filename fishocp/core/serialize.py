"""JSON-safe conversion of the values that solutions and problems carry."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["jsonable"]


def jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, enums, tuples and non-finite floats to JSON-safe values.

    Non-finite floats become ``None`` except ``inf``, which becomes the string
    ``"inf"`` (``"-inf"``) so bounds survive a round trip.
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(value, complex):
        return [value.real, value.imag]
    if hasattr(value, "value") and isinstance(value.value, str):  # enums
        return value.value
    return value
