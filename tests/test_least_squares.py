"""fishocp.LeastSquares: against scipy's lsq_linear, the closed-form KKT solution and lstsq; its certificate;
hostile input; infeasibility; problem files and the CLI on problems/least_squares_bcd_drag.toml."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear
from typer.testing import CliRunner

import fishocp
from fishocp.cli.app import app
from fishocp.core.errors import ConfigError, NoSolution, ProblemError, SolveFailed
from fishocp.core.status import Status
from fishocp.methods.least_squares import LSQ_LINEAR_STATUS, certified, qp_form
from fishocp.methods.least_squares_kkt import kkt_residuals

ROOT = Path(__file__).resolve().parents[1]
DRAG = ROOT / "problems/least_squares_bcd_drag.toml"
SOLVERS = ("osqp", "lsq_linear")
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _random_problem(seed: int, *, m: int, n: int, bounded: bool = True, weighted: bool = True,
                    ridge: bool = False) -> fishocp.LeastSquares:
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n))
    b = rng.normal(size=m) * 3.0
    kwargs = {}
    if weighted:
        kwargs["weights"] = rng.uniform(0.2, 2.0, m)
    if ridge:
        kwargs.update(R=rng.normal(size=(n, n)), rho=float(rng.uniform(0.01, 1.0)))
    if bounded:
        lower = rng.uniform(-1.0, 0.0, n)
        kwargs.update(lower=np.where(rng.random(n) < 0.2, -np.inf, lower),
                      upper=np.where(rng.random(n) < 0.2, np.inf, lower + rng.uniform(0.1, 1.5, n)))
    return fishocp.LeastSquares(A=A, b=b, **kwargs)


def _objective(problem: fishocp.LeastSquares, x: np.ndarray) -> float:
    r = problem.weights * (problem.A @ x - problem.b)
    out = 0.5 * r @ r
    if problem.rho:
        rx = problem.regularizer @ x
        out += 0.5 * problem.rho * rx @ rx
    return float(out)


# --------------------------------------------------------------------------- peers and closed forms
@FAST
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(3, 9), n=st.integers(1, 4), ridge=st.booleans())
def test_bounded_problems_agree_with_scipy_lsq_linear(seed: int, m: int, n: int, ridge: bool) -> None:
    """Bounds only: both backends reach scipy's lsq_linear (bvls, on the stacked system) and certify it."""
    problem = _random_problem(seed, m=max(m, n), n=n, ridge=ridge)
    A, b = problem.stacked()
    ref = lsq_linear(A, b, bounds=(problem.lower, problem.upper), method="bvls", tol=1e-14)
    scale = 1.0 + _objective(problem, ref.x)
    for solver in SOLVERS:
        sol = problem.solve(solver)
        assert sol.status is Status.OPTIMAL, (solver, sol.message)
        assert abs(sol.objective - _objective(problem, ref.x)) <= 1e-7 * scale
        np.testing.assert_allclose(sol.x, ref.x, atol=1e-5 * (1 + np.max(np.abs(ref.x))))
        assert sol.objective == pytest.approx(_objective(problem, sol.x), rel=1e-12, abs=1e-300)


@FAST
@given(seed=st.integers(0, 2**32 - 1), col=st.lists(st.integers(-4, 4), min_size=3, max_size=3),
       data=st.integers(-6, 3))
def test_badly_scaled_columns_and_data_are_solved_as_accurately(seed: int, col: list[int], data: int) -> None:
    """Columns of A over 8 decades and b of any size (a drag coefficient beside a force offset): the osqp
    backend, in scaled unknowns, still reaches lsq_linear's optimum and is certified."""
    rng = np.random.default_rng(seed)
    scale = 10.0 ** np.array(col, float)                 # unknown j is of size 1 / scale_j
    A = rng.normal(size=(10, 3)) * scale
    size = 10.0 ** data
    b = (A @ (rng.uniform(-2, 2, 3) / scale) + 0.3 * rng.normal(size=10)) * size
    x_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    boxed = rng.random(3) < 0.5
    bound = np.where(boxed, 0.7 * np.abs(x_ls), np.inf)  # binding where boxed
    problem = fishocp.LeastSquares(A=A, b=b, lower=-bound, upper=bound)
    ref = problem.solve("lsq_linear")
    sol = problem.solve("osqp")
    assert ref.status is Status.OPTIMAL and sol.status is Status.OPTIMAL, (ref.message, sol.message)
    assert abs(sol.objective - ref.objective) <= 1e-8 * ref.objective + 1e-12 * size ** 2
    np.testing.assert_allclose(sol.x * scale / size, ref.x * scale / size, atol=1e-5)


