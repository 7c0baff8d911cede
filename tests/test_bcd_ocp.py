"""The nonlinear BCD minimum-time OCP on the seed's three moves (Fig. 5.11-5.13)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fishocp
from fishocp import BCDMinTimeDepthChange, Status
from fishocp.models import BCDParams

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

SEED_FILES = ["bcd_dive_5m_to_5p05m.toml", "bcd_dive_5m_to_6m.toml", "bcd_rise_0p74m_to_0p3m.toml"]


@pytest.fixture(scope="module", params=SEED_FILES)
def solved(request, solved_file):
    """The file's primary solve (its own solver and options), shared with the CLI tests."""
    _, solutions = solved_file(request.param)
    return solutions[0].problem, solutions[0]


def test_converges_on_the_seed_files(solved):
    problem, sol = solved
    assert sol.ok, sol.message
    assert sol.stats.extras["refined"] is True


def test_returned_input_never_exceeds_its_bound(solved):
    """Checked against the bound itself: IPOPT's bound relaxation must not leak into the answer."""
    problem, sol = solved
    assert np.all(np.abs(sol.u) <= problem.input_bound)
    assert np.all(np.abs(sol.x[:, 1]) <= problem.velocity_bound)
    s = sol.sample(np.linspace(0.0, sol.final_time, 3001))
    assert np.all(np.abs(s.gas_rate) <= problem.input_bound * (1 + 1e-9))


def test_solution_verifies_itself(solved):
    problem, sol = solved
    res = sol.residuals()
    assert res.dynamics_defect < 1e-5 and res.boundary_defect < 1e-12
    assert res.input_violation == 0.0 and res.state_violation == 0.0
    x_end, _ = problem.model.equilibrium(problem.target)
    np.testing.assert_allclose(sol.x[-1], x_end, rtol=1e-12, atol=1e-18)


def test_optimum_is_no_slower_than_the_safe_plan(solved):
    """safe_virtual() is feasible for the nonlinear problem, so the optimum cannot take longer."""
    problem, sol = solved
    plan = problem.safe_virtual().solve()
    assert problem.check_feasibility(plan).safe
    assert sol.final_time <= plan.final_time * (1 + 1e-9)


def test_virtual_plans_ask_more_input_than_k_s_allows():
    """Eq. 5.26 drops the gas-compression term: the virtual plan needs more than K_s u_max."""
    for start, target in ((5.0, 5.05), (5.0, 6.0)):
        problem = BCDMinTimeDepthChange(start, target)
        report = problem.check_feasibility(problem.virtual().solve())
        assert report.peak_input_ratio > problem.input_safety
        assert not report.safe


def test_k_s_reading_fig_5_11_is_bang_bang_only_without_velocity_scaling():
    """Fig. 5.11 is bang-bang: true with velocity_safety = 1, false if K_s also scaled the velocity."""
    assert BCDMinTimeDepthChange(5.0, 5.05).virtual().solve().structure == "bang-bang"
    assert BCDMinTimeDepthChange(5.0, 5.05, velocity_safety=0.3).virtual().solve().structure == "bang-off-bang"
    assert BCDMinTimeDepthChange(5.0, 6.0).virtual().solve().structure == "bang-off-bang"


def test_fig_5_13_rise_reaches_the_velocity_bound():
    """With u_max = 1.2e-7 m^3/s the rise of Fig. 5.13 is BBFBB, not the bang-bang the text reports."""
    problem = BCDMinTimeDepthChange(0.74, 0.3, params=BCDParams.seed().replace(u_max=1.2e-7))
    assert problem.virtual().solve().structure == "bang-off-bang"


def test_iteration_limit_is_a_failing_solution():
    sol = BCDMinTimeDepthChange(5.0, 6.0).solve("ipopt", max_iter=1)
    assert sol.status is Status.ITERATION_LIMIT and sol.x is None
    with pytest.raises(fishocp.ProblemError, match="no trajectory"):
        BCDMinTimeDepthChange(5.0, 6.0).check_feasibility(sol)


@pytest.mark.parametrize("kwargs, field", [
    (dict(start=-0.5), "start"),
    (dict(target=-1.0), "target"),
    (dict(target=5.0), "target"),
    (dict(input_safety=0.0), "input_safety"),
    (dict(input_safety=1.5), "input_safety"),
    (dict(velocity_safety=float("nan")), "velocity_safety"),
])
def test_bad_input(kwargs, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        BCDMinTimeDepthChange(**(dict(start=5.0, target=6.0) | kwargs))


def test_grid_solution_respects_the_input_bound_exactly():
    """Without refinement the inputs are IPOPT's own: bound_relax_factor = 0 keeps them inside."""
    problem = BCDMinTimeDepthChange(5.0, 5.05)
    sol = problem.solve("ipopt", intervals=100, refine=False)
    assert sol.ok
    assert np.all(np.abs(sol.u) <= problem.input_bound)
