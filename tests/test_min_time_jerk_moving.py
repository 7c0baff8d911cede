"""``MinTimeJerk`` between moving states, through the public API (problem, solve, sample, files, CLI).

Reference: ruckig (one DoF, ``minimum_duration``, several DoF with time and phase
synchronisation).  Where ruckig has no answer, the solution must land on the target by its own
exact knots and respect the bounds, or the problem must raise a ``ProblemError`` naming a field.
The method-level oracles (exact rational re-integration, LP minimality search) are in
tests/test_jerk_general.py.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import ruckig
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import fishocp
from fishocp import MinTimeJerk, ProblemError, Status

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("current_position", "current_velocity", "current_acceleration", "target_position", "target_velocity",
          "target_acceleration", "max_jerk", "max_velocity", "min_velocity", "max_acceleration", "min_acceleration")


def ruckig_duration(axes, minimum_duration=None, synchronization=None, end_state=False):
    """ruckig's duration for axes ``(p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin)``; None on error.
    With ``end_state``: ``(duration, (p, v, a) of its own trajectory at that duration)`` of one axis."""
    inp = ruckig.InputParameter(len(axes))
    for k, name in enumerate(FIELDS):
        setattr(inp, name, [float(ax[k]) for ax in axes])
    if minimum_duration is not None:
        inp.minimum_duration = minimum_duration
    if synchronization is not None:
        inp.synchronization = synchronization
    traj = ruckig.Trajectory(len(axes))
    try:
        res = ruckig.Ruckig(len(axes)).calculate(inp, traj)
    except (ruckig.RuckigError, ValueError):  # ValueError: a result code the binding does not name
        return None
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        return None
    if end_state:
        p, v, acc = traj.at_time(traj.duration)
        return traj.duration, (float(p[0]), float(v[0]), float(acc[0])), _ruckig_overshoot(traj, axes[0])
    return traj.duration


def _ruckig_overshoot(traj, ax) -> float:
    """How far ruckig's own trajectory leaves the velocity/acceleration bounds (sampled), relative to them."""
    vmax, vmin, amax, amin = ax[7:11]
    worst = 0.0
    for t in np.linspace(0.0, traj.duration, 4001):
        _, v, a = traj.at_time(float(t))
        worst = max(worst, (v[0] - vmax) / abs(vmax), (vmin - v[0]) / abs(vmin), (a[0] - amax) / abs(amax),
                    (amin - a[0]) / abs(amin))
    return worst


def problem(ax, **extra) -> MinTimeJerk:
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = ax
    return MinTimeJerk(p0, pf, jerk_max=J, velocity_max=vmax, velocity_min=vmin, acceleration_max=amax,
                       acceleration_min=amin, start_velocity=v0, start_acceleration=a0, target_velocity=vf,
                       target_acceleration=af, **extra)


@st.composite
def axes(draw, brake: bool = True):
    """Random states and asymmetric limits in units, scaled by a length L (1e-5..1e5: ten decades)
    and a time tau (1e-2..1e2).  Components are rounded to 1e-9 of their scale."""
    L = 10.0 ** draw(st.floats(-5.0, 5.0))
    tau = 10.0 ** draw(st.floats(-2.0, 2.0))
    J, vmax, amax = (10.0 ** draw(st.floats(-1.0, 1.0)) for _ in range(3))
    vmin, amin = -vmax * draw(st.floats(0.3, 3.0)), -amax * draw(st.floats(0.3, 3.0))
    ext = 1.4 if brake else 1.0

    def state(e):
        v = round(draw(st.one_of(st.just(0.0), st.floats(vmin * e, vmax * e))), 9)
        a = round(draw(st.one_of(st.just(0.0), st.floats(amin * e, amax * e))), 9)
        return min(max(v, vmin * e), vmax * e), min(max(a, amin * e), amax * e)

    (v0, a0), (vf, af) = state(ext), state(1.0)
    p0, pf = round(draw(st.floats(-1.0, 1.0)), 9), round(draw(st.floats(-1.0, 1.0)), 9)
    if (p0, v0, a0) == (pf, vf, af):
        pf = p0 + 0.5
    sv, sa, sj = L / tau, L / tau**2, L / tau**3
    return (p0 * L, v0 * sv, a0 * sa, pf * L, vf * sv, af * sa, J * sj, vmax * sv, vmin * sv, amax * sa, amin * sa)


