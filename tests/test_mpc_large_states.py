"""States far outside a model's range: LinearMPC never returns an input outside its hard box as optimal.

OSQP's termination test is relative to the size of the QP's vectors, so for a large state its
"solved" first input can leave the input box by far more than ``eps``; OSQP also clamps bounds to
+-1e30 and, when that (or a NaN) breaks ``l <= u``, keeps its previous data -- the next solve would
answer the previous step's QP.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from fishocp import LinearMPC, ProblemError
from fishocp.core.status import Status
from fishocp.methods.qp import OSQP_INFTY, QPSolver
from fishocp.models.steering import steering_model

BOX = 0.5


@pytest.fixture(params=["sparse", "condensed"])
def mpc(request):
    return LinearMPC(steering_model(), horizon=20, Q=1.0, R=1.0, u_bounds=BOX, du_bounds=0.2,
                     formulation=request.param)


@pytest.mark.parametrize("heading", [1e3, -1e3, 50.0])
def test_a_saturated_step_is_polished_onto_the_box(mpc, heading):
    step = mpc.step(np.array([heading, 0.0, 0.0]))
    assert step.status is Status.OPTIMAL
    assert abs(step.u[0]) <= BOX * (1 + 1e-6)
    assert step.u[0] == pytest.approx(-np.sign(heading) * BOX, abs=1e-4)  # far off: the input saturates


@pytest.mark.parametrize("heading", [1e6, 1e10, 1e28])
def test_a_huge_state_is_not_optimal_outside_the_box(mpc, heading):
    try:
        step = mpc.step(np.array([heading, 0.0, 0.0]))
    except ProblemError as exc:  # the condensed QP's cost term leaves OSQP's range first
        assert "is too large for this MPC" in str(exc)
        step = None
    if step is None:
        pass
    elif step.status.has_solution:
        assert abs(step.u[0]) <= BOX * (1 + 1e-4)
    else:
        assert np.isnan(step.u).all()
    after = mpc.step(np.array([0.1, 0.0, 0.0]))  # the next step is not spoiled by the failed one
    assert after.status is Status.OPTIMAL and abs(after.u[0]) <= BOX


@pytest.mark.parametrize("heading", [1e200, 1e308])
def test_a_state_beyond_osqp_range_is_refused_by_name(mpc, heading):
    with pytest.raises(ProblemError, match=r"`x` = \[1e\+(200|308), 0.0, 0.0\] is too large for this MPC"):
        mpc.step(np.array([heading, 0.0, 0.0]))


def test_qp_updates_osqp_would_ignore_are_refused():
    qp = QPSolver(sp.eye(2, format="csc"), np.zeros(2), sp.eye(2, format="csc"), -np.ones(2), np.ones(2))
    with pytest.raises(ProblemError, match="`q` must be finite"):
        qp.update(q=np.array([np.inf, 0.0]))
    with pytest.raises(ProblemError, match="`l` must not contain NaN"):
        qp.update(l=np.array([np.nan, 0.0]))
    with pytest.raises(ProblemError, match=r"`l`\[0\] = -1e\+35 exceeds `u`\[0\] = -1e\+34 \(OSQP clamps"):
        qp.update(l=np.array([-1e35, -1.0]), u=np.array([-1e34, 1.0]))  # both beyond -1e30: l > u once clamped
    assert OSQP_INFTY == 1e30
    qp.update(q=np.array([1.0, -1.0]))
    res = qp.solve()
    np.testing.assert_allclose(res.x, [-1.0, 1.0], atol=5e-3)  # the valid update took effect (OSQP's accuracy)
