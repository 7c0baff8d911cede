"""fishocp.OCP on any CasADi model: the issue's acceptance code, CasADi's own examples as peers, closed forms.

The peers are written here with CasADi's ``Opti`` from the examples' published
formulations (race car: ``docs/examples/python/race_car.py``; Van der Pol:
``direct_multiple_shooting.py`` and ``direct_collocation.py``), at the same
discretisation; fishocp must reach the same optimum to 1e-6 relative.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import fishocp
from fishocp import OCP, ProblemError, Status
from fishocp.results.trajectory import ArcKind


def race_car_dynamics() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    return ca.Function("f", [x, u], [ca.vertcat(x[1], u - x[1])])


def test_acceptance_race_car_runs_as_written():
    """The issue's acceptance code, verbatim."""
    import casadi as ca, numpy as np, fishocp  # noqa: E401,I001
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)                       # position, speed; throttle
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], u - x[1])])        # CasADi's race_car example
    ocp = fishocp.OCP(dynamics=f, x0=[0.0, 0.0], xf=[1.0, None],      # None: free terminal state
                      u_bounds=([0.0], [1.0]), objective="min_time", intervals=100,
                      path=lambda x, u: x[1] - (1 - ca.sin(2 * ca.pi * x[0]) / 2))   # g(x, u) <= 0
    sol = ocp.solve("ipopt")
    print(sol.status, sol.ok, sol.final_time, sol.sample(np.linspace(0, sol.final_time, 5)).states)
    assert sol.status is Status.OPTIMAL and sol.ok
    states = sol.sample(np.linspace(0, sol.final_time, 5)).states
    assert states.shape == (5, 2)
    assert states[0] == pytest.approx([0.0, 0.0]) and states[-1, 0] == pytest.approx(1.0, abs=1e-9)
    res = sol.residuals()
    assert res.dynamics_defect < 1e-6 and res.path_violation <= 1e-9 and res.input_violation == 0.0


def test_acceptance_linear_mpc_runs_as_written():
    import numpy as np, fishocp  # noqa: E401,I001
    sys = fishocp.models.steering.steering_model()                     # any control.StateSpace with dt > 0
    mpc = fishocp.LinearMPC(sys, horizon=20, Q=np.eye(3), R=[[1.0]], u_bounds=(-0.5, 0.5))
    step = mpc.step(np.array([0.1, 0.0, 0.0]))
    print(step.u, step.status)
    assert step.status is Status.OPTIMAL and step.u.shape == (1,) and abs(step.u[0]) <= 0.5 + 1e-6


def _opti_race_car(N: int = 100) -> float:
    """CasADi's race_car example (Opti, RK4 one step per interval)."""
    opti = ca.Opti()
    X, U, T = opti.variable(2, N + 1), opti.variable(1, N), opti.variable()
    f = race_car_dynamics()
    dt = T / N
    for k in range(N):
        k1 = f(X[:, k], U[:, k])
        k2 = f(X[:, k] + dt / 2 * k1, U[:, k])
        k3 = f(X[:, k] + dt / 2 * k2, U[:, k])
        k4 = f(X[:, k] + dt * k3, U[:, k])
        opti.subject_to(X[:, k + 1] == X[:, k] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    opti.subject_to(X[1, :] <= 1 - ca.sin(2 * ca.pi * X[0, :]) / 2)
    opti.subject_to(opti.bounded(0, U, 1))
    opti.subject_to(X[0, 0] == 0)
    opti.subject_to(X[1, 0] == 0)
    opti.subject_to(X[0, -1] == 1)
    opti.subject_to(T >= 0)
    opti.minimize(T)
    opti.set_initial(X[1, :], 1)
    opti.set_initial(T, 1)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-10})
    return float(opti.solve().value(T))


def test_race_car_matches_casadi_example():
    """Unrefined, the grid NLP is CasADi's own transcription: the same optimum."""
    ocp = OCP(dynamics=race_car_dynamics(), x0=[0, 0], xf=[1, None], u_bounds=([0], [1]), objective="min_time",
              intervals=100, steps=1, path=lambda x, u: x[1] - (1 - ca.sin(2 * ca.pi * x[0]) / 2))
    sol = ocp.solve("ipopt", tol=1e-10, refine=False)
    assert sol.ok
    assert sol.final_time == pytest.approx(_opti_race_car(), rel=1e-6)


def _race_car_exact() -> tuple[float, float, float]:
    """Switching times and final time of the race car, from its arcs in closed form.

    Full throttle from rest (``v = 1 - e^-t``, ``p = t - v``) until the speed limit
    ``v = 1 - sin(2 pi p) / 2`` is reached; on the limit the throttle that holds it is
    ``u_b = v (1 - pi cos(2 pi p))``, admissible until it reaches 1; then full throttle
    to ``p = 1`` (``v = 1 - (1 - v_b) e^-s``).  Root finding and quadrature only.
    """
    from scipy.integrate import quad
    from scipy.optimize import brentq
    limit = lambda p: 1 - np.sin(2 * np.pi * p) / 2  # noqa: E731
    t1 = brentq(lambda t: (1 - np.exp(-t)) - limit(t - 1 + np.exp(-t)), 0.1, 0.75, xtol=1e-15)
    p_in = t1 - 1 + np.exp(-t1)
    p_out = brentq(lambda p: limit(p) * (1 - np.pi * np.cos(2 * np.pi * p)) - 1, 0.25, 0.6, xtol=1e-15)
    t2 = t1 + quad(lambda p: 1 / limit(p), p_in, p_out, epsabs=1e-14, epsrel=1e-14)[0]
    v_out = limit(p_out)
    s3 = brentq(lambda s: p_out + s - (1 - v_out) * (1 - np.exp(-s)) - 1, 0.01, 3.0, xtol=1e-15)
    return t1, t2, t2 + s3


def test_race_car_refined_on_its_speed_limit_matches_closed_form():
    """The speed limit is a boundary arc of a path constraint: switching times exact, not grid-bound."""
    ocp = OCP(dynamics=race_car_dynamics(), x0=[0, 0], xf=[1, None], u_bounds=([0], [1]), objective="min_time",
              intervals=100, path=lambda x, u: x[1] - (1 - ca.sin(2 * ca.pi * x[0]) / 2))
    sol = ocp.solve("ipopt")
    t1, t2, T = _race_car_exact()
    assert sol.status is Status.OPTIMAL and sol.stats.extras["refined"]
    assert [a.kind for a in sol.arcs] == [ArcKind.UPPER, ArcKind.BOUNDARY, ArcKind.UPPER]
    assert sol.switch_times == pytest.approx([t1, t2], abs=1e-6)
    assert sol.final_time == pytest.approx(T, abs=1e-6)
    grid = ocp.solve("ipopt", refine=False)
    assert abs(grid.final_time - T) > 1e-5      # the grid solve cuts the limit between nodes
    t = np.linspace(0, sol.final_time, 2001)
    s = sol.sample(t)
    assert np.max(s.states[:, 1] - (1 - np.sin(2 * np.pi * s.states[:, 0]) / 2)) <= 1e-9
    assert np.all((s.inputs >= -1e-12) & (s.inputs <= 1 + 1e-9))


def test_refinement_reports_unsupported_boundary_control():
    """A path constraint whose boundary control is not affine in the input: grid solution, status says so."""
    f = race_car_dynamics()
    ocp = OCP(dynamics=f, x0=[0, 0], xf=[1, None], u_bounds=([0], [1]), objective="min_time", intervals=60,
              path=lambda x, u: x[1] + 0.2 * u ** 2 - (1 - ca.sin(2 * ca.pi * x[0]) / 2))
    sol = ocp.solve("ipopt")
    if sol.stats.extras["refined"]:
        pytest.fail("a boundary control that is not affine in the input cannot be refined")
    assert sol.status is Status.FEASIBLE and "not affine in the input" in sol.message


def vdp() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("f", [x, u], [ca.vertcat((1 - x[1] ** 2) * x[0] - x[1] + u, x[0])])