def check_solution(sol, ax, tol=1e-12):
    """End state (exact knots and ``sample``) and bounds (knots and exact velocity extrema inside arcs),
    from the first knot inside the bounds on (a start outside them is braked back first)."""
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = ax
    T = sol.final_time
    x, jerk = sol.x, sol.u[:-1, 0]
    vpk = max(np.max(np.abs(x[:, 1])), abs(v0), abs(vf))
    apk = max(np.max(np.abs(x[:, 2])), abs(a0), abs(af))
    scale = (max(abs(p0), abs(pf), abs(pf - p0), vpk * T), max(vpk, apk * T), max(apk, J * T))
    for end in (x[-1], sol.sample([T, 2 * T + 1.0]).states[0], sol.sample([2 * T + 1.0]).states[0]):
        for k, goal in enumerate((pf, vf, af)):
            assert abs(end[k] - goal) <= tol * scale[k], (k, end, goal)
    assert np.all(np.abs(jerk) <= J * (1 + 1e-15))
    vext = [x[k, 1] - x[k, 2] ** 2 / (2 * jerk[k]) if jerk[k] != 0 and x[k, 2] * x[k + 1, 2] < 0 else x[k, 1]
            for k in range(jerk.size)]
    inside = False
    for k in range(jerk.size + 1):
        v, a = x[k, 1], x[k, 2]
        ok = (vmin * (1 + tol) - 1e-300 <= v <= vmax * (1 + tol) + 1e-300
              and amin * (1 + tol) - 1e-300 <= a <= amax * (1 + tol) + 1e-300
              and (a <= 0 or v + a * a / (2 * J) <= vmax * (1 + tol))
              and (a >= 0 or v - a * a / (2 * J) >= vmin * (1 + tol)))
        inside = inside or ok
        if inside:
            swing_v = max(abs(vmax), abs(vmin), float(np.max(np.abs(vext))))
            swing_a = max(abs(amax), abs(amin))
            assert vmin - tol * swing_v <= v <= vmax + tol * swing_v, ("v", k, v)
            assert amin - tol * swing_a <= a <= amax + tol * swing_a, ("a", k, a)
            if k < jerk.size:
                assert vmin - tol * swing_v <= vext[k] <= vmax + tol * swing_v, ("v extremum", k, vext[k])
        else:
            assert sol.status is Status.NOT_CERTIFIED and k < 4, (k, x[k], sol.status)


# --------------------------------------------------------------------------- against ruckig
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(axes())
@example((0.0, 0.0, 0.0, 1e-8, 1.52e-5, 0.0, 1e6, 100.0, -100.0, 1e4, -1e4))  # ruckig stops 1e-8 m short
@example((0.0, 0.0, 0.0, 1e-4, 0.0, 5e-9, 1e-10, 3.162277660168379e-07, -3.162277660168379e-07, 1e-8, -1e-8))
# ^ ruckig's 392.7 s trajectory reaches 6.7e-7 m/s, twice the velocity bound; the bounded optimum takes 528.3 s
def test_solve_matches_ruckig_or_names_the_error(ax):
    compare_with_ruckig(ax)


def compare_with_ruckig(ax):
    """Durations equal to ruckig's to 1e-9 (unless ruckig's own trajectory misses), exact end state and bounds,
    or a ``ProblemError`` naming a field where ruckig has no answer either."""
    rk = ruckig_duration([ax], end_state=True)
    T_r = None if rk is None else rk[0]
    try:
        sol = problem(ax).solve()
    except ProblemError as err:
        assert T_r is None, f"ruckig solves it in {T_r} s but MinTimeJerk raises: {err}"
        assert "`" in str(err)  # names the field
        return
    assert sol.solver == "analytic" and sol.status in (Status.OPTIMAL, Status.NOT_CERTIFIED)
    check_solution(sol, ax)
    if T_r is not None and sol.status is Status.OPTIMAL and sol.final_time != pytest.approx(T_r, rel=1e-9, abs=0.0):
        # acceptable only when ruckig's own trajectory misses the target by more than 1e-9 of the scale
        # (its tolerances are absolute: a 1e-8 m move ending at 1.5e-5 m/s is "reached" 1e-8 m short)
        # or ours is shorter (and check_solution verified it lands exactly within the bounds)
        T, J = max(sol.final_time, T_r), ax[6]
        scales = (abs(ax[0]) + abs(ax[3]) + J * T**3, abs(ax[1]) + abs(ax[4]) + J * T**2, abs(ax[2]) + abs(ax[5]) + J * T)
        miss = max(abs(x - y) / sc for x, y, sc in zip(rk[1], ax[3:6], scales))
        # or ruckig's trajectory leaves the bounds (seen with a target acceleration: twice the velocity bound)
        assert miss > 1e-9 or rk[2] > 1e-9 or sol.final_time < T_r, (sol.final_time, T_r, miss, rk[2])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(axes(brake=False), st.floats(1.0, 3.0))
