"""MinTimeJerk: the analytic backend against the numerical ones, validation, batch, comparison."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import fishocp
from fishocp import MinTimeJerk, Status

P_ATM, G, M, RHO = 101325.0, 9.8, 0.5, 997.0  # Table 5.2


def seed_jerk(depth: float, u_max: float = 1e-6, k_s: float = 0.3) -> float:
    """Eq. 5.27: K_s |c1| u_max / (P_atm + rho g x1(t0)), c1 = -P_atm rho g / m."""
    return k_s * P_ATM * RHO * G / M * u_max / (P_ATM + RHO * G * depth)


SEED_MOVES = {  # Sec. 5.2.4: the virtual problems of Fig. 5.11, 5.12 and 5.13
    "fig_5_11": fishocp.BCDMinTimeDepthChange(5.0, 5.05).virtual(),
    "fig_5_12": fishocp.BCDMinTimeDepthChange(5.0, 6.0).virtual(),
    "fig_5_13": fishocp.BCDMinTimeDepthChange(
        0.74, 0.3, params=fishocp.models.BCDParams.seed().replace(u_max=1.2e-7)).virtual(),
}

NUMERIC = [pytest.param("ipopt", id="ipopt"), pytest.param("fatrop", id="fatrop")]


def test_fig_5_11_is_bang_bang_with_closed_form_time():
    """Eq. 5.34 with no active velocity bound: T = (32 D / J)^(1/3), switches at T/4 and 3T/4."""
    problem = SEED_MOVES["fig_5_11"]
    assert problem.jerk_max == pytest.approx(seed_jerk(5.0), rel=1e-12)
    sol = problem.solve()
    T = (32 * 0.05 / seed_jerk(5.0)) ** (1 / 3)
    assert sol.solver == "analytic" and sol.ok
    assert sol.structure == "bang-bang"
    assert sol.final_time == pytest.approx(T, rel=1e-12)
    np.testing.assert_allclose(sol.switch_times, [T / 4, 3 * T / 4], rtol=1e-12)


def test_fig_5_12_is_bang_off_bang_with_closed_form_time():
    """Eq. 5.37: the velocity bound V is reached; T = D/V + 2 sqrt(V/J)."""
    problem = SEED_MOVES["fig_5_12"]
    J, V = problem.jerk_max, problem.velocity_max
    sol = problem.solve()
    assert sol.structure == "bang-off-bang"
    assert sol.final_time == pytest.approx(1.0 / V + 2 * math.sqrt(V / J), rel=1e-12)
    assert np.max(np.abs(sol.sample(np.linspace(0, sol.final_time, 5001)).velocity)) <= V * (1 + 1e-12)


@pytest.mark.parametrize("name", sorted(SEED_MOVES))
def test_analytic_meets_boundary_conditions_and_bounds(name):
    problem = SEED_MOVES[name]
    sol = problem.solve("analytic")
    s = sol.sample(np.linspace(0.0, sol.final_time, 20001))
    assert s.position[0] == problem.start
    assert s.position[-1] == pytest.approx(problem.target, abs=1e-12 * abs(problem.target))
    assert abs(s.velocity[-1]) <= 1e-12 and abs(s.acceleration[-1]) <= 1e-12
    assert np.all(np.abs(s.jerk) <= problem.jerk_max)
    assert np.all(np.abs(s.velocity) <= problem.velocity_max * (1 + 1e-12))
    res = sol.residuals()
    assert res.dynamics_defect < 1e-10 and res.boundary_defect < 1e-12


@pytest.mark.parametrize("solver", NUMERIC)
@pytest.mark.parametrize("name", sorted(SEED_MOVES))
def test_refined_numeric_final_time_matches_analytic(name, solver):
    """The issue's bar: refined numeric and analytic final times agree to 1e-6 relative."""
    problem = SEED_MOVES[name]
    exact = problem.solve("analytic")
    numeric = problem.solve(solver)
    assert numeric.ok, numeric.message
    assert numeric.stats.extras["refined"] is True
    cmp = fishocp.results.compare(exact, numeric)
    assert abs(cmp.relative_final_time_difference) <= 1e-6
    assert numeric.structure == exact.structure
    assert cmp.switch_times_matched and cmp.max_switch_time_difference < 1e-6 * exact.final_time
    assert cmp.max_deviation["position"] < 1e-6 * problem.distance


def test_grid_solution_is_grid_bound_and_refinement_removes_it():
    problem = SEED_MOVES["fig_5_12"]
    exact = problem.solve("analytic").final_time
    grid = problem.solve("ipopt", intervals=100, refine=False)
    refined = problem.solve("ipopt", intervals=100)
    assert grid.ok and refined.ok
    assert abs(grid.final_time / exact - 1) > 1e-4          # switching instants pinned to the grid
    assert abs(refined.final_time / exact - 1) < 1e-9
    assert grid.final_time > refined.final_time            # the grid solution is feasible, hence slower