def _opti_vdp(method: str, N: int = 20, M: int = 4, d: int = 3) -> float:
    """Van der Pol of CasADi's direct_multiple_shooting (RK4, M steps) / direct_collocation (Legendre, d)."""
    T = 10.0
    f = vdp()
    L = lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2  # noqa: E731
    opti = ca.Opti()
    X, U = opti.variable(2, N + 1), opti.variable(1, N)
    J = 0
    h = T / N
    if method == "ms":
        dt = h / M
        for k in range(N):
            xk, q = X[:, k], 0
            for _ in range(M):
                k1, q1 = f(xk, U[k]), L(xk, U[k])
                k2, q2 = f(xk + dt / 2 * k1, U[k]), L(xk + dt / 2 * k1, U[k])
                k3, q3 = f(xk + dt / 2 * k2, U[k]), L(xk + dt / 2 * k2, U[k])
                k4, q4 = f(xk + dt * k3, U[k]), L(xk + dt * k3, U[k])
                xk = xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                q = q + dt / 6 * (q1 + 2 * q2 + 2 * q3 + q4)
            opti.subject_to(X[:, k + 1] == xk)
            J += q
    else:
        tau = np.append(0, ca.collocation_points(d, "legendre"))
        C, D, B = np.zeros((d + 1, d + 1)), np.zeros(d + 1), np.zeros(d + 1)
        for j in range(d + 1):
            p = np.poly1d([1.0])
            for r in range(d + 1):
                if r != j:
                    p *= np.poly1d([1, -tau[r]]) / (tau[j] - tau[r])
            D[j] = p(1.0)
            dp = np.polyder(p)
            C[j] = [dp(tau[r]) for r in range(d + 1)]
            B[j] = np.polyint(p)(1.0)
        XC = [opti.variable(2, d) for _ in range(N)]
        for k in range(N):
            pts = [X[:, k]] + [XC[k][:, j] for j in range(d)]
            for j in range(1, d + 1):
                xp = sum(C[r, j] * pts[r] for r in range(d + 1))
                opti.subject_to(h * f(pts[j], U[k]) == xp)
                J += B[j] * L(pts[j], U[k]) * h
            opti.subject_to(X[:, k + 1] == sum(D[r] * pts[r] for r in range(d + 1)))
            opti.subject_to(XC[k][0, :] >= -0.25)
    opti.subject_to(X[:, 0] == ca.vertcat(0, 1))
    opti.subject_to(X[0, 1:] >= -0.25)
    opti.subject_to(opti.bounded(-1, U, 1))
    opti.minimize(J)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-10})
    return float(opti.solve().value(J))


@pytest.mark.parametrize("method", ["ms", "collocation"])
def test_van_der_pol_matches_casadi_examples(method):
    ocp = OCP(dynamics=vdp(), x0=[0, 1], x_bounds=([-0.25, -np.inf], [np.inf, np.inf]), u_bounds=(-1, 1),
              lagrange=lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2, final_time=10.0, intervals=20,
              method="multiple_shooting" if method == "ms" else "collocation", steps=4, degree=3,
              scheme="legendre")
    sol = ocp.solve("ipopt", tol=1e-10)
    assert sol.ok, sol.message
    assert sol.objective == pytest.approx(_opti_vdp(method), rel=1e-6)


@pytest.mark.parametrize("solver", ["fatrop", "sqpmethod"])
def test_other_backends_reach_the_same_optimum(solver):
    base = OCP(dynamics=vdp(), x0=[0, 1], x_bounds=([-0.25, -np.inf], [np.inf, np.inf]), u_bounds=(-1, 1),
               lagrange=lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2, final_time=10.0, intervals=20, steps=4)
    ref = base.solve("ipopt", tol=1e-10)
    other = base.solve(solver, tol=1e-9)
    assert other.ok, other.message
    assert other.objective == pytest.approx(ref.objective, rel=1e-6)


def test_collocation_radau_and_cvodes_agree_with_fine_rk4():
    kw = dict(dynamics=vdp(), x0=[0, 1], u_bounds=(-1, 1), lagrange=lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2,
              final_time=10.0, intervals=40)
    fine = OCP(**kw, steps=20).solve("ipopt")
    radau = OCP(**kw, method="collocation", scheme="radau", degree=4).solve("ipopt")
    cvodes = OCP(**kw, integrator="cvodes").solve("ipopt")
    for s in (fine, radau, cvodes):
        assert s.ok, s.message
    assert radau.objective == pytest.approx(fine.objective, rel=1e-5)
    assert cvodes.objective == pytest.approx(fine.objective, rel=1e-6)
    t = np.linspace(0, 10, 7)
    np.testing.assert_allclose(radau.sample(t).states, fine.sample(t).states, atol=1e-3)


def double_integrator() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("f", [x, u], [ca.vertcat(x[1], u)])


def test_double_integrator_switch_is_exact_after_refinement():
    """Rest to rest over d with |u| <= a: bang-bang, T = 2 sqrt(d / a), switch at T / 2."""
    d, a = 2.0, 0.5
    ocp = OCP(dynamics=double_integrator(), x0=[0, 0], xf=[d, 0], u_bounds=(-a, a), objective="min_time",
              intervals=31)                                   # odd: the switch is not on a node
    sol = ocp.solve("ipopt", tol=1e-10)
    T = 2 * math.sqrt(d / a)
    assert sol.ok and sol.stats.extras["refined"]
    assert sol.final_time == pytest.approx(T, abs=1e-6)
    np.testing.assert_allclose(sol.switch_times, [T / 2], atol=1e-6)
    grid = ocp.solve("ipopt", refine=False)
    assert abs(grid.final_time - T) > 1e-4               # the grid solution is grid-bound


