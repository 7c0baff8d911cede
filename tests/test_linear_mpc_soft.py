"""fishocp.LinearMPC with a soft state box that must be violated: OSQP's last iterate polished on its active set.

The measured case: a double integrator (dt = 0.1 s), horizon 20, ``Q = diag(1, 0.1)``, ``R = 0.01``,
``|u| <= 1``, soft velocity box ``|x_2| <= 0.5`` (``soft_weight = 1e4``), 200 starts drawn uniformly in
``[-3, 3] x [-1, 1]`` (seed 0), solved one after the other by one controller.  OSQP alone (the code before
the polish) certifies 62 of the 200 sparse solves and 197 of the condensed ones within its default 4000
iterations; with the polish 200 and 200.  Clarabel, solving the same QPs, agrees with the polished plans
to 4e-7 (measured outside the suite; Clarabel is not a test dependency).
"""
from __future__ import annotations

import numpy as np
import pytest

import fishocp.control.linear_mpc as linear_mpc
from fishocp import LinearMPC, Status

_DI = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}


def _mpc(formulation="sparse", **kw):
    return LinearMPC(_DI, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]),
                     formulation=formulation, **kw)


@pytest.mark.parametrize(("formulation", "least"), [("sparse", 195), ("condensed", 197)])
def test_soft_box_that_must_be_violated_is_certified_in_nearly_every_step(formulation, least):
    """Status counts over the 200 fixed-seed starts (OSQP alone: sparse 62, condensed 197)."""
    states = np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(200, 2))
    assert (np.abs(states[:, 1]) > 0.5).sum() > 80              # the box must be violated in many
    mpc = _mpc(formulation)
    steps = [mpc.step(x) for x in states]
    assert sum(s.status is Status.OPTIMAL for s in steps) >= least
    assert all(s.plan is not None for s in steps if s.status is Status.OPTIMAL)


def _kkt_residuals(mpc, x, w):
    """Primal violation of ``l <= A w <= u`` of the step's QP (bounds shifted by ``x``)."""
    Aw = mpc._Acon @ w
    lo, hi = mpc._l0 - mpc._E @ x, mpc._u0 - mpc._E @ x
    return float(np.max(np.maximum(lo - Aw, 0.0) + np.maximum(Aw - hi, 0.0)))


def test_where_the_box_can_be_met_the_plans_are_the_current_ones(monkeypatch):
    """Starts inside the box: where OSQP certifies alone the plan is bit-for-bit the one without the polish;
    where it stops short, the polished plan is optimal, meets the box and equals a tightly solved one."""
    states = np.random.default_rng(1).uniform([-3.0, -0.4], [3.0, 0.4], size=(12, 2))
    new = [_mpc().step(x) for x in states]                      # one fresh controller per start: no warm start
    monkeypatch.setattr(linear_mpc, "_POLISHED", ())            # OSQP alone, as before the polish
    old = [_mpc().step(x) for x in states]
    tight = _mpc(eps=1e-9, max_iter=50_000)
    polished = 0
    for x, a, b in zip(states, new, old):
        assert a.status is Status.OPTIMAL
        if b.status is Status.OPTIMAL:
            np.testing.assert_array_equal(a.plan.inputs, b.plan.inputs)
            continue
        polished += 1
        ref = tight.step(x)
        assert ref.status is Status.OPTIMAL
        np.testing.assert_allclose(a.plan.inputs, ref.plan.inputs, atol=1e-5)
        np.testing.assert_allclose(a.plan.states, ref.plan.states, atol=1e-5)
        assert a.plan.cost == pytest.approx(ref.plan.cost, rel=1e-6)
        assert np.max(np.abs(a.plan.states[1:, 1])) <= 0.5 + 1e-6  # the box is met: the slacks are zero
    assert 0 < polished < len(states)                           # both paths were exercised


def test_polished_plan_satisfies_the_qp_and_the_model():
    """A start 2x outside the box: the polished sparse plan obeys the dynamics and the input bound."""
    mpc = _mpc()
    x = np.array([1.0, 0.95])
    step = mpc.step(x)
    assert step.status is Status.OPTIMAL and step.iterations == mpc.max_iter    # OSQP alone stops at its limit
    A, B = np.array(_DI["A"]), np.array(_DI["B"])
    z = x.copy()
    for k in range(mpc.N):
        z = A @ z + B[:, 0] * step.plan.inputs[k, 0]
        np.testing.assert_allclose(z, step.plan.states[k + 1], atol=1e-8)
    assert np.max(np.abs(step.plan.inputs)) <= 1.0 + 1e-8
    w = np.concatenate([step.plan.inputs.ravel(), step.plan.states[1:].ravel(),
                        np.maximum(np.abs(step.plan.states[1:, 1]) - 0.5, 0.0)])
    assert _kkt_residuals(mpc, x, w) < 1e-8


def test_closed_loop_from_outside_the_box_is_certified_and_enters_it():
    """Two 40-step closed loops started beyond the box (OSQP alone: 19 and 14 steps certified; with the
    polish 38 and 40, the later OSQP solves warm-started from the polished KKT points)."""
    A, B = np.array(_DI["A"]), np.array(_DI["B"])[:, 0]
    certified = 0
    for x0 in ([2.0, -0.9], [0.5, 1.0]):
        mpc, x = _mpc(), np.array(x0)
        for k in range(40):
            step = mpc.step(x)
            certified += step.status is Status.OPTIMAL
            x = A @ x + B * step.u[0]
            if k >= 10:
                assert abs(x[1]) <= 0.5 + 1e-4                     # inside the box once it could be met
    assert certified >= 76
