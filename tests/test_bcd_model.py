"""The BCD model against the equations and numbers of Sec. 5.2.1-5.2.2 (Table 5.2)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fishocp
from fishocp.models import BCD, BCDParams

P_ATM, G, M, RHO, CD, V1 = 101325.0, 9.8, 0.5, 997.0, 0.25, 4e-6  # Table 5.2


def test_v0_derived_by_eq_5_14_and_rounded_value_available():
    assert BCDParams.seed().neutral_volume == pytest.approx(M / RHO - V1, rel=1e-15)
    assert BCDParams.seed(rounded_v0=True).neutral_volume == 5e-4


def test_neutral_surface_volume_eq_5_17():
    bcd = BCD()
    v0 = M / RHO - V1
    for depth in (0.0, 0.74, 5.0, 6.0):
        assert bcd.neutral_surface_volume(depth) == pytest.approx(v0 + v0 * RHO * G / P_ATM * depth, rel=1e-14)


@pytest.mark.parametrize("depth", [0.3, 0.74, 5.0, 5.05, 6.0])
def test_equilibrium_zeroes_net_vertical_force(depth):
    """At the equilibrium of Eq. 5.17 the net force of Eq. 5.11, m g - rho g (V1 + V2), vanishes."""
    bcd = BCD()
    x, u = bcd.equilibrium(depth)
    v2 = P_ATM * (bcd.params.surface_volume + x[2]) / (P_ATM + RHO * G * depth)  # Eq. 5.12
    assert M * G - RHO * G * (V1 + v2) == pytest.approx(0.0, abs=1e-12)
    assert np.abs(bcd.rhs(x, u)).max() < 1e-12


def test_dynamics_match_eq_5_13_written_out():
    bcd = BCD()
    x = np.array([5.3, 0.012, 2e-7])
    v_in = bcd.params.surface_volume
    expected = G - RHO * G / M * (V1 + P_ATM * (v_in + x[2]) / (P_ATM + RHO * G * x[0])) - CD / M * x[1] * abs(x[1])
    assert bcd.rhs(x, [3e-7])[1] == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert bcd.rhs(x, [3e-7])[2] == 3e-7


def test_x2max_at_5m_is_0p0208_with_the_derived_v0():
    """Sec. 5.2.2: 'Based on Eq. 5.24, the maximum diving velocity x2max is 0.0208 m/s'.

    Eq. 5.14's V0 = 4.975e-4 m^3 gives 0.02085 m/s; Table 5.2's rounded 5e-4 gives
    0.02074 m/s, which would print as 0.0207: the seed's number follows the derived V0.
    """
    assert round(BCD().max_descent_velocity(), 4) == 0.0208
    assert round(BCD(BCDParams.seed(rounded_v0=True)).max_descent_velocity(), 4) == 0.0207


@settings(max_examples=200, deadline=None)
@given(u_max=st.floats(1e-9, 1e-3))
def test_x2max_is_the_smallest_positive_root_of_eq_5_24(u_max):
    bcd = BCD()
    v0 = bcd.params.neutral_volume
    lin, cub = RHO * G * v0 / P_ATM, CD / P_ATM
    x = bcd.max_descent_velocity(u_max)
    peak = 2 * lin / 3 * math.sqrt(lin / (3 * cub))
    if u_max >= peak:
        assert math.isinf(x)
        return
    assert abs(lin * x - cub * x**3 - u_max) <= 1e-12 * u_max
    roots = np.roots([-cub, 0.0, lin, -u_max])
    positive = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0)
    assert x == pytest.approx(positive[0], rel=1e-9)


def test_jerk_bound_eq_5_27():
    """|û| <= K_s c1 u_max / (P_atm + rho g x1(t0)), c1 = -P_atm rho g / m (Eq. 5.15)."""
    bcd = BCD()
    c1 = -P_ATM * RHO * G / M
    expected = 0.3 * abs(c1) * 1e-6 / (P_ATM + RHO * G * 5.0)
    assert bcd.jerk_bound(5.0, safety=0.3) == pytest.approx(expected, rel=1e-14)
    assert bcd.coefficients[0] == pytest.approx(c1, rel=1e-15)


def test_linearisation_is_unstable_at_equilibrium():
    """Eq. 5.18 linearised: x1'' = c2 / P(x1eq) x1' -> eigenvalues +-sqrt(c2 / (P_atm + rho g z)) and 0."""
    bcd = BCD()
    x, u = bcd.equilibrium(5.0)
    sys = bcd.linearize(x, u)
    c2 = bcd.coefficients[1]
    rate = math.sqrt(c2 / (P_ATM + RHO * G * 5.0))
    poles = np.sort(np.real(sys.poles()))
    np.testing.assert_allclose(poles, [-rate, 0.0, rate], atol=1e-12)
    assert sys.isctime()


def test_inverse_dynamics_are_consistent_with_f():
    """Along a virtual plan, f(x_needed, u_needed) gives the plan's acceleration, and u is d(V3)/dt."""
    problem = fishocp.BCDMinTimeDepthChange(5.0, 5.05)
    plan = problem.virtual().solve()
    model = problem.model
    t = np.linspace(0.0, plan.final_time, 4001)
    s = plan.sample(t)
    gas, rate = (np.asarray(v).ravel() for v in model.inverse_dynamics(s.position, s.velocity, s.acceleration, s.jerk))
    xdot = model.rhs_many(np.column_stack([s.position, s.velocity, gas]), rate[:, None])
    np.testing.assert_allclose(xdot[:, 1], s.acceleration, atol=1e-15)
    # rate jumps with the jerk at switching instants: compare away from them
    knots = np.concatenate([[0.0], plan.switch_times, [plan.final_time]])
    away = np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > 3 * (t[1] - t[0])
    np.testing.assert_allclose(np.gradient(gas, t)[away], rate[away], rtol=0, atol=1e-4 * np.abs(rate).max())
    assert gas[0] == pytest.approx(0.0, abs=1e-18)


@pytest.mark.parametrize("field, value", [("mass", 0.0), ("rho", -1.0), ("u_max", float("nan")), ("z_eq", -1.0),
                                          ("k_s", float("inf")), ("v1", 1.0)])
def test_bad_parameters_raise_problem_error_naming_the_field(field, value):
    with pytest.raises(fishocp.ProblemError, match=field):
        BCDParams.seed().replace(**{field: value})


def test_equilibrium_above_surface_is_refused():
    with pytest.raises(fishocp.ProblemError, match="depth"):
        BCD().equilibrium(-0.1)
