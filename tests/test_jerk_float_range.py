"""Moves whose closed form leaves the float64 range are refused (or masked), never returned as optimal.

The minimum time is at least ``|pf - p0| / max(vmax, -vmin)`` and the closed forms start from
``|pf - p0| / 2J`` (Eq. 5.33); when these overflow, or the second falls below the smallest
normal float, the closed form would return ``inf``, ``0`` or a cube root short of digits.
"""
from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from fishocp import MinTimeJerk, ProblemError
from fishocp.cli.app import app
from fishocp.methods import jerk_profiles as jp
from fishocp.methods.jerk_general import float_range_reason
from fishocp.methods.jerk_profiles import RANGE_FLAG, out_of_range, solve_batch

TINY = sys.float_info.min
PATHS = [None, False] if jp._rest_kernel is not None else [False]

REFUSED = [
    # (fields, the word of the message)
    (dict(start=1e308, target=6.0, jerk_max=0.004, velocity_max=0.02), "overflows"),   # D / V: inf
    (dict(start=-1e308, target=1e308, jerk_max=1.0), "overflows"),                     # D itself: inf
    (dict(start=0.0, target=1e300, jerk_max=1e-10), "overflows"),                      # D / 2J: inf
    (dict(start=0.0, target=1.0, jerk_max=1e308, velocity_max=1e308, acceleration_max=1e308), "underflows"),  # 2J: inf
    (dict(start=0.0, target=1e-300, jerk_max=1e300), "underflows"),                    # D / 2J subnormal
    (dict(start=0.0, target=1e-300, jerk_max=1e300, start_velocity=1e-3), "underflows"),  # moving states too
]


@pytest.mark.parametrize("fields, word", REFUSED)
def test_out_of_range_moves_are_refused_by_name(fields, word):
    with pytest.raises(ProblemError, match=rf"`start` = .* `target` = .*`jerk_max` = .* {word} the float range; "
                                           r"rescale the units"):
        MinTimeJerk(**fields)


def test_the_boundary_is_the_smallest_normal_float():
    # D / 2J exactly the smallest normal float is solved (and agrees with the scaled move); half of it is refused
    J = 0.5
    ok = MinTimeJerk(0.0, TINY, jerk_max=J).solve()
    assert ok.status == "optimal"
    # rest to rest without bounds T = 4 Tj, D = 2 J Tj^3 (Eq. 5.33): T = 4 (D / 2J)^(1/3), digits intact
    assert ok.final_time == pytest.approx(4.0 * math.cbrt(TINY / (2 * J)), rel=1e-13, abs=0.0)
    assert ok.final_time > 1e-102
    assert float_range_reason(0.0, TINY, J, math.inf, -math.inf) is None
    with pytest.raises(ProblemError, match="underflows"):
        MinTimeJerk(0.0, TINY / 2, jerk_max=J)


def test_states_that_overflow_are_refused():
    # the duration is finite (1e300 s) but J t^3 of its arcs is not: the states cannot be evaluated
    problem = MinTimeJerk(0.0, 1.0, jerk_max=1e-308, velocity_max=1e-300)
    with pytest.raises(ProblemError, match=r"leaves the float64 range \(final time 9.99+e\+299 s.*rescale the units"):
        problem.solve()


@pytest.mark.parametrize("compiled", PATHS)
def test_kernel_flags_the_rows_out_of_range(compiled):
    start = np.array([0.0, 0.0, 1e308, 0.0, 0.0])
    target = np.array([1.0, 1e-300, 6.0, 10.0, 0.0])
    J = np.array([1.0, 1e300, 0.004, 1e308, 1.0])
    V = np.array([np.inf, np.inf, 0.02, np.inf, 1.0])
    T = solve_batch(start[:1], target[:1], J[:1], np.inf, V[:1], checks=True, compiled=compiled)
    assert T[4] == 0
    T = solve_batch(start, target, J, np.inf, V, checks=True, compiled=compiled)
    assert T[4] & RANGE_FLAG
    np.testing.assert_array_equal(out_of_range(start, target, J, T[0]), [False, True, True, True, False])


def test_batch_raises_naming_the_row_or_masks_it():
    rows = dict(start=[0.0, 0.0, 1e308, 0.0], target=[1.0, 1e-300, 6.0, 2.0], jerk_max=[1.0, 1e300, 0.004, 1.0],
                velocity_max=[1.0, 1.0, 0.02, 1.0])
    with pytest.raises(ProblemError, match=r"underflows the float range; rescale the units \(index 1\)"):
        MinTimeJerk.batch(**rows)
    masked = MinTimeJerk.batch(**rows, on_error="mask")
    np.testing.assert_array_equal(masked.ok, [True, False, False, True])
    assert np.isnan(masked.final_time[1:3]).all() and np.isnan(masked.durations[1:3]).all()
    good = MinTimeJerk.batch(*([np.asarray(v)[[0, 3]] for v in rows.values()]))
    np.testing.assert_array_equal(masked.final_time[[0, 3]], good.final_time)


def test_moving_batch_raises_naming_the_row_or_masks_it():
    rows = dict(start=[0.0, 0.0, 0.0], target=[1.0, 10.0, 1.0], jerk_max=[1.0, 1e308, 1.0],
                start_velocity=[0.5, 1e-3, 0.0], target_velocity=[0.0, 0.0, 0.1])
    with pytest.raises(ProblemError, match=r"underflows the float range; rescale the units \(index 1\)"):
        MinTimeJerk.batch(**rows)
    masked = MinTimeJerk.batch(**rows, on_error="mask")
    np.testing.assert_array_equal(masked.ok, [True, False, True])
    assert math.isnan(masked.final_time[1])
    for i in (0, 2):
        one = MinTimeJerk(rows["start"][i], rows["target"][i], jerk_max=rows["jerk_max"][i],
                          start_velocity=rows["start_velocity"][i], target_velocity=rows["target_velocity"][i])
        assert masked.final_time[i] == one.solve().final_time


def test_cli_exits_2_naming_the_fields(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text('kind = "min_time_jerk"\nstart = 1e308\ntarget = 6.0\njerk_max = 0.004\nvelocity_max = 0.02\n'
                    '[solve]\nsolver = "analytic"\n')
    result = CliRunner().invoke(app, ["solve", str(path), "--json"], catch_exceptions=True)
    assert result.exit_code == 2, result.output
    error = json.loads(result.output)["error"]
    assert error["type"] == "ProblemError"
    assert "`start` = 1e+308 m" in error["message"] and "overflows the float range" in error["message"]
