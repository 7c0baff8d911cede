"""FishCalibration is ``optimal`` only with its certificate: a first-order stationary point (projected gradient)
and an identifiable fit (full-rank Jacobian); scipy's gtol / ftol / xtol stop alone is not enough."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fishocp.applications.steering.calibration import GRADIENT_TOL, FishCalibration, certify
from fishocp.cli.app import app
from fishocp.core.status import Status

ROOT = Path(__file__).resolve().parents[1]


def test_the_seed_calibration_is_certified():
    sol = FishCalibration().solve()
    assert sol.status is Status.OPTIMAL, sol.message
    assert "certified" in sol.message and "rank 6 of 6" in sol.message and "the data alone: rank 3" in sol.message


@pytest.mark.parametrize(("tol", "status", "why"), [(1e-3, Status.OPTIMAL_INACCURATE, "first order only"),
                                                   (1e-2, Status.NOT_CERTIFIED, "not a stationary point")])
def test_a_loose_stop_is_not_optimal(tol, status, why):
    """scipy reports its gtol test met at these tolerances; the gradient says otherwise."""
    sol = FishCalibration().solve(tol=tol)
    assert sol.status is status and why in sol.message, sol.message


def test_certify_projects_the_gradient_on_the_upper_bounds():
    """At an upper bound a negative gradient component is the bound's multiplier, a positive one is not."""
    jac = np.eye(2)
    upper = np.array([0.0, np.inf])
    at_bound = np.array([0.0, 1.0])
    assert certify(jac, np.array([-0.5, 0.0]), at_bound, upper, prior_weight=0.0, data_rows=2)[0] is Status.OPTIMAL
    status, message = certify(jac, np.array([0.5, 0.0]), at_bound, upper, prior_weight=0.0, data_rows=2)
    assert status is Status.NOT_CERTIFIED and "not a stationary point" in message
    small = 10 * GRADIENT_TOL
    assert certify(jac, np.array([0.0, small]), at_bound, upper, prior_weight=0.0,
                   data_rows=2)[0] is Status.OPTIMAL_INACCURATE
    rank_deficient = np.array([[1.0, 1.0], [1.0, 1.0]])
    assert certify(rank_deficient, np.zeros(2), np.zeros(2), np.full(2, np.inf), prior_weight=0.0,
                   data_rows=2)[0] is Status.NOT_CERTIFIED


def test_without_the_prior_the_fit_is_not_identifiable_exit_1(tmp_path):
    """Three measurements cannot fix six parameters (the module docstring): rank 3 of 6, not_certified."""
    text = (ROOT / "problems" / "fish_calibration.toml").read_text().replace("prior_weight = 1e-3", "prior_weight = 0.0")
    (tmp_path / "cal.toml").write_text(text)
    result = CliRunner().invoke(app, ["solve", str(tmp_path / "cal.toml"), "--json"], catch_exceptions=False)
    report = json.loads(result.stdout)
    assert result.exit_code == 1 and report["status"] == "not_certified" and "not identifiable" in report["message"]
    assert "rank 3 of 6" in report["message"] and report["values"]        # a result exists, it is not certified
