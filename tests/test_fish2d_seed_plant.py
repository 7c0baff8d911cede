"""The seed's simulator (Eq. 3.29 with the damping linearised by Eq. 3.7), Eq. 3.31, and the three-joint mode (Eq. 2.8)."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from fishocp.models import Fish2D, Fish2DParams
from fishocp.models.fish2d import SEED_EQ_3_29_AMPLITUDE, SEED_EQ_3_29_R_BAR, SEED_EQ_3_29_U_BAR, Damping
from fishocp.models.nomoto import EQ_3_31_DEN, EQ_3_31_NUM, EQ_3_31_OPERATING_POINT, NomotoModel, compare_with_eq_3_31

SEED = Fish2D(Fish2DParams.seed_eq_3_29())


def test_preset_constants_follow_from_the_stated_measurements():
    """A1 = A2 gives 0.35 m/s at 3 Hz (Sec. 2.5); r_bar gives the 0.37-m radius at 0.5 rad without sideslip."""
    def miss(a: float) -> float:
        params = Fish2DParams(amplitude1=a, amplitude2=a, damping=Damping.LINEAR, u_bar=SEED_EQ_3_29_U_BAR,
                              v_bar=0.3, r_bar=0.1)
        return Fish2D(params).steady_speed(3.0) - 0.35

    assert brentq(miss, 0.05, 0.5, xtol=1e-15) == pytest.approx(SEED_EQ_3_29_AMPLITUDE, rel=1e-12)
    assert SEED.steady_speed(3.0) == pytest.approx(0.35, rel=1e-9)
    x_u, _, n_r = SEED.damping_coefficients()
    p = SEED.params
    radius = n_r * math.cos(0.5) / (x_u * p.d0 * math.sin(0.5))
    assert radius == pytest.approx(0.37, rel=1e-12)
    assert SEED_EQ_3_29_R_BAR == pytest.approx(n_r / (2 * p.c_r), rel=1e-15)


def test_yaw_pole_is_the_modulus_of_the_identified_pair_of_eq_3_30():
    """exp(-0.5 N_|r| / m3) = 0.90992; Eq. 3.30's pair 0.9099 +- 0.009j has modulus 0.90995."""
    _, _, n_r = SEED.damping_coefficients()
    pole = math.exp(-0.5 * n_r / SEED.params.m3)
    eq_3_30 = np.roots([1.0, -2.832, 2.67, -0.8381])
    pair = abs(eq_3_30[np.argmax(np.abs(eq_3_30.imag))])
    assert pole == pytest.approx(0.90992, abs=1e-5)
    assert pole == pytest.approx(pair, abs=1e-4)


def test_thrust_near_1_hz_is_the_seeds_mean_force():
    """F_xd_bar(1 Hz) = -0.0328 N on this preset; the seed's "-0.035 N obtained through simulation" is its 1.03-Hz value."""
    assert SEED.mean_force(1.0)[0] == pytest.approx(-0.03278, abs=1e-5)


def test_turn_rate_grows_almost_linearly_with_the_bias():
    """Fig. 2.10b / 3.6b: the steady 2.4-Hz turn rate is proportional to sin(bias) (exponent 0.984, R^2 > 0.999)."""
    biases = np.linspace(0.05, 0.5, 10)
    rates = np.array([abs(SEED.steady_turn(2.4, b)[0]) for b in biases])
    exponent = np.polyfit(np.log(biases), np.log(rates), 1)[0]
    slope = rates @ biases / (biases @ biases)
    r2 = 1 - np.sum((rates - slope * biases) ** 2) / np.sum((rates - rates.mean()) ** 2)
    assert exponent == pytest.approx(0.984, abs=0.005)
    assert r2 > 0.999
    assert rates[-1] == pytest.approx(0.5314, abs=1e-3)
    quadratic = Fish2D(Fish2DParams.seed_calibrated())
    q_rates = np.array([abs(quadratic.steady_turn(2.4, b)[0]) for b in biases])
    assert np.polyfit(np.log(biases), np.log(q_rates), 1)[0] < 0.6  # the calibrated quadratic plant: like sqrt(bias)


