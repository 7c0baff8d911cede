"""fishocp.LinearMPC and fishocp.NonlinearMPC on models that are not the seed's, and the seed's MPCs as configurations."""
from __future__ import annotations

import casadi as ca
import control
import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp

import fishocp
from fishocp import LinearMPC, NonlinearMPC, ProblemError, Status
from fishocp.methods.qp import QPSolver


def steering():
    return fishocp.models.steering.steering_model()


def lqr_gain(A, B, Q, R):
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), P


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_unconstrained_first_input_is_lqr(formulation):
    """With the DARE terminal cost, the first input is the infinite-horizon LQR input (any horizon)."""
    sys = steering()
    mpc = LinearMPC(sys, horizon=7, Q=np.eye(3), R=2.0, formulation=formulation, eps=1e-9)
    K, P = lqr_gain(sys.A, sys.B, np.eye(3), 2.0 * np.eye(1))
    x = np.array([0.02, -0.01, 0.005])
    step = mpc.step(x)
    assert step.status is Status.OPTIMAL
    assert step.u == pytest.approx(-(K @ x), abs=1e-7)
    assert step.plan.cost == pytest.approx(float(x @ P @ x), rel=1e-6)


def test_sparse_and_condensed_agree_with_bounds_and_references():
    sys = steering()
    kw = dict(horizon=15, Q=np.diag([1.0, 0.5, 0.1]), R=0.3, u_bounds=(-0.4, 0.4), du_bounds=0.1, eps=1e-9)
    a, b = LinearMPC(sys, **kw), LinearMPC(sys, formulation="condensed", **kw)
    x, r = np.array([1.0, -0.5, 0.2]), np.array([0.3, 0.3, 0.3])
    sa, sb = a.step(x, r, u_prev=[0.0]), b.step(x, r, u_prev=[0.0])
    np.testing.assert_allclose(sa.plan.inputs, sb.plan.inputs, atol=1e-5)
    assert sa.plan.cost == pytest.approx(sb.plan.cost, rel=1e-5)
    u = np.r_[0.0, sa.plan.inputs[:, 0]]
    assert np.max(np.abs(u)) <= 0.4 + 1e-6 and np.max(np.abs(np.diff(u))) <= 0.1 + 1e-6
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    z = x.copy()
    for k in range(15):                                    # the plan obeys the model
        z = A @ z + B[:, 0] * sa.plan.inputs[k, 0]
        np.testing.assert_allclose(z, sa.plan.states[k + 1], atol=1e-5)


def test_soft_state_bounds_never_make_the_qp_infeasible():
    """A double integrator starting outside the soft box: the QP still solves; the plan returns into it."""
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    sys = control.ss(A, B, np.eye(2), np.zeros((2, 1)), 0.1)
    mpc = LinearMPC(sys, horizon=30, Q=np.eye(2), R=0.1, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]))
    step = mpc.step(np.array([0.0, 1.5]))                  # speed 1.5 > 0.5
    assert step.status.has_solution
    assert np.all(np.abs(step.plan.states[-10:, 1]) <= 0.5 + 1e-3)


def _double_integrator_outside_its_box(**kw):
    model = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}
    return LinearMPC(model, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0,
                     x_bounds=([-np.inf, -0.5], [np.inf, 0.5]), formulation="condensed", **kw)


