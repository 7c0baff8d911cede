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
    assert r["runs"] == 2 and 5 <= r["triggers"] <= 44      # far fewer than one per sample... at most all 44


@pytest.mark.cli
def test_cli_bad_input_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('kind = "steering_scenario"\n[[controllers]]\nkind = "petc"\nsigma = -1.0\n')
    out = subprocess.run([*CLI, "simulate", str(f), "--json"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2


def test_negative_duration():
    with pytest.raises(ProblemError, match="duration"):
        SubTask(0.5, -1.0)
