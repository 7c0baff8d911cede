"""Shared test fixtures: paths of the real problem files and solver profiles."""
from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
SOLVERS = ROOT / "solvers"
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT
