"""fishocp.moesp: recovery of known systems, bad input, and cross-checks against SIPPY and nfoursid."""
from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fishocp
from fishocp.methods.subspace import moesp, moesp_fit


def random_stable_system(rng: np.random.Generator, order: int = 3, dt: float = 0.5) -> control.StateSpace:
    """Poles drawn in 0.2 < |z| < 0.95 (one real pole, a complex pair), random B and C."""
    radius, angle, real = rng.uniform(0.5, 0.95), rng.uniform(0.1, 1.2), rng.uniform(0.2, 0.9)
    block = radius * np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    a = np.zeros((order, order))
    a[:2, :2], a[2:, 2:] = block, real * np.eye(order - 2)
    t = rng.standard_normal((order, order)) + 2 * np.eye(order)
    a = t @ a @ np.linalg.inv(t)
    return control.ss(a, rng.standard_normal((order, 1)), rng.standard_normal((1, order)), 0, dt)


def markov(sys: control.StateSpace, count: int = 25) -> np.ndarray:
    a, b, c = (np.asarray(m) for m in (sys.A, sys.B, sys.C))
    return np.array([(c @ np.linalg.matrix_power(a, k) @ b).item() for k in range(count)])


def _output(sys, u, x0):
    return np.ravel(control.forced_response(sys, U=u, X0=x0).outputs)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_noise_free_recovery_to_1e_6(seed):
    """Noise-free data: Markov parameters and poles of a random stable 3rd-order system to 1e-6."""
    rng = np.random.default_rng(seed)
    sys = random_stable_system(rng)
    u = rng.standard_normal(300)
    y = _output(sys, u, rng.standard_normal(3))
    fit = moesp_fit(u, y, order=3, dt=0.5)
    h_true = markov(sys)
    assert np.max(np.abs(markov(fit.system) - h_true)) <= 1e-6 * np.max(np.abs(h_true))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fit.system.A)),
                               np.sort_complex(np.linalg.eigvals(np.asarray(sys.A))), atol=1e-6)
    assert fit.system.dt == 0.5
    assert fit.singular_values[3] < 1e-8 * fit.singular_values[0]  # the order shows as a gap


def test_noisy_recovery_within_stated_tolerance():
    """5 % output noise (std relative to the output's), 2000 samples: Markov parameters within 3 %."""
    rng = np.random.default_rng(11)
    sys = random_stable_system(rng)
    u = rng.standard_normal(2000)
    y = _output(sys, u, np.zeros(3))
    y_noisy = y + 0.05 * y.std() * rng.standard_normal(y.size)
    h_true = markov(sys)
    err = np.max(np.abs(markov(moesp(u, y_noisy, 3, 0.5)) - h_true)) / np.max(np.abs(h_true))
    assert err < 0.03


def test_integrating_system_like_eq_3_30():
    """A heading model has a pole at z = 1 (Eq. 3.28); MOESP finds it from an input-driven record."""
    from fishocp.models.steering import steering_model

    sys = steering_model()
    rng = np.random.default_rng(5)
    u = rng.uniform(-0.3, 0.3, 200)
    y = _output(sys, u, np.zeros(3))
    fit = moesp(u, y, 3, 0.5)
    np.testing.assert_allclose(markov(fit, 40), markov(sys, 40), rtol=1e-6, atol=1e-9)


def test_bad_input_names_the_field():
    u, y = np.zeros(100), np.zeros(100)
    with pytest.raises(fishocp.ProblemError, match="same length"):
        moesp(u, y[:-1])
    with pytest.raises(fishocp.ProblemError, match="too short"):
        moesp(np.ones(30), np.ones(30), order=3)
    with pytest.raises(fishocp.ProblemError, match="NaN"):
        moesp(np.r_[np.nan, u[1:]], y)
    with pytest.raises(fishocp.ProblemError, match="order"):
        moesp(u, y, order=0)
    with pytest.raises(fishocp.ProblemError, match="horizon"):
        moesp(u, y, order=3, horizon=3)


def _record(seed: int = 2, n: int = 1000, noise: float = 0.0):
    rng = np.random.default_rng(seed)
    sys = random_stable_system(rng)
    u = rng.standard_normal(n)
    y = _output(sys, u, np.zeros(3))
    return sys, u, y + noise * y.std() * rng.standard_normal(n)


def test_cross_check_with_sippy_moesp():
    sippy = pytest.importorskip("sippy_unipi")
    sys, u, y = _record(noise=0.02)
    ours = moesp(u, y, 3, 0.5, horizon=8)
    peer = sippy.system_identification(y[None, :], u[None, :], "MOESP", SS_fixed_order=3, SS_f=8, tsample=0.5)
    peer_sys = control.ss(peer.A, peer.B, peer.C, peer.D, 0.5)
    h_true = markov(sys)
    err_ours = np.max(np.abs(markov(ours) - h_true)) / np.max(np.abs(h_true))
    err_peer = np.max(np.abs(markov(peer_sys) - h_true)) / np.max(np.abs(h_true))
    assert err_ours < 0.05 and err_peer < 0.1
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(ours.A))),
                               np.sort(np.abs(np.linalg.eigvals(peer.A))), atol=0.03)


def test_cross_check_with_nfoursid():
    pd = pytest.importorskip("pandas")
    nfoursid = pytest.importorskip("nfoursid.nfoursid")
    sys, u, y = _record(noise=0.0)
    frame = pd.DataFrame({"u": u, "y": y})
    peer = nfoursid.NFourSID(frame, output_columns=["y"], input_columns=["u"], num_block_rows=8)
    peer.subspace_identification()
    peer_ss, _ = peer.system_identification(rank=3)
    ours = moesp(u, y, 3, 0.5)
    peer_sys = control.ss(peer_ss.a, peer_ss.b, peer_ss.c, peer_ss.d, 0.5)
    np.testing.assert_allclose(markov(ours), markov(sys), atol=1e-8)
    np.testing.assert_allclose(markov(peer_sys), markov(sys), atol=1e-6)
