"""FishCalibration against Sec. 2.5 and the stored preset Fish2DParams.seed_calibrated()."""
from __future__ import annotations

import pytest

import fishocp
from fishocp.applications.steering.calibration import FishCalibration
from fishocp.models.fish2d import CALIBRATED, Fish2D, Fish2DParams


def test_calibration_reproduces_the_preset():
    sol = FishCalibration().solve()
    assert sol.ok
    for name, value in CALIBRATED.items():
        assert sol.values[name] == pytest.approx(value, rel=1e-4), name
    assert sol.residuals().worst_fitted_error < 1e-4


def test_preset_top_speed_at_3_hz():
    """Sec. 2.5: 0.35 m/s (0.98 BL/s) at 3 Hz, within 5 %."""
    assert Fish2D(Fish2DParams.seed_calibrated()).steady_speed(3.0) == pytest.approx(0.35, rel=0.05)


def test_preset_turn_at_half_radian_bias():
    """Sec. 2.5: 0.48 rad/s and 0.37 m at 0.5 rad (read at 2.4 Hz)."""
    rate, radius = Fish2D(Fish2DParams.seed_calibrated()).steady_turn(2.4, 0.5)
    assert abs(rate) == pytest.approx(0.48, rel=0.05)
    assert radius == pytest.approx(0.37, rel=0.05)


def test_table_3_1_alone_misses_the_measurements():
    """Without calibration the radius (0.29 m) and speed (0.49 m/s) are off: the fit is needed."""
    fish = Fish2D(Fish2DParams.seed())
    assert fish.steady_speed(3.0) > 0.4
    assert fish.steady_turn(2.4, 0.5)[1] < 0.3


@pytest.mark.parametrize("changes, field", [({"free": ("k_f", "mass")}, "free"), ({"top_speed": -0.35}, "top_speed"),
                                            ({"turn_bias": 0.8}, "turn_bias"), ({"prior_weight": float("nan")}, "prior_weight")])
def test_bad_input(changes, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        FishCalibration(**changes)