@FAST
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(4, 9), n=st.integers(2, 5), p=st.integers(1, 2))
def test_equality_constraints_match_the_kkt_system(seed: int, m: int, n: int, p: int) -> None:
    """``C x = d`` without bounds: x and y solve [[A'W^2A + rho R'R, C'], [C, 0]] [x; y] = [A'W^2 b; d]."""
    rng = np.random.default_rng(seed)
    A, b, w = rng.normal(size=(m, n)), rng.normal(size=m), rng.uniform(0.5, 2.0, m)
    C, d = rng.normal(size=(p, n)), rng.normal(size=p)
    rho = float(rng.uniform(0.0, 0.5))
    problem = fishocp.LeastSquares(A=A, b=b, weights=w, rho=rho, C=C, constraint_lower=d, constraint_upper=d)
    H = A.T @ (w[:, None] ** 2 * A) + rho * np.eye(n)
    kkt = np.block([[H, C.T], [C, np.zeros((p, p))]])
    exact = np.linalg.solve(kkt, np.concatenate([A.T @ (w ** 2 * b), d]))
    sol = problem.solve("osqp")
    assert sol.status is Status.OPTIMAL, sol.message
    np.testing.assert_allclose(sol.x, exact[:n], atol=1e-6 * (1 + np.max(np.abs(exact[:n]))))
    z, y = sol.multipliers
    np.testing.assert_allclose(y, exact[n:], atol=1e-4 * (1 + np.max(np.abs(exact[n:]))))
    assert np.all(z == 0) and sol.active_constraints.tolist() == [2] * p


@FAST
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 9), n=st.integers(1, 4), sparse=st.booleans())
def test_inactive_bounds_give_the_lstsq_solution(seed: int, m: int, n: int, sparse: bool) -> None:
    """Bounds far from the unconstrained minimiser change nothing: the answer is np.linalg.lstsq's."""
    rng = np.random.default_rng(seed)
    m = max(m, n)
    A, b = rng.normal(size=(m, n)), rng.normal(size=m)
    x_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    wide = np.max(np.abs(x_ls)) + 1.0
    problem = fishocp.LeastSquares(A=sp.csr_matrix(A) if sparse else A, b=b, lower=-wide, upper=wide)
    for solver in SOLVERS:
        sol = problem.solve(solver)
        assert sol.status is Status.OPTIMAL, (solver, sol.message)
        np.testing.assert_allclose(sol.x, x_ls, atol=1e-6 * wide)
        assert not sol.active_bounds.any()
        assert abs(sol.residual_norm - np.linalg.norm(A @ x_ls - b)) <= 1e-6 * (1 + np.linalg.norm(b))


# --------------------------------------------------------------------------- the certificate
@FAST
@given(seed=st.integers(0, 2**32 - 1), step=st.floats(1e-3, 1.0), sign=st.sampled_from([-1.0, 1.0]))
def test_a_wrong_answer_is_not_certified(seed: int, step: float, sign: float) -> None:
    """Move the optimum along a random direction: the KKT check fails and the status is not optimal."""
    problem = _random_problem(seed, m=8, n=3, ridge=True)
    good = problem.solve("lsq_linear").raise_for_status()
    direction = np.random.default_rng(seed + 1).normal(size=3)
    wrong = good.x + sign * step * (1 + np.max(np.abs(good.x))) * direction / np.linalg.norm(direction)
    res, _, _ = kkt_residuals(problem, wrong, None, 1e-6)
    assert not res.holds
    sol = certified(problem, "test", "claimed optimal", Status.OPTIMAL, wrong, None, kkt_tol=1e-6, started=0.0,
                    iterations=1, message="a backend claims this")
    assert sol.status is Status.NOT_CERTIFIED and not sol.ok
    assert sol.kkt.worst[0] in sol.message and "> kkt_tol" in sol.message


