"""Closed-loop MPC scenarios (``kind = "linear_mpc"``, ``"nonlinear_mpc"``) are simulations: ``completed`` only
when every controller step is certified; uncertified steps give ``not_certified``, missing inputs ``failed``."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fishocp.cli.app import app
from fishocp.control import linear_mpc as linear_mpc_module
from fishocp.control.mpc_scenarios import _outcome
from fishocp.core.status import Status
from fishocp.io.problem_files import load

ROOT = Path(__file__).resolve().parents[1]
OWN = ROOT / "examples" / "own_vehicle"
LINEAR = ROOT / "problems" / "steering_linear_mpc.toml"


def _simulate(path: Path, *extra: str) -> tuple[int, dict]:
    result = CliRunner().invoke(app, ["simulate", str(path), "--json", *extra], catch_exceptions=False)
    return result.exit_code, json.loads(result.stdout)


@pytest.mark.cli
def test_certified_closed_loops_are_completed_never_optimal():
    for path, steps in ((LINEAR, 40), (OWN / "cart_nmpc.toml", 60)):
        code, report = _simulate(path)
        (entry,) = report["results"]
        assert (code, report["status"]) == (0, "completed"), report["message"]
        assert entry["step_statuses"] == {"optimal": steps}
        assert f"every one of the {steps} controller steps is certified" in report["message"]


@pytest.mark.cli
def test_rti_steps_without_a_certificate_make_the_loop_not_certified(tmp_path):
    """The RTI's one SQP iteration per step is ``feasible`` when not converged: the loop is not ok, exit 1."""
    shutil.copy(OWN / "cart.py", tmp_path / "cart.py")
    (tmp_path / "rti.toml").write_text((OWN / "cart_nmpc.toml").read_text() + "rti = true\n")
    code, report = _simulate(tmp_path / "rti.toml")
    counts = report["results"][0]["step_statuses"]
    assert code == 1 and report["status"] == "not_certified"
    assert sum(counts.values()) == 60 and counts.get("feasible", 0) > 0 and set(counts) <= {"optimal", "feasible"}
    assert f"{counts['feasible']} of 60 controller steps" in report["message"]
    assert f"feasible {counts['feasible']}" in report["message"]
    assert CliRunner().invoke(app, ["simulate", str(tmp_path / "rti.toml")]).exit_code == 1   # the table too


def _patched_step(monkeypatch, statuses):
    """LinearMPC.step that reports ``statuses[k]`` at step k (its input nan when the status has no solution)."""
    original, calls = linear_mpc_module.LinearMPC.step, []

    def step(self, *args, **kwargs):
        s = original(self, *args, **kwargs)
        status = statuses[len(calls) % len(statuses)]
        calls.append(status)
        u = s.u if status.has_solution else np.full_like(s.u, np.nan)
        return type(s)(u, status, s.plan if status.has_solution else None, s.iterations, s.time)

    monkeypatch.setattr(linear_mpc_module.LinearMPC, "step", step)


@pytest.mark.parametrize(("injected", "expected"), [
    (Status.OPTIMAL_INACCURATE, Status.NOT_CERTIFIED),
    (Status.FEASIBLE, Status.NOT_CERTIFIED),
    (Status.ITERATION_LIMIT, Status.FAILED),
    (Status.SOLVER_ERROR, Status.FAILED),
])
def test_one_uncertified_or_missing_step_is_not_ok(monkeypatch, injected, expected):
    _patched_step(monkeypatch, [Status.OPTIMAL] * 9 + [injected])
    solution = load(LINEAR).simulate()
    (entry,) = solution.results
    assert solution.status is expected and not solution.ok
    assert entry["step_statuses"] == {"optimal": 36, injected.value: 4}
    assert "4 of 40 controller steps" in solution.message and f"{injected.value} 4" in solution.message
    assert entry["failed_steps"] == (0 if injected.has_solution else 4)


def test_outcome_rules():
    assert _outcome({"optimal": 5}, 5, True)[0] is Status.COMPLETED
    assert _outcome({"optimal": 5}, 5, False)[0] is Status.FAILED          # a non-finite trajectory
    assert _outcome({"optimal": 3, "feasible": 1, "solver_error": 1}, 5, True)[0] is Status.FAILED
    assert _outcome({"solver_error": 5}, 5, True)[0] is Status.FAILED
    status, message = _outcome({"optimal": 4, "optimal_inaccurate": 1}, 5, True)
    assert status is Status.NOT_CERTIFIED and "1 of 5" in message and "optimal_inaccurate 1" in message
