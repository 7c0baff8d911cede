"""``MinTimeJerk`` between moving states in the numerical backends (ipopt, fatrop, fishocp.OCP).

Reference: the closed form (itself checked against ruckig in tests/test_min_time_jerk_moving.py)
and hand-derived stopping distances for position limits.
"""
from __future__ import annotations

import numpy as np
import pytest

from fishocp import MinTimeJerk, ProblemError, Status


def test_ipopt_imposes_position_limits():
    """From v0 = 1 m/s (J = 1, |a| <= 1) the shortest stop is -J for 1 s, then a = -1 for 0.5 s:
    it covers 5/6 + 1/8 = 0.9583 m, the overshoot of the time-optimal move.  A limit at 0.96 m is
    inactive; at 0.9 m no profile exists, which IPOPT must find too (the closed form raises)."""
    moving = dict(start=0.0, target=0.1, jerk_max=1.0, velocity_max=2.0, acceleration_max=1.0, start_velocity=1.0)
    free = MinTimeJerk(**moving).solve()
    peak = float(np.max(free.sample(np.linspace(0, free.final_time, 4001)).states[:, 0]))
    assert peak == pytest.approx(5 / 6 + 1 / 8, rel=1e-6)
    inactive = MinTimeJerk(**moving, position_max=0.96).solve("ipopt", intervals=60)
    assert inactive.status is Status.OPTIMAL and float(np.max(inactive.x[:, 0])) <= 0.96
    assert inactive.final_time == pytest.approx(free.final_time, rel=1e-6)
    blocked = MinTimeJerk(**moving, position_max=0.9)
    with pytest.raises(ProblemError, match="`position_max`"):
        blocked.solve()
    assert not blocked.solve("ipopt", intervals=60).status.has_solution


MOVING = MinTimeJerk(5.2, 6.0, jerk_max=3.955330521114943e-3, velocity_max=2.0845295640798185e-2, velocity_min=-1e-2,
                     acceleration_max=8e-3, start_velocity=1e-2, start_acceleration=-1e-3, target_velocity=2e-3)


@pytest.mark.parametrize("how", ["ipopt", "fatrop", "OCP"])
def test_numerical_backends_take_the_moving_states(how):
    """Analytic vs numerical between moving states: the same final time and switching times.  The
    profile has a 0.33 s plateau at a_min; on 100 intervals (0.41 s each) the grid merges it, the
    refinement fails and the solution is honestly only ``feasible`` (grid-bound, slower)."""
    exact = MOVING.solve()
    solve = (lambda n: MOVING.to_ocp(intervals=n).solve()) if how == "OCP" else (lambda n: MOVING.solve(how, intervals=n))
    num = solve(300)
    assert exact.status is Status.OPTIMAL and num.status is Status.OPTIMAL, num.message
    assert num.final_time == pytest.approx(exact.final_time, rel=1e-9)
    np.testing.assert_allclose(num.x[0], MOVING.start_state, rtol=0, atol=1e-12)
    np.testing.assert_allclose(num.x[-1], MOVING.target_state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(num.switch_times, exact.switch_times, rtol=0, atol=1e-6 * exact.final_time)
    coarse = solve(100)
    assert coarse.status is Status.FEASIBLE or coarse.final_time == pytest.approx(exact.final_time, rel=1e-9)
    assert exact.final_time <= coarse.final_time <= exact.final_time * (1 + 1e-3)


def test_minimum_duration_in_the_numerical_backend():
    p = MinTimeJerk(0.0, 1.0, jerk_max=1.0, velocity_max=2.0, acceleration_max=1.0, start_velocity=0.3,
                    minimum_duration=8.0)
    assert p.solve().final_time == pytest.approx(8.0, rel=1e-12)
    num = p.solve("ipopt", intervals=40)
    assert num.final_time == pytest.approx(8.0, rel=1e-6)