def test_a_loose_osqp_solve_is_caught_by_the_certificate() -> None:
    """OSQP stopped at eps = 1e-1 without polish says 'solved'; fishocp's KKT check says otherwise."""
    problem = _random_problem(3, m=30, n=8, ridge=False)
    loose = problem.solve("osqp", eps_abs=1e-1, eps_rel=1e-1, polish=False)
    assert loose.stats.backend_status == "OSQP_SOLVED"
    assert loose.status is Status.NOT_CERTIFIED and "residual" in loose.message
    with pytest.raises(SolveFailed):
        loose.raise_for_status()
    assert problem.solve("osqp").status is Status.OPTIMAL


def test_status_table_and_active_set_on_a_small_example() -> None:
    assert LSQ_LINEAR_STATUS["0"] is Status.ITERATION_LIMIT and LSQ_LINEAR_STATUS["1"] is Status.OPTIMAL
    problem = fishocp.LeastSquares(A=[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], b=[1.0, 2.0, 4.0], upper=[1.5, 1.5])
    for solver in SOLVERS:
        sol = problem.solve(solver).raise_for_status()
        np.testing.assert_allclose(sol.x, [1.5, 1.5], atol=1e-9)
        assert sol.active_bounds.tolist() == [1, 1]
        z, _ = sol.multipliers  # g = A'(Ax - b) = [0.5 - 1 + 3 - 4, ...] = [-1.5 + ..]: z = -g > 0 at the upper bound
        np.testing.assert_allclose(z, -(np.array([[1, 0], [0, 1], [1, 1]]).T @ (np.array([1.5, 1.5, 3.0]) - [1, 2, 4])),
                                   atol=1e-7)
        assert sol.objective == pytest.approx(0.5 * (0.25 + 0.25 + 1.0))


def test_fixed_unknowns_and_sparse_trf() -> None:
    rng = np.random.default_rng(5)
    A = sp.random(40, 6, density=0.4, random_state=5, format="csr") + sp.eye(40, 6)
    b = rng.normal(size=40)
    problem = fishocp.LeastSquares(A=A, b=b, lower=[0.2, -1, -1, -1, -1, -1], upper=[0.2, 1, 1, 1, 1, 0.0])
    a, c = problem.solve("osqp").raise_for_status(), problem.solve("lsq_linear").raise_for_status()
    assert a.x[0] == pytest.approx(0.2) and c.x[0] == 0.2 and c.active_bounds[0] == 2
    assert a.objective == pytest.approx(c.objective, rel=1e-8)
    assert c.stats.extras["method"] == "trf"


# --------------------------------------------------------------------------- infeasible and refused
def _infeasible() -> fishocp.LeastSquares:
    return fishocp.LeastSquares(A=np.eye(2), b=[1.0, 1.0], lower=0.0, upper=1.0, C=[[1.0, 1.0]],
                                constraint_lower=3.0, constraint_upper=3.0)


def test_infeasible_constraints_are_reported_infeasible() -> None:
    sol = _infeasible().solve("osqp")
    assert sol.status is Status.INFEASIBLE and "infeasible" in sol.message
    with pytest.raises(NoSolution):
        sol.x
    with pytest.raises(SolveFailed):
        sol.raise_for_status()
    out = json.loads(json.dumps(sol.to_dict()))
    assert out["status"] == "infeasible" and out["x"] is None and out["kkt"] is None


