"""PETC (Eq. 4.14-4.19): sigma = 0 is state feedback; robot and remote predictor copies agree."""
import math

import numpy as np
import pytest

from fishocp import ProblemError, analyse_gains
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.control.petc import PETC, PETCGains, straight_state
from fishocp.sim.channels import ChannelSpec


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
