"""python-control's own state-feedback and estimation cases replayed through fishocp, both time domains.

The matrices, poles and weights are those of python-control's ``statefbk_test.py`` and
``stochsys_test.py``; where those draw random systems (``rss``/``drss``) a fixed seed gives the
same shapes.  Tolerances: gains equal python-control's own call (or the closed form the
python-control test states) to 1e-10 relative, closed-loop poles to 1e-8.  The references are
computed with python-control's other solver where there is one (slycot against fishocp's
default scipy), so the comparison is not fishocp's call compared with itself.
"""
from __future__ import annotations

import control
import numpy as np
import pytest

from fishocp.core.errors import ProblemError
from fishocp.problems.gains import (
    LQR,
    ContinuousPoles,
    GainSynthesis,
    Kalman,
    PartialPoles,
    Poles,
    analyse_gains,
)

GAIN_RTOL = 1e-10
POLE_ATOL = 1e-8

# statefbk_test.testPlace ("shamelessly stolen from scipy example code")
PLACE_A = np.array([[1.380, -0.2077, 6.715, -5.676], [-0.5814, -4.290, 0, 0.6750],
                    [1.067, 4.273, -6.654, 5.893], [0.0480, 4.273, 1.343, -2.104]])
PLACE_B = np.array([[0, 5.679], [1.136, 1.136], [0, 0], [-3.146, 0]])
PLACE_P = np.array([-0.5 + 1j, -0.5 - 1j, -5.0566, -8.6659])


def same_poles(achieved, expected, atol=POLE_ATOL):
    a, e = np.sort_complex(np.asarray(achieved, complex)), np.sort_complex(np.asarray(expected, complex))
    np.testing.assert_allclose(a, e, rtol=0, atol=atol)


def same_gain(K, K_ref, rtol=GAIN_RTOL):
    K, K_ref = np.atleast_2d(K), np.atleast_2d(K_ref)
    scale = max(1.0, float(np.abs(K_ref).max()))
    np.testing.assert_allclose(K, K_ref, rtol=rtol, atol=rtol * scale)


def model(A, B, C=None, dt=0.0):
    A, B = np.atleast_2d(A), np.atleast_2d(B)
    C = np.eye(A.shape[0]) if C is None else np.atleast_2d(C)
    return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])), dt)


def seeded_system(seed, n, p, m, dt=0.0):
    """A strictly proper system of the shape python-control draws with rss/drss (stable, fixed seed)."""
    rng = np.random.default_rng(seed)
    poles = -rng.uniform(0.5, 3.0, n) if dt == 0 else rng.uniform(-0.8, 0.8, n)
    V = rng.standard_normal((n, n))
    A = V @ np.diag(poles) @ np.linalg.inv(V)
    return control.ss(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), np.zeros((p, m)), dt)


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_place_scipy_example(dt):
    """testPlace: 4 states, 2 inputs; in discrete time the poles are exp(P dt)."""
    P = PLACE_P if dt == 0 else np.exp(PLACE_P * dt)
    sol = GainSynthesis(model=model(PLACE_A, PLACE_B, dt=dt), feedback=Poles(P)).solve(pole_method="place")
    assert sol.ok and sol.feedback_method == "place" and sol.continuous is (dt == 0)
    same_gain(sol.gain, control.place(PLACE_A, PLACE_B, P))
    same_poles(sol.closed_loop_poles, P)
    assert sol.residuals().pole_error < POLE_ATOL


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_place_repeated_beyond_rank_b_is_problem_error(dt):
    """testPlace: three poles at -0.5 with rank(B) = 2 -- control.place raises ValueError, fishocp names the field."""
    P = np.array([-0.5, -0.5, -0.5, -8.6659])
    P = P if dt == 0 else np.exp(P * dt)
    problem = GainSynthesis(model=model(PLACE_A, PLACE_B, dt=dt), feedback=Poles(P))
    with pytest.raises(ValueError):
        control.place(PLACE_A, PLACE_B, P)
    with pytest.raises(ProblemError, match=r"`feedback.poles` repeats .*\(3 times\).*rank B = 2"):
        problem.solve()