def test_rise_mirrors_dive():
    up = MinTimeJerk(6.0, 5.0, jerk_max=seed_jerk(5.0), velocity_max=0.0208).solve()
    down = MinTimeJerk(5.0, 6.0, jerk_max=seed_jerk(5.0), velocity_max=0.0208).solve()
    assert up.final_time == pytest.approx(down.final_time, rel=1e-14)
    assert up.structure == down.structure == "bang-off-bang"
    t = np.linspace(0, up.final_time, 101)
    np.testing.assert_allclose(up.sample(t).velocity, -down.sample(t).velocity, atol=1e-15)


def test_acceleration_plateau_structures_numeric_and_analytic_agree():
    problem = MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=0.5, acceleration_max=0.3)
    exact = problem.solve()
    assert exact.structure == "bang-off-bang-acc"
    numeric = problem.solve("ipopt", intervals=120)
    assert numeric.structure == exact.structure
    assert numeric.final_time == pytest.approx(exact.final_time, rel=1e-6)


def test_iteration_limit_returns_failing_status_without_numbers():
    sol = SEED_MOVES["fig_5_12"].solve("ipopt", max_iter=2)
    assert sol.status is Status.ITERATION_LIMIT
    assert not sol.ok and sol.t is None and sol.x is None and sol.final_time is None
    assert sol.last_iterate is not None
    with pytest.raises(fishocp.SolveFailed, match="iteration_limit"):
        sol.raise_for_status()
    with pytest.raises(RuntimeError):
        sol.sample([0.0])


def test_solution_to_dict_is_json_and_does_not_mutate_problem():
    problem = SEED_MOVES["fig_5_11"]
    before = problem.to_dict()
    d = problem.solve("ipopt").to_dict(samples=True)
    text = json.dumps(d)
    assert json.loads(text)["structure"] == "bang-bang"
    assert problem.to_dict() == before
    assert MinTimeJerk.from_dict(json.loads(json.dumps(before))) == problem


@pytest.mark.parametrize("kwargs, field", [
    (dict(jerk_max=0.0), "jerk_max"),
    (dict(jerk_max=-1.0), "jerk_max"),
    (dict(jerk_max=math.nan), "jerk_max"),
    (dict(jerk_max=math.inf), "jerk_max"),
    (dict(velocity_max=0.0), "velocity_max"),
    (dict(velocity_max=-2.0), "velocity_max"),
    (dict(acceleration_max=math.nan), "acceleration_max"),
    (dict(target=0.0), "target"),
    (dict(start=math.inf), "start"),
])
def test_bad_input_raises_problem_error_naming_the_field(kwargs, field):
    args = dict(start=0.0, target=1.0, jerk_max=1.0) | kwargs
    with pytest.raises(fishocp.ProblemError, match=field):
        MinTimeJerk(**args)


def test_unknown_solver_and_unknown_option_are_config_errors():
    problem = SEED_MOVES["fig_5_11"]
    with pytest.raises(fishocp.ConfigError, match="available: analytic, fatrop, ipopt"):
        problem.solve("snopt")
    with pytest.raises(fishocp.ConfigError, match="intervalls"):
        problem.solve("ipopt", intervalls=10)
    with pytest.raises(fishocp.ConfigError, match="unknown option"):
        problem.solve("analytic", intervals=10)
    with pytest.raises(fishocp.ProblemError, match="intervals"):
        problem.solve("ipopt", intervals=0)


def test_batch_matches_scalar_and_validates():
    rng = np.random.default_rng(7)
    n = 500
    start = rng.uniform(0, 5, n)
    target = start + rng.choice([-1, 1], n) * rng.uniform(0.01, 2, n)
    jerk = rng.uniform(1e-3, 1e-2, n)
    vmax = np.where(rng.random(n) < 0.5, rng.uniform(0.005, 0.05, n), np.inf)
    out = MinTimeJerk.batch(start, target, jerk, vmax)
    for i in range(0, n, 25):
        sol = MinTimeJerk(start[i], target[i], jerk[i], vmax[i]).solve()
        assert out.final_time[i] == pytest.approx(sol.final_time, rel=1e-12)
        assert out.structure[i] == sol.structure
    with pytest.raises(fishocp.ProblemError, match="index 3"):
        MinTimeJerk.batch([0, 0, 0, 0], [1, 1, 1, 0], 1.0)
    with pytest.raises(fishocp.ProblemError, match="jerk_max"):
        MinTimeJerk.batch([0, 0], [1, 1], [1.0, -1.0])


def test_fishocp_compare_is_printable_and_refuses_failed_solutions():
    problem = SEED_MOVES["fig_5_12"]
    a, b = problem.solve(), problem.solve("ipopt", intervals=60, refine=False)
    text = str(fishocp.results.compare(a, b))
    assert "final time" in text and "bang-off-bang" in text
    failed = problem.solve("ipopt", max_iter=1)
    with pytest.raises(fishocp.ProblemError, match="sol_b"):
        fishocp.results.compare(a, failed)


@pytest.mark.parametrize("bad", ["max_iter=5", [("max_iter", 5)], 3])
def test_solver_options_must_be_a_table(bad) -> None:
    """A mapping option given as anything else is refused by name, before any solve (checked on every
    call, also after the option types of the backend were read once)."""
    p = MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=0.5)
    for _ in range(2):
        with pytest.raises(fishocp.ConfigError, match="`solver_options` must be a table"):
            p.solve("ipopt", solver_options=bad)
