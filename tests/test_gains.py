"""Gain synthesis and analysis (Sec. 4.1-4.2.1): seed reference numbers, oracles, properties.

Reference numbers are transcribed from the seed (Sec. 4.1, Eq. 3.30, 4.1, 4.3, 4.20, Sec. 4.2.4)
with their source in each test's docstring; tolerances follow from the digits printed.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from fishocp.core.errors import FishocpWarning
from fishocp.io.problem_files import load
from fishocp.methods.lti.certificates import loop_matrices
from fishocp.methods.lti.design import normalised_settling_time
from fishocp.methods.lti.trigger_bound import lyapunov_difference
from fishocp.models.steering import EQ_3_30_DENOMINATOR, EQ_3_30_NUMERATOR, steering_model
from fishocp.problems.gains.problem import (
    LQR,
    ContinuousPoles,
    ContinuousSpec,
    GainAnalysis,
    GainSynthesis,
    Kalman,
    Poles,
    analyse_gains,
)

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

# Printed gains (Sec. 4.1, Eq. 4.20, Sec. 4.2.4).
OSFC_K = np.array([[-4.173, 3.614, -3.115]])      # u = K x + Kd psi_d (Eq. 4.3)
OSFC_KD = -3.344
OSFC_L = np.array([[-36.238], [-76.058], [-40.044]])
PETC_K = np.array([[3.45, -3.04, 2.67]])          # u = -K x + H q (Eq. 4.7, 4.18)
PETC_H = 0.05
PETC_L = np.array([[-36.23], [-76.05], [-40.04]])
EXPERIMENT_K = np.array([[3.7, -3.33, 2.93]])


@pytest.fixture(scope="module")
def osfc():
    return load(PROBLEMS / "gains_osfc_seed.toml").solve()


@pytest.fixture(scope="module")
def petc():
    return load(PROBLEMS / "gains_petc_seed.toml").solve()


def test_eq_4_1_realisation_matches_eq_3_30():
    """Eq. 4.1's (A, B, C) has Eq. 3.30's transfer function: denominator exactly, numerator to C's digits.

    Gap: the realisation gives -0.0308 z^2 + 0.026425 z (+ 1.7e-18) against the printed
    -0.03081 z^2 + 0.02642 z, i.e. 1.0e-5 and 5.0e-6 absolute (3.2e-4 and 1.9e-4 relative):
    C is printed to four digits (0.25 * -0.1232 = -0.0308).
    """
    tf = control.tf(steering_model())
    num = np.asarray(tf.num[0][0], dtype=float)
    den = np.asarray(tf.den[0][0], dtype=float)
    num = np.concatenate([np.zeros(3 - num.size), num])
    np.testing.assert_allclose(den / den[0], EQ_3_30_DENOMINATOR, rtol=0, atol=1e-12)
    gap = np.abs(num / den[0] - np.array(EQ_3_30_NUMERATOR))
    np.testing.assert_allclose(gap, [1.0e-5, 5.0e-6, 0.0], atol=1e-7)


def test_steering_sign_convention_eq_3_30():
    """A positive bias first turns the heading negative (C B = -0.0308, Eq. 3.30's leading coefficient)."""
    sys = steering_model()
    assert sys.dt == 0.5 and sys.ninputs == 1 and sys.noutputs == 1
    response = control.forced_response(sys, T=np.arange(0, 3.0, 0.5), U=np.ones(6))
    y = np.asarray(response.outputs).ravel()
    assert y[0] == 0.0 and y[1] == pytest.approx(-0.0308, abs=1e-12) and np.all(y[1:] < 0)


def test_osfc_gain_from_continuous_poles_sec_4_1(osfc):
    """Sec. 4.1's K follows from s = -0.15, -0.5, -5 rad/s at T = 0.5 s (u = K x, Eq. 4.3).

    Gap: K = [-4.17348, 3.61478, -3.11517] against the printed [-4.173, 3.614, -3.115]:
    at most 7.8e-4, the printed K's last digit.
    """
    assert osfc.ok and osfc.convention.value == "u=Kx"
    assert np.abs(osfc.K - OSFC_K).max() < 1e-3
    assert np.abs(osfc.K - OSFC_K).max() > 1e-4  # the gap is real, not an echo of the printed numbers


def test_osfc_reference_gain_eq_4_3(osfc):
    """K_d of Eq. 4.3 for zero steady-state error.

    Gaps: from the designed K, K_d = -3.3534 vs printed -3.344 (0.28 %); from the printed
    (rounded) K it would be -3.4057 (1.8 %), and the printed K_d leaves a 1.8 % steady-state
    error on the nominal model (reference_error of the analysis).
    """
    kd = float(osfc.Kd[0, 0])
    assert kd == pytest.approx(-3.35340, abs=1e-4)
    assert abs(kd - OSFC_KD) / abs(OSFC_KD) == pytest.approx(0.0028, abs=2e-4)
    assert osfc.residuals().reference_error < 1e-12
    printed = analyse_gains(steering_model(), OSFC_K, L=OSFC_L, Kd=OSFC_KD, convention="u=Kx")
    assert printed.residuals().reference_error == pytest.approx(0.0181, abs=2e-4)


def test_osfc_no_overshoot_sec_4_1(osfc):
    """Sec. 4.1: "critical damping ... without overshooting": the step ψ_d = 1 rad rises monotonically to 1."""
    loop = osfc.closed_loop()
    t = np.arange(0, 60.0, 0.5)
    y = np.asarray(control.forced_response(loop, T=t, U=np.ones_like(t)).outputs)[0]
    assert np.all(np.diff(y) >= -1e-12)
    assert y.max() <= 1.0 + 1e-12 and y[-1] == pytest.approx(1.0, abs=0.02)
    assert np.all(np.abs(osfc.closed_loop_poles.imag) == 0)  # real poles: overdamped, not a double pole


def test_osfc_observer_roundtrip(osfc):
    """The observer poles of the file (printed L's poles, 4 digits) give back L to 1e-4 relative."""
    np.testing.assert_allclose(osfc.L, OSFC_L, rtol=2e-4)
    assert osfc.residuals().observer_pole_error < 1e-9


def test_petc_gains_eq_4_20(petc):
    """Eq. 4.20 with integral action (Eq. 4.5-4.7): K within 0.006, H within 5e-4 of the printed values.

    Gap: K = [3.4446, -3.0389, 2.6724], H = 0.0497 against [3.45, -3.04, 2.67], 0.05;
    only K1 exceeds the printed 2-digit rounding (by 0.0004).  The spec is inferred (the seed
    states none), see problems/gains_petc_seed.toml.
    """
    assert petc.ok and petc.H is not None
    assert np.abs(petc.K - PETC_K).max() < 0.006
    assert abs(petc.H[0, 0] - PETC_H) < 5e-4
    np.testing.assert_allclose(petc.L, PETC_L, rtol=2e-3)
    assert petc.certificates.augmented_controllability.full


def test_printed_gain_sets_chapter_4():
    """Every printed set: OSFC and PETC stable, the experiment's K of Sec. 4.2.4 unstable on the model
    (spectral radius 1.0157), so that set, and the analysis, are not certified."""
    sol = load(PROBLEMS / "gains_analyse_seed.toml").solve()
    assert not sol.ok and sol.status.value == "not_certified" and sol.status.has_solution and not sol.stable
    assert [r.status.value for r in sol] == ["optimal", "optimal", "not_certified"]
    assert "petc_experiment" in sol.message and "osfc:" not in sol.message
    osfc, petc, exp = sol["osfc"], sol["petc"], sol["petc_experiment"]
    np.testing.assert_allclose(np.sort(np.abs(osfc.closed_loop_poles)), [0.082102, 0.780653, 0.925995], atol=1e-6)
    assert petc.stable and petc.spectral_radius == pytest.approx(0.964373, abs=1e-6)
    assert not exp.stable and exp.spectral_radius == pytest.approx(1.015689, abs=1e-6)
    assert exp.P is None and exp.sigma_bound is None
    assert any("UNSTABLE" in w for w in exp.warnings)
    d = sol.to_dict()
    assert d["stable"] is False and [s["stable"] for s in d["gain_sets"]] == [True, True, False]
    assert [s["status"] for s in d["gain_sets"]] == ["optimal", "optimal", "not_certified"]
    json.dumps(d)


def test_convention_only_flips_K():
    """u = K x with K and u = -K x with -K are the same controller (Eq. 4.3 vs Eq. 4.7)."""
    a = analyse_gains("steering_seed", OSFC_K, convention="u=Kx")
    b = analyse_gains("steering_seed", -OSFC_K, convention="u=-Kx")
    np.testing.assert_allclose(a.closed_loop_poles, b.closed_loop_poles, atol=1e-12)
    np.testing.assert_allclose(a.gain, b.gain)
    assert a.sigma_bound == pytest.approx(b.sigma_bound, rel=1e-12)


@settings(max_examples=30, deadline=None)
@given(real=st.floats(-0.9, 0.9), radius=st.floats(0.05, 0.95), angle=st.floats(0.05, 3.0))
def test_closed_loop_poles_equal_requested(real, radius, angle):
    """Property: placed poles (a real one and a conjugate pair, anywhere inside the unit circle) are achieved."""
    pair = radius * np.exp(1j * angle)
    problem = GainSynthesis(model="steering_seed", feedback=Poles([real, pair, pair.conjugate()]))
    sol = problem.solve()
    assert sol.ok
    assert sol.residuals().pole_error < 1e-7


def test_dlqr_against_scipy_dare():
    """LQR gain and Riccati solution equal scipy's solve_discrete_are, with and without integrators."""
    A, B, C, D = (np.asarray(m) for m in (steering_model().A, steering_model().B, steering_model().C, steering_model().D))
    Q, R = np.diag([1.0, 0.5, 0.1]), np.array([[2.0]])
    sol = GainSynthesis(model="steering_seed", feedback=LQR(Q=Q, R=R)).solve()
    X = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)
    np.testing.assert_allclose(sol.riccati.X, X, rtol=1e-9)
    np.testing.assert_allclose(sol.K, K, rtol=1e-9)
    assert sol.residuals().riccati_residual < 1e-10
    aug = GainSynthesis(model="steering_seed", feedback=LQR(Q=[1.0, 1.0, 1.0, 0.01], R=1.0), integral=True).solve()
    Aa = np.block([[A, np.zeros((3, 1))], [C, np.eye(1)]])
    Ba = np.vstack([B, D])
    Xa = scipy.linalg.solve_discrete_are(Aa, Ba, np.diag([1.0, 1.0, 1.0, 0.01]), np.eye(1))
    Ka = np.linalg.solve(np.eye(1) + Ba.T @ Xa @ Ba, Ba.T @ Xa @ Aa)
    np.testing.assert_allclose(np.hstack([aug.K, -aug.H]), Ka, rtol=1e-8)
    assert aug.stable