@pytest.mark.parametrize("A, B, P", [
    ([[1.0, -2.0], [3.0, -4.0]], [[5.0], [7.0]], [-2.0, -2.0]),             # testPlace_varga_continuous
    ([[0.0, 1.0], [100.0, 0.0]], [[0.0], [1.0]], [-20 + 10j, -20 - 10j]),   # regression of python-control #177
])
def test_place_varga_continuous(A, B, P):
    pytest.importorskip("slycot")
    sol = GainSynthesis(model=model(A, B), feedback=Poles(P)).solve(pole_method="varga")
    assert sol.ok and sol.feedback_method == "varga"
    same_gain(sol.gain, control.place_varga(np.array(A), np.array(B), P))
    same_poles(sol.closed_loop_poles, P, atol=1e-6 if P[0] == P[1] else POLE_ATOL)  # a double pole: sqrt(eps) sensitivity


def test_place_varga_discrete():
    """testPlace_varga_discrete: A = diag(1, 0.5), poles [0.5, 0.5] with dtime=True."""
    pytest.importorskip("slycot")
    A, B, P = np.array([[1.0, 0.0], [0.0, 0.5]]), np.array([[5.0], [7.0]]), [0.5, 0.5]
    sol = GainSynthesis(model=model(A, B, dt=1.0), feedback=Poles(P)).solve(pole_method="varga")
    same_gain(sol.gain, control.place_varga(A, B, P, dtime=True))
    same_poles(sol.closed_loop_poles, P, atol=1e-6)


def test_partial_placement_continuous():
    """testPlace_varga_continuous_partial_eigs: eigenvalues -1, -2; alpha = -1.5 moves -1 to -3, keeps -2."""
    pytest.importorskip("slycot")
    A, B = np.array([[1.0, -2.0], [3.0, -4.0]]), np.array([[5.0], [7.0]])
    sol = GainSynthesis(model=model(A, B), feedback=PartialPoles(poles=[-3.0], alpha=-1.5)).solve()
    assert sol.ok and sol.feedback_method == "varga"
    same_gain(sol.gain, control.place_varga(A, B, [-3.0], alpha=-1.5))
    same_poles(sol.closed_loop_poles, [-2.0, -3.0])
    np.testing.assert_allclose(np.sort(sol.requested_poles.real), [-3.0, -2.0], atol=1e-12)
    assert sol.residuals().pole_error < POLE_ATOL


def test_partial_placement_discrete():
    """testPlace_varga_discrete_partial_eigs: eigenvalues 1 and 0.5, alpha = 0.51 moves only z = 1.

    python-control is given two poles [0.2, 0.6] and places 0.6; fishocp asks for exactly one
    pole per moved mode and refuses the ambiguous pair, naming the mode.
    """
    pytest.importorskip("slycot")
    A, B = np.array([[1.0, 0.0], [0.0, 0.5]]), np.array([[5.0], [7.0]])
    with pytest.raises(ProblemError, match=r"`feedback.poles` must list 1 pole\(s\), one per mode of \(A, B\) "
                                           r"with \|λ\| >= 0.51 \(1\) \(got 2\)"):
        GainSynthesis(model=model(A, B, dt=1.0), feedback=PartialPoles(poles=[0.2, 0.6], alpha=0.51))
    sol = GainSynthesis(model=model(A, B, dt=1.0), feedback=PartialPoles(poles=[0.6], alpha=0.51)).solve()
    same_gain(sol.gain, control.place_varga(A, B, [0.2, 0.6], dtime=True, alpha=0.51))
    same_poles(sol.closed_loop_poles, [0.5, 0.6])
    with pytest.raises(ProblemError, match=r"`feedback.alpha` = 1.2 keeps the unstable mode\(s\) 1 of \(A, B\)"):
        GainSynthesis(model=model(np.diag([1.0, 1.5]), B, dt=1.0), feedback=PartialPoles(poles=[0.6], alpha=1.2))


def test_lqr_integrator_closed_form():
    """test_LQR_integrator: A = 0, B = 1, Q = 10, R = 2 gives S = sqrt(QR), K = S / R, pole -K;
    test_DLQR_4args: the same matrices in discrete time give K = 0, S = Q."""
    sol = GainSynthesis(model=model(0.0, 1.0), feedback=LQR(Q=10.0, R=2.0)).solve()
    same_gain(sol.gain, [[np.sqrt(5.0)]])
    same_gain(sol.riccati.X, [[np.sqrt(20.0)]])
    same_poles(sol.closed_loop_poles, [-np.sqrt(5.0)])
    assert sol.feedback_method == "lqr" and sol.residuals().riccati_residual < 1e-14
    disc = GainSynthesis(model=model(0.0, 1.0, dt=0.1), feedback=LQR(Q=10.0, R=2.0)).solve()
    assert disc.feedback_method == "dlqr" and np.abs(disc.gain).max() < 1e-14
    same_gain(disc.riccati.X, [[10.0]])


