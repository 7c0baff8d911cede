"""Every example runs headless and writes at least one PNG."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("[0-9][0-9]_*.py"))
ARGS = {"10_replan_mid_dive.py": ["--png", str(ROOT / "examples" / "out" / "10_replan_mid_dive.png")]}
"""Examples that save a figure only when asked."""


@pytest.mark.cli
@pytest.mark.slow
@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_and_writes_png(script, tmp_path):
    out = ROOT / "examples" / "out"
    before = {p: p.stat().st_mtime for p in out.glob("*.png")} if out.exists() else {}
    env = dict(os.environ, MPLBACKEND="Agg")
    out.mkdir(exist_ok=True)
    result = subprocess.run([sys.executable, str(script), *ARGS.get(script.name, [])], capture_output=True, text=True, cwd=tmp_path,
                            env=env, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    written = [p for p in out.glob("*.png") if before.get(p) != p.stat().st_mtime]
    assert written, "the example wrote no PNG"
