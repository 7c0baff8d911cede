"""Motion tomography (Chapter 6): grid traversal, fields, particle data, both solvers, bad input."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fishocp
import fishocp.applications.tomography as tomo
from fishocp.applications.tomography import (
    Fan,
    FlowSpec,
    GriddedField,
    ParticleVehicle,
    RadialField,
    Scenario,
    Tomography,
    TomographyGrid,
    Trajectory,
    UniformField,
    VortexField,
    integration_error,
)
from fishocp.applications.tomography.solvers import KACZMARZ_STATUS
from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.status import Status

SOLVERS = [pytest.param("kaczmarz", id="kaczmarz"), pytest.param("osqp", id="osqp")]
# Recovery tolerance (max |f - f_true|, m/s) on noise-free particle data in a piecewise-constant
# field, per backend.  The data are exact up to the RK4 steps that straddle a cell edge, where the
# velocity jumps: an O(dt |jump|) = 0.01 s * 0.3 m/s error per crossing, i.e. a few 1e-4 m/s in f.
RECOVERY_ATOL = {"kaczmarz": 1e-3, "osqp": 1e-3}
GRID10 = TomographyGrid((0.0, 10.0), (0.0, 10.0), 6, 6)


def _length(points: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))


# --------------------------------------------------------------------------- grid (Eq. 6.8)
def test_grid_alias_and_cells() -> None:
    assert tomo.Grid is TomographyGrid
    g = TomographyGrid((0.0, 5.0), (0.0, 3.0), 10, 6)
    assert g.n_cells == 60 and g.dx == g.dy == 0.5
    assert tuple(g.cell_of([[0.1, 0.1], [4.9, 2.9], [6.0, 1.0]])) == (0, 59, -1)


def test_diagonal_through_corners_eq_6_8() -> None:
    """The main diagonal passes through 5 interior grid corners: 6 cells, no corner neighbours."""
    tr = GRID10.traversal_lengths([[0.0, 0.0], [10.0, 10.0]])
    assert tr.order == (0, 7, 14, 21, 28, 35)
    np.testing.assert_allclose(tr.piece_lengths, 10.0 * math.sqrt(2) / 6, rtol=1e-14)
    assert abs(tr.lengths.sum() - 10.0 * math.sqrt(2)) < 1e-12


def test_path_along_edges_is_counted_once() -> None:
    """On an interior grid line the +Y row takes the length; on the top boundary the last row."""
    y_line = GRID10.y_edges[2]
    tr = GRID10.traversal([[0.0, y_line], [10.0, y_line]])
    assert tr.order == tuple(range(12, 18)) and abs(tr.total_length - 10.0) < 1e-12
    top = GRID10.traversal([[0.0, 10.0], [10.0, 10.0]])
    assert top.order == tuple(range(30, 36))
    left = GRID10.traversal([[0.0, 10.0], [0.0, 0.0]])
    assert left.order == (30, 24, 18, 12, 6, 0) and abs(left.total_length - 10.0) < 1e-12


def test_path_through_one_corner_and_reentry() -> None:
    g = TomographyGrid((0.0, 2.0), (0.0, 2.0), 2, 2)
    tr = g.traversal([[0.5, 1.5], [1.5, 0.5]])  # crosses the centre corner (1, 1) exactly
    assert tr.order == (2, 1) and np.allclose(tr.lengths, [0, math.sqrt(2) / 2, math.sqrt(2) / 2, 0])
    back = g.traversal([[0.5, 0.5], [1.5, 0.5], [0.5, 0.5]])  # out and back: cell 0 visited twice
    assert tuple(back.cells) == (0, 1, 0) and np.allclose(back.lengths, [1.0, 1.0, 0, 0])


def test_outside_parts_are_not_counted() -> None:
    tr = GRID10.traversal([[-5.0, 5.0], [15.0, 5.0], [15.0, 20.0]])
    assert abs(tr.total_length - 10.0) < 1e-12 and tr.order == tuple(range(18, 24))


@st.composite
def polylines(draw: st.DrawFn) -> tuple[TomographyGrid, np.ndarray]:
    """Grids of 1..12 x 1..12 cells on boxes of 0.1..100 m; 2..12 vertices, a third snapped to grid lines."""
    x0, y0 = draw(st.floats(-50, 50)), draw(st.floats(-50, 50))
    w, h = draw(st.floats(0.1, 100)), draw(st.floats(0.1, 100))
    g = TomographyGrid((x0, x0 + w), (y0, y0 + h), draw(st.integers(1, 12)), draw(st.integers(1, 12)))
    n = draw(st.integers(2, 12))
    pts = []
    for _ in range(n):
        u = draw(st.one_of(st.floats(0, 1), st.integers(0, g.nx).map(lambda k: ("x", k))))
        v = draw(st.one_of(st.floats(0, 1), st.integers(0, g.ny).map(lambda k: ("y", k))))
        px = g.x_edges[u[1]] if isinstance(u, tuple) else g.x_range[0] + u * w
        py = g.y_edges[v[1]] if isinstance(v, tuple) else g.y_range[0] + v * h
        pts.append((min(max(px, g.x_range[0]), g.x_range[1]), min(max(py, g.y_range[0]), g.y_range[1])))
    return g, np.array(pts)


@settings(max_examples=80, deadline=None)
@given(polylines())
def test_traversal_lengths_sum_to_polyline_length(case: tuple[TomographyGrid, np.ndarray]) -> None:
    """Eq. 6.8 summed over cells is the in-domain length (1e-12 relative to the box), edges/corners included."""
    g, pts = case
    tr = g.traversal_lengths(pts)
    scale = max(1.0, g.x_range[1] - g.x_range[0] + g.y_range[1] - g.y_range[0])
    assert abs(tr.lengths.sum() - _length(pts)) <= 1e-12 * scale * len(pts)
    assert (tr.lengths >= 0).all()
    for c, a, b in zip(tr.cells, tr.entry, tr.exit):  # every piece ends inside its own (closed) cell
        ix, iy = c % g.nx, c // g.nx
        for p in (a, b):
            assert g.x_edges[ix] - 1e-9 * scale <= p[0] <= g.x_edges[ix + 1] + 1e-9 * scale
            assert g.y_edges[iy] - 1e-9 * scale <= p[1] <= g.y_edges[iy + 1] + 1e-9 * scale


def test_memory_matrix_weighting_eq_6_9() -> None:
    """L_(i,j) = length / ||s_h e(psi) + f_j||."""
    g = TomographyGrid((0.0, 2.0), (0.0, 1.0), 2, 1)
    lengths = g.length_matrix([np.array([[0.0, 0.5], [2.0, 0.5]])])
    flow = np.array([[0.0, 0.0], [0.3, 0.4]])
    m = g.memory_matrix(lengths, [0.0], [1.0], flow).toarray()
    np.testing.assert_allclose(m, [[1.0, 1.0 / math.hypot(1.3, 0.4)]], rtol=1e-15)
    diff = g.difference_operator().toarray()
    assert diff.shape == (1, 2) and np.allclose(diff.sum(axis=1), 0)


# --------------------------------------------------------------------------- fields (Eq. 6.14)
def test_radial_field_eq_6_14_magnitude_and_direction() -> None:
    f = RadialField(h1=0.6, h2=0.08, center=(5.0, 5.0))
    pts = np.array([[8.0, 9.0], [5.0, 2.0], [5.0, 5.0]])
    v = f.velocity(pts)
    rho2 = np.sum((pts[:2] - 5.0) ** 2, axis=1)
    np.testing.assert_allclose(np.hypot(*v[:2].T), 0.6 * np.exp(-0.08 * rho2), rtol=1e-12)
    np.testing.assert_allclose(v[0] / np.linalg.norm(v[0]), [0.6, 0.8], rtol=1e-12)  # outward
    assert np.allclose(v[2], 0.0)  # regularised centre


def test_vortex_is_azimuthal_and_counter_clockwise() -> None:
    v = VortexField(circulation=1.0, core_radius=0.5).velocity([[1.0, 0.0], [0.0, 2.0]])
    assert v[0, 0] == pytest.approx(0.0, abs=1e-15) and v[0, 1] > 0 and v[1, 0] < 0
    assert v[0, 1] == pytest.approx((1 - math.exp(-4)) / (2 * math.pi), rel=1e-9)


def test_gridded_symbolic_and_numeric_agree() -> None:
    g = TomographyGrid((0.0, 3.0), (0.0, 2.0), 3, 2)
    field = GriddedField.from_array(g, np.arange(12.0).reshape(6, 2))
    pts = np.vstack([np.random.default_rng(0).uniform([0, 0], [3, 2], (50, 2)), [[1.0, 1.0], [3.0, 2.0], [0.0, 0.0]]])
    np.testing.assert_array_equal(field.velocity(pts), np.asarray(field.function(pts.T)).T)
    np.testing.assert_allclose(field.cell_means(g), field.values, rtol=1e-12)


# --------------------------------------------------------------------------- data (Eq. 6.1-6.3)
def test_particle_in_uniform_flow_has_d_equal_flow_times_duration() -> None:
    """Eq. 6.3 with f constant: d = f (t^f - t^0); RK4 is exact for a constant field."""
    flow = UniformField(0.1, -0.05)
    (tr,) = ParticleVehicle(flow, speed=1.0, dt=0.1).simulate(GRID10, [[0.0, 5.0]], [0.0])
    assert tr.points[-1, 0] == pytest.approx(10.0, abs=1e-12)
    np.testing.assert_allclose(integration_error(tr), np.array([0.1, -0.05]) * tr.duration, atol=1e-12)


@pytest.mark.parametrize(("points", "times", "rule"), [
    ([[0.0, 0.0]], [0.0], "at least two points"),
    ([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], [0.0, 1.0, 1.0], "strictly increasing"),
    ([[0.0, 0.0], [1.0, 0.0]], [0.0], "one entry per point"),
])
def test_bad_trajectories_are_refused(points, times, rule) -> None:
    with pytest.raises(ProblemError, match=rule):
        Trajectory(points, times, speed=1.0, heading=0.0)


def _track(points: list[list[float]]) -> Trajectory:
    return Trajectory(points, np.arange(len(points), dtype=float), speed=1.0, heading=0.0)


@pytest.mark.parametrize(("kwargs", "rule"), [
    (dict(trajectories=(_track([[1.0, 1.0], [11.0, 1.0]]),)), "outside the domain"),
    (dict(trajectories=(_track([[1.0, 1.0], [2.0, 1.0]]),), regularization=-0.1), "regularization"),
    (dict(trajectories=(_track([[1.0, 1.0], [2.0, 1.0]]),), f_max=0.0), "f_max"),
    (dict(trajectories=(_track([[1.0, 1.0], [2.0, 1.0]]),), fill_unvisited=True), "needs `regularization` > 0"),
    (dict(), "at least one trajectory"),
])
def test_bad_problems_are_refused(kwargs, rule) -> None:
    with pytest.raises(ProblemError, match=rule):
        Tomography(GRID10, **kwargs)


def test_zero_cells_and_bad_options_are_refused() -> None:
    with pytest.raises(ProblemError, match="`nx` must be an integer >= 1"):
        TomographyGrid((0.0, 1.0), (0.0, 1.0), 0, 3)
    with pytest.raises(ProblemError, match="low < high"):
        TomographyGrid((1.0, 1.0), (0.0, 1.0), 2, 3)
    problem = Tomography(GRID10, trajectories=(_track([[1.0, 1.0], [2.0, 1.0]]),))
    with pytest.raises(ConfigError, match="unknown option"):
        problem.solve("osqp", rho=0.1)


# --------------------------------------------------------------------------- solvers
@pytest.fixture(scope="module")
def gridded_case() -> tuple[Tomography, np.ndarray]:
    """3 x 3 cells, random piecewise-constant truth, 20 crossing passes (L has full column rank)."""
    g = TomographyGrid((0.0, 3.0), (0.0, 3.0), 3, 3)
    truth = np.random.default_rng(1).uniform(-0.15, 0.15, (9, 2))
    fans = (Fan((0.0, 0.0), (3.0, 3.0), 5, 1.2), Fan((3.0, 0.0), (0.0, 3.0), 5, 1.2),
            Fan((0.0, 1.5), (3.0, 1.5), 5, 1.0), Fan((1.5, 0.0), (1.5, 3.0), 5, 1.0))
    scenario = Scenario(FlowSpec(gridded=GriddedField.from_array(g, truth)), fans, speed=1.0, dt=0.01)
    return Tomography(g, scenario=scenario, f_max=0.5), truth


@pytest.mark.parametrize("solver", SOLVERS)
def test_noise_free_particle_data_recover_the_field(solver: str, gridded_case) -> None:
    problem, truth = gridded_case
    sol = problem.solve(solver).raise_for_status()
    assert sol.coverage == 1.0
    np.testing.assert_allclose(sol.flow, truth, atol=RECOVERY_ATOL[solver])
    assert sol.residuals().relative_data_residual < 1e-2


def test_qp_meets_its_bounds(gridded_case) -> None:
    problem, truth = gridded_case
    bounded = problem.replace(f_max=0.08, regularization=0.5)
    sol = bounded.solve("osqp").raise_for_status()
    assert np.max(np.abs(sol.flow)) <= 0.08 + 1e-9
    assert np.isclose(np.max(np.abs(sol.flow)), 0.08, atol=1e-6)  # the bound is active
    assert sol.residuals().bound_violation <= 1e-9
    kz = bounded.solve("kaczmarz", max_sweeps=200)
    assert kz.flow is None or np.max(np.abs(kz.flow)) <= 0.08 + 1e-12


@pytest.mark.parametrize("solver", SOLVERS)
def test_unvisited_cells_are_masked_or_filled(solver: str) -> None:
    g = TomographyGrid((0.0, 3.0), (0.0, 3.0), 3, 3)
    tracks = tuple(Trajectory([[0.0, y], [3.0, y]], [0.0, 3.0 / 1.1], 1.0, 0.0) for y in (0.5, 2.5))
    problem = Tomography(g, trajectories=tracks, regularization=1.0, truth=UniformField(0.1, 0.0))
    sol = problem.solve(solver)
    assert sol.ok and sol.coverage == pytest.approx(6 / 9)
    assert np.isnan(sol.flow[3:6]).all() and not sol.filled.any()
    assert sol.to_dict()["flow"][4] == [None, None]
    filled = problem.replace(fill_unvisited=True).solve(solver)
    assert filled.filled.tolist() == [False] * 3 + [True] * 3 + [False] * 3
    assert np.isfinite(filled.flow).all() and "3 unvisited cells filled by smoothing" in filled.message
    np.testing.assert_allclose(filled.flow[:, 0], 0.1, atol=1e-6)


def test_kaczmarz_status_table_is_explicit() -> None:
    assert KACZMARZ_STATUS["max_sweeps"] is Status.ITERATION_LIMIT
    assert KACZMARZ_STATUS["converged"] is Status.OPTIMAL


def test_iteration_limit_keeps_the_last_estimate_with_a_non_ok_status(gridded_case) -> None:
    problem, _ = gridded_case
    sol = problem.solve("kaczmarz", max_sweeps=2)
    assert sol.status is Status.ITERATION_LIMIT and sol.flow is not None and not sol.ok
    with pytest.raises(fishocp.SolveFailed):
        sol.raise_for_status()


def test_to_dict_is_json_safe_and_problem_round_trips(gridded_case) -> None:
    problem, _ = gridded_case
    sol = problem.solve("osqp")
    out = json.loads(json.dumps(sol.to_dict()))
    for key in ("rmse", "relative_error", "coverage", "iterations", "solver", "wall_time"):
        assert key in out
    again = Tomography.from_dict(json.loads(json.dumps(problem.to_dict())))
    np.testing.assert_array_equal(again.errors, problem.errors)


def test_plot_returns_axes(gridded_case) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem, _ = gridded_case
    ax = problem.solve("osqp").plot()
    assert len(ax.collections) >= 2  # true and estimated quivers
    plt.close(ax.figure)


def test_particle_scenario_eq_6_14_is_estimated_on_its_visited_cells() -> None:
    """Fig. 6.3 setting (36 cells, 24 passes): the centre stays unvisited; the estimate is close."""
    problem = Tomography(GRID10, scenario=_fig_6_3_scenario(), regularization=1.0, f_max=0.7)
    sol = problem.solve("osqp").raise_for_status()
    assert sol.coverage == pytest.approx(32 / 36)
    assert not sol.visited[[14, 15, 20, 21]].any()  # the four centre cells: the repulsion keeps vehicles out
    assert sol.relative_error < 0.2


def _fig_6_3_scenario() -> Scenario:
    c = (5.0, 5.0)
    corners = tuple(Fan(s, c, 4, 1.2) for s in ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)))
    edges = tuple(Fan(s, c, 2, 1.0) for s in ((5.0, 0.0), (10.0, 5.0), (5.0, 10.0), (0.0, 5.0)))
    return Scenario(RadialField(0.6, 0.08, c), corners + edges, speed=1.0)
