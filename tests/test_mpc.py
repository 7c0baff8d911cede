"""Event-triggered MPC: QP bounds, LQR/PETC equivalence without active bounds, no oscillation, validation."""
import math

import numpy as np
import pytest

from fishocp import ProblemError
from fishocp.applications.steering.loop import run_loop
from fishocp.applications.steering.metrics import run_metrics
from fishocp.applications.steering.plant import SteeringPlant
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.control.mpc.loop import EventTriggeredMPCLoop
from fishocp.control.mpc.problem import EventTriggeredMPC, MPCCost, petc_gain
from fishocp.control.petc import PETC, PETCGains
from fishocp.control.triggers import CostRiseTrigger, PeriodicTrigger, StateErrorTrigger
from fishocp.core.status import Status
from fishocp.sim.channels import ChannelSpec


def test_unconstrained_equals_lqr():
    """With the Riccati terminal cost the first MPC input is the infinite-horizon LQR input."""
    p = EventTriggeredMPC(horizon=15, eps=1e-8, cost="lqr")
    K, _ = p.lqr()
    x = np.array([0.01, 0.02, -0.01, 0.003])
    status, plan = p.compile().solve(x)
    assert status is Status.OPTIMAL
    assert np.max(np.abs(plan.inputs)) < 0.5
    assert plan.inputs[0] == pytest.approx(-(K @ x)[0], abs=1e-6)


def test_unconstrained_equals_petc_law():
    """Default cost: without active bounds the first input is Eq. 4.18, u = -K x_bar + H q_3."""
    p = EventTriggeredMPC(horizon=15, eps=1e-8)
    assert p.cost is MPCCost.PETC
    g = PETCGains.seed()
    x = np.array([0.01, 0.02, -0.01, 0.3])
    status, plan = p.compile().solve(x)
    assert status is Status.OPTIMAL
    assert plan.inputs[0] == pytest.approx(-np.dot(g.K, x[:3]) + g.H * x[3], abs=1e-6)
    for k in range(5):                                              # the whole plan follows the law
        assert plan.inputs[k] == pytest.approx(-petc_gain(g) @ plan.states[k], abs=1e-5)
    assert plan.cost == pytest.approx(0.0, abs=1e-8)


def test_saturated_plan_is_feasible_and_closest():
    """With the servo bound active the plan stays feasible and its cost is no larger than clipping's."""
    p = EventTriggeredMPC(horizon=20, eps=1e-7)
    c = p.compile()
    x = np.array([-0.8, -0.8, -0.4, 0.0])                         # Eq. 4.18 asks for far more than 0.5 rad
    assert abs(petc_gain(p.gains) @ x) > 0.5
    status, plan = c.solve(x)
    assert status.has_solution
    assert np.max(np.abs(plan.inputs)) <= 0.5 + 1e-4
    z, clipped = x.copy(), []
    for _ in range(20):                                              # the saturated PETC on the model
        clipped.append(float(np.clip(-petc_gain(p.gains) @ z, -0.5, 0.5)))
        z = c.Aa @ z + c.Ba[:, 0] * clipped[-1]
    assert plan.cost <= c.plan_cost(x, np.array(clipped)) + 1e-6
    assert plan.cost == pytest.approx(c.plan_cost(x, plan.inputs), rel=1e-4, abs=1e-6)


def _step_scenario(preset: str = "seed_calibrated") -> SteeringScenario:
    return SteeringScenario(controllers=(ControllerSpec(kind="petc"),), channels=(ChannelSpec(),),
                            schedule=(SubTask(math.pi / 4, 22.0),), position_noise=0.0,
                            plant=SteeringPlant(preset=preset))