def test_minimum_duration_matches_ruckig(ax, factor):
    T_r = ruckig_duration([ax])
    if T_r is None:
        return
    md = factor * T_r
    T_md = ruckig_duration([ax], minimum_duration=md)
    sol = problem(ax, minimum_duration=md).solve()
    assert sol.final_time >= md * (1 - 1e-12)
    check_solution(sol, ax, tol=1e-11)
    if T_md is not None:
        assert sol.final_time == pytest.approx(T_md, rel=1e-9)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(axes(brake=False), min_size=2, max_size=3))
def test_time_synchronised_axes_match_ruckig(group):
    if any(ruckig_duration([ax]) is None for ax in group):
        return
    plan = MinTimeJerk.synchronized([problem(ax) for ax in group])
    assert plan.mode == "time"
    T_r = ruckig_duration(group, synchronization=ruckig.Synchronization.Time)
    if T_r is not None:
        assert plan.duration == pytest.approx(T_r, rel=1e-9)
    for ax, sol in zip(group, plan.solutions):
        assert sol.final_time == pytest.approx(plan.duration, rel=1e-13)
        check_solution(sol, ax, tol=1e-11)
    assert plan.sample([0.0, plan.duration]).shape == (len(group), 2, 3)


def test_time_synchronised_short_axis_moves_until_the_common_end():
    """Rest to rest, 1 m and 0.2 m: both axes end at Ruckig's 3.4142 s, and the short one is still moving
    just before it (it is stretched over the duration, as Ruckig's time sync does, not parked early)."""
    long_, short = (MinTimeJerk(0.0, d, jerk_max=1.0, velocity_max=0.5, acceleration_max=1.0) for d in (1.0, 0.2))
    plan = MinTimeJerk.synchronized([long_, short], mode="time")
    assert plan.duration == pytest.approx(2.0 + math.sqrt(2.0), rel=1e-12)
    sol = plan.solutions[1]
    assert sol.structure == "blend"
    near_end = sol.sample(np.array([0.9 * plan.duration, plan.duration]))
    assert near_end.position[0] < 0.2 - 1e-4 and near_end.velocity[0] > 1e-3
    assert near_end.position[1] == pytest.approx(0.2, abs=1e-14) and near_end.velocity[1] == pytest.approx(0.0, abs=1e-14)


def test_phase_synchronised_axes_move_on_a_line_like_ruckig():
    a = (0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, -1.0, 1.0, -1.0)
    b = (1.0, -0.05, 0.0, 0.5, 0.0, 0.0, 1.0, 1.0, -1.0, 1.0, -1.0)  # -0.5 times axis a
    plan = MinTimeJerk.synchronized([problem(a), problem(b)], mode="phase")
    assert plan.mode == "phase" and plan.message == ""
    assert plan.duration == pytest.approx(ruckig_duration([a, b], synchronization=ruckig.Synchronization.Phase),
                                          rel=1e-9)
    t = np.linspace(0.0, plan.duration, 41)
    xa, xb = plan.sample(t)
    np.testing.assert_allclose(xb[:, 0] - 1.0, -0.5 * xa[:, 0], atol=1e-13)
    for ax, sol in zip((a, b), plan.solutions):
        check_solution(sol, ax, tol=1e-11)
    c = (0.0, 0.0, 0.0, 1.0, 0.3, 0.0, 1.0, 1.0, -1.0, 1.0, -1.0)
    fallback = MinTimeJerk.synchronized([problem(a), problem(c)], mode="phase")
    assert fallback.mode == "time" and "not collinear" in fallback.message


def test_a_minimum_duration_inside_a_blocked_interval_moves_to_its_end():
    """This axis can take [1.392, 1.765] s or >= 2.452 s: asking for at least 2 s gives 2.452 s, as ruckig."""
    ax = (0.961, -0.1877, -0.3027, 0.4143, -0.2835, 0.753, 1.6196, 0.1724, -0.4727, 0.9029, -1.9502)
    sol = problem(ax, minimum_duration=2.0).solve()
    assert sol.status is Status.OPTIMAL and sol.final_time > 2.4
    assert sol.final_time == pytest.approx(ruckig_duration([ax], minimum_duration=2.0), rel=1e-9)
    check_solution(sol, ax, tol=1e-11)
    with pytest.raises(ProblemError, match="duration"):
        problem(ax).solve_duration(2.0)  # an exact duration inside the blocked interval does not exist