def test_printed_signs_change_only_the_sway_equation():
    """Eq. 3.29 as printed: v' = (-T_y - Y_|v| v + m2 u r) / m1; every other row equals the physical model."""
    printed = Fish2D(Fish2DParams.seed_eq_3_29(printed_signs=True))
    physical = Fish2D(printed.params.replace(eq_3_29_printed_signs=False))
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.normal(size=6) * [1, 0.2, 1, 0.05, 1, 0.3]
        u = [rng.uniform(0.5, 3.0), rng.uniform(-0.5, 0.5)]
        a, b = printed.rhs(x, u), physical.rhs(x, u)
        np.testing.assert_array_equal(np.delete(a, 3), np.delete(b, 3))
        tx, ty, _ = (float(v) for v in np.asarray(ca.evalf(ca.vertcat(*physical.forces(*u)))).ravel())
        _, y_v, _ = printed.damping_coefficients()
        p = printed.params
        assert a[3] == pytest.approx((-ty - y_v * x[3] + p.m2 * x[1] * x[5]) / p.m1, rel=1e-12)


def test_eq_3_31_to_its_printed_digits():
    """Eq. 3.26-3.28, ZOH at 0.5 s, with F_xd_bar = -0.035 N at the fitted (v_bar, r_bar): all six printed coefficients."""
    out = compare_with_eq_3_31(NomotoModel.eq_3_31())
    num, den = out["numerator"], out["denominator"]
    assert round(num[0], 4) == EQ_3_31_NUM[0] and round(num[1], 4) == EQ_3_31_NUM[1]
    assert round(num[2], 3) == EQ_3_31_NUM[2]
    assert round(den[1], 3) == EQ_3_31_DEN[1] and round(den[2], 2) == EQ_3_31_DEN[2] and round(den[3], 3) == EQ_3_31_DEN[3]
    # a 1.4 % larger thrust no longer prints the numerator
    off = NomotoModel.from_fish(Fish2D(), 2.0, mean_force=-0.0355, operating_point=EQ_3_31_OPERATING_POINT)
    num_off = compare_with_eq_3_31(off)["numerator"]
    assert (round(num_off[0], 4), round(num_off[1], 4), round(num_off[2], 3)) != EQ_3_31_NUM


def test_three_joint_mode_without_servo_flapping_is_the_two_joint_fish():
    """servo_amplitude = 0 reproduces the two-joint EBT force exactly; the DSC joint bound caps B1 (Eq. 2.8)."""
    fish = Fish2D(Fish2DParams.seed_eq_3_29())
    three = Fish2D(fish.params.replace(servo_amplitude=0.0, servo_phase=1.0))
    for f in (0.5, 1.0, 2.0):
        np.testing.assert_array_equal(three.mean_force(f), fish.mean_force(f))
    with pytest.raises(ValueError, match="servo_amplitude"):
        Fish2DParams.seed_eq_3_29().replace(servo_amplitude=0.4)


def test_three_joint_mode_is_about_50_percent_faster_at_low_frequency():
    """Fig. 2.8: a few degrees of servo flapping raise the 0.5-1 Hz speed by about half, nearly independently of frequency."""
    base = Fish2DParams.seed_eq_3_29()
    phases = np.linspace(-math.pi, math.pi, 37)
    b1 = 0.034  # rad (1.9 deg): +50 % on the linear-damping plant at its best phase
    gains = []
    for f in (0.5, 0.75, 1.0):
        two = Fish2D(base).steady_speed(f)
        best = max(Fish2D(base.replace(servo_amplitude=b1, servo_phase=float(ph))).steady_speed(f) for ph in phases)
        gains.append(best / two)
    assert all(1.4 < g < 1.6 for g in gains)
    assert max(gains) - min(gains) < 0.05
