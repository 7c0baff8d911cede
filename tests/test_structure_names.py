"""Structure names read as words: the four jerk-limited names, and any other arc sequence spelled arc by arc."""
from __future__ import annotations

import pytest

from fishocp.results.trajectory import Arc, ArcKind, structure_name


def _arcs(symbols: str) -> list[Arc]:
    kinds = {"+": ArcKind.UPPER, "-": ArcKind.LOWER, "0": ArcKind.BOUNDARY, "~": ArcKind.FREE}
    return [Arc(kinds[s], float(i), 1.0) for i, s in enumerate(symbols)]


@pytest.mark.parametrize("symbols, direction, name", [
    ("+-+", 1, "bang-bang"), ("-+-", -1, "bang-bang"), ("+-0-+", 1, "bang-off-bang"),
    ("+0-0+", 1, "bang-bang-acc"), ("+0-0-0+", 1, "bang-off-bang-acc"),
    ("~-~", 1, "free-min-free"), ("~-~", -1, "free-max-free"), ("-+~+", 1, "min-max-free-max"),
    ("0", 1, "off"), ("", 1, ""),
])
def test_structure_name(symbols, direction, name):
    assert structure_name(_arcs(symbols), direction) == name


def test_no_name_contains_symbols():
    for symbols in ("+", "-", "~", "0", "+~", "~0-", "-+-+"):
        name = structure_name(_arcs(symbols))
        assert name and not set(name) & {"+", "~", ",", "0"}