def test_kalman_against_scipy_dare():
    """Steady-state Kalman predictor L = A P C'(C P C' + V)^-1 (Eq. 4.2 form), noise on the bias input."""
    sys = steering_model()
    A, B, C = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    W, V = np.array([[1e-3]]), np.array([[1e-4]])
    sol = GainSynthesis(model=sys, feedback=Poles([0.9, 0.8, 0.5]), observer=Kalman(W=1e-3, V=1e-4, noise="input")).solve()
    P = scipy.linalg.solve_discrete_are(A.T, C.T, B @ W @ B.T, V)
    L = A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
    np.testing.assert_allclose(sol.L, L, rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(sol.observer_poles), np.sort_complex(np.linalg.eigvals(A - L @ C)), atol=1e-9)
    assert sol.residuals().kalman_residual < 1e-10 and sol.observer_method == "dlqe"


@pytest.mark.parametrize("fixture", ["osfc", "petc"])
def test_sigma_bound_by_simulation_eq_4_13(fixture, request):
    """For σ just below ε, δ_V of Eq. 4.11 is negative for random x' and errors with ‖e‖ = σ‖x'‖,
    and below the decay estimate of Eq. 4.13; the seed's σ = 0.2 (Fig. 4.4) is far outside ε."""
    sol = request.getfixturevalue(fixture)
    lyap = sol.certificates.lyapunov
    loop = loop_matrices(sol.model, sol.gain, sol.H)
    rng = np.random.default_rng(413)
    n = loop.Lam.shape[0]
    x = rng.standard_normal((20000, n)) * rng.lognormal(0, 2, (20000, 1))
    e = rng.standard_normal((20000, n))
    worst = (x @ loop.Lam.T @ lyap.P @ loop.M)  # the direction that raises δ_V the most (cross term)
    e[:5000] = worst[:5000]
    sigma = 0.999 * sol.sigma_bound
    e *= (sigma * np.linalg.norm(x, axis=1) / np.linalg.norm(e, axis=1))[:, None]
    dv = lyapunov_difference(loop.Lam, loop.M, lyap.P, x, e)
    b = lyap.bound
    estimate = -(b.lambda_min_Q - 2 * sigma * b.cross_norm - sigma**2 * b.quadratic_norm) * np.sum(x * x, axis=1)
    assert np.all(dv < 0)
    assert np.all(dv <= estimate * (1 - 1e-9) + 1e-12 * np.abs(estimate))
    big = 0.2 * np.linalg.norm(x, axis=1)[:, None] * worst / np.linalg.norm(worst, axis=1)[:, None]
    assert np.any(lyapunov_difference(loop.Lam, loop.M, lyap.P, x[:5000], big[:5000]) > 0)
    assert sol.sigma_bound < 1e-3


