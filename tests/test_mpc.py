"""Event-triggered MPC: QP bounds, LQR equivalence without active bounds, validation."""
import numpy as np
import pytest

from fishocp import ProblemError
from fishocp.control.mpc import EventTriggeredMPC
from fishocp.control.triggers import CostRiseTrigger, StateErrorTrigger
from fishocp.status import Status


def test_unconstrained_equals_lqr():
    """With the Riccati terminal cost the first MPC input is the infinite-horizon LQR input."""
    p = EventTriggeredMPC(horizon=15, eps=1e-8)
    K, _ = p.lqr()
    x = np.array([0.01, 0.02, -0.01, 0.003])
    status, plan = p.compile().solve(x)
    assert status is Status.OPTIMAL
    assert np.max(np.abs(plan.inputs)) < 0.5
    assert plan.inputs[0] == pytest.approx(-(K @ x)[0], abs=1e-6)


def test_bounds_met_when_active():
    p = EventTriggeredMPC(horizon=20, rate_max=0.1)
    c = p.compile()
    status, plan = c.solve(np.array([3.0, -2.0, 1.0, 5.0]), u_prev=0.0)
    assert status.has_solution
    assert np.max(np.abs(plan.inputs)) <= 0.5 + 1e-3
    assert np.max(np.abs(np.diff(np.r_[0.0, plan.inputs]))) <= 0.1 + 1e-3
    assert np.max(np.abs(plan.inputs)) > 0.3                       # the bound matters here
    Aa = np.block([[np.array([[2.832, -1.335, 0.8381], [2, 0, 0], [0, 0.5, 0]]), np.zeros((3, 1))],
                   [np.array([[-0.1232, 0.05285, 0.0, 1.0]])]])
    pred = plan.states[0]
    for k in range(3):                                             # dynamics defect of the plan
        pred = Aa @ pred + np.array([0.25, 0, 0, 0]) * plan.inputs[k]
        assert np.allclose(pred, plan.states[k + 1], atol=1e-3)


def test_qpsolvers_path_agrees():
    p = EventTriggeredMPC(horizon=10, eps=1e-7)
    x = np.array([0.5, 0.3, 0.1, 1.0])
    _, a = p.compile("osqp").solve(x)
    _, b = p.compile("qpsolvers").solve(x)
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-4)


def test_triggers():
    x, xp = np.ones(4), np.ones(4) * 1.3
    assert StateErrorTrigger(0.2).should_update(x, xp, 0.0)
    assert not StateErrorTrigger(0.4).should_update(x, xp, 0.0)
    assert CostRiseTrigger(0.5, 0.0).should_update(x, x, 0.0, plan_cost=2.0, optimal_cost=1.0)
    assert not CostRiseTrigger(0.5, 0.0).should_update(x, x, 0.0, plan_cost=1.4, optimal_cost=1.0)


@pytest.mark.parametrize("kw", [{"horizon": 0}, {"bias_max": -1.0}, {"input_weight": 0.0}, {"rate_max": -0.1}])
def test_bad_mpc(kw):
    with pytest.raises(ProblemError):
        EventTriggeredMPC(**kw)