# testLQR_warning / testDLQR_warning: python-control marks "[Q N; N' R] not positive semidefinite"
# as a warning it does not implement (xfail); fishocp refuses the weight.
WARN_A = np.array([[-2.0, 3, 1], [-1, 0, 0], [0, 1, 0]])
WARN_B = np.array([[-1.0, 0, 0]]).T


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_indefinite_cross_weight_is_problem_error(dt):
    with pytest.raises(ProblemError, match=r"`feedback.N`: the joint weight \[\[Q, N\], \[N', R\]\] must be positive "
                                           r"semidefinite .* smallest eigenvalue"):
        GainSynthesis(model=model(WARN_A, WARN_B, dt=dt), feedback=LQR(Q=np.eye(3), R=1.0, N=[[1.0], [1.0], [2.0]]))


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_lqr_cross_term_against_slycot(dt):
    """The same plant with an admissible cross weight: fishocp (scipy) against python-control with slycot."""
    N = np.array([[0.1], [0.1], [0.2]])
    sol = GainSynthesis(model=model(WARN_A, WARN_B, dt=dt), feedback=LQR(Q=np.eye(3), R=1.0, N=N)).solve()
    assert sol.ok
    method = "slycot" if pytest.importorskip("slycot") else "scipy"
    K_ref, S_ref, _ = (control.lqr if dt == 0 else control.dlqr)(WARN_A, WARN_B, np.eye(3), np.eye(1), N,
                                                                 method=method)
    same_gain(sol.gain, K_ref)
    same_gain(sol.riccati.X, S_ref)
    same_poles(sol.closed_loop_poles, np.linalg.eigvals(WARN_A - WARN_B @ K_ref))


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_lqr_integral_action(dt):
    """test_lqr_integral_continuous/_discrete: rss(4, 4, 2), C = I, integrators on the first two states.

    python-control's ``lqr(sys, Q, R, integral_action=C_int)`` is fishocp's LQR with integral action
    on the outputs ``y = C_int x``: ``K = [Kp, Ki]`` there is ``[K, -H]`` here (``u = -K x + H q``).
    """
    sys = seeded_system(17, 4, 4, 2, dt)
    C_int = np.eye(2, 4)
    K_ref, _, _ = control.lqr(control.ss(sys.A, sys.B, np.eye(4), 0, dt), np.eye(6), np.eye(2), integral_action=C_int)
    plant = control.ss(sys.A, sys.B, C_int, np.zeros((2, 2)), dt)
    sol = GainSynthesis(model=plant, feedback=LQR(Q=np.eye(6), R=np.eye(2)), integral=True).solve()
    assert sol.ok
    same_gain(np.hstack([sol.gain, -sol.H]), K_ref)
    # python-control's closed loop (controller from create_statefbk_iosystem) has the same poles
    full = control.ss(sys.A, sys.B, np.eye(4), 0, dt)
    _, clsys = control.create_statefbk_iosystem(full, K_ref, integral_action=C_int)
    same_poles(sol.closed_loop_poles, clsys.poles())
    same_poles(np.linalg.eigvals(np.asarray(sol.closed_loop().A)), clsys.poles())


def test_lqe_closed_forms():
    """test_LQE / test_DLQE: A = 0, G = 0.1, C = 1, QN = 10, RN = 2.

    Continuous: P = sqrt(G QN G RN), L = P / RN; discrete (predictor): P = G QN G, L = 0.
    The noise enters through the input (G = B = 0.1).
    """
    A, G, C, QN, RN = 0.0, 0.1, 1.0, 10.0, 2.0
    cont = GainSynthesis(model=model(A, G, C), feedback=Poles([-1.0]),
                         observer=Kalman(W=QN, V=RN, noise="input")).solve()
    P = np.sqrt(G * QN * G * RN)
    same_gain(cont.L, [[P / RN]])
    same_gain(cont.kalman.X, [[P]])
    same_poles(cont.observer_poles, [-P / RN])
    assert cont.observer_method == "lqe" and cont.residuals().kalman_residual < 1e-14
    disc = GainSynthesis(model=model(A, G, C, dt=0.1), feedback=Poles([0.5]),
                         observer=Kalman(W=QN, V=RN, noise="input")).solve()
    assert disc.observer_method == "dlqe" and np.abs(disc.L).max() < 1e-14
    same_gain(disc.kalman.X, [[G * QN * G]])


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_lqe_call_format_system(dt):
    """test_lqe_call_format / test_lqe_discrete: rss(4, 3, 2) with QN = I, RN = I and G = B."""
    sys = seeded_system(5, 4, 3, 2, dt)
    sol = GainSynthesis(model=sys, feedback=LQR(Q=1.0, R=1.0), observer=Kalman(W=np.eye(2), V=np.eye(3),
                                                                                noise="input")).solve()
    method = "slycot" if pytest.importorskip("slycot") else "scipy"
    L_ref, P_ref, _ = (control.lqe if dt == 0 else control.dlqe)(sys, np.eye(2), np.eye(3), method=method)
    same_gain(sol.L, L_ref)
    same_gain(sol.kalman.X, P_ref)
    # python-control's slycot path returns the eigenvalues in single precision (complex64): recompute
    same_poles(sol.observer_poles, np.linalg.eigvals(sys.A - L_ref @ sys.C))


