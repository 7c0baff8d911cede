"""Shared test fixtures: paths of the real problem files, and their solves cached for the whole run; hypothesis profiles."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use("Agg")

# The suite is a gate: property tests draw the same examples on every run ("default"), so a
# result does not depend on the run.  `pytest --hypothesis-profile=explore` draws new ones.
settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile("default")

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
SOLVERS = ROOT / "solvers"
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def solved_file() -> Callable[[str | Path], tuple[dict[str, Any], list[Any]]]:
    """``solved_file(path) -> (report, solutions)`` of ``fishocp solve FILE``, computed once per test run.

    The report is the object ``fishocp solve FILE --json`` prints; ``solutions[0]`` is the
    primary solve with the file's own solver and options.  The seed's BCD OCPs take
    seconds each, so every test that needs one of them shares this cache.
    """
    from fishocp.cli.solve import solve_file

    cache: dict[Path, tuple[dict[str, Any], list[Any]]] = {}

    def get(path: str | Path) -> tuple[dict[str, Any], list[Any]]:
        key = (PROBLEMS / path if not Path(path).is_absolute() else Path(path)).resolve()
        if key not in cache:
            cache[key] = solve_file(key)
        return cache[key]

    return get
