"""rockit's hello_world and car examples, expressed in fishocp.OCP: same optimum at the same discretisation.

rockit (``pip install 'fishocp[test]'`` installs rockit-meco) is the peer; its examples are
rebuilt here from their published formulation (``rockit/examples/hello_world.py``,
``car_example.py``), not copied.  IPOPT's default bound relaxation (1e-8) in rockit
moves its optimum by ~1e-8 relative; the bar is 1e-6.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import fishocp

rockit = pytest.importorskip("rockit")

IPOPT = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}}


def test_hello_world_matches_rockit():
    ocp = rockit.Ocp(t0=0, T=10)
    x1, x2, u = ocp.state(), ocp.state(), ocp.control()
    ocp.set_der(x1, (1 - x2**2) * x1 - x2 + u)
    ocp.set_der(x2, x1)
    ocp.add_objective(ocp.integral(x1**2 + x2**2 + u**2))
    ocp.add_objective(ocp.at_tf(x1**2))
    ocp.subject_to(x1 >= -0.25)
    ocp.subject_to(-1 <= (u <= 1))
    ocp.subject_to(ocp.at_t0(x1) == 0)
    ocp.subject_to(ocp.at_t0(x2) == 1)
    ocp.solver("ipopt", IPOPT)
    ocp.method(rockit.MultipleShooting(N=10, intg="rk"))
    peer = ocp.solve()
    _, x1_peer = peer.sample(x1, grid="control")

    x, v = ca.SX.sym("x", 2), ca.SX.sym("u")
    f = ca.Function("vdp", [x, v], [ca.vertcat((1 - x[1] ** 2) * x[0] - x[1] + v, x[0])])
    mine = fishocp.OCP(dynamics=f, x0=[0, 1], x_bounds=([-0.25, -np.inf], [np.inf, np.inf]), u_bounds=(-1, 1),
                       lagrange=lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2, mayer=lambda x: x[0] ** 2,
                       final_time=10.0, intervals=10, steps=1).solve("ipopt", tol=1e-10)
    assert mine.ok
    assert mine.objective == pytest.approx(float(peer.value(ocp._objective)), rel=1e-6)
    np.testing.assert_allclose(mine.x[:, 0], x1_peer, atol=1e-6)


def test_car_matches_rockit_and_refinement_removes_the_grid_error():
    m, c, d, F = 500.0, 2.0, 1000.0, 2500.0
    ocp = rockit.Ocp(T=rockit.FreeTime(1.0))
    p, v, u = ocp.state(), ocp.state(), ocp.control()
    ocp.set_der(p, v)
    ocp.set_der(v, 1 / m * (u - c * v**2))
    ocp.add_objective(ocp.T)
    ocp.subject_to(-F <= (u <= F))
    ocp.subject_to(v >= 0)
    ocp.subject_to(ocp.at_t0(p) == 0)
    ocp.subject_to(ocp.at_t0(v) == 0)
    ocp.subject_to(ocp.at_tf(p) == d)
    ocp.subject_to(ocp.at_tf(v) == 0)
    ocp.solver("ipopt", IPOPT)
    ocp.method(rockit.MultipleShooting(N=20, M=1, intg="rk"))
    T_peer = float(ocp.solve().value(ocp.T))

    x, w = ca.SX.sym("x", 2), ca.SX.sym("u")
    f = ca.Function("car", [x, w], [ca.vertcat(x[1], (w - c * x[1] ** 2) / m)])
    car = fishocp.OCP(dynamics=f, x0=[0, 0], xf=[d, 0], x_bounds=([-np.inf, 0], [np.inf, np.inf]),
                      u_bounds=(-F, F), objective="min_time", time_guess=1.0, intervals=20, steps=1)
    grid = car.solve("ipopt", tol=1e-10, refine=False)
    assert grid.ok and grid.final_time == pytest.approx(T_peer, rel=1e-6)
    from test_ocp import car_with_drag_closed_form

    _, T_exact = car_with_drag_closed_form(m, c, d, F)
    refined = car.replace(steps=8).solve("ipopt", tol=1e-12)
    assert refined.ok
    assert abs(refined.final_time - T_exact) < 1e-6 < abs(T_peer - T_exact)   # rockit's answer is grid-bound
