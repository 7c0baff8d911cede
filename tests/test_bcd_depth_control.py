"""BCD analysis (Sec. 5.2.1-5.2.2) and tracking of the minimum-time plan."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fishocp
from fishocp.applications.bcd import BCDTracking, DepthNMPC
from fishocp.applications.bcd.analysis import instability_certificate, phase_portrait, velocity_boundary_runs
from fishocp.applications.bcd.tracking import _kalman_gain
from fishocp.models import BCD

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("depth", [0.74, 5.0, 6.0])
def test_equilibrium_is_unstable_eq_5_18_5_19(depth):
    """A positive real eigenvalue, and Vdot of V = x1' x2 positive definite on a ball (Eq. 5.19)."""
    cert = instability_certificate(BCD(), depth, radius=0.3)
    assert cert.unstable
    assert np.max(cert.eigenvalues.real) > 0.5
    assert cert.min_vdot_ratio > 0


def test_phase_portrait_points_away_in_the_first_quadrant():
    """Fig. 5.9c: in the first quadrant (deeper and sinking) the state moves to infinity."""
    dz, v, dz_dot, v_dot = phase_portrait(BCD(), 5.0, depth_span=0.5, velocity_span=0.05, samples=11)
    first = (dz > 0) & (v > 0)
    assert np.all(dz_dot[first] > 0) and np.all(v_dot[first] > 0)


def test_velocity_boundary_experiment_sec_5_2_2():
    """Below x2max the electrolyser arrests the dive; above it the device sinks (Fig. 5.10)."""
    below, at, above = velocity_boundary_runs(BCD(), 5.0, offsets=(-0.005, 0.0, 0.005))
    assert below.recovers and not above.recovers
    # at x2max the speed holds for a while before the instability takes over
    assert not at.recovers and at.t[-1] > above.t[-1]


def test_bad_analysis_input():
    with pytest.raises(fishocp.ProblemError, match="depth"):
        instability_certificate(BCD(), -1.0)
    with pytest.raises(fishocp.ProblemError, match="radius"):
        instability_certificate(BCD(), 5.0, radius=3.0)


@pytest.fixture(scope="module")
def short_move():
    return BCDTracking.from_file(ROOT / "problems" / "bcd_track_5m_to_5p05m.toml").simulate()


def test_tracking_controllers_never_exceed_the_input_bound(short_move):
    for entry in short_move.results:
        assert entry["peak_input_ratio"] <= 1.0 + 1e-12
        assert entry["lost"] == 0
        assert entry["tracking_rmse"] < 0.01          # m, on a 5 cm move with 1 mm sensor noise
    nmpc = [e for e in short_move.results if e["controller"] == "nmpc"]
    assert all(e["failed_steps"] == 0 for e in nmpc)


def test_tracking_is_reproducible_from_the_seed():
    problem = BCDTracking(5.0, 5.05, plans=("safe_virtual",), controllers=("pda",), settle_time=2.0)
    a, b = problem.simulate(), problem.simulate()
    assert a.results == b.results


def test_nmpc_step_respects_bounds_and_warm_starts():
    model = BCD()
    nmpc = DepthNMPC(model, 0.2, 20, 1e-6, model.max_descent_velocity())
    z = np.full(21, 5.01)
    v = np.zeros(21)
    first = nmpc.step(model.equilibrium(5.0)[0], z, v, np.zeros(20))
    second = nmpc.step(model.equilibrium(5.0)[0], z, v, np.zeros(20))
    assert first.status.has_solution and abs(first.u) <= 1e-6
    assert second.iterations <= first.iterations


@pytest.mark.parametrize("kwargs, field", [(dict(dt=0.0), "dt"), (dict(horizon=0), "horizon"),
                                           (dict(depth_noise=-1.0), "depth_noise"), (dict(controllers=("lqr",)), "controllers"),
                                           (dict(start=-1.0), "start"), (dict(runs=0), "runs")])
def test_bad_tracking_input(kwargs, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        BCDTracking(**(dict(start=5.0, target=5.05) | kwargs))


def test_a_sample_too_long_for_the_estimator_is_named():
    # at dt = 24 s the unstable equilibrium (Eq. 5.18) grows ~2e8-fold per step: the DARE of the depth
    # estimator has no stabilising solution, which is the file's `dt`, not an internal error
    problem = BCDTracking(5.0, 5.05, plans=("safe_virtual",), controllers=("pda",), settle_time=5.0, dt=24.0)
    with pytest.raises(fishocp.ProblemError, match=r"`dt` = 24.0 s is too long for the depth estimator: .* grows by a "
                                                   r"factor 1.9\d*e\+08 .*use a shorter `dt`"):
        problem.solve()
    model = problem.planning_problem.model
    assert np.isfinite(_kalman_gain(model, 5.0, 20.0, 1e-3)).all()  # 20 s still has its estimator


@pytest.mark.cli
def test_cli_simulate_json_on_the_short_move():
    out = subprocess.run([sys.executable, "-m", "fishocp.cli", "simulate", "problems/bcd_track_5m_to_5p05m.toml",
                          "--json"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert {e["controller"] for e in report["results"]} == {"nmpc", "pda"}
    for entry in report["results"]:
        for key in ("tracking_rmse", "peak_input_ratio", "peak_velocity_ratio"):
            assert key in entry


@pytest.mark.parametrize("name", ["bcd_track_5m_to_6m.toml", "bcd_track_0p74m_to_0p3m.toml"])
def test_input_bound_holds_on_the_other_seed_moves(name):
    """The seed's virtual plans of Fig. 5.12/5.13 (shortened to the plan itself to keep the test fast)."""
    problem = BCDTracking.from_file(ROOT / "problems" / name).replace(plans=("virtual",), settle_time=0.0)
    result = problem.simulate()
    for entry in result.results:
        assert entry["peak_input_ratio"] <= 1.0 + 1e-12
