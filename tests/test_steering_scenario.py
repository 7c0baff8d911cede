"""SteeringScenario: validation, reproducible Monte Carlo, CLI on the real files."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from fishocp import ConfigError, ProblemError
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.io.problem_files import load

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

CLI = [sys.executable, "-m", "fishocp"]


def test_monte_carlo_reproducible_from_seed():
    p = SteeringScenario(controllers=(ControllerSpec(kind="pid"),), schedule=(SubTask(math.pi / 4, 5.0),), seed=3,
                         steady_after=2.0)
    a, b = p.simulate(runs=2), p.simulate(runs=2)
    assert a.results == b.results
    c = p.replace(seed=4).simulate(runs=2)
    assert c.results[0]["mse_total"] != a.results[0]["mse_total"]


@pytest.mark.parametrize("kw", [{"schedule": ()}, {"controllers": ()}, {"runs": 0}, {"frequency": -2.0},
                                {"heading_lag": 0}, {"straight": 0.3}])
def test_bad_scenarios(kw):
    base = {"controllers": (ControllerSpec(kind="petc"),)}
    with pytest.raises(ProblemError):
        SteeringScenario(**{**base, **kw})


def test_bad_controller_kind_and_sigma():
    with pytest.raises(ProblemError, match="kind"):
        ControllerSpec(kind="lqg")
    with pytest.raises(ProblemError, match="sigma"):
        ControllerSpec(kind="petc", sigma=-0.2)


def test_files_load():
    for f in ("steering_petc_step", "steering_sigma_sweep", "steering_rcr_0p5hz", "steering_table_4_1"):
        assert isinstance(load(PROBLEMS / f"{f}.toml"), SteeringScenario)


def test_unknown_key(tmp_path):
    f = tmp_path / "x.toml"
    f.write_text('kind = "steering_scenario"\nbogus = 1\n[[controllers]]\nkind = "petc"\n')
    with pytest.raises(ConfigError, match="bogus"):
        load(f)


@pytest.mark.cli
def test_cli_json_fig_4_4():
    out = subprocess.run([*CLI, "simulate", str(PROBLEMS / "steering_petc_step.toml"), "--json", "--runs", "2"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    r = d["results"][0]
    assert {"controller", "channel", "runs", "triggers", "mse_total", "mse_subtasks", "max_abs_bias",
            "bias_violations"} <= set(r)
    # seed plant, 3-sigma noise: 5-run mean 26.8 +- 2.1 (std of a run); 2 runs: 25.5 (seed 13, noise-driven)
    assert r["runs"] == 2 and 20.0 <= r["triggers"] <= 33.0
    assert r["overshoot"][0] < 0.1                              # "negligible" (seed)


@pytest.mark.cli
def test_cli_table_4_1_layout():
    """`fishocp simulate problems/steering_table_4_1.toml` prints Table 4.1: triggers and MSE per sub-task, per controller."""
    out = subprocess.run([*CLI, "simulate", str(PROBLEMS / "steering_table_4_1.toml"), "--runs", "1"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode in (0, 1), out.stderr
    header = next(line for line in out.stdout.splitlines() if line.startswith("controller"))
    cols = ["triggers_subtasks[1]", "triggers_subtasks[2]", "triggers", "mse_subtasks[1]", "mse_subtasks[2]",
            "mse_total"]
    positions = [header.index(c + " [") for c in cols]
    assert positions == sorted(positions)
    rows = [line.split()[0] for line in out.stdout.splitlines()[2:] if line.split()]
    assert {"PETC", "OSFC", "PID", "MPC"} <= set(rows)


@pytest.mark.cli
def test_cli_bad_input_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('kind = "steering_scenario"\n[[controllers]]\nkind = "petc"\nsigma = -1.0\n')
    out = subprocess.run([*CLI, "simulate", str(f), "--json"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2


def test_negative_duration():
    with pytest.raises(ProblemError, match="duration"):
        SubTask(0.5, -1.0)
