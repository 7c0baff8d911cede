"""The planar fish (Eq. 3.2-3.18, 3.29) and its Nomoto reduction (Eq. 3.19-3.28) against Table 3.1."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest

import fishocp
from fishocp.models.fish2d import Damping, Fish2D, Fish2DParams
from fishocp.models.nomoto import EQ_3_31_DEN, NomotoModel, compare_with_eq_3_31

# Table 3.1
D0, L0, L1, L2, L_FIN, D_FIN = 0.04, 0.042, 0.058, 0.022, 0.04, 0.08
CX, CY, CR, SX, SY, VC = 0.39, 2.2, 0.0055, 0.0025, 0.02, 0.08
K11, K22, K55, KF, IZ, M = 0.095, 0.83, 0.55, 0.2, 0.0047, 0.9
RHO = 997.0  # Table 5.2, the seed's stated water density


@pytest.fixture(scope="module")
def fish() -> Fish2D:
    return Fish2D()


def test_added_masses_eq_3_4():
    p = Fish2DParams.seed()
    assert p.m1 == pytest.approx(M + K22 * M, rel=1e-15)  # m - Y_vdot, Y_vdot = -k22 m
    assert p.m2 == pytest.approx(M + K11 * M, rel=1e-15)  # m - X_udot
    assert p.m3 == pytest.approx(IZ + K55 * IZ, rel=1e-15)  # I_z - N_rdot
    assert p.fin_added_mass == pytest.approx(math.pi * RHO * D_FIN**2 / 4)  # Eq. 3.9


def test_linearised_damping_eq_3_7():
    fish = Fish2D(Fish2DParams.seed().replace(u_bar=0.2, v_bar=0.03, r_bar=0.25))
    xu, yv, nr = fish.damping_coefficients()
    # d/du (1/2 rho s c |u| u) = rho s c |u|; d/dr (c_r |r| r) = 2 c_r |r|
    assert xu == pytest.approx(RHO * SX * CX * 0.2)
    assert yv == pytest.approx(RHO * SY * CY * 0.03)
    assert nr == pytest.approx(2 * CR * 0.25)


def test_rhs_eq_3_29_with_consistent_sway_sign(fish):
    """Eq. 3.29 / 3.8 evaluated by hand at an arbitrary state (sway sign of Eq. 3.8, quadratic damping)."""
    x = np.array([0.3, 0.25, -0.1, 0.02, 0.7, -0.15])
    f_hz, delta = 2.2, 0.2
    out = fish.rhs(x, [f_hz, delta])
    fbar = fish.thrust(f_hz)
    tx, ty = -KF * math.cos(delta) * fbar, -KF * math.sin(delta) * fbar  # tail-ward frame turned by pi
    nt = KF * D0 * fbar * math.sin(delta)  # Eq. 3.18 with F_yd_bar = 0
    m1, m2, m3 = M * (1 + K22), M * (1 + K11), IZ * (1 + K55)
    _, u, _, v, psi, r = x
    expect = [u * math.cos(psi) - v * math.sin(psi),
              (tx - 0.5 * RHO * SX * CX * abs(u) * u + m1 * v * r) / m2,
              u * math.sin(psi) + v * math.cos(psi),
              (ty - 0.5 * RHO * SY * CY * abs(v) * v - m2 * u * r) / m1,
              r,
              (nt - CR * abs(r) * r) / m3]
    np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-15)


def test_mean_thrust_is_forward_and_lateral_mean_vanishes(fish):
    """Eq. 3.16 averaged: F_xd_bar < 0 (forward in the tail-ward frame, like the seed's -0.035 N), F_yd_bar = 0."""
    for f_hz in (1.0, 2.0, 3.0):
        fx, fy = fish.mean_force(f_hz)
        assert fx < 0
        assert abs(fy) < 1e-12 * abs(fx)


def test_thrust_quadratic_in_omega_matches_direct_average(fish):
    """F_xd_bar = c2 w^2 + c1 w + c0 exactly (Eq. 3.16 is a quadratic form in (w, V_c)); 64 phases vs 512."""
    phases = np.linspace(0, 2 * math.pi, 512, endpoint=False)
    for f_hz in (0.7, 1.8, 2.9):
        dense = np.asarray(fish.ebt_force.map(512)(phases[None, :], f_hz)).mean(axis=1)[0]
        assert fish.thrust(f_hz) == pytest.approx(dense, rel=1e-9)


def test_positive_bias_gives_negative_yaw_rate_like_eq_3_30(fish):
    rate, radius = fish.steady_turn(2.0, 0.3)
    assert rate < 0 and radius > 0
    rate_neg, radius_neg = fish.steady_turn(2.0, -0.3)
    assert rate_neg == pytest.approx(-rate, rel=1e-9) and radius_neg == pytest.approx(radius, rel=1e-9)
    # identified Eq. 3.30 (steering_model, Eq. 4.1): first heading change after a positive bias is negative
    from fishocp.models.steering import steering_model

    seed = steering_model()
    assert (np.asarray(seed.C) @ np.asarray(seed.B)).item() < 0


def test_steady_speed_is_a_rest_point(fish):
    u = fish.steady_speed(2.5)
    assert np.abs(fish.rhs([0, u, 0, 0, 0, 0], [2.5, 0.0])[[1, 3, 5]]).max() < 1e-12
    rate, radius = fish.steady_turn(2.5, 0.4)
    assert radius > 0 and rate < 0


def test_radius_independent_of_frequency_with_quadratic_damping(fish):
    """Sec. 2.5 observes the frequency has a very small effect on the radius; the model gives none."""
    radii = [fish.steady_turn(f, 0.5)[1] for f in (1.8, 2.1, 2.4)]
    assert max(radii) - min(radii) < 1e-6 * radii[0]


def test_linear_damping_variant_matches_at_operating_point():
    quad = Fish2D()
    u_bar = 0.5 * quad.steady_speed(3.0)
    lin = Fish2D(quad.params.replace(damping=Damping.LINEAR))
    assert lin.operating_point()[0] == pytest.approx(u_bar, rel=1e-9)
    assert lin.steady_speed(3.0) > 0


def test_nomoto_coefficients_eq_3_27_and_poles(fish):
    nom = NomotoModel.from_fish(fish, 2.0)
    p = fish.params
    v_bar, r_bar = fish.operating_point()[1:]
    m1, m3 = M * (1 + K22), IZ * (1 + K55)
    y_v, n_r = RHO * SY * CY * v_bar, 2 * CR * r_bar
    n_d = KF * D0 * fish.thrust(2.0)
    a = (n_d / m3, y_v * n_d / (m1 * m3), (m3 * y_v + m1 * n_r) / (m1 * m3), y_v * n_r / (m1 * m3))
    np.testing.assert_allclose(nom.coefficients, a, rtol=1e-12)
    poles = np.sort(np.roots([1, a[2], a[3]]).real)
    np.testing.assert_allclose(poles, np.sort([-y_v / m1, -n_r / m3]), rtol=1e-9)
    # the numerator cancels -Y_v/m1 exactly (Eq. 3.26 has no v -> r coupling)
    assert a[1] / a[0] == pytest.approx(y_v / m1, rel=1e-12)
    # Eq. 3.26 state space gives the same r/delta as Eq. 3.27
    ss_r = control.ss2tf(nom.state_space()[1, 0])
    w = 0.37j
    assert complex(ss_r(w)) == pytest.approx(complex(nom.yaw_rate_tf()(w)), rel=1e-9)
    assert p.d0 == D0


def test_nomoto_zoh_discretisation_and_eq_3_31_comparison(fish):
    nom = NomotoModel.from_fish(fish, 2.0, mean_force=-0.035)  # the seed's F_xd_bar, Sec. 3.3
    disc = nom.discrete_heading_tf(0.5)
    poles = np.sort(np.abs(disc.poles()))
    expected = np.sort(np.abs(np.exp(np.r_[0.0, nom.poles] * 0.5)))
    np.testing.assert_allclose(poles, expected, rtol=1e-8)
    cmp = compare_with_eq_3_31(nom)
    assert cmp["eq_3_31_denominator"] == list(EQ_3_31_DEN)
    assert cmp["heading_rate_per_bias"] < 0 and cmp["eq_3_31_heading_rate_per_bias"] < 0
    # the seed's rounded Eq. 3.31 has no pole at z = 1 (printed digits: D(1) = 0.001)
    assert min(abs(complex(*z) - 1) for z in cmp["eq_3_31_poles_z"]) > 0.05


@pytest.mark.parametrize("field, value", [("mass", 0.0), ("l1", -0.01), ("amplitude1", 0.6), ("amplitude2", 0.0),
                                          ("c_r", float("nan")), ("inertia", -1.0), ("k22", -0.1)])
def test_bad_parameters_raise_problem_error_naming_field(field, value):
    with pytest.raises(fishocp.ProblemError, match=field):
        Fish2DParams.seed().replace(**{field: value})


@pytest.mark.parametrize("frequency", [0.0, -1.0, float("nan")])
def test_bad_frequency_raises(fish, frequency):
    with pytest.raises(fishocp.ProblemError, match="frequency"):
        fish.steady_speed(frequency)
