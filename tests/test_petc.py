"""PETC (Eq. 4.14-4.19): sigma = 0 is state feedback; robot and remote predictor copies agree."""
import math
from pathlib import Path

import numpy as np
import pytest

from fishocp import ProblemError, analyse_gains
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.control.petc import PETC, PETCGains, straight_state
from fishocp.io.problem_files import load
from fishocp.sim.channels import ChannelSpec

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _scenario(*controllers, channel=ChannelSpec(), duration=10.0):
    return SteeringScenario(controllers=controllers, channels=(channel,),
                            schedule=(SubTask(math.pi / 4, duration),), straight=3.0)


def test_eq_4_20_gains_are_stable_on_the_model():
    """The gains of Eq. 4.20 stabilise the augmented loop (Eq. 4.6-4.8) and the observer."""
    g = PETCGains.seed()
    sol = analyse_gains("steering_seed", g.K, L=g.L, H=g.H)
    assert sol.stable and sol.spectral_radius < 0.97


def test_sigma_zero_perfect_channel_is_state_feedback():
    """sigma = 0 over a perfect channel: PETC and OSFC (u = -K x_bar + H q_3 each sample) coincide exactly."""
    p = _scenario(ControllerSpec(kind="petc", sigma=0.0), ControllerSpec(kind="osfc"))
    a, b = p.run(controller=0), p.run(controller=1)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.psi, b.psi)


def test_robot_and_remote_predictors_identical_over_lossy_delayed_channel():
    """Predictor-1/Integrator-1 equal Predictor-2/Integrator-2 at every sample (Sec. 4.2.2)."""
    gaps = []

    def check(ctl, k):
        gaps.append(max(np.max(np.abs(ctl.robot.z - ctl.mirror.z)), abs(ctl.robot.q - ctl.mirror.q)))

    p = _scenario(ControllerSpec(kind="petc", sigma=0.2), channel=ChannelSpec(rate=1.0, loss=0.4, delay=0.5))
    tr = p.run(on_step=check)
    assert max(gaps) == 0.0 and tr.received.sum() > 0 and np.all(tr.mirror_gap == 0)


def test_trigger_rule_eq_4_19():
    ctl = PETC(sigma=0.5)
    ctl.reset(0, -0.5)
    assert ctl.remote_packet(0, -0.5) is None             # z_2 = x_bar after the reset
    ctl.observer.xbar = ctl.observer.xbar * 2.0           # ||z2 - xbar|| = ||xbar|| / 2 ... not > 0.5 ||xbar||
    assert ctl.remote_packet(1, -0.5) is None
    ctl.observer.xbar = ctl.observer.xbar * 1.5
    assert ctl.remote_packet(2, -0.5) is not None


def test_straight_state_output():
    x = straight_state(0.3)
    assert float(np.array([-0.1232, 0.05285, 0.0]) @ x) == pytest.approx(0.3)


def test_bad_sigma():
    with pytest.raises(ProblemError, match="sigma"):
        PETC(sigma=-0.1)


def _linear_plant_sends(ctl: PETC, A: np.ndarray, b: np.ndarray, c: np.ndarray, samples: int = 44,
                        bias_max: float = 0.5) -> int:
    """Packets PETC sends over a perfect channel when the plant is the linear model ``(A, b, c)`` itself.

    The plant starts at the straight-swimming state the task divider resets to (heading error -pi/4,
    Sec. 4.2.2) and the servo bound applies to robot and mirror alike.
    """
    x = straight_state(-math.pi / 4, ctl.model)
    ctl.reset(0, float(c @ x))
    sent = 0
    for k in range(samples):
        y = float(c @ x)
        packet = ctl.remote_packet(k, y)
        if packet is not None:
            ctl.deliver(packet, k)
            sent += 1
        u = min(max(ctl.robot_input(), -bias_max), bias_max)
        ctl.advance(u, min(max(ctl.mirror_input(), -bias_max), bias_max), y)
        x = A @ x + b * u
    return sent


def test_no_event_when_the_plant_is_the_predictors_model():
    """Eq. 4.19 fires only on a predictor-observer gap: on a plant that *is* Eq. 4.1, PETC sends the
    initial packet and nothing else for 22 s; changing two coefficients of the plant's A by 0.1 % already
    adds events.
    (This is why the trigger counts of Fig. 4.4-4.6 measure how well the model fits the simulator.)"""
    model = PETC().model
    A, B, C, _ = model.matrices()
    assert _linear_plant_sends(PETC(sigma=0.2, initial_send=True), A, B[:, 0], C[0]) == 1
    A_off = A.copy()
    A_off[0, 1:] *= 1.001
    assert _linear_plant_sends(PETC(sigma=0.2, initial_send=True), A_off, B[:, 0], C[0]) > 1


def test_controller_model_entry_runs_the_given_model():
    """``controllers.model``: PETC and OSFC run the given model; bad combinations name the field."""
    spec = load(PROBLEMS / "steering_rcr_0p5hz.toml").controllers[2]
    ctl = spec.factory()()
    assert ctl.model.n == 2 and ctl.model is spec.model and ctl.observer.A.shape == (2, 2)
    table = {"A": [[0.9]], "B": [[1.0]], "C": [[1.0]], "dt": 0.5}
    assert ControllerSpec(kind="osfc", K=(1.0,), L=(0.5,), model=table).factory()().model.n == 1
    cases = [(dict(kind="pid", model=table), "read by"),
             (dict(kind="petc", model=table), "one entry per state"),
             (dict(kind="petc", K=(1.0,), L=(0.5,), model="no_such_model"), "preset"),
             (dict(kind="petc", K=(1.0,), L=(0.5,), model={**table, "B": [[1.0, 0.0]], "D": [[0.0, 0.0]]}),
              "one input")]
    for kwargs, words in cases:
        with pytest.raises(ProblemError, match=words) as info:
            ControllerSpec(**kwargs)
        assert "controllers.model" in str(info.value) or "controllers.K" in str(info.value)
    with pytest.raises(ProblemError, match="sample_time"):
        _scenario(ControllerSpec(kind="petc", K=(1.0,), L=(0.5,), model={**table, "dt": 0.25}))
