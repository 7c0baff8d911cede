"""Generated C of the linear MPC (OSQP code generation) and of the CasADi models, compiled and compared.

The MPC library is OSQP's own generated solver behind ``<prefix>_solve(p, out)``; it is
compared with the Python :class:`~fishocp.control.mpc.MPCController` on the same QP, to
the OSQP tolerance (both plans against the exact optimum).  A QP whose linear term
depends on the parameters (a reference) checks the ``q`` update a generic linear MPC needs.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
import scipy.sparse as sp
from codegen_support import RTOL, arr, compile_library, real, scaled_error

from fishocp.control.linear_mpc import LinearMPC
from fishocp.control.mpc import EventTriggeredMPC
from fishocp.io.codegen.mpc import AffineQP, affine_qp
from fishocp.methods.qp import solve_qp

STEPS = 1000


@pytest.fixture(scope="module")
def mpc_problem():
    return EventTriggeredMPC()      # the MPC of the steering scenarios (Table 4.1): servo bound, petc cost


@pytest.fixture(scope="module")
def mpc_libs(mpc_problem, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mpc")
    return {p: compile_library(mpc_problem, tmp, p) for p in ("float64", "float32")}


def _exact(qp, p):
    q, l, u = qp.vectors(p)
    res = solve_qp(qp.P, q, qp.A, l, u, eps_abs=1e-10, eps_rel=1e-10, max_iter=200000)
    return qp.Ow @ res.x + qp.Op @ p


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_mpc_plan_matches_osqp_from_python(mpc_problem, mpc_libs, precision):
    """>= 1000 warm-started solves: C and Python plans are eps-accurate solutions of the same QP."""
    lib, so = mpc_libs[precision]
    R = real(precision)
    ctrl = mpc_problem.compile()
    qp = affine_qp(mpc_problem)
    so.mpc_init()
    rng = np.random.default_rng(0)
    x, u_prev, N, eps = np.zeros(4), 0.0, mpc_problem.horizon, mpc_problem.eps
    d_cpy, d_c, d_py, active = [], [], [], 0
    for k in range(STEPS):
        x = 0.8 * x + rng.normal(size=4) * np.array([1.5, 3.0, 1.5, 0.3])
        status, plan = ctrl.solve(x, u_prev)
        out, it = (R * N)(), ctypes.c_int()
        st = so.mpc_solve(arr(R, np.r_[x, u_prev]), out, ctypes.byref(it))
        assert status.has_solution and st == 1, (k, status, st)
        c_plan = np.array(out[:])
        d_cpy.append(np.abs(c_plan - plan.inputs).max())
        if k % 10 == 0:  # the exact optimum on a subset (a tight solve per step would be slow)
            star = _exact(qp, np.r_[x, u_prev])
            d_c.append(np.abs(c_plan - star).max())
            d_py.append(np.abs(plan.inputs - star).max())
        active += bool(np.any(np.abs(plan.inputs) > 0.5 - 1e-3))
        u_prev = float(plan.inputs[0])
    print(f"MPC {precision}: |C - Python| <= {max(d_cpy) / eps:.3g} eps (median {np.median(d_cpy) / eps:.3g}); "
          f"to the optimum C {max(d_c) / eps:.3g} eps, Python {max(d_py) / eps:.3g} eps")
    assert active > 100                                  # the servo bound is active in many steps
    assert max(d_cpy) <= 50 * eps                        # measured: 29 eps at most (median 1e-3 eps)
    assert max(d_c) <= 1.5 * max(d_py) + 10 * eps        # C is as close to the optimum as Python's OSQP


RATE_MAX = 0.2   # rad per sample


@pytest.fixture(scope="module")
def rate_problem():
    return EventTriggeredMPC(rate_max=RATE_MAX)  # Table 4.1's MPC with |u_k - u_{k-1}| <= rate_max


@pytest.fixture(scope="module")
def rate_libs(rate_problem, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mpc_rate")
    return {p: compile_library(rate_problem, tmp, p) for p in ("float64", "float32")}


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_rate_bounded_mpc_matches_osqp_from_python_in_closed_loop(rate_problem, rate_libs, precision):
    """The rate bound's rows depend on the previous input (parameter ``u_prev``): 1000 closed-loop solves.

    The model Eq. 4.6 runs with the Python plan's first input and process noise; every 50
    samples the heading error jumps (a new reference), so both bounds are active often.
    """
    from fishocp.control.mpc.problem import augmented_model

    lib, so = rate_libs[precision]
    R = real(precision)
    assert [name for name, _, _ in lib.info["params"]] == ["x0", "u_prev"]
    ctrl = rate_problem.compile()
    qp = affine_qp(rate_problem)
    Aa, Ba = augmented_model(rate_problem.model)
    so.mpc_init()
    rng = np.random.default_rng(0)
    x, u_prev, N, eps = np.zeros(4), 0.0, rate_problem.horizon, rate_problem.eps
    d_cpy, d_c, d_py, rate_active, bound_active = [], [], [], 0, 0
    for k in range(STEPS):
        if k % 50 == 0:
            x[:3] += rng.normal(size=3)
        status, plan = ctrl.solve(x, u_prev)
        out, it = (R * N)(), ctypes.c_int()
        st = so.mpc_solve(arr(R, np.r_[x, u_prev]), out, ctypes.byref(it))
        assert status.has_solution and st == 1, (k, status, st, it.value)
        c_plan = np.array(out[:])
        d_cpy.append(np.abs(c_plan - plan.inputs).max())
        if k % 10 == 0:
            star = _exact(qp, np.r_[x, u_prev])
            d_c.append(np.abs(c_plan - star).max())
            d_py.append(np.abs(plan.inputs - star).max())
        rate_active += bool(np.any(np.abs(np.diff(np.r_[u_prev, plan.inputs])) > RATE_MAX - 1e-3))
        bound_active += bool(np.any(np.abs(plan.inputs) > rate_problem.bias_max - 1e-3))
        u_prev = float(plan.inputs[0])
        x = Aa @ x + Ba[:, 0] * u_prev + np.r_[rng.normal(size=3) * 0.05, 0.0]
    print(f"rate-bounded MPC {precision}: |C - Python| <= {max(d_cpy) / eps:.3g} eps (median "
          f"{np.median(d_cpy) / eps:.3g}); to the optimum C {max(d_c) / eps:.3g} eps, Python {max(d_py) / eps:.3g} eps")
    assert rate_active > 300 and bound_active > 100
    assert max(d_cpy) <= 50 * eps                        # measured: 11 eps (float64), 21 eps (float32)
    assert max(d_c) <= 1.5 * max(d_py) + 10 * eps        # C is as close to the optimum as Python's OSQP


# ------------------------------------------------------------------ the generic LinearMPC (any LTI model)
_DI = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}  # double integrator
LINEAR_CASES = [("sparse", "float64"), ("condensed", "float64"), ("sparse", "float32"), ("condensed", "float32")]


def _linear_mpc(formulation, precision):
    # float32 OSQP meets 1e-4 on this QP, not 1e-5 (11 of 1000 sparse solves hit the iteration limit)
    return LinearMPC(_DI, 15, Q=np.diag([10.0, 1.0]), R=0.1, u_bounds=1.0, du_bounds=0.2, formulation=formulation,
                     eps=1e-5 if precision == "float64" else 1e-4)


@pytest.mark.parametrize(("formulation", "precision"), LINEAR_CASES)
def test_linear_mpc_with_rate_bound_and_reference_matches_its_python_steps(formulation, precision, tmp_path):
    """``LinearMPC.affine_qp()``: x0, u_prev and the constant references r, u_ref as parameters; 1000 closed-loop steps."""
    mpc = _linear_mpc(formulation, precision)
    lib, so = compile_library(mpc, tmp_path, precision, prefix="lmpc")
    assert [name for name, _, _ in lib.info["params"]] == ["x0", "u_prev", "r", "u_ref"]
    R = real(precision)
    py = _linear_mpc(formulation, precision)
    qp = affine_qp(mpc)
    A, B = np.array(_DI["A"]), np.array(_DI["B"])
    so.lmpc_init()
    rng = np.random.default_rng(0)
    x, u_prev, N, eps = np.zeros(2), 0.0, 15, mpc.eps
    d_cpy, d_c, d_py, rate_active = [], [], [], 0
    for k in range(STEPS):
        if k % 100 == 0:
            r = np.array([rng.uniform(-2.0, 2.0), 0.0])
        step = py.step(x, r, u_prev=np.array([u_prev]))
        p = np.r_[x, u_prev, r, 0.0]
        out, it = (R * N)(), ctypes.c_int()
        st = so.lmpc_solve(arr(R, p), out, ctypes.byref(it))
        assert step.status.has_solution and st == 1, (k, step.status, st, it.value)
        plan, c_plan = step.plan.inputs.ravel(), np.array(out[:])
        d_cpy.append(np.abs(c_plan - plan).max())
        if k % 20 == 0:
            star = _exact(qp, p)
            d_c.append(np.abs(c_plan - star).max())
            d_py.append(np.abs(plan - star).max())
        rate_active += bool(abs(plan[0] - u_prev) > 0.2 - 1e-4)
        u_prev = float(plan[0])
        x = A @ x + B[:, 0] * u_prev
    print(f"LinearMPC {formulation} {precision}: |C - Python| <= {max(d_cpy):.3g} (median {np.median(d_cpy):.3g}); "
          f"to the optimum C {max(d_c):.3g}, Python {max(d_py):.3g}")
    assert rate_active > 100
    assert max(d_c) <= 1.5 * max(d_py) + 10 * eps        # C is as close to the optimum as Python's OSQP
    if precision == "float64":                          # the same OSQP iterations: equal up to rounding
        assert np.median(d_cpy) <= 1e-8                 # measured: 0 (sparse), 3e-12 (condensed)


def test_linear_mpc_affine_qp_of_the_event_triggered_configuration(rate_problem):
    """The condensed LinearMPC with the PETC feedback (Eq. 4.18) describes the same QP as the event-triggered MPC."""
    from fishocp.control.mpc.controller import linear_mpc

    a, b = affine_qp(rate_problem), affine_qp(linear_mpc(rate_problem))
    assert [n for n, _ in b.params] == ["x0", "u_prev", "r", "u_ref"]
    assert abs(a.P - b.P).max() < 1e-12 and abs(a.A - b.A).max() < 1e-12
    rng = np.random.default_rng(4)
    for _ in range(5):
        x0, u_prev = rng.normal(size=4), float(rng.normal()) * 0.3
        pa, pb = np.r_[x0, u_prev], np.r_[x0, u_prev, np.zeros(4), 0.0]
        for va, vb in zip(a.vectors(pa), b.vectors(pb), strict=True):
            assert np.allclose(va, vb, atol=1e-12)
        w = rng.normal(size=a.P.shape[0])
        assert np.allclose(a.Ow @ w + a.Op @ pa, b.Ow @ w + b.Op @ pb, atol=1e-12)


@pytest.fixture(scope="module")
def tracking_qp():
    """A QP with q affine in a reference: min sum (u_k - r)^2 + 0.1 u_k^2, |u_k| <= 1, |u_k - u_{k-1}| <= 0.3."""
    N = 6
    P = sp.csc_matrix(2.2 * np.eye(N))
    D = np.eye(N) - np.eye(N, k=-1)
    A = sp.csc_matrix(np.vstack([np.eye(N), D]))
    l0 = np.r_[-np.ones(N), -0.3 * np.ones(N)]
    u0 = np.r_[np.ones(N), 0.3 * np.ones(N)]
    G = np.zeros((2 * N, 2))
    G[N, 0] = 1.0                                         # rate row 0: u_0 - u_prev
    Gq = np.zeros((N, 2))
    Gq[:, 1] = -2.0
    return AffineQP(P=P, A=A, q0=np.zeros(N), l0=l0, u0=u0, Gq=Gq, Gl=G, Gu=G.copy(), Ow=np.eye(N),
                    Op=np.zeros((N, 2)), params=(("u_prev", 1), ("r", 1)), outputs=tuple(f"u{k}" for k in range(N)),
                    settings={"eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 4000}, description="reference tracking")


def test_qp_with_reference_in_the_linear_term(tracking_qp, tmp_path):
    lib, so = compile_library(tracking_qp, tmp_path, "float64", prefix="track")
    R = real("float64")
    so.track_init()
    rng = np.random.default_rng(2)
    u_prev, errs = 0.0, []
    for _ in range(200):
        p = np.array([u_prev, rng.uniform(-2, 2)])
        out = (R * 6)()
        assert so.track_solve(arr(R, p), out, None) == 1
        errs.append(np.abs(np.array(out[:]) - _exact(tracking_qp, p)).max())
        u_prev = out[0]
    assert max(errs) <= 1e-4


# ------------------------------------------------------------------ CasADi models
@pytest.fixture(scope="module")
def model_libs(tmp_path_factory):
    from fishocp.models.bcd import BCD
    from fishocp.models.triple_integrator import TripleIntegrator

    tmp = tmp_path_factory.mktemp("models")
    out = {}
    for model, prefix in ((BCD(), "bcd"), (TripleIntegrator(), "jerk")):
        for p in ("float64", "float32"):
            out[prefix, p] = (model, *compile_library(model, tmp / prefix, p, prefix=prefix, steps=2))
    return out


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("name", ["bcd", "jerk"])
def test_model_functions_match_casadi(model_libs, name, precision):
    """Dynamics and a 2-sub-step RK4 over 1000 random points of the model's typical range."""
    import casadi as ca

    from fishocp.models.base import rk4_step

    model, lib, so = model_libs[name, precision]
    R = real(precision)
    nx, nu = model.nx, model.nu
    x_s, u_s = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    h_s = ca.SX.sym("h")
    F = ca.Function("F", [x_s, u_s, h_s], [rk4_step(model.f, x_s, u_s, h_s, 2)])
    rng = np.random.default_rng(4)
    if name == "bcd":   # depth 0.3..6 m, speed +-0.02 m/s, gas volume around the neutral one, gas rate +-1e-7
        x0 = model.equilibrium(5.0)[0]
        X = np.asarray(x0, float).ravel()[None, :] * (1 + 0.05 * rng.normal(size=(STEPS, nx)))
        X[:, 0] = rng.uniform(0.3, 6.0, STEPS)
        X[:, 1] = rng.uniform(-0.02, 0.02, STEPS)
        U = rng.uniform(-1e-7, 1e-7, (STEPS, nu))
        H = rng.uniform(0.05, 1.0, STEPS)
    else:
        X, U, H = rng.normal(size=(STEPS, nx)), rng.normal(size=(STEPS, nu)), rng.uniform(0.01, 1.0, STEPS)
    cf, pf, cr, pr = [], [], [], []
    for x, u, h in zip(X, U, H):
        xd, xn = (R * nx)(), (R * nx)()
        assert getattr(so, f"{lib.prefix}_dynamics")(arr(R, x), arr(R, u), xd) == 0
        assert getattr(so, f"{lib.prefix}_rk4")(arr(R, x), arr(R, u), R(h), xn) == 0
        cf.append(xd[:])
        pf.append(model.rhs(x, u))
        cr.append(xn[:])
        pr.append(np.asarray(F(x, u, h)).ravel())
    cf, pf, cr, pr = map(np.array, (cf, pf, cr, pr))
    for j in range(nx):  # per component: the BCD's states differ by orders of magnitude
        assert scaled_error(cf[:, j], pf[:, j]) <= RTOL[precision]
        assert scaled_error(cr[:, j], pr[:, j]) <= RTOL[precision]
