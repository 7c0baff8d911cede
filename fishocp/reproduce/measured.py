"""What a reproduction computes: named values and the figures that show them."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Measured"]


@dataclass
class Measured:
    """The result of one item's computation.

    Attributes
    ----------
    values
        Quantity key -> fishocp's value (a float, a string, a bool or a list of floats).
    figures
        Name -> matplotlib figure; the runner writes each as ``<item>_<name>.png`` and closes it.
    notes
        Extra lines for the report (what was run, e.g. the number of Monte Carlo runs).
    """

    values: Mapping[str, Any]
    figures: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
