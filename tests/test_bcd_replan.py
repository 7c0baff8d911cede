"""Re-planning the BCD's dive from its measured moving state when the target changes (Sec. 5.2.3-5.2.4).

Reference: ruckig for the duration of the re-planned move (a moving start); the closed loop
must end at the new target with the spliced reference continuous at the re-planning instant.
"""
from __future__ import annotations

import numpy as np
import pytest
import ruckig

from fishocp import BCDTracking, MinTimeJerk, ProblemError, Status
from fishocp.applications.bcd import BCDMinTimeDepthChange
from fishocp.applications.bcd.replan import replanned_problem


def ruckig_duration(p: MinTimeJerk) -> float:
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = (
        [p.start], [p.start_velocity], [p.start_acceleration])
    inp.target_position, inp.max_jerk, inp.max_velocity = [p.target], [p.jerk_max], [p.velocity_max]
    inp.max_acceleration = [1e3]  # no acceleration bound in the virtual plan
    traj = ruckig.Trajectory(1)
    ruckig.Ruckig(1).calculate(inp, traj)
    return traj.duration


def test_replanned_problem_starts_from_the_moving_state():
    planning = BCDMinTimeDepthChange(5.0, 6.0)
    plan = planning.virtual()
    p = replanned_problem(planning, plan, np.array([5.3, 0.6 * plan.velocity_max]), -1e-4, 5.5)
    assert (p.start, p.start_velocity, p.start_acceleration, p.target) == (5.3, 0.6 * plan.velocity_max, -1e-4, 5.5)
    # Eq. 5.27 at the current depth, with the plan's own safety factor
    assert p.jerk_max == pytest.approx(plan.jerk_max * (planning.model.jerk_bound(5.3) / planning.model.jerk_bound(5.0)),
                                       rel=1e-12)
    sol = p.solve()
    assert sol.status is Status.OPTIMAL
    assert sol.final_time == pytest.approx(ruckig_duration(p), rel=1e-9)
    np.testing.assert_allclose(sol.sample([0.0]).states[0], [5.3, 0.6 * plan.velocity_max, -1e-4], rtol=0, atol=0)


def test_tracking_replans_mid_dive_and_ends_at_the_new_target():
    common = dict(plans=("safe_virtual",), controllers=("pda",), settle_time=10.0, seed=3)
    sc = BCDTracking(5.0, 5.2, retarget_time=20.0, retarget_depth=5.1, **common)
    sol = sc.simulate()
    assert sol.status.ok, sol.message
    (row,) = sol.results
    assert np.isfinite(row["replan_time"]) and row["final_error"] < 5e-3
    run = sol.traces["runs"]["safe_virtual/pda"]
    ref, k = run["reference"], 100  # 20 s / 0.2 s
    # the reference is the old plan before the re-planning instant and starts the new plan at the estimate there
    old = sc.planning_problem.safe_virtual().solve("analytic").sample(np.arange(k) * sc.dt)
    np.testing.assert_array_equal(ref.position[:k], old.position)
    assert ref.position[k] == pytest.approx(run["estimate"][k][0], abs=1e-15)
    assert ref.velocity[k] == pytest.approx(run["estimate"][k][1], abs=1e-15)
    assert ref.position[-1] == pytest.approx(5.1, abs=1e-12) and ref.velocity[-1] == pytest.approx(0.0, abs=1e-15)
    assert abs(run["x"][-1, 0] - 5.1) < 5e-3


@pytest.mark.parametrize("kwargs, field", [(dict(retarget_time=10.0), "retarget_time"),
                                           (dict(retarget_depth=5.1), "retarget_depth"),
                                           (dict(retarget_time=-1.0, retarget_depth=5.1), "retarget_time"),
                                           (dict(retarget_time=1.0, retarget_depth=float("nan")), "retarget_depth"),
                                           (dict(retarget_time=1.0, retarget_depth=-0.5), "retarget_depth")])
def test_bad_retarget_names_the_field(kwargs, field):
    with pytest.raises(ProblemError, match=f"`{field}`"):
        BCDTracking(5.0, 5.05, **kwargs)
