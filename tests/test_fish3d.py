"""Fish3D (Eq. 5.1-5.12, Table 5.1) and the fish3d_maneuver scenarios (Sec. 5.1.4)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fishocp
import fishocp.applications.fish3d.maneuver
from fishocp.applications.fish3d.maneuver import Fish3DManeuver, ManeuverPhase
from fishocp.io.problem_files import load
from fishocp.models.fish3d import Fish3D, Fish3DParams
from fishocp.sim import Method, simulate

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "problems" / "fish3d_spiral.toml", ROOT / "problems" / "fish3d_vertical.toml"]


@pytest.fixture(scope="module")
def fish() -> Fish3D:
    return Fish3D()


@pytest.mark.parametrize("depth", [0.0, 0.5, 3.0])
def test_neutral_gas_zeroes_net_vertical_force_eq_5_10_5_12(fish, depth):
    """Eq. 5.10 with Eq. 5.12, written out here: m g - rho g (V1 + P_atm n / (P_atm + rho g Z)) = 0 at n = neutral_gas."""
    p = fish.params
    n = fish.neutral_gas(depth)
    v2 = p.p_atm * n / (p.p_atm + p.rho * p.g * depth)
    assert p.mass * p.g - p.rho * p.g * (p.v1 + v2) == pytest.approx(0.0, abs=1e-12)
    assert abs(fish.rhs(fish.rest_state(depth), [0.0, 0.0, 0.0, 0.0])[6]) < 1e-12
    # 1 % more gas is buoyant: upward (negative) acceleration; the force of Eq. 5.10 is m wdot
    heavier = fish.rhs(fish.rest_state(depth, 0.99 * n), [0.0, 0.0, 0.0, 0.0])[6]
    assert heavier * p.mass == pytest.approx(p.rho * p.g * 0.01 * v2, rel=1e-9)
    assert fish.rhs(fish.rest_state(depth, 1.01 * n), [0.0, 0.0, 0.0, 0.0])[6] < 0


def test_seed_parameters_table_5_1():
    p = Fish3DParams.seed()
    assert (p.l0, p.l1, p.fin_span, p.fin_chord, p.v1, p.v_chamber) == (0.05, 0.04, 0.09, 0.05, 7.96e-4, 9e-6)
    assert (p.a_x, p.a_y, p.a_z, p.c_dx, p.c_dy, p.c_dz, p.inertia, p.mass) == (0.01, 0.03, 0.015, 0.4, 2.2, 0.2,
                                                                                   0.025, 0.8)
    assert p.bcd_params.neutral_volume == pytest.approx(0.8 / 997 - 7.96e-4)  # Eq. 5.14: 6.4 ml < 9 ml chamber
    assert p.gas_rate_at(3.0) == 2e-8 and p.gas_rate_at(5.0) == 7e-8  # Sec. 5.2


def test_zero_bias_neutral_motion_stays_planar_and_straight(fish):
    """No bias, neutral buoyancy: Z, w constant; after the start-up the course is constant (r averages to 0)."""
    sim = simulate(fish, fish.rest_state(0.5), np.tile([1.5, 0.0, 0.0, 0.0], (2000, 1)), 0.01, Method.RK4)
    x = sim.x
    assert np.max(np.abs(x[:, 2] - 0.5)) < 1e-12 and np.max(np.abs(x[:, 6])) < 1e-12
    late = x[1000:]  # 15 strokes after 10 s
    course = np.unwrap(np.arctan2(np.diff(late[::200, 1]), np.diff(late[::200, 0])))  # over whole strokes
    assert np.ptp(course) < 1e-3
    assert abs(late[-1, 3] - late[-201, 3]) < 1e-4  # heading back after 3 strokes: no turning (a turn: ~1 rad)
    assert np.mean(late[:, 4]) > 0.1  # it does swim forward


def test_positive_bias_turns_to_port_negative_yaw_rate(fish):
    """Module convention: bias > 0 puts the tail to port and gives r < 0 (psi decreasing); mirror for bias < 0."""
    u_ss, v_ss, r_ss = fish.steady_swimming(1.0, math.radians(30))
    assert r_ss < 0 and u_ss > 0
    assert fish.steady_swimming(1.0, math.radians(-30))[2] == pytest.approx(-r_ss, rel=1e-9)
    sim = simulate(fish, fish.rest_state(0.5), np.tile([1.0, math.radians(30), 0, 0], (1500, 1)), 0.01, Method.RK4)
    assert sim.x[-1, 3] < -2.0  # more than 115 deg to port in 15 s


def test_fin_forces_eq_5_6_5_7_signs(fish):
    """A still fin held at a bias in a stream is a drag (not a thrust); a flapping fin at rest in still water
    pushes forward on average (the added-mass term of Eq. 5.6)."""
    still = np.asarray(fish.fin_force(0.0, 0.0, 0.4, 0.2)).ravel()
    assert still[0] < 0
    phases = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    mean = np.asarray(fish.fin_force.map(64)(phases[None, :], 1.0, 0.0, 0.0)).mean(axis=1)
    assert mean[0] > 0 and abs(mean[1]) < 1e-12 and abs(mean[2]) < 1e-12
    lower, upper = fish.input_bounds()
    assert lower[2] == lower[3] == 0.0 and upper[2] == 7e-8 and upper[3] == 3.5e-6  # Sec. 5.2


def test_steady_speed_grows_with_frequency_fig_5_4a(fish):
    speeds = [fish.steady_swimming(f)[0] for f in (0.5, 1.0, 2.0)]
    assert speeds[0] < speeds[1] < speeds[2]
    assert speeds[2] == pytest.approx(2 * speeds[1], rel=1e-6)  # added-mass thrust ~ f^2, drag ~ u^2


def test_turn_rate_1hz_30deg_near_spiral_mean_sec_5_1_4(fish):
    """Sec. 5.1.4: 900 deg in 44 s at 1 Hz, i.e. 20.5 deg/s on average.

    The seed states neither the spiral's bias nor the start-up; at the +-30 deg of
    Fig. 5.4b the simulated periodic turn rate is 18.9 deg/s.  10 % covers that
    reading; the stroke-averaged forces (frozen u, v, r) overestimate it by ~19 %.
    """
    r_sim = fish.swimming_average(1.0, -math.radians(30))[2]
    assert math.degrees(r_sim) == pytest.approx(900.0 / 44.0, rel=0.10)
    assert fish.steady_swimming(1.0, -math.radians(30))[2] > r_sim > 0
    u_sim = fish.swimming_average(1.0)[0]
    assert u_sim == pytest.approx(fish.steady_swimming(1.0)[0], rel=0.05)  # straight: within-stroke effects small


def test_spiral_rises_when_gas_is_generated():
    problem = load(FILES[0])
    sol = problem.simulate()
    total = sol.results[0]
    assert sol.ok and total["time_to_surface"] is not None
    assert total["depth_end"] == 0.0 and total["turn_deg"] > 360  # clockwise: r > 0, psi increasing
    no_gas = problem.replace(phases=(ManeuverPhase(duration=30.0, frequency=1.0, bias_deg=-30.0),))
    still = no_gas.simulate().results[0]
    assert still["time_to_surface"] is None and still["depth_change"] == pytest.approx(0.0, abs=1e-12)


def test_gas_venting_and_empty_chamber(fish):
    """Over the chamber capacity the gas cannot grow; an empty chamber cannot release."""
    full = fish.rest_state(0.5, float(fish.chamber_capacity(0.5)))
    assert fish.rhs(full, [0.0, 0.0, 7e-8, 0.0])[9] == 0.0
    assert fish.rhs(fish.rest_state(0.5, 0.0), [0.0, 0.0, 0.0, 3.5e-6])[9] == 0.0


@pytest.mark.parametrize("changes, field", [
    ({"start_depth": -0.1}, "start_depth"),
    ({"start_deficit": 1e-3}, "start_deficit"),
    ({"phases": (ManeuverPhase(duration=1.0, gas_rate=1e-6),)}, "gas_rate"),
    ({"dt": 0.2}, "dt"),
])
def test_bad_scenarios_raise_problem_error(changes, field):
    base = {"phases": (ManeuverPhase(duration=1.0),), "start_depth": 0.5}
    with pytest.raises(fishocp.ProblemError, match=field):
        Fish3DManeuver(**{**base, **changes})


@pytest.mark.parametrize("kwargs, field", [
    ({"duration": 1.0, "frequency": 0.0}, "frequency"),
    ({"duration": 1.0, "release_rate": -1e-7}, "release_rate"),
    ({"duration": 1.0, "gas_rate": -1e-8}, "gas_rate"),
    ({"duration": -1.0}, "duration"),
    ({"duration": 1.0, "voltage": 6.0}, "voltage"),
])
def test_bad_phases_raise_problem_error(kwargs, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        Fish3DManeuver(phases=(ManeuverPhase(**kwargs),), start_depth=0.5)


def test_bad_model_inputs_raise_problem_error(fish):
    with pytest.raises(fishocp.ProblemError, match="v1"):
        Fish3DParams(v1=9e-4)  # heavier than water even with a full chamber
    with pytest.raises(fishocp.ProblemError, match="mass"):
        Fish3DParams(mass=-0.8)
    with pytest.raises(fishocp.ProblemError, match="frequency"):
        fish.steady_swimming(-1.0)
    with pytest.raises(fishocp.ProblemError, match="depth"):
        fish.neutral_gas(-0.2)
    with pytest.raises(fishocp.ProblemError, match="gas"):
        fish.rest_state(0.5, -1e-6)


def test_cli_simulate_json_on_both_files():
    """The console entry point on both files, run side by side (each run is mostly interpreter start-up)."""
    code = "import fishocp.applications.fish3d.maneuver, fishocp.cli; fishocp.cli.main()"
    procs = [subprocess.Popen([sys.executable, "-c", code, "simulate", str(path), "--json"], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for path in FILES]
    for path, proc in zip(FILES, procs):
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        report = json.loads(stdout)  # exactly one JSON object
        assert report["status"] == "completed" and report["results"][0]["name"] == "total"
        assert len(report["results"]) == 1 + len(load(path).phases)
        assert report["results"][0]["depth_change"] < 0  # both end higher than they start


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_problem_round_trips_through_to_dict(path):
    problem = load(path)
    data = json.loads(json.dumps(problem.to_dict()))
    assert Fish3DManeuver.from_dict(data) == problem