def test_sdp_maximises_sigma_bound(osfc):
    """The LMI search (backend "sdp") raises ε for the OSFC loop; its P is re-checked by simulation."""
    pytest.importorskip("cvxpy")
    problem = load(PROBLEMS / "gains_osfc_seed.toml")
    sol = problem.solve("sdp")
    assert sol.status.has_solution and sol.certificates.lyapunov.method == "sdp"
    assert sol.sigma_bound > 1.3 * osfc.sigma_bound
    np.testing.assert_allclose(sol.K, osfc.K)
    P = sol.P
    assert np.linalg.eigvalsh(P).min() > 0
    loop = loop_matrices(sol.model, sol.gain, None)
    rng = np.random.default_rng(7)
    x = rng.standard_normal((5000, 3))
    e = rng.standard_normal((5000, 3))
    e *= (0.999 * sol.sigma_bound * np.linalg.norm(x, axis=1) / np.linalg.norm(e, axis=1))[:, None]
    assert np.all(lyapunov_difference(loop.Lam, loop.M, P, x, e) < 0)


def test_critically_damped_spec_falls_back_to_ackermann():
    """ζ = 1 (Sec. 4.1's "critically damped") asks for a double pole: place refuses, Ackermann warns."""
    spec = ContinuousSpec(settling_time=10.0, damping=1.0)
    problem = GainSynthesis(model="steering_seed", feedback=spec)
    with pytest.warns(FishocpWarning, match="Ackermann") as record:
        sol = problem.solve()
    assert record[0].filename == __file__  # stacklevel points at user code
    assert sol.feedback_method == "acker" and sol.warnings
    assert sol.residuals().pole_error < 1e-6
    wn = 5.8339 / 10.0
    np.testing.assert_allclose(np.sort(spec.continuous_poles(3).real), [-5 * wn, -wn, -wn], rtol=1e-4)