def test_soft_box_that_must_be_violated_still_converges():
    """Started up to 2x beyond its velocity box, the condensed QP converges (L1 + quadratic slack penalty:
    197 of 200 certified by OSQP alone within 4000 iterations, 200 with the active-set polish of its last
    iterate; 30 by OSQP alone with the L1 penalty alone) and its first input is the tightly solved one;
    where the box can be met the quadratic term changes nothing (the sparse form: test_linear_mpc_soft.py)."""
    mpc, tight = _double_integrator_outside_its_box(), _double_integrator_outside_its_box(eps=1e-10, max_iter=200_000)
    l1_only = _double_integrator_outside_its_box(soft_quadratic_weight=0.0, eps=1e-9, max_iter=200_000)
    rng = np.random.default_rng(0)
    states = rng.uniform([-3.0, -1.0], [3.0, 1.0], size=(200, 2))
    steps = [mpc.step(x) for x in states]
    assert sum(s.status is Status.OPTIMAL for s in steps) >= 195
    outside = np.abs(states[:, 1]) > 0.5
    assert outside.sum() > 80
    for x, s in zip(states[outside][:20], [s for s, o in zip(steps, outside) if o][:20]):
        ref = tight.step(x)
        if s.status is Status.OPTIMAL and ref.status is Status.OPTIMAL:
            assert s.u[0] == pytest.approx(ref.u[0], abs=1e-3)
    for x in states[~outside][:10]:                        # the box can be met: same plan as the L1 penalty alone
        a, b = tight.step(x), l1_only.step(x)
        np.testing.assert_allclose(a.plan.inputs, b.plan.inputs, atol=1e-5)
        assert np.max(np.abs(a.plan.states[1:, 1])) <= 0.5 + 1e-5


def test_step_time_and_warm_start():
    """Warm-started steps along a closed loop take no more ADMM iterations than the cold first one."""
    sys = steering()
    mpc = LinearMPC(sys, horizon=20, Q=np.eye(3), R=1.0, u_bounds=0.5)
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    x = np.array([0.5, 0.2, -0.1])
    iters = []
    for _ in range(15):
        s = mpc.step(x)
        iters.append(s.iterations)
        x = A @ x + B[:, 0] * s.u[0]
    assert max(iters[3:]) <= iters[0]
    assert s.time > 0


def test_linear_mpc_equals_a_hand_written_osqp_qp():
    """The condensed QP written out by hand and solved by OSQP gives the same first input."""
    sys = steering()
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    N, Q, R = 10, np.eye(3), np.eye(1)
    _, P = lqr_gain(A, B, Q, R)
    Phi = np.vstack([np.linalg.matrix_power(A, k) for k in range(1, N + 1)])
    Gam = np.zeros((3 * N, N))
    for k in range(N):
        for j in range(k + 1):
            Gam[3 * k:3 * k + 3, j] = (np.linalg.matrix_power(A, k - j) @ B)[:, 0]
    Qb = scipy.linalg.block_diag(*([Q] * (N - 1) + [P]))
    x = np.array([2.0, 1.0, 0.5])
    H = 2 * (Gam.T @ Qb @ Gam + np.eye(N))
    q = 2 * Gam.T @ Qb @ Phi @ x
    res = QPSolver(H, q, sp.eye(N), -0.5 * np.ones(N), 0.5 * np.ones(N), eps_abs=1e-9, eps_rel=1e-9).solve()
    step = LinearMPC(sys, N, Q, R, u_bounds=0.5, eps=1e-9).step(x)
    assert step.u[0] == pytest.approx(res.x[0], abs=1e-6)


@pytest.mark.parametrize("kw, match", [
    (dict(horizon=0), "horizon"),
    (dict(Q=-np.eye(3)), "Q"),
    (dict(R=0.0), "R"),
    (dict(u_bounds=(1.0, -1.0)), "u_bounds"),
    (dict(feedback=np.ones((1, 3))), "condensed"),
    (dict(formulation="dense"), "formulation"),
    (dict(soft_quadratic_weight=-1.0), "soft_quadratic_weight"),
])
def test_linear_mpc_bad_input(kw, match):
    args = dict(model=steering(), horizon=10, Q=np.eye(3), R=1.0) | kw
    with pytest.raises(ProblemError, match=match):
        LinearMPC(**args)


def test_linear_mpc_refuses_unknown_sample_time():
    sys = control.ss(np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)), True)
    with pytest.raises(ProblemError, match="dt=True"):
        LinearMPC(sys, 5, 1.0, 1.0)
    with pytest.raises(ProblemError, match="discrete"):
        LinearMPC(control.ss(-np.eye(1), np.ones((1, 1)), np.eye(1), 0), 5, 1.0, 1.0)


