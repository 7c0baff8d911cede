"""`fishocp solve --json` on the real problem files of this issue (subprocess, as a user runs it)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import PROBLEMS, ROOT

ENTRY = "import fishocp.applications.steering, fishocp.applications.steering.calibration, fishocp.cli; fishocp.cli.main()"


def _solve(name: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", ENTRY, "solve", str(PROBLEMS / name), "--json"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.mark.cli
def test_cli_fish_calibration():
    out = _solve("fish_calibration.toml")
    assert out["status"] == "optimal"
    assert out["predictions"]["top_speed"] == pytest.approx(0.35, rel=1e-4)
    assert out["residuals"]["worst_fitted_error"] < 1e-4
    assert set(out["values"]) == {"k_f", "amplitude1", "amplitude2", "c_x", "c_y", "c_r"}


@pytest.mark.cli
def test_cli_steering_identification():
    out = _solve("steering_identification.toml")
    assert out["status"] == "optimal" and out["bank_size"] == 20
    assert out["bank_mse_min"] == out["chosen_mse"] <= out["bank_mse_median"]
    assert len(out["poles_z"]) == 3 and out["heading_rate_per_bias"] < 0
    assert "holdout_mse" in out["residuals"] and "holdout_mse_eq_4_1" in out


def test_cli_bad_value_exits_2_naming_the_field(tmp_path):
    """In-process (typer's runner) to keep the suite fast; the subprocess tests above cover the console path."""
    from typer.testing import CliRunner

    import fishocp.applications.steering  # noqa: F401
    from fishocp.cli.app import app

    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "steering_identification"\nbias_range = 0.9\n')
    result = CliRunner().invoke(app, ["solve", str(bad), "--json"])
    assert result.exit_code == 2
    assert "bias_range" in json.loads(result.stdout)["error"]["message"]
