"""Simulator: RK2/RK4/CVODES from one CasADi Function, batched runs, sensors (Sec. 3.4)."""
from __future__ import annotations

import numpy as np
import pytest

import fishocp
from fishocp.models.fish2d import Fish2D
from fishocp.sim import Method, PositionSensor, heading_from_positions, simulate, simulate_batch, step_function


@pytest.fixture(scope="module")
def fish() -> Fish2D:
    return Fish2D()


def _inputs(n: int, rng: np.random.Generator) -> np.ndarray:
    return np.stack([np.full(n, 2.0), rng.uniform(-0.3, 0.3, n)], axis=-1)


def test_methods_converge_with_expected_order(fish):
    """Halving the step divides the error by ~4 (RK2) and ~16 (RK4); CVODES agrees with fine RK4."""
    rng = np.random.default_rng(3)
    u = _inputs(20, rng)  # 20 holds of 0.5 s
    x0 = [0, fish.steady_speed(2.0), 0, 0, 0, 0]
    ref = simulate(fish, x0, u, 0.5, Method.RK4, substeps=256).x[-1]
    ratios = {}
    for method, sub in ((Method.RK2, 8), (Method.RK4, 2)):
        e1 = np.abs(simulate(fish, x0, u, 0.5, method, substeps=sub).x[-1] - ref).max()
        e2 = np.abs(simulate(fish, x0, u, 0.5, method, substeps=2 * sub).x[-1] - ref).max()
        ratios[method] = e1 / e2
    assert 3.0 < ratios[Method.RK2] < 5.0
    assert 12.0 < ratios[Method.RK4] < 20.0
    cv = simulate(fish, x0, u, 0.5, Method.CVODES).x[-1]
    assert np.abs(cv - ref).max() < 1e-6


@pytest.mark.parametrize("engine", ["numpy", "casadi"])
def test_batch_equals_single_runs(fish, engine):
    rng = np.random.default_rng(4)
    u = np.stack([_inputs(60, rng) for _ in range(5)])
    x0 = np.tile([0, 0.3, 0, 0, 0, 0], (5, 1))
    x0[:, 4] = rng.uniform(-1, 1, 5)
    batch = simulate_batch(fish, x0, u, 0.05, Method.RK2, engine=engine)
    assert batch.x.shape == (5, 61, 6)
    for k in range(5):
        single = simulate(fish, x0[k], u[k], 0.05, Method.RK2)
        np.testing.assert_allclose(batch.x[k], single.x, rtol=1e-13, atol=1e-13)


def test_rk2_step_is_heun(fish):
    step = step_function(fish, 0.1, Method.RK2)
    x, u = np.array([0.1, 0.2, -0.1, 0.01, 0.3, 0.05]), np.array([2.0, 0.1])
    k1 = fish.rhs(x, u)
    k2 = fish.rhs(x + 0.1 * k1, u)
    np.testing.assert_allclose(np.asarray(step(x, u)).ravel(), x + 0.05 * (k1 + k2), rtol=1e-14)


def test_sensor_noise_and_rate_are_reproducible():
    t = np.arange(0, 10.0001, 0.05)
    x = np.zeros((t.size, 6))
    x[:, 0] = 0.3 * t
    sensor = PositionSensor(rate=10.0, noise=0.01)
    ts, xy = sensor.measure(t, x, 0.05, 7)
    ts2, xy2 = sensor.measure(t, x, 0.05, np.random.default_rng(7))
    np.testing.assert_array_equal(xy, xy2)
    assert ts[1] - ts[0] == pytest.approx(0.1)
    noise = xy - np.stack([0.3 * ts, np.zeros_like(ts)], axis=-1)
    assert 0.007 < noise.std() < 0.013


def test_heading_from_positions_recovers_a_circle():
    """Chords of a polygon whose k-th side has direction psi_k (several turns: unwrapped)."""
    psi = -0.5 * np.linspace(0, 30, 301)
    steps = np.stack([np.cos(psi), np.sin(psi)], axis=-1) * 0.01
    xy = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    np.testing.assert_allclose(heading_from_positions(xy, lag=1), psi, atol=1e-12)


@pytest.mark.parametrize("kwargs, field", [({"dt": 0.0}, "dt"), ({"dt": 0.05, "substeps": 0}, "substeps"),
                                           ({"dt": 0.05, "method": "euler"}, "method")])
def test_bad_integrator_arguments(fish, kwargs, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        step_function(fish, **kwargs)


def test_bad_shapes_and_sensor_rate(fish):
    with pytest.raises(fishocp.ProblemError, match="inputs"):
        simulate(fish, np.zeros(6), np.zeros((10, 3)), 0.05)
    with pytest.raises(fishocp.ProblemError, match="x0"):
        simulate_batch(fish, np.zeros((2, 5)), np.zeros((2, 10, 2)), 0.05)
    with pytest.raises(fishocp.ProblemError, match="rate"):
        PositionSensor(rate=3.0).stride(0.05)
    with pytest.raises(fishocp.ProblemError, match="noise"):
        PositionSensor(noise=float("nan"))