@pytest.mark.parametrize("damping", [0.4, 0.7, 1.0, 1.5])
def test_normalised_settling_time_against_step_info(damping):
    """The exact 2 % settling time of the prototype pair matches control.step_info on a fine grid."""
    ts = normalised_settling_time(damping, 0.02)
    proto = control.tf([1.0], [1.0, 2 * damping, 1.0])
    t = np.linspace(0, 40, 40001)
    info = control.step_info(proto, T=t, SettlingTimeThreshold=0.02)
    assert ts == pytest.approx(info["SettlingTime"], abs=2e-3)  # grid step 1e-3 s
    if damping == 1.0:
        assert ts == pytest.approx(5.8339, abs=1e-4)


def test_integral_loop_has_unit_dc_gain(petc):
    """With the integrator of Eq. 4.5, the closed loop (observer included) tracks a constant reference."""
    loop = petc.closed_loop()
    dc = control.dcgain(loop)
    assert np.asarray(dc).ravel()[0] == pytest.approx(1.0, abs=1e-9)
    poles = np.linalg.eigvals(loop.A)
    expected = np.concatenate([petc.closed_loop_poles, petc.observer_poles])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), atol=1e-7)


def test_problem_roundtrip_and_json(osfc, petc):
    """to_dict -> from_dict gives an equal problem; solutions serialise with complex poles as [re, im]."""
    for sol in (osfc, petc):
        problem = sol.problem
        again = type(problem).from_dict(json.loads(json.dumps(problem.to_dict())))
        assert again == problem
        d = json.loads(json.dumps(sol.to_dict()))
        for key in ("K", "L", "H", "Kd", "closed_loop_poles", "observer_poles", "spectral_radius", "stable", "P",
                    "sigma_bound"):
            assert key in d
        assert all(len(p) == 2 for p in d["closed_loop_poles"])
    analysis = load(PROBLEMS / "gains_analyse_seed.toml")
    assert GainAnalysis.from_dict(json.loads(json.dumps(analysis.to_dict()))) == analysis


def test_transfer_function_model_and_lqr_default():
    """A discrete TransferFunction is accepted (python-control's realisation); LQR needs no poles."""
    tf = control.tf(EQ_3_30_NUMERATOR, EQ_3_30_DENOMINATOR, 0.5)
    sol = GainSynthesis(model=tf, feedback=LQR(Q=1.0, R=10.0), observer=ContinuousPoles([-1.0, -1.5, -2.0])).solve()
    assert sol.ok and sol.stable and sol.requested_poles is None
    assert sol.residuals().observer_pole_error < 1e-8
    assert math.isfinite(sol.sigma_bound)


def test_c_header_of_synthesis_has_every_array(osfc):
    """The firmware header names the sample time, dimensions and every gain of the set."""
    from fishocp.io.gains_export import to_c_header

    text = to_c_header(osfc)
    for token in ("osfc_dt = 0.5", "OSFC_N_STATES 3", "osfc_K[1][3]", "osfc_L[3][1]", "osfc_Kd[1][1]",
                  "osfc_K_sign = 1.0", "osfc_A[3][3]"):
        assert token in text
    assert "osfc_H" not in text and "osfc_sigma_bound" in text