def test_lsq_linear_refuses_general_constraints_and_names_osqp() -> None:
    with pytest.raises(ConfigError, match="'lsq_linear' takes bounds only.*use solver 'osqp'"):
        _infeasible().solve("lsq_linear")
    with pytest.raises(ConfigError, match="bvls"):
        fishocp.LeastSquares(A=sp.eye(3, format="csr"), b=[1.0, 2, 3]).solve("lsq_linear", method="bvls")
    with pytest.raises(ProblemError, match="kkt_tol"):
        fishocp.LeastSquares(A=np.eye(2), b=[1.0, 2]).solve("osqp", kkt_tol=-1.0)


@pytest.mark.parametrize(("kwargs", "needle"), [
    (dict(A=[[1.0, math.nan]], b=[1.0]), "`A`"),
    (dict(A=[[1.0, math.inf]], b=[1.0]), "`A`"),
    (dict(A=sp.csr_matrix(np.array([[1.0, np.nan]])), b=[1.0]), "`A`"),
    (dict(A=[1.0, 2.0], b=[1.0]), "`A` must be a matrix"),
    (dict(A=[[1.0 + 1j]], b=[1.0]), "`A` must be real"),
    (dict(A=np.eye(2), b=[1.0, math.nan]), "`b`"),
    (dict(A=np.eye(2), b=[1.0, 2.0, 3.0]), "`b` must have shape (2,), one per row of A"),
    (dict(A=np.eye(2), b=[1.0, 2.0], weights=[1.0, -1.0]), "`weights`[1] = -1.0 must be >= 0"),
    (dict(A=np.eye(2), b=[1.0, 2.0], weights=[1.0, math.inf]), "`weights`"),
    (dict(A=np.eye(2), b=[1.0, 2.0], rho=-1.0), "`rho`"),
    (dict(A=np.eye(2), b=[1.0, 2.0], rho=math.inf), "`rho` must be finite"),
    (dict(A=np.eye(2), b=[1.0, 2.0], rho=math.nan), "`rho`"),
    (dict(A=np.eye(2), b=[1.0, 2.0], R=np.eye(3), rho=1.0), "`R` must have 2 columns"),
    (dict(A=np.eye(2), b=[1.0, 2.0], lower=[0.0, 2.0], upper=[1.0, 1.0]), "`lower`[1] = 2.0 exceeds `upper`[1]"),
    (dict(A=np.eye(2), b=[1.0, 2.0], lower=[0.0, math.nan]), "`lower`"),
    (dict(A=np.eye(2), b=[1.0, 2.0], lower=math.inf), "`lower`[0] = inf leaves no feasible value"),
    (dict(A=np.eye(2), b=[1.0, 2.0], upper=[1.0]), "`upper` must have shape (2,)"),
    (dict(A=np.eye(2), b=[1.0, 2.0], C=[[1.0, 1.0]]), "`C` is given without"),
    (dict(A=np.eye(2), b=[1.0, 2.0], constraint_upper=[1.0]), "`constraint_upper` is given but `C` is not"),
    (dict(A=np.eye(2), b=[1.0, 2.0], C=[[1.0, 1.0]], constraint_lower=[2.0], constraint_upper=[1.0]),
     "`constraint_lower`[0] = 2.0 exceeds `constraint_upper`[0]"),
    (dict(A=np.eye(2), b=[1.0, 2.0], names=("a",)), "`names` must have 2 entries"),
    (dict(A={"shape": [2, 2], "row": [0, 5], "col": [0, 1], "data": [1.0, 1.0]}, b=[1.0, 2.0]), "`A.row`"),
    (dict(A="[[1, 2]]", b=[1.0]), "`A`"),
])
def test_hostile_input_is_refused_naming_the_field(kwargs: dict, needle: str) -> None:
    with pytest.raises(ProblemError) as err:
        fishocp.LeastSquares(**kwargs)
    assert needle in str(err.value)


