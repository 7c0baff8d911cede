"""Problem files that bring their own model: ``kind = "ocp"``, ``"linear_mpc"``, ``"nonlinear_mpc"`` by import path."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import fishocp
from fishocp.cli.app import app
from fishocp.io.problem_files import load

ROOT = Path(__file__).resolve().parents[1]
OWN = ROOT / "examples" / "own_vehicle"


def run_in_process(*args: str):
    result = CliRunner().invoke(app, list(args), catch_exceptions=False)
    return result.exit_code, result.stdout, result.stderr


@pytest.mark.cli
def test_solve_own_model_file_json_in_its_own_interpreter():
    """`fishocp solve FILE --json` on a file naming the user's module (next to the file) by import path."""
    out = subprocess.run([sys.executable, "-m", "fishocp.cli", "solve", str(OWN / "cart_rest_to_rest.toml"), "--json"],
                         capture_output=True, text=True, cwd=ROOT / "tests", timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["status"] == "optimal" and report["kind"] == "ocp"
    assert report["final_time"] > 0 and report["wall_time"] > 0
    assert report["stats"]["extras"]["refined"] is True and len(report["switch_times"]) == 1


def test_path_constraint_by_import_path():
    code, out, _ = run_in_process("solve", str(OWN / "cart_min_time.toml"), "--json")
    assert code == 0
    report = json.loads(out)
    # the speed limit is a refined boundary arc, held by the RK4-integrated boundary control
    assert report["status"] == "optimal" and report["residuals"]["path_violation"] <= 1e-7
    assert report["stats"]["extras"]["refined"] is True and len(report["switch_times"]) == 2
    problem = load(OWN / "cart_min_time.toml")
    assert isinstance(problem, fishocp.OCP) and problem.spec.state_names == ("position", "speed")


@pytest.mark.parametrize("model, name", [("no_such_module_xyz:cart", "no_such_module_xyz"),
                                         ("cart:no_such_function", "no_such_function")])
def test_missing_module_or_attribute_is_exit_2_naming_it(tmp_path, model, name):
    text = (OWN / "cart_rest_to_rest.toml").read_text().replace('model = "cart:cart"', f'model = "{model}"')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    (tmp_path / "cart.py").write_text((OWN / "cart.py").read_text())
    code, out, err = run_in_process("solve", str(path), "--json")
    assert code == 2
    assert name in json.loads(out)["error"]["message"]


def test_bad_ocp_values_are_exit_2(tmp_path):
    (tmp_path / "cart.py").write_text((OWN / "cart.py").read_text())
    text = (OWN / "cart_rest_to_rest.toml").read_text()
    for old, new, word in (("x0 = [0.0, 0.0]", "x0 = [0.0, 0.0, 0.0]", "x0"),
                           ("intervals = 40", "intervals = 40\nwheels = 4", "wheels")):
        path = tmp_path / "bad.toml"
        path.write_text(text.replace(old, new))
        code, out, _ = run_in_process("solve", str(path), "--json")
        assert code == 2 and word in json.loads(out)["error"]["message"]


def test_infeasible_file_exits_1_without_trajectory(tmp_path):
    (tmp_path / "cart.py").write_text((OWN / "cart.py").read_text())
    text = (OWN / "cart_rest_to_rest.toml").read_text().replace('objective = "min_time"\ntime_guess = 2.0',
                                                                 'R = 1.0\nfinal_time = 0.5')
    path = tmp_path / "infeasible.toml"
    path.write_text(text)
    code, out, _ = run_in_process("solve", str(path), "--json")
    report = json.loads(out)
    assert code == 1 and report["status"] == "infeasible" and report["final_time"] is None
    assert "residuals" not in report


def test_linear_mpc_scenario_file():
    code, out, _ = run_in_process("simulate", str(ROOT / "problems" / "steering_linear_mpc.toml"), "--json")
    assert code == 0
    (entry,) = json.loads(out)["results"]
    assert entry["failed_steps"] == 0 and entry["peak_input"] <= 0.5 + 1e-6 and entry["final_error"] < 1e-3


def test_linear_mpc_file_with_a_soft_state_box(tmp_path):
    """``x_bounds`` with its two slack weights from a file; a negative weight exits 2 naming it."""
    text = (ROOT / "problems" / "steering_linear_mpc.toml").read_text()
    soft = text + 'x_bounds = [[-0.2, -inf, -inf], [0.2, inf, inf]]\nsoft_weight = 1e3\nsoft_quadratic_weight = 10.0\n'
    (tmp_path / "soft.toml").write_text(soft)
    ctl = load(tmp_path / "soft.toml").controller()
    assert ctl.soft_weight == 1e3 and ctl.soft_quadratic_weight == 10.0
    code, out, _ = run_in_process("simulate", str(tmp_path / "soft.toml"), "--json")
    assert code == 0 and json.loads(out)["results"][0]["failed_steps"] == 0
    (tmp_path / "bad.toml").write_text(soft.replace("soft_quadratic_weight = 10.0", "soft_quadratic_weight = -1.0"))
    code, out, _ = run_in_process("simulate", str(tmp_path / "bad.toml"), "--json")
    assert code == 2 and "soft_quadratic_weight" in out


def test_nonlinear_mpc_scenario_file_with_own_model():
    code, out, _ = run_in_process("simulate", str(OWN / "cart_nmpc.toml"), "--json")
    assert code == 0
    (entry,) = json.loads(out)["results"]
    assert entry["failed_steps"] == 0 and entry["peak_input"] <= 1.0 + 1e-9 and entry["final_error"] < 1e-3