@pytest.mark.parametrize("ninputs", [1, 2])
def test_refgain_pattern(ninputs):
    """test_refgain_pattern: the reference gain for unit DC gain equals python-control's
    ``Kf = -inv(C (A - B K)^-1 B)`` and the closed loop is ``feedback(sys, K) * Kf``."""
    sys = seeded_system(11 + ninputs, 2, 2, ninputs)
    C = np.eye(ninputs, 2)
    K, _, _ = control.lqr(sys.A, sys.B, np.eye(2), np.eye(ninputs))
    Kf = -np.linalg.inv(C @ np.linalg.inv(sys.A - sys.B @ K) @ sys.B)
    plant = control.ss(sys.A, sys.B, C, np.zeros((ninputs, ninputs)))
    sol = GainSynthesis(model=plant, feedback=LQR(Q=np.eye(2), R=np.eye(ninputs)), reference_gain=True).solve()
    same_gain(sol.gain, K)
    same_gain(sol.Kd, Kf)
    assert sol.residuals().reference_error < 1e-10
    manual = control.feedback(control.ss(sys.A, sys.B, np.eye(2), 0), K) * Kf   # full-state output, as there
    loop = sol.closed_loop()
    same_poles(np.linalg.eigvals(np.asarray(loop.A)), manual.poles())
    np.testing.assert_allclose(control.dcgain(loop)[:ninputs].reshape(ninputs, -1), np.eye(ninputs), atol=1e-10)


@pytest.mark.parametrize("dt", [0.0, 0.1])
def test_analysis_of_python_control_gains(dt):
    """analyse_gains certifies a python-control LQR gain in either time domain (Hurwitz / Schur)."""
    sys = seeded_system(3, 3, 1, 1, dt)
    K, _, _ = (control.lqr if dt == 0 else control.dlqr)(sys, np.eye(3), np.eye(1))
    E = np.linalg.eigvals(sys.A - sys.B @ K)   # python-control's own E can be complex64 (slycot path)
    sol = analyse_gains(sys, K)
    assert sol.stable and sol.continuous is (dt == 0)
    same_poles(sol.closed_loop_poles, E)
    if dt == 0:
        assert sol.spectral_radius is None and sol.spectral_abscissa == pytest.approx(np.max(E.real), abs=1e-12)
        assert sol.certificates.lyapunov.method == "lyap" and sol.sigma_bound is None
    else:
        assert sol.spectral_radius == pytest.approx(np.max(np.abs(E)), abs=1e-12)
        assert sol.certificates.lyapunov.method == "dlyap" and sol.sigma_bound > 0


def test_continuous_observer_from_poles_and_mapping():
    """Observer poles in s on a continuous model are placed directly; on a discrete one mapped by exp(sT)."""
    sys = seeded_system(8, 3, 1, 1)
    poles = [-2.0, -3.0, -4.0]
    cont = GainSynthesis(model=sys, feedback=ContinuousPoles([-1.0, -1.5, -2.5]), observer=Poles(poles)).solve()
    same_poles(cont.observer_poles, poles)
    same_gain(cont.L, control.place(sys.A.T, sys.C.T, poles).T)
    disc_sys = control.c2d(sys, 0.1)
    disc = GainSynthesis(model=disc_sys, feedback=ContinuousPoles([-1.0, -1.5, -2.5]),
                         observer=ContinuousPoles(poles)).solve()
    same_poles(disc.observer_poles, np.exp(np.array(poles) * 0.1))