# --------------------------------------------------------------------------- results, files, CLI
def test_round_trips_save_and_plot(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = fishocp.LeastSquares(A=sp.csr_matrix(np.array([[1.0, 0], [0, 2.0], [1, 1]])), b=[1.0, 2, 3],
                                   lower=[0, -np.inf], upper=[0.5, np.inf], names=("a", "b"))
    again = fishocp.LeastSquares.from_dict(json.loads(json.dumps(problem.to_dict())))
    assert sp.issparse(again.A) and np.array_equal(again.A.toarray(), problem.A.toarray())
    assert again.upper[1] == math.inf and again.names == ("a", "b")
    sol = problem.solve("osqp").raise_for_status()
    loaded = fishocp.load_solution(sol.save(tmp_path / "lsq.npz"))
    np.testing.assert_array_equal(loaded.x, sol.x)
    assert loaded.kkt == sol.kkt and loaded.status is sol.status
    axes = sol.plot()
    assert len(axes) == 2
    plt.close(axes[0].figure)


def test_problem_file_with_npz_data(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    A, b = rng.normal(size=(12, 3)), rng.normal(size=12)
    np.savez(tmp_path / "fit.npz", A=A, b=b, upper=np.full(3, 0.1))
    (tmp_path / "fit.toml").write_text('kind = "least_squares"\ndata = "fit.npz"\nlower = -0.1\n')
    problem = fishocp.load(tmp_path / "fit.toml")
    np.testing.assert_array_equal(problem.A, A)
    ref = lsq_linear(A, b, bounds=(-0.1, 0.1), method="bvls", tol=1e-14)
    np.testing.assert_allclose(problem.solve().raise_for_status().x, ref.x, atol=1e-7)
    (tmp_path / "both.toml").write_text('kind = "least_squares"\ndata = "fit.npz"\nb = [1.0]\n')
    with pytest.raises(ConfigError, match=r"\['b'\] given both"):
        fishocp.load(tmp_path / "both.toml")
    np.savez(tmp_path / "odd.npz", A=A, b=b, Q=A)
    (tmp_path / "odd.toml").write_text('kind = "least_squares"\ndata = "odd.npz"\n')
    with pytest.raises(ConfigError, match=r"unknown array\(s\) \['Q'\]"):
        fishocp.load(tmp_path / "odd.toml")
    (tmp_path / "none.toml").write_text('kind = "least_squares"\ndata = "missing.npz"\n')
    with pytest.raises(ConfigError, match="does not exist"):
        fishocp.load(tmp_path / "none.toml")


def test_the_guide_example_runs_and_is_certified() -> None:
    """docs/guide/least_squares.md: six unweighted dives, forces of 1e-4 N beside a constant column."""
    import re

    code = re.findall(r"```python\n(.*?)```", (ROOT / "docs/guide/least_squares.md").read_text(), re.S)[0]
    scope: dict = {}
    exec(compile(code, "least_squares.md", "exec"), scope)   # noqa: S102 - the project's own guide
    sol = scope["sol"]
    assert sol.status is Status.OPTIMAL and sol.x[1] == pytest.approx(0.25, abs=1e-3)
    ref = scope["problem"].solve("lsq_linear").x
    assert sol.x == pytest.approx(ref, abs=1e-9)
    # without the scaling OSQP stops early on these units (C'_D off in the 4th digit with OSQP 1.1):
    # then the certificate must not say optimal
    unscaled = scope["problem"].solve("osqp", scaling=False)
    assert unscaled.status is not Status.OPTIMAL or abs(unscaled.x[1] - ref[1]) <= 1e-5 * ref[1]


@pytest.mark.cli
def test_cli_table_and_plot_on_the_shipped_file(tmp_path: Path) -> None:
    figure = tmp_path / "fit.png"
    result = CliRunner().invoke(app, ["solve", str(DRAG), "--plot", str(figure)])
    assert result.exit_code == 0, result.output
    assert figure.stat().st_size > 10_000
    for text in ("C_D_prime [kg/m]", "lsq_linear", "optimal", "stationarity", "lower"):
        assert text in result.output


@pytest.mark.cli
@pytest.mark.parametrize("solver", SOLVERS)
def test_cli_json_on_the_shipped_file(solver: str) -> None:
    result = CliRunner().invoke(app, ["solve", str(DRAG), "--solver", solver, "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["status"] == "optimal" and report["solver"] == solver
    c_lin, c_d, f_trim = report["x"]
    assert abs(c_lin) < 1e-12 and report["active_bounds"][0] == -1   # linear drag held at its bound
    assert c_d == pytest.approx(0.25, abs=0.005)                      # Table 5.2: C'_D = 0.25
    assert abs(f_trim) < 2e-5 and report["kkt"]["stationarity"] <= report["kkt"]["tolerance"]


@pytest.mark.cli
@pytest.mark.parametrize(("old", "new", "needle"), [
    ("lower = [0.0, 0.0, -2e-5]", "lower = [0.0, 0.0, 3e-5]", "`lower`[2] = 3e-05 exceeds `upper`[2]"),
    ("rho = 4e10", "rho = -1.0", "`rho`"),
    ("rho = 4e10", "rho = 4e10\nweights_typo = 1", "weights_typo"),
])
def test_cli_bad_input_exits_2_naming_the_field(tmp_path: Path, old: str, new: str, needle: str) -> None:
    text = DRAG.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    result = CliRunner().invoke(app, ["solve", str(path), "--json"])
    assert result.exit_code == 2, result.output
    assert needle in json.loads(result.output)["error"]["message"]


@pytest.mark.cli
def test_cli_non_optimal_exits_1_and_lsq_linear_with_constraints_exits_2(tmp_path: Path) -> None:
    path = tmp_path / "infeasible.toml"
    path.write_text('kind = "least_squares"\nA = [[1.0, 0.0], [0.0, 1.0]]\nb = [1.0, 1.0]\nlower = 0.0\n'
                    'upper = 1.0\nC = [[1.0, 1.0]]\nconstraint_lower = 3.0\nconstraint_upper = 3.0\n')
    result = CliRunner().invoke(app, ["solve", str(path), "--json"])
    assert result.exit_code == 1 and json.loads(result.output)["status"] == "infeasible"
    table = CliRunner().invoke(app, ["solve", str(path)])
    assert table.exit_code == 1 and "no solution" in table.output
    refused = CliRunner().invoke(app, ["solve", str(path), "--solver", "lsq_linear", "--json"])
    assert refused.exit_code == 2 and "use solver 'osqp'" in json.loads(refused.output)["error"]["message"]


def test_tomography_inner_problem_is_its_least_squares() -> None:
    """The tomography's QP per outer iteration is the LeastSquares' qp_form: L'L + lambda D'D + mu I."""
    from fishocp.applications.tomography import Fan, Scenario, Tomography, TomographyGrid, UniformField
    from fishocp.applications.tomography.solvers import inner_least_squares

    grid = TomographyGrid((0.0, 4.0), (0.0, 4.0), 2, 2)
    fans = (Fan((0.0, 0.5), (4.0, 0.5)), Fan((0.0, 3.5), (4.0, 3.5)), Fan((0.5, 0.0), (0.5, 4.0)))
    problem = Tomography(grid, scenario=Scenario(UniformField(0.1, 0.0), fans, speed=1.0), regularization=0.3,
                         f_max=0.5)
    cells = np.arange(4)
    flow = np.full((4, 2), 0.05)
    P, q, G, low, up = qp_form(inner_least_squares(problem, cells, flow, 1e-3))
    lm = problem.memory_matrix(flow).toarray()
    dm = grid.difference_operator(cells).toarray()
    mu = 1e-3 * np.max(np.sum(lm ** 2, axis=0))
    h = lm.T @ lm + 0.3 * dm.T @ dm + mu * np.eye(4)
    np.testing.assert_allclose(P.toarray(), np.kron(np.eye(2), h), rtol=1e-12, atol=1e-14)
    expect = -np.concatenate([lm.T @ problem.errors[:, k] + mu * flow[:, k] for k in range(2)])
    np.testing.assert_allclose(q, expect, rtol=1e-12, atol=1e-15)
    assert np.all(low == -0.5) and np.all(up == 0.5)
