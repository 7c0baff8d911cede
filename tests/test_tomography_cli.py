"""`fishocp solve` on the real tomography problem files (Fig. 6.3, 6.9)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import fishocp.applications.tomography  # noqa: F401  (registers the kind until fishocp/__init__ imports it)
from fishocp.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted((ROOT / "problems").glob("tomography_*.toml"))
KEYS = ("rmse", "relative_error", "coverage", "iterations", "solver", "wall_time")


def test_the_three_files_exist() -> None:
    assert [f.name for f in FILES] == ["tomography_particles_36cells.toml", "tomography_pool_240cells.toml",
                                       "tomography_pool_60cells.toml"]


@pytest.mark.cli
@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_cli_subprocess_json(path: Path) -> None:
    cmd = [sys.executable, "-c", "import fishocp.applications.tomography, fishocp.cli; fishocp.cli.main()", "solve", str(path), "--json"]
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert all(k in report for k in KEYS) and report["status"] == "optimal"
    assert 0 < report["coverage"] < 1 and report["relative_error"] < 0.4  # centre cells unvisited (Fig. 6.3, 6.9)


def test_cli_kaczmarz_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    result = CliRunner().invoke(app, ["solve", str(ROOT / "problems/tomography_pool_60cells.toml"), "--solver", "kaczmarz",
                                      "--json", "--plot", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["solver"] == "kaczmarz" and out.stat().st_size > 10_000


@pytest.mark.parametrize(("line", "needle"), [("regularization = -1.0", "regularization"), ("f_max = 0.0", "f_max")])
def test_cli_bad_values_exit_2(tmp_path: Path, line: str, needle: str) -> None:
    text = (ROOT / "problems/tomography_particles_36cells.toml").read_text()
    key = line.split(" =")[0]
    bad = "\n".join(line if ln.startswith(key + " ") else ln for ln in text.splitlines())
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    result = CliRunner().invoke(app, ["solve", str(path), "--json"])
    assert result.exit_code == 2
    assert json.loads(result.output)["error"]["type"] == "ProblemError" and needle in result.output


def test_cli_start_outside_domain_exit_2(tmp_path: Path) -> None:
    text = (ROOT / "problems/tomography_pool_60cells.toml").read_text().replace("start = [0.0, 0.0]", "start = [-1.0, 0.0]")
    path = tmp_path / "outside.toml"
    path.write_text(text)
    result = CliRunner().invoke(app, ["solve", str(path), "--json"])
    assert result.exit_code == 2 and "must lie in the sensing domain" in result.output