# --------------------------------------------------------------------------- sampling
def test_sample_is_exact_and_clamped_at_the_end_state():
    p = MinTimeJerk(5.2, 6.0, jerk_max=3.955e-3, velocity_max=0.0208, velocity_min=-0.01, acceleration_max=8e-3,
                    start_velocity=0.01, start_acceleration=-1e-3, target_velocity=0.002)
    sol = p.solve()
    T = sol.final_time
    assert sol.status is Status.OPTIMAL
    np.testing.assert_array_equal(sol.sample([T, T * (1 + 1e-15), 10 * T]).states,
                                  np.tile(p.target_state, (3, 1)))  # the target itself, not an extrapolation
    np.testing.assert_array_equal(sol.sample([0.0]).states[0], p.start_state)
    np.testing.assert_allclose(sol.sample(sol.t[:-1]).states, sol.x[:-1], rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("field, value", [
    ("start", math.nan), ("target", math.nan), ("start_velocity", math.nan), ("start_acceleration", math.inf),
    ("target_velocity", math.nan), ("target_acceleration", math.nan), ("jerk_max", math.nan),
    ("velocity_max", math.nan), ("acceleration_max", -1.0), ("velocity_min", 0.5), ("acceleration_min", math.nan),
    ("position_min", math.nan), ("position_max", math.nan), ("minimum_duration", math.nan),
    ("minimum_duration", -1.0), ("target_velocity", 3.0), ("target_acceleration", -2.0),
])
def test_bad_input_names_the_field(field, value):
    base = dict(start=0.0, target=1.0, jerk_max=1.0, velocity_max=2.0, acceleration_max=1.0)
    with pytest.raises(ProblemError, match=f"`{field}`"):
        MinTimeJerk(**{**base, field: value})


def test_position_limits():
    with pytest.raises(ProblemError, match="`target`.*outside the position limits"):
        MinTimeJerk(0.0, 0.6, jerk_max=1.0, position_max=0.5)
    with pytest.raises(ProblemError, match="`start`.*outside the position limits"):
        MinTimeJerk(-1.0, 0.3, jerk_max=1.0, position_min=-0.5)
    moving = dict(start=0.0, target=0.1, jerk_max=1.0, velocity_max=2.0, acceleration_max=1.0, start_velocity=1.0)
    free = MinTimeJerk(**moving).solve()
    peak = float(np.max(free.sample(np.linspace(0, free.final_time, 2001)).states[:, 0]))
    assert peak > 0.95  # the move overshoots to 0.958 m before coming back
    assert MinTimeJerk(**moving, position_max=0.96).solve().final_time == free.final_time
    with pytest.raises(ProblemError, match="`position_max`"):
        MinTimeJerk(**moving, position_max=0.9).solve()


def test_unrecoverable_start_names_the_field():
    # the target acceleration can only be reached after undershooting v_min (ruckig errors too)
    ax = (-0.6085, 0.2267, 1.085, 0.1442, -0.2142, 1.5748, 8.113, 0.3407, -0.3597, 1.9624, -5.1642)
    assert ruckig_duration([ax]) is None
    with pytest.raises(ProblemError, match="`target_acceleration`"):
        problem(ax)


def test_braked_start_is_usable_but_not_certified():
    ax = (0.0, 2.0, 0.2, 1.0, 0.0, 0.0, 1.0, 1.0, -0.8, 0.6, -0.9)  # v0 above v_max
    sol = problem(ax).solve()
    assert sol.status is Status.NOT_CERTIFIED and sol.structure.startswith("brake, ")
    assert sol.final_time == pytest.approx(ruckig_duration([ax]), rel=1e-9)
    with pytest.raises(ProblemError, match="numerical backends need a start inside the bounds"):
        problem(ax).to_ocp()


# --------------------------------------------------------------------------- files, CLI
def test_problem_file_round_trip(tmp_path):
    p = MinTimeJerk(5.2, 6.0, jerk_max=3.955e-3, velocity_max=0.0208, velocity_min=-0.01, start_velocity=0.01,
                    position_min=0.0, position_max=10.0, minimum_duration=60.0)
    d = p.to_dict()
    assert d["position_max"] == 10.0 and d["minimum_duration"] == 60.0 and "acceleration_min" not in d
    rest = MinTimeJerk(0.0, 1.0, jerk_max=1.0).to_dict()
    assert not {"position_min", "position_max", "minimum_duration", "velocity_min"} & set(rest)
    text = "\n".join(f"{k} = {v if v in ('inf', '-inf') else json.dumps(v)}" for k, v in d.items())  # TOML inf
    path = tmp_path / "moving.toml"
    path.write_text(text + "\n")
    assert fishocp.load(path) == p


@pytest.mark.cli
def test_cli_solves_the_moving_problem_file():
    out = subprocess.run([sys.executable, "-m", "fishocp.cli", "solve", "problems/min_time_jerk_replan_moving.toml",
                          "--json"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["status"] == "optimal" and report["structure"] == "bang-off-bang-acc-end"
    ax = (5.2, 1e-2, -1e-3, 6.0, 0.0, 0.0, 3.955330521114943e-3, 2.0845295640798185e-2, -1e-2, 8e-3, -8e-3)
    assert report["final_time"] == pytest.approx(ruckig_duration([ax]), rel=1e-9)
    (num,) = report["compare"]
    assert num["solver"] == "ipopt" and num["status"] == "optimal"
    assert num["comparison"]["relative_final_time_difference"] < 1e-6


def test_same_moving_state_at_start_and_target():
    # v0 = vf, a0 = af != 0: the +J-first frame has an extra first component (the zero-length move)
    # the -J-first frame lacks, so the components of the two frames must be matched
    ax = (0.0, 0.25, 0.25, 0.5, 0.25, 0.25, 0.1, 1.0, -1.0, 1.0, -1.0)
    sol = problem(ax).solve()
    assert sol.final_time == pytest.approx(12.947686271705797, rel=1e-9)  # ruckig 0.19.4
    assert sol.final_time == pytest.approx(ruckig_duration([ax]), rel=1e-9)
    check_solution(sol, ax)


@st.composite
def on_one_arc(draw):
    """Axes whose target lies on (or next to) a single constant-jerk arc from the start: the same
    moving state shifted in position, or the state ``+-J`` reaches after a time ``t`` (rounded, so
    a hair off the arc).  There one frame of the extremal chain has a single-point component."""
    ax = list(draw(axes(brake=False)))
    p0, v0, a0, J = ax[0], ax[1], ax[2], ax[6]
    vmax, vmin, amax, amin = ax[7:11]
    if v0 == 0.0 and a0 == 0.0:
        v0, a0 = 0.5 * (vmax if draw(st.booleans()) else vmin), 0.5 * (amax if draw(st.booleans()) else amin)
        ax[1], ax[2] = v0, a0
    if draw(st.booleans()):  # the same moving state
        ax[4], ax[5] = v0, a0
        if ax[3] == p0:
            ax[3] = p0 + (amax - amin) ** 3 / J**2
        return tuple(ax)
    j = J if draw(st.booleans()) else -J
    t = draw(st.floats(0.05, 2.0)) * (amax - amin) / J
    af = a0 + j * t
    vf = v0 + a0 * t + 0.5 * j * t * t
    assume(amin < af < amax and vmin < vf < vmax and min(v0 + (a0 * a0 / (2 * J) if a0 > 0 else 0), vf) < vmax)
    pf = p0 + (v0 + (0.5 * a0 + j * t / 6.0) * t) * t
    return (p0, v0, a0, pf, vf, af, *ax[6:])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(on_one_arc())
def test_target_on_one_arc_from_the_start_matches_ruckig(ax):
    compare_with_ruckig(ax)


@pytest.mark.parametrize("moving", [False, True], ids=["rest to rest", "moving"])
def test_batch_refuses_an_unknown_on_error(moving):
    extra = {"start_velocity": [0.1]} if moving else {}
    with pytest.raises(ProblemError, match="`on_error` must be 'raise' or 'mask' .got 'bogus'."):
        MinTimeJerk.batch([0.0], [1.0], 1.0, 1.0, 1.0, on_error="bogus", **extra)


@pytest.mark.parametrize("moving", [False, True], ids=["rest to rest", "moving"])
@pytest.mark.parametrize("field, value", [("velocity_max", [1.0, 10**400]), ("velocity_max", "x"),
                                          ("acceleration_max", 10**400), ("jerk_max", 10**400),
                                          ("start", [0.0, 10**400])])
def test_batch_names_a_bound_that_is_no_float(moving, field, value):
    """A bound beyond the float range or not a number is named as itself -- also where its mirror
    is the symmetric lower bound (it was an OverflowError / ValueError from the mirror)."""
    kw = {"start": [0.0, 0.0], "target": 1.0, "jerk_max": 1.0, field: value}
    if moving:
        kw["start_velocity"] = 0.1
    with pytest.raises(ProblemError, match=f"`{field}` must be a number"):
        MinTimeJerk.batch(**kw)