# ------------------------------------------------------------------------------------------ NonlinearMPC
def pendulum() -> ca.Function:
    """A damped pendulum driven by torque: a 2-state model (the seed's NMPC was tied to 3 states)."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("pendulum", [x, u], [ca.vertcat(x[1], -9.81 * ca.sin(x[0]) - 0.2 * x[1] + u)])


def plant_step(f, dt, steps=20):
    x, u = ca.SX.sym("x", f.size1_in(0)), ca.SX.sym("u", f.size1_in(1))
    return ca.Function("plant", [x, u], [fishocp.models.rk4_step(f, x, u, dt, steps)])


@pytest.mark.parametrize("rti", [False, True], ids=["ipopt", "rti"])
def test_nonlinear_mpc_swings_a_two_state_pendulum_to_a_setpoint(rti):
    f = pendulum()
    mpc = NonlinearMPC(f, dt=0.05, horizon=30, Q=np.diag([10.0, 0.1]), R=0.01, P=np.diag([100.0, 1.0]),
                       u_bounds=([-8.0], [8.0]), rti=rti)
    plant = plant_step(f, 0.05)
    x, target = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    u_eq = 9.81 * np.sin(1.0)
    for _ in range(80):
        s = mpc.step(x, target, [u_eq])
        assert s.status.has_solution and abs(s.u[0]) <= 8.0
        x = np.asarray(plant(x, s.u)).ravel()
    assert abs(x[0] - 1.0) < 2e-2 and abs(x[1]) < 5e-2


def test_nonlinear_mpc_warm_start_and_soft_bounds():
    f = pendulum()
    mpc = NonlinearMPC(f, dt=0.05, horizon=20, Q=[1.0, 0.1], R=0.01, u_bounds=([-5.0], [5.0]),
                       soft_x_bounds=([-np.inf, -1.0], [np.inf, 1.0]))
    first = mpc.step([0.5, 3.0], [0.0, 0.0])                 # starts beyond the soft speed bound
    second = mpc.step([0.5, 3.0], [0.0, 0.0])
    assert first.status.has_solution and second.iterations <= first.iterations
    cold = mpc.step([0.5, 3.0], [0.0, 0.0], cold=True)
    assert cold.u == pytest.approx(second.u, abs=1e-5)


@pytest.mark.parametrize("kw, match", [(dict(dt=0.0), "dt"), (dict(horizon=0), "horizon"),
                                       (dict(u_bounds=([-np.inf], [1.0])), "u_bounds"), (dict(Q=[1.0]), "Q")])
def test_nonlinear_mpc_bad_input(kw, match):
    args = dict(dynamics=pendulum(), dt=0.1, horizon=10, Q=[1.0, 1.0], u_bounds=([-1.0], [1.0])) | kw
    with pytest.raises(ProblemError, match=match):
        NonlinearMPC(**args)


def test_depth_nmpc_is_a_nonlinear_mpc_configuration():
    from fishocp.applications.bcd.nmpc import DepthNMPC
    from fishocp.models import BCD

    model = BCD()
    nmpc = DepthNMPC(model, 0.2, 20, 1e-6, model.max_descent_velocity())
    assert isinstance(nmpc.mpc, NonlinearMPC) and nmpc.mpc.nx == 3
    z, v = np.full(21, 5.01), np.zeros(21)
    step = nmpc.step(model.equilibrium(5.0)[0], z, v, np.zeros(20))
    assert step.status.has_solution and abs(step.u) <= 1e-6


def test_event_triggered_mpc_is_a_linear_mpc_configuration():
    from fishocp.control.mpc.problem import EventTriggeredMPC

    for cost, formulation in (("petc", "condensed"), ("lqr", "sparse")):
        ctrl = EventTriggeredMPC(cost=cost).compile()
        assert isinstance(ctrl.linear, LinearMPC) and ctrl.linear.formulation == formulation