@pytest.mark.parametrize("trigger", [PeriodicTrigger(), StateErrorTrigger(0.2)], ids=["periodic", "sigma0.2"])
def test_no_oscillation_on_fish2d_step(trigger):
    """pi/4 step on the quadratic-damping fish, perfect channel, no noise: the MPC settles like the PETC.

    The LQR cost (kept as ``cost="lqr"``) overshoots by 0.43-0.53 rad and is still swinging
    (|error| up to 0.35-0.39 rad in the last 5 s); the default cost overshoots by about
    0.25 rad, as the PETC does, and ends within 0.02 rad.  (On the seed's linear-damping plant,
    which Eq. 4.1 describes, the LQR cost settles too: :func:`test_lqr_cost_settles_on_the_seed_plant`.)
    """
    sc = _step_scenario()
    settings, windows = sc.settings(), sc.windows()

    def run(ctl):
        tr = run_loop(ctl, settings, windows, ChannelSpec(), np.random.default_rng(0))
        return tr, run_metrics(tr, 1, 0.5, 0.5, 10.0, 0.15)

    tr, m = run(EventTriggeredMPCLoop(EventTriggeredMPC(trigger=trigger).compile()))
    _, m_petc = run(PETC())
    assert m.overshoot[0] < 0.3                                      # psi_max < pi/4 + 0.3 rad
    assert m.overshoot[0] <= m_petc.overshoot[0] + 0.02
    assert abs(tr.psi[-1] - math.pi / 4) < 0.05
    assert m.mse_total < 0.01 and m.mse_total <= 1.5 * m_petc.mse_total
    assert np.max(np.abs(tr.u_cmd[tr.subtask >= 0])) <= 0.5 + 1e-3  # the MPC never asks beyond the servo
    assert np.max(np.abs(tr.psi[-10:] - math.pi / 4)) < 0.15          # no sustained swing in the last 5 s
    tr_lqr, m_lqr = run(EventTriggeredMPCLoop(EventTriggeredMPC(trigger=trigger, cost="lqr").compile()))
    assert m_lqr.overshoot[0] > 0.4                                  # the failure this test guards against
    assert np.max(np.abs(tr_lqr.psi[-10:] - math.pi / 4)) > 0.3


def test_lqr_cost_settles_on_the_seed_plant():
    """The LQR cost's swing is the quadratic plant's gain mismatch with Eq. 4.1: on Eq. 3.29 it overshoots < 0.1 rad."""
    sc = _step_scenario("seed_eq_3_29")
    ctl = EventTriggeredMPCLoop(EventTriggeredMPC(trigger=PeriodicTrigger(), cost="lqr").compile())
    tr = run_loop(ctl, sc.settings(), sc.windows(), ChannelSpec(), np.random.default_rng(0))
    m = run_metrics(tr, 1, 0.5, 0.5, 10.0, 0.15)
    assert m.overshoot[0] < 0.1 and np.max(np.abs(tr.psi[-10:] - math.pi / 4)) < 0.05


def test_table_4_1_mse_comparable_to_petc():
    """Table 4.1's scenario (2 Hz, then 0.3 Hz): MPC mean MSE within 25 % of the PETC's over 3 runs."""
    from pathlib import Path

    from fishocp.io.problem_files import load

    sc = load(Path(__file__).resolve().parents[1] / "problems" / "steering_table_4_1.toml")
    settings, windows = sc.settings(), sc.windows()
    compiled = EventTriggeredMPC().compile()
    mse = {"petc": [], "mpc": []}
    for r in range(3):
        for name, ctl in (("petc", PETC()), ("mpc", EventTriggeredMPCLoop(compiled))):
            tr = run_loop(ctl, settings, windows, sc.channels[0], np.random.default_rng([sc.seed, 0, r]))
            mse[name].append(run_metrics(tr, 2, 0.5, 0.5, sc.steady_after, sc.settle_band).mse_total)
    assert np.mean(mse["mpc"]) <= 1.25 * np.mean(mse["petc"])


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


@pytest.mark.parametrize("cost", ["petc", "lqr"])
@pytest.mark.parametrize("rate_max", [None, 0.1])
def test_qpsolvers_path_agrees(cost, rate_max):
    p = EventTriggeredMPC(horizon=10, eps=1e-7, cost=cost, rate_max=rate_max)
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


@pytest.mark.parametrize("kw", [{"horizon": 0}, {"bias_max": -1.0}, {"input_weight": 0.0}, {"rate_max": -0.1},
                                {"cost": "lqg"}, {"gains": (1.0, 2.0, 3.0)}])
def test_bad_mpc(kw):
    with pytest.raises(ProblemError):
        EventTriggeredMPC(**kw)