def car_with_drag_closed_form(m=500.0, c=2.0, d=1000.0, F=2500.0) -> tuple[float, float]:
    """Rest to rest with ``v' = (u - c v^2) / m``, ``|u| <= F``: full thrust, then full brake.

    ``v = V tanh(t / tau)`` while accelerating, ``v = V tan(atan(v1 / V) - s / tau)`` while
    braking, ``V = sqrt(F / c)``, ``tau = m / sqrt(F c)``; the distance is
    ``V tau (ln cosh a + ln(1 + tanh^2 a) / 2)`` with ``a = t1 / tau``.
    """
    from scipy.optimize import brentq

    V, tau = math.sqrt(F / c), m / math.sqrt(F * c)
    a = brentq(lambda a: V * tau * (math.log(math.cosh(a)) + 0.5 * math.log1p(math.tanh(a) ** 2)) - d, 1e-9, 50)
    t1 = a * tau
    return t1, t1 + tau * math.atan(math.tanh(a))


def test_car_with_drag_matches_closed_form():
    """rockit's car example (m = 500, c = 2, d = 1000, F_max = 2500): switching time to 1e-6 s after refinement."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    f = ca.Function("car", [x, u], [ca.vertcat(x[1], (u - 2 * x[1] ** 2) / 500)])
    ocp = OCP(dynamics=f, x0=[0, 0], xf=[1000, 0], x_bounds=([-np.inf, 0], [np.inf, np.inf]),
              u_bounds=(-2500, 2500), objective="min_time", time_guess=30.0, intervals=20, steps=8)
    sol = ocp.solve("ipopt", tol=1e-12)
    t1, T = car_with_drag_closed_form()
    assert sol.ok, sol.message
    assert sol.final_time == pytest.approx(T, abs=1e-6)
    np.testing.assert_allclose(sol.switch_times, [t1], atol=1e-6)


def test_tracking_with_reference_and_input_rate():
    """Track r(t) = sin(t) in position with a double integrator: the error is small, rate penalty respected."""
    ocp = OCP(dynamics=double_integrator(), x0=[0, 1], u_bounds=(-3, 3), Q=np.diag([100.0, 0.0]), R=1e-3,
              reference=lambda t: [ca.sin(t), ca.cos(t)], input_rate_weight=1e-3, final_time=6.0, intervals=60)
    sol = ocp.solve("ipopt")
    assert sol.ok
    t = np.linspace(0, 6, 61)
    assert np.max(np.abs(sol.sample(t).states[:, 0] - np.sin(t))) < 2e-2


def test_discrete_dynamics_and_parameters():
    """A discrete step with a parameter: x+ = a x + u, minimise the input energy to reach 1 in 10 steps."""
    x, u, p = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("p")
    F = ca.Function("F", [x, u, p], [p * x + u])
    ocp = OCP(dynamics=F, discrete=True, dt=0.1, x0=[0.0], xf=[1.0], parameters=[0.9], intervals=10,
              R=1.0, u_bounds=(-10, 10))
    sol = ocp.solve("ipopt")
    assert sol.ok and sol.final_time == pytest.approx(1.0)
    # closed form: u_k proportional to a^(N-1-k)
    a, N = 0.9, 10
    g = a ** (N - 1 - np.arange(N))
    np.testing.assert_allclose(sol.u[:N, 0], g / (g @ g), rtol=1e-6)
    assert sol.residuals().dynamics_defect < 1e-9


def test_free_parameter_is_optimised():
    """A free parameter (the thrust scale of a double integrator) within bounds: min-time picks the largest."""
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("p")
    F = ca.Function("F", [x, u, p], [ca.vertcat(x[1], p * u)])
    ocp = OCP(dynamics=F, x0=[0, 0], xf=[1, 0], u_bounds=(-1, 1), p_bounds=([0.5], [2.0]), parameters=[1.0],
              objective="min_time", intervals=40)
    sol = ocp.solve("ipopt")
    assert sol.parameters == pytest.approx([2.0], abs=1e-6)
    assert "refinement does not apply" in sol.message


def test_warm_start_from_a_previous_solution_takes_fewer_iterations():
    ocp = OCP(dynamics=vdp(), x0=[0, 1], u_bounds=(-1, 1), lagrange=lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2,
              final_time=10.0, intervals=40)
    cold = ocp.solve("ipopt")
    warm = ocp.solve("ipopt", warm_start=cold)
    assert warm.ok and warm.stats.iterations < cold.stats.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-8)
    guessed = ocp.replace(guess=cold).solve("ipopt")
    assert guessed.stats.iterations <= cold.stats.iterations


def test_infeasible_ocp_is_reported_without_arrays():
    """Reach 10 m in a fixed 1 s with |u| <= 1: impossible."""
    ocp = OCP(dynamics=double_integrator(), x0=[0, 0], xf=[10, 0], u_bounds=(-1, 1), R=1.0, final_time=1.0,
              intervals=20)
    sol = ocp.solve("ipopt")
    assert sol.status is Status.INFEASIBLE and not sol.ok
    assert sol.t is None and sol.x is None and sol.final_time is None
    with pytest.raises(fishocp.NoSolution):
        sol.sample([0.0])


@pytest.mark.parametrize("kwargs, field", [
    (dict(x0=[0.0, 0.0, 0.0]), "x0"),                                   # mismatched dimensions
    (dict(xf=[1.0]), "xf"),
    (dict(u_bounds=([0.0, 0.0], [1.0, 1.0])), "u_bounds"),
    (dict(dynamics=lambda x, u: [math.sin(x[0]), u]), "dynamics"),     # not CasADi: math on symbols
    (dict(dynamics=42), "dynamics"),
    (dict(u_bounds=([-np.inf], [1.0])), "u_bounds"),                    # min time needs a finite input box
    (dict(xf=[5.0, 0.0], x_bounds=([-1.0, -1.0], [2.0, 1.0])), "xf"),   # terminal state outside the bounds
    (dict(intervals=0), "intervals"),
    (dict(objective="fastest"), "objective"),
    (dict(path=lambda x, u: math.sin(x[0])), "path"),
])
def test_bad_input_names_the_field(kwargs, field):
    base = dict(dynamics=double_integrator(), x0=[0.0, 0.0], xf=[1.0, 0.0], u_bounds=([-1.0], [1.0]),
                objective="min_time")
    with pytest.raises(ProblemError, match=field):
        OCP(**(base | kwargs))


def test_missing_model_module_or_attribute_is_a_config_error():
    base = dict(x0=[0.0, 0.0], xf=[1.0, 0.0], u_bounds=([-1.0], [1.0]), objective="min_time")
    with pytest.raises(fishocp.ConfigError, match="no_such_module_xyz"):
        OCP(dynamics="no_such_module_xyz.cars:cart", **base)
    with pytest.raises(fishocp.ConfigError, match="no_such_attribute"):
        OCP(dynamics="math:no_such_attribute", **base)


def test_solve_options_are_validated():
    ocp = OCP(dynamics=double_integrator(), x0=[0, 0], xf=[1, 0], u_bounds=(-1, 1), objective="min_time")
    for bad in (dict(tol=math.inf), dict(tol=0.0), dict(time_limit=-1.0), dict(intervals=0)):
        with pytest.raises(ProblemError):
            ocp.solve("ipopt", **bad)
    with pytest.raises(fishocp.ConfigError):
        ocp.solve("ipopt", not_an_option=1)
    with pytest.raises(fishocp.ConfigError, match="fatrop"):
        ocp.replace(input_rate_weight=1.0).solve("fatrop")


def test_time_limit_is_a_status():
    ocp = OCP(dynamics=vdp(), x0=[0, 1], u_bounds=(-1, 1), lagrange=lambda x, u: x[0] ** 2 + x[1] ** 2 + u ** 2,
              final_time=10.0, intervals=200, steps=4)
    sol = ocp.solve("ipopt", time_limit=1e-4)
    assert sol.status is Status.TIME_LIMIT and sol.x is None


def test_a_model_subclass_with_its_own_ocp_is_solvable():
    """A user's Model and a problem class with its own ocp() find the numerical backends (no internal imports)."""
    from fishocp.models import Model

    class Cart(Model):
        state_names = ("p", "v")
        input_names = ("F",)

        def _rhs(self, x, u):
            return ca.vertcat(x[1], u[0] - 0.1 * x[1])

    sol = OCP(dynamics=Cart(), x0=[0, 0], xf=[1, 0], u_bounds=(-1, 1), objective="min_time").solve()
    assert sol.ok and sol.solver == "ipopt" and sol.state_names == ("p", "v")
    assert sol.sample([0.5]).p.shape == (1,)


def test_own_model_guide_code_runs():
    """The first Python block of the "Your own model" guide page (the acceptance code) runs as written."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "own_model.md").read_text()
    code = text.split("```python", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    exec(compile(code, "docs/guide/own_model.md", "exec"), namespace)
    assert namespace["sol"].ok and namespace["step"].status is Status.OPTIMAL
    assert namespace["sol"].final_time == pytest.approx(1.9046, abs=1e-4)
