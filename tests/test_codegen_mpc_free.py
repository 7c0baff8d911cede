"""``<prefix>_solve_free``: the generated MPC without a previous input, against Python's ``u_prev=None``.

Python's :meth:`fishocp.LinearMPC.step` (and the event-triggered MPC built on it) leaves the
rate bound of ``u_0`` free when there is no previous input; the generated C offers the same
solve as ``<prefix>_solve_free`` on the same warm-started workspace.  The closed loops
restart every few samples (a start-up: no previous input, a new heading error) and compare
every plan with Python's at the tolerance of the C-vs-Python tests of
``tests/test_codegen_mpc_models.py``.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
import scipy.sparse as sp
from codegen_support import arr, compile_library, real

from fishocp.control.linear_mpc import LinearMPC
from fishocp.control.mpc import EventTriggeredMPC
from fishocp.control.mpc.problem import augmented_model
from fishocp.core.errors import ProblemError
from fishocp.io.codegen import generate
from fishocp.io.codegen.mpc import affine_qp
from fishocp.methods.qp import solve_qp

RATE_MAX = 0.2      # rad per sample
STEPS = 600
RESTART = 30        # samples between start-ups


def _exact(qp, p, free):
    q, lo, hi = qp.vectors_free(p) if free else qp.vectors(p)
    res = solve_qp(qp.P, q, qp.A, lo, hi, eps_abs=1e-10, eps_rel=1e-10, max_iter=200000)
    return qp.Ow @ res.x + qp.Op @ p


def test_free_rows_are_the_rate_rows_of_u0():
    """The rows opened without ``u_prev`` are the ``nu`` rate rows of ``u_0``, as in ``LinearMPC.step``."""
    et = affine_qp(EventTriggeredMPC(rate_max=RATE_MAX))
    N = EventTriggeredMPC().horizon
    assert et.rows_free_without_u_prev() == (N,)                        # servo rows T first, then D T
    assert affine_qp(EventTriggeredMPC()).rows_free_without_u_prev() == ()
    for formulation in ("sparse", "condensed"):
        mpc = LinearMPC(_TWO_INPUTS, 8, Q=np.eye(2), R=np.eye(2), u_bounds=1.0, du_bounds=0.1,
                        formulation=formulation)
        start, n = mpc._rate_first
        assert affine_qp(mpc).rows_free_without_u_prev() == tuple(range(start, start + n))
    lib = generate(EventTriggeredMPC(), prefix="norate")
    assert "#define NORATE_N_FREE_ROWS 0" in lib.files["norate.h"]
    assert lib.info["free_rows"] == []


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_free_qp_is_the_python_step_without_u_prev(formulation):
    """``AffineQP.vectors_free`` solved tightly gives the plan of ``step(..., u_prev=None)`` (no compiler)."""
    mpc = LinearMPC(_TWO_INPUTS, 8, Q=np.eye(2), R=0.1 * np.eye(2), u_bounds=1.0, du_bounds=0.1,
                    formulation=formulation, eps=1e-9, max_iter=100000)
    qp = affine_qp(mpc)
    rng = np.random.default_rng(3)
    moved = 0
    for _ in range(10):
        x, u_prev = rng.normal(size=2) * 3.0, rng.normal(size=2)
        step = mpc.step(x, u_prev=None)
        p = np.r_[x, u_prev, np.zeros(2), np.zeros(2)]
        assert np.abs(_exact(qp, p, True) - step.plan.inputs.ravel()).max() < 1e-6
        moved += np.abs(step.plan.inputs[0] - u_prev).max() > 0.1 + 1e-6   # u_prev would have bound u_0
    assert moved >= 5


@pytest.fixture(scope="module")
def rate_problem():
    return EventTriggeredMPC(rate_max=RATE_MAX)   # Table 4.1's MPC with |u_k - u_{k-1}| <= rate_max


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_event_triggered_mpc_solve_free_matches_python_without_u_prev(rate_problem, precision, tmp_path):
    """Closed loop of Eq. 4.6 with a start-up every 30 samples: ``mpc_solve_free`` vs ``solve(x, None)``."""
    lib, so = compile_library(rate_problem, tmp_path, precision)
    R = real(precision)
    ctrl = rate_problem.compile()
    qp = affine_qp(rate_problem)
    Aa, Ba = augmented_model(rate_problem.model)
    so.mpc_init()
    rng = np.random.default_rng(1)
    x, u_prev, N, eps = np.zeros(4), 0.0, rate_problem.horizon, rate_problem.eps
    d_cpy, d_free, d_c, d_py, free_jumps = [], [], [], [], 0
    for k in range(STEPS):
        free = k % RESTART == 0
        if free:
            x[:3] += rng.normal(size=3)
        status, plan = ctrl.solve(x, None if free else u_prev)
        out, it = (R * N)(), ctypes.c_int()
        # the u_prev entry of p is garbage at a start-up: solve_free must not read it
        p = np.r_[x, 1e3 if free else u_prev]
        st = (so.mpc_solve_free if free else so.mpc_solve)(arr(R, p), out, ctypes.byref(it))
        assert status.has_solution and st == 1, (k, status, st, it.value)
        c_plan = np.array(out[:])
        d_cpy.append(np.abs(c_plan - plan.inputs).max())
        if free:
            d_free.append(d_cpy[-1])
            star = _exact(qp, p, True)
            d_c.append(np.abs(c_plan - star).max())
            d_py.append(np.abs(plan.inputs - star).max())
            free_jumps += bool(abs(plan.inputs[0] - u_prev) > RATE_MAX + 1e-3)   # the bound really is open
        u_prev = float(plan.inputs[0])
        x = Aa @ x + Ba[:, 0] * u_prev + np.r_[rng.normal(size=3) * 0.05, 0.0]
    print(f"solve_free {precision}: |C - Python| at start-ups <= {max(d_free) / eps:.3g} eps, all steps "
          f"{max(d_cpy) / eps:.3g} eps; to the optimum C {max(d_c) / eps:.3g} eps, Python {max(d_py) / eps:.3g} eps; "
          f"{free_jumps} of {len(d_free)} start-ups move u_0 by more than rate_max")
    assert free_jumps >= 5
    assert max(d_cpy) <= 50 * eps                        # the tolerance of the solve tests
    assert max(d_c) <= 1.5 * max(d_py) + 10 * eps        # C is as close to the optimum as Python's OSQP


_TWO_INPUTS = {"A": [[1.0, 0.1], [0.0, 0.9]], "B": [[0.1, 0.0], [0.05, 0.1]], "C": [[1.0, 0.0]], "dt": 0.1}


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_linear_mpc_solve_free_matches_step_without_u_prev(formulation, tmp_path):
    """Two inputs (two free rows), reference tracking, a start-up every 30 steps: C equals Python in float64."""
    def make():
        return LinearMPC(_TWO_INPUTS, 10, Q=np.diag([10.0, 1.0]), R=0.1 * np.eye(2), u_bounds=1.0, du_bounds=0.1,
                         formulation=formulation, eps=1e-5)

    mpc = make()
    lib, so = compile_library(mpc, tmp_path, "float64", prefix="lmpc")
    assert lib.info["free_rows"] == list(affine_qp(mpc).rows_free_without_u_prev())
    assert len(lib.info["free_rows"]) == 2
    R = real("float64")
    A, B = np.array(_TWO_INPUTS["A"]), np.array(_TWO_INPUTS["B"])
    so.lmpc_init()
    rng = np.random.default_rng(5)
    x, u_prev, nout = np.zeros(2), np.zeros(2), 20
    d_cpy, d_free = [], []
    for k in range(STEPS // 2):
        free = k % RESTART == 0
        if free:
            r = np.array([rng.uniform(-2.0, 2.0), 0.0])
        step = mpc.step(x, r, u_prev=None if free else u_prev)
        p = np.r_[x, np.full(2, -7.0) if free else u_prev, r, 0.0, 0.0]
        out, it = (R * nout)(), ctypes.c_int()
        st = (so.lmpc_solve_free if free else so.lmpc_solve)(arr(R, p), out, ctypes.byref(it))
        assert step.status.has_solution and st == 1, (k, step.status, st, it.value)
        d_cpy.append(np.abs(np.array(out[:]) - step.plan.inputs.ravel()).max())
        if free:
            d_free.append(d_cpy[-1])
        u_prev = step.plan.inputs[0].copy()
        x = A @ x + B @ u_prev
    print(f"LinearMPC {formulation} solve_free: |C - Python| at start-ups max {max(d_free):.3g}, "
          f"all steps max {max(d_cpy):.3g} (median {np.median(d_cpy):.3g})")
    assert np.median(d_cpy) <= 1e-8                      # the same OSQP iterations: equal up to rounding
    assert max(d_cpy) <= 50 * mpc.eps


def test_solve_free_without_rate_bound_is_solve(tmp_path):
    """No rate bound: no free rows, and ``solve_free`` is ``solve`` bit for bit (two copies, same sequence)."""
    prob = EventTriggeredMPC()
    _, so_a = compile_library(prob, tmp_path / "a", "float64")
    _, so_b = compile_library(prob, tmp_path / "b", "float64")    # its own static workspace (another .so)
    R, N = real("float64"), prob.horizon
    so_a.mpc_init()
    so_b.mpc_init()
    rng = np.random.default_rng(2)
    for _ in range(50):
        p = rng.normal(size=5) * np.array([1.5, 3.0, 1.5, 0.3, 0.2])
        a, b = (R * N)(), (R * N)()
        assert so_a.mpc_solve(arr(R, p), a, None) == 1
        assert so_b.mpc_solve_free(arr(R, p), b, None) == 1
        assert list(a) == list(b)


def _tracking_qp(**kw):
    """min sum (u_k - r)^2 + 0.1 u_k^2, |u_k| <= 1, |u_k - u_{k-1}| <= 0.3 (p = [u_prev, r])."""
    from fishocp.io.codegen.mpc import AffineQP

    N = 6
    D = np.eye(N) - np.eye(N, k=-1)
    G = np.zeros((2 * N, 2))
    G[N, 0] = 1.0                                         # rate row 0: u_0 - u_prev
    Gq = np.zeros((N, 2))
    Gq[:, 1] = -2.0
    return AffineQP(P=sp.csc_matrix(2.2 * np.eye(N)), A=sp.csc_matrix(np.vstack([np.eye(N), D])), q0=np.zeros(N),
                    l0=np.r_[-np.ones(N), -0.3 * np.ones(N)], u0=np.r_[np.ones(N), 0.3 * np.ones(N)], Gq=Gq, Gl=G,
                    Gu=G.copy(), Ow=np.eye(N), Op=np.zeros((N, 2)), params=(("u_prev", 1), ("r", 1)),
                    outputs=tuple(f"u{k}" for k in range(N)), settings={"eps_abs": 1e-6, "eps_rel": 1e-6},
                    description="reference tracking", **kw)


def test_affine_qp_free_rows_explicit_and_checked():
    assert _tracking_qp().rows_free_without_u_prev() == (6,)
    assert _tracking_qp(free_rows=(7, 6)).rows_free_without_u_prev() == (6, 7)
    for bad in ((12,), (-1,), (6, 6), (1.5,)):
        with pytest.raises(ProblemError, match="free_rows"):
            _tracking_qp(free_rows=bad)


def test_affine_qp_solve_free_against_the_exact_optimum(tmp_path):
    """A hand-written AffineQP: ``track_solve_free`` solves the QP with the rate row of u_0 open."""
    qp = _tracking_qp()
    _, so = compile_library(qp, tmp_path, "float64", prefix="track")
    R = real("float64")
    so.track_init()
    rng = np.random.default_rng(8)
    errs, opened = [], 0
    for _ in range(100):
        p = np.array([rng.uniform(-1, 1), rng.uniform(-2, 2)])
        out = (R * 6)()
        assert so.track_solve_free(arr(R, p), out, None) == 1
        errs.append(np.abs(np.array(out[:]) - _exact(qp, p, True)).max())
        opened += abs(out[0] - p[0]) > 0.3 + 1e-4
    assert opened > 20 and max(errs) <= 1e-4           # the bound of test_qp_with_reference_in_the_linear_term
