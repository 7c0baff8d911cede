"""The robotic fish of Eq. 6.15-6.16 in a non-uniform flow, and active heading control (Eq. 6.18)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fishocp.applications.tomography import Fan, RadialField, Scenario, Tomography, TomographyGrid, UniformField
from fishocp.models.base import Model
from fishocp.models.flow_fish import AHCGains, FlowFish, FlowFishParams

HEADING_BAND = 0.3
"""rad: Sec. 6.3, Fig. 6.7b - with AHC the heading stays within +-0.3 rad of the entry heading."""


def test_seed_parameters_and_provenance() -> None:
    p = FlowFishParams.seed()
    assert (p.mass, p.inertia, p.length) == (0.9, 0.0047, 0.3)  # Table 3.1, Sec. 6.3
    g = AHCGains.seed()
    assert (g.kp, g.ki) == (-1.2, -0.005)  # Sec. 6.3
    assert isinstance(FlowFish(), Model)


def test_steering_calibration_sec_2_5() -> None:
    """Steady turn rate at 0.5 rad bias is 0.48 rad/s; positive bias turns toward -psi (Eq. 3.30 sign)."""
    fish = FlowFish()
    p = fish.params
    x = [0.0, 0.0, 0.0, 0.0, 0.0, -0.48]
    rdot = fish.rhs(x, [0.0, 0.0, -p.steer_gain * 0.5])[5]
    assert rdot == pytest.approx(0.0, abs=1e-12)


def test_uniform_flow_drifts_without_turning_eq_6_2() -> None:
    """In a uniform flow N_f = 0 and the fish moves at s_h e(psi) + f, the particle model Eq. 6.2."""
    fish = FlowFish(UniformField(0.05, -0.02))
    x = fish.initial_state((1.0, 1.0), heading=0.7, speed=0.25)
    xdot = fish.rhs(x, [fish.params.surge_thrust(0.25), 0.0, 0.0])
    np.testing.assert_allclose(xdot[[0, 2]], 0.25 * np.array([math.cos(0.7), math.sin(0.7)]) + [0.05, -0.02], atol=1e-15)
    np.testing.assert_allclose(xdot[[1, 3, 4, 5]], 0.0, atol=1e-15)


def test_flow_moment_eq_6_16_sign() -> None:
    """Head in faster +Y flow than the tail: the moment turns the fish from X toward Y (N_f > 0)."""
    shear = type("Shear", (), {"symbolic": staticmethod(lambda p: np.array([0.0, 0.1]) * p[0])})()
    fish = FlowFish(shear)
    x = fish.initial_state((0.0, 0.0), heading=0.0, speed=0.25)
    rdot = fish.rhs(x, [fish.params.surge_thrust(0.25), 0.0, 0.0])[5]
    n_f = fish.params.flow_force_gain * 2 * fish.params.arm**2 * 0.1
    assert rdot == pytest.approx(n_f / fish.params.inertia, rel=1e-12) and rdot > 0


@pytest.fixture(scope="module")
def pool_runs() -> dict[bool, Tomography]:
    grid = TomographyGrid((0.0, 5.0), (0.0, 3.0), 10, 6)
    c = (2.5, 1.5)
    fans = tuple(Fan(s, c, 6, 1.0) for s in ((0.0, 0.0), (5.0, 0.0), (5.0, 3.0), (0.0, 3.0)))
    return {ahc: Tomography(grid, scenario=Scenario(RadialField(0.3, 1.0, c), fans, speed=0.25, vehicle="fish",
                                                    ahc=ahc, max_time=120.0), regularization=1.0, f_max=0.17)
            for ahc in (True, False)}


def test_ahc_keeps_heading_in_band_sec_6_3(pool_runs) -> None:
    """With AHC (Eq. 6.18) all 24 passes stay within +-0.3 rad; without it the jet turns them further."""
    with_ahc = max(t.max_heading_deviation for t in pool_runs[True].trajectories)
    without = max(t.max_heading_deviation for t in pool_runs[False].trajectories)
    assert with_ahc <= HEADING_BAND < without


def test_ahc_reduces_the_estimation_error_sec_6_2(pool_runs) -> None:
    errors = {ahc: p.solve("osqp").raise_for_status().relative_error for ahc, p in pool_runs.items()}
    assert errors[True] < 0.5 * errors[False]
    assert pool_runs[True].report(None)["max_heading_deviation"] <= HEADING_BAND
