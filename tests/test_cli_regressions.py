"""Hostile problem files found by long runs of the command-line fuzzer (tests/test_fuzz_cli.py with
many more examples), kept as fixed cases: one JSON object on stdout, the documented exit code,
an error naming the field where the input is at fault."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fishocp import MinTimeJerk, ProblemError
from fishocp.cli.app import app

ROOT = Path(__file__).resolve().parents[1]


def run(tmp_path: Path, command: str, text: str) -> tuple[int, dict]:
    path = tmp_path / "case.toml"
    path.write_text(text)
    result = CliRunner().invoke(app, [command, str(path), "--json"], catch_exceptions=True)
    lines = [ln for ln in result.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stdout  # nothing but the report on stdout
    return result.exit_code, json.loads(lines[0])


def with_changes(name: str, **changes) -> str:
    doc = tomllib.loads((ROOT / "problems" / name).read_text())
    doc.update(changes)
    out = []
    for key, value in doc.items():
        if isinstance(value, dict):
            continue
        out.append(f"{key} = {json.dumps(value)}")
    return "\n".join(out) + "\n"


def test_linear_mpc_weights_osqp_cannot_factorize(tmp_path):
    # R = 2^63 - 1 against Q = 1: OSQP's KKT factorization fails (and printed to stdout through Python)
    code, report = run(tmp_path, "simulate", with_changes("steering_linear_mpc.toml", R=9_223_372_036_854_775_807,
                                                          steps=4))
    assert code == 2
    error = report["error"]
    assert error["type"] == "ProblemError"
    assert "`R`" in error["message"] and "OSQP error 4, non-convex" in error["message"]


def test_a_duration_cvodes_cannot_reintegrate_is_reported_unverified(tmp_path):
    # 9.2e18 m at 0.02 m/s: the closed form is exact (4.4e20 s) but CVODES cannot re-integrate its arcs;
    # the residual check says so (null) instead of ending in an internal error
    text = ('kind = "min_time_jerk"\nstart = 9223372036854775807\ntarget = 6.0\njerk_max = 0.003955330521114943\n'
            'velocity_max = 0.020845295640798185\n[solve]\nsolver = "analytic"\n')
    code, report = run(tmp_path, "solve", text)
    assert code == 0 and report["status"] == "optimal"
    assert report["final_time"] == pytest.approx((9.223372036854775807e18 - 6.0) / 0.020845295640798185, rel=1e-12)
    assert report["residuals"]["dynamics_defect"] is None
    assert report["residuals"]["boundary_defect"] < 1e-12
    residuals = MinTimeJerk(9.223372036854775807e18, 6.0, jerk_max=0.003955330521114943,
                            velocity_max=0.020845295640798185).solve().residuals()
    assert math.isnan(residuals.dynamics_defect) and not residuals.ok()


def test_mpc_scenario_states_are_validated_by_name(tmp_path):
    code, report = run(tmp_path, "simulate", 'kind = "linear_mpc"\nmodel = "steering_seed"\nhorizon = 5\nQ = 1.0\n'
                                             'R = 1.0\nu_bounds = 0.5\nx0 = {}\nsteps = 4\n')
    assert code == 2 and report["error"]["message"] == "`x0` must be an array of real numbers (got {})"
    (tmp_path / "cart.py").write_text((ROOT / "examples/own_vehicle/cart.py").read_text())
    text = (ROOT / "examples/own_vehicle/cart_nmpc.toml").read_text().replace("reference = [1.0, 0.0]",
                                                                            'reference = ["a", 1]')
    assert 'reference = ["a", 1]' in text
    code, report = run(tmp_path, "simulate", text)
    assert code == 2 and report["error"]["message"].startswith("`reference` must be an array of real numbers")


def test_a_start_outside_the_bounds_names_the_field_for_the_numerical_backends():
    problem = MinTimeJerk(5.2, 6.0, jerk_max=0.004, velocity_max=0.0078125, velocity_min=-0.01,
                          acceleration_max=0.008, start_velocity=0.01, start_acceleration=-0.001)
    with pytest.raises(ProblemError, match=r"`start_velocity` = 0.01 m/s lies outside \[`velocity_min`, "
                                           r"`velocity_max`\] = \[-0.01, 0.0078125\]: the numerical backends"):
        problem.ocp()
    overshoot = MinTimeJerk(0.0, 1.0, jerk_max=0.004, velocity_max=0.02, start_velocity=0.019,
                            start_acceleration=0.005)
    with pytest.raises(ProblemError, match=r"reaches 0.022125 m/s even at full jerk `jerk_max` = 0.004 m/s\^3, "
                                           r"beyond `velocity_max` = 0.02"):
        overshoot.ocp()
    assert overshoot.solve().status == "not_certified"  # the analytic backend brakes it back (and says so)


@pytest.mark.parametrize("key, value, message", [
    ("distance_weight", "1e308", "`distance_weight` must be in [0, 1e+08] (got 1e+308)"),
    ("distance_time", "1e308", "`distance_time` / 0.05 s ask(s) for inf RK4 steps of the distance run"),
])
def test_calibration_weights_and_durations_are_bounded(tmp_path, key, value, message):
    lines = [ln for ln in (ROOT / "problems/fish_calibration.toml").read_text().splitlines()
             if not ln.startswith(f"{key} =")]
    at = lines.index("[solve]")
    code, report = run(tmp_path, "solve", "\n".join(lines[:at] + [f"{key} = {value}"] + lines[at:]) + "\n")
    assert code == 2 and message in report["error"]["message"]


@pytest.mark.parametrize("line, hostile, message", [
    ("rate = 2.0", "rate = 1e308", "`channels.rate` must be > 0 Hz and <= 1e+09 Hz (got 1e+308)"),  # integer slots
    ("duration = 22.0", "duration = 1e-308", "`schedule.duration` must be at least one `sample_time`"),  # no samples
])
def test_steering_scenario_values_without_a_run_are_named(tmp_path, line, hostile, message):
    text = (ROOT / "problems/steering_petc_step.toml").read_text()
    assert text.count(line) == 1
    code, report = run(tmp_path, "simulate", text.replace(line, hostile))
    assert code == 2 and message in report["error"]["message"]
