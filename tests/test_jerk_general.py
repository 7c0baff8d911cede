"""Time-optimal jerk-limited profiles between arbitrary states (fishocp.methods.jerk_general, jerk_chain, jerk_sync).

Reference: ruckig (Ruckig.calculate, one and two DoF).  Independent checks where ruckig has no
answer: exact rational re-integration (fractions.Fraction) and a fine LP search (scipy HiGHS,
piecewise-constant jerk) for shorter durations.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
import ruckig
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fishocp import ProblemError
from fishocp.methods import jerk_profiles as jp
from fishocp.methods import jerk_sync
from fishocp.methods.jerk_profiles import Structure

INF = math.inf


# --------------------------------------------------------------------------- helpers
def ruckig_duration(*case):
    r = ruckig_solve(*case)
    return None if r is None else r[0]


def ruckig_solve(p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin):
    """ruckig's duration and the end state its own trajectory reaches (None on error)."""
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [p0], [v0], [a0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [pf], [vf], [af]
    inp.max_velocity, inp.min_velocity = [vmax], [vmin]
    inp.max_acceleration, inp.min_acceleration = [amax], [amin]
    inp.max_jerk = [J]
    traj = ruckig.Trajectory(1)
    try:
        res = ruckig.Ruckig(1).calculate(inp, traj)
    except ruckig.RuckigError:
        return None
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        return None
    p, v, a = traj.at_time(traj.duration)
    return traj.duration, (float(p[0]), float(v[0]), float(a[0]))


def arc_extrema(prof):
    """Knot states plus the velocity extrema inside arcs (where the acceleration crosses 0)."""
    d, j = prof.arcs()
    times, states = prof.knots()
    v = list(states[:, 1])
    for k in range(d.size):
        a_s, a_e = states[k, 2], states[k + 1, 2]
        if j[k] != 0.0 and a_s * a_e < 0.0:
            v.append(states[k, 1] - a_s * a_s / (2.0 * j[k]))
    return states, np.array(v)


def check_profile(prof, case, *, end_tol=1e-12, lim_tol=1e-12, brake_ok=True):
    """End state exact and bounds respected (outside the brake pre-phase)."""
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = case
    states, vext = arc_extrema(prof)
    T = prof.final_time
    vpk = max(np.max(np.abs(vext)), abs(v0), abs(vf))
    apk = max(np.max(np.abs(states[:, 2])), abs(a0), abs(af))
    sp = max(abs(p0), abs(pf), abs(pf - p0), vpk * T)
    sv = max(vpk, apk * T)
    sa = max(apk, J * T)
    end = states[-1]
    assert abs(end[0] - pf) <= end_tol * sp, (end, pf, sp)
    assert abs(end[1] - vf) <= end_tol * sv, (end, vf, sv)
    assert abs(end[2] - af) <= end_tol * sa, (end, af, sa)
    d, j = prof.arcs()
    assert np.all(d >= 0.0) and np.all(np.abs(j) <= J * (1 + 1e-15))
    # Bounds hold from the first knot inside the bounds on (a start outside them is first
    # braked; ruckig's brake may leave the velocity above its bound, still heading back).
    # "relative": to the bound, or to the velocity/acceleration swing of the profile when that
    # is larger (a braked start can swing the velocity far beyond the bound first).
    vt = lambda x, hi, lo: (x <= hi + lim_tol * max(abs(hi), sw(x)) + 1e-300) and (  # noqa: E731
        x >= lo - lim_tol * max(abs(lo), sw(x)) - 1e-300)
    vsw = float(np.max(np.abs(vext)))
    asw = float(np.max(np.abs(states[:, 2])))
    sw = lambda x: vsw if x is not None and kind[0] == "v" else asw  # noqa: E731
    kind = ["v"]
    inside = False
    for k in range(d.size + 1):
        pk, vk, ak = states[k]
        if not inside:
            kind[0] = "v"
            inside = vt(vk, vmax, vmin)
            kind[0] = "a"
            inside = inside and vt(ak, amax, amin) and (
                (ak <= 0.0 or vk + ak * ak / (2 * J) <= vmax * (1 + lim_tol)) and
                (ak >= 0.0 or vk - ak * ak / (2 * J) >= vmin * (1 + lim_tol)))
            if not inside:
                assert brake_ok and k < 4, (k, states[k])
                continue
        kind[0] = "v"
        assert vt(vk, vmax, vmin), ("v", k, vk)
        if k < d.size and j[k] != 0.0 and ak * states[k + 1, 2] < 0.0:
            assert vt(vk - ak * ak / (2.0 * j[k]), vmax, vmin), ("v extremum", k)
        kind[0] = "a"
        assert vt(ak, amax, amin), ("a", k, ak)


def exact_end_state(prof):
    """End state by exact rational integration of the float arcs (no rounding at all); a
    plateau/cruise starts from its exact acceleration/velocity, as the profile defines it."""
    if isinstance(prof, jp.Profile):
        d, j, snaps = prof._arcs_snapped()
    else:
        (d, j), snaps = prof.arcs(), None
    p, v, a = (Fraction(float(x)) for x in prof.start)
    for k, (dt, jj) in enumerate(zip(d, j)):
        if snaps is not None and snaps[k] is not None:
            a = Fraction(float(snaps[k][0]))
            if snaps[k][1] is not None:
                v = Fraction(float(snaps[k][1]))
        dt, jj = Fraction(float(dt)), Fraction(float(jj))
        p, v, a = p + v * dt + a * dt**2 / 2 + jj * dt**3 / 6, v + a * dt + jj * dt**2 / 2, a + jj * dt
    return p, v, a


# --------------------------------------------------------------------------- strategies
@st.composite
def cases(draw, brake: bool = True):
    """Random states and asymmetric limits in units, then scaled by a length L and a time tau
    (L in 1e-5..1e5, tau in 1e-2..1e2: ten decades of length, four of time)."""
    L = 10.0 ** draw(st.floats(-5.0, 5.0))
    tau = 10.0 ** draw(st.floats(-2.0, 2.0))
    J = 10.0 ** draw(st.floats(-1.0, 1.0))
    vmax = 10.0 ** draw(st.floats(-1.0, 1.0))
    vmin = -vmax * draw(st.floats(0.3, 3.0))
    amax = 10.0 ** draw(st.floats(-1.0, 1.0))
    amin = -amax * draw(st.floats(0.3, 3.0))
    ext = 1.4 if brake else 1.0

    def state(e):  # rounded to 1e-9 of the unit scale: no meaningless sub-1e-9 components
        v = round(draw(st.one_of(st.just(0.0), st.floats(vmin * e, vmax * e))), 9)
        a = round(draw(st.one_of(st.just(0.0), st.floats(amin * e, amax * e))), 9)
        return min(max(v, vmin * e), vmax * e), min(max(a, amin * e), amax * e)

    v0, a0 = state(ext)
    vf, af = state(1.0)
    p0 = round(draw(st.floats(-1.0, 1.0)), 9)  # no sub-1e-9 fractions of the length scale
    pf = round(draw(st.floats(-1.0, 1.0)), 9)
    sv, sa, sj = L / tau, L / tau**2, L / tau**3
    return (p0 * L, v0 * sv, a0 * sa, pf * L, vf * sv, af * sa, J * sj, vmax * sv, vmin * sv, amax * sa, amin * sa)


# --------------------------------------------------------------------------- against ruckig
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_matches_ruckig_or_named_error(case):
    rk = ruckig_solve(*case)
    T_r = None if rk is None else rk[0]
    try:
        prof = jp.solve_general(*case)
    except ProblemError as err:
        assert T_r is None, f"ruckig solves it ({T_r}) but we raise: {err}"
        assert "no profile reaches the target" in str(err) or "cannot be reached" in str(err) or "must be" in str(err)
        return
    check_profile(prof, case)
    if case[:3] == case[3:6]:  # already at the target: T = 0 (ruckig may return a non-zero loop)
        assert prof.final_time == 0.0 and prof.structure is Structure.REST
        return
    if T_r is not None and prof.final_time != pytest.approx(T_r, rel=1e-9, abs=0.0):
        # Only acceptable when ruckig's own trajectory misses the target by more than 1e-9 of
        # the scale (its tolerances are absolute: a tiny component such as af = 1e-9 m/s^2 is
        # "reached" by a single 1e-9 s arc that leaves v = 5e-19 instead of 0).
        T = max(prof.final_time, T_r)
        J = case[6]
        scales = (abs(case[0]) + abs(case[3]) + J * T**3, abs(case[1]) + abs(case[4]) + J * T**2,
                  abs(case[2]) + abs(case[5]) + J * T)
        miss = max(abs(x - y) / s for x, y, s in zip(rk[1], case[3:6], scales))
        if miss <= 1e-9:
            # ruckig's profile is exact: ours may only be shorter, and then the fine LP search
            # (from an in-bounds start) must confirm that nothing shorter than ours exists
            assert prof.final_time < T_r, (prof.final_time, T_r)
            if prof.brake_time == 0.0:
                T = prof.final_time
                assert _lp_feasible(case, 1.02 * T, N=240)
                assert not any(_lp_feasible(case, f * T, N=240) for f in (0.5, 0.9, 0.99))
        T_r = None
    if T_r is None:  # ruckig has no (exact) answer: exact rational re-integration must land on the target
        p, v, a = exact_end_state(prof)
        T = prof.final_time
        J = case[6]
        sp = abs(case[0]) + abs(case[3]) + abs(float(v)) * T + J * T**3
        assert abs(float(p) - case[3]) <= 1e-11 * sp


def _random_rows(n, seed, ext=1.0):
    rng = np.random.default_rng(seed)
    r = lambda lo, hi: 10 ** rng.uniform(lo, hi, n)  # noqa: E731
    J, vmax, amax = r(-1, 1), r(-1, 1), r(-1, 1)
    vmin, amin = -vmax * rng.uniform(0.3, 3, n), -amax * rng.uniform(0.3, 3, n)

    def state(e):
        v = rng.uniform(0, e, n) * np.where(rng.random(n) < 0.5, vmax, vmin)
        a = rng.uniform(0, e, n) * np.where(rng.random(n) < 0.5, amax, amin)
        return np.where(rng.random(n) < 0.2, 0.0, v), np.where(rng.random(n) < 0.2, 0.0, a)

    v0, a0 = state(ext)
    vf, af = state(1.0)
    return rng.uniform(-1, 1, n), v0, a0, rng.uniform(-1, 1, n), vf, af, J, vmax, vmin, amax, amin


def test_batch_against_ruckig_many_rows():
    """4000 random rows (brake starts included): every row ruckig solves agrees to 1e-9."""
    rows = _random_rows(4000, 11, ext=1.4)
    res = jp.solve_general_batch(*rows, on_error="mask")
    agree = solved_only_by_us = 0
    for i in range(4000):
        case = tuple(float(x[i]) for x in rows)
        T_r = ruckig_duration(*case)
        if T_r is None:
            solved_only_by_us += bool(res.ok[i])
            continue
        assert res.ok[i], case
        assert res.final_time[i] == pytest.approx(T_r, rel=1e-9, abs=0.0), case
        agree += 1
    assert agree > 2500 and solved_only_by_us < 10


# --------------------------------------------------------------------------- cases ruckig rejects that we solve
def _lp_feasible(case, T, N=160):
    """Piecewise-constant jerk on N equal steps reaching the target at T within the bounds?

    Variables are u = j / J in [-1, 1] and every row is scaled by J T^3 (position), J T^2
    (velocity) or J T (acceleration), so all coefficients are O(1/N) (HiGHS drops matrix
    entries below 1e-9).  Velocity/acceleration bounds are imposed at the N step ends.
    """
    from scipy.optimize import linprog

    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = case
    h = T / N
    k = np.arange(1, N + 1)
    i = np.arange(N)
    m = (k[:, None] - i[None, :]).astype(float)  # steps after i up to k
    on = m > 0
    Aa = np.where(on, 1.0 / N, 0.0)  # a_k = a0 + J T * Aa @ u
    Av = np.where(on, (m - 0.5) / N**2, 0.0)  # v_k = v0 + a0 t_k + J T^2 * Av @ u
    Ap = np.where(on, ((m - 1.0) * m / 2.0 + 1.0 / 6.0) / N**3, 0.0)  # p_k = ... + J T^3 * Ap @ u
    t = h * k
    v_off, a_off = v0 + a0 * t, a0 + 0.0 * t
    p_end = p0 + v0 * T + a0 * T * T / 2.0
    sv, sa, sp = J * T**2, J * T, J * T**3
    rows, rhs = [], []
    if math.isfinite(vmax):
        rows.append(Av), rhs.append((vmax - v_off) / sv)
    if math.isfinite(vmin):
        rows.append(-Av), rhs.append((v_off - vmin) / sv)
    if math.isfinite(amax):
        rows.append(Aa), rhs.append((amax - a_off) / sa)
    if math.isfinite(amin):
        rows.append(-Aa), rhs.append((a_off - amin) / sa)
    A_eq = np.vstack((Ap[-1], Av[-1], Aa[-1]))
    b_eq = np.array([(pf - p_end) / sp, (vf - v_off[-1]) / sv, (af - a0) / sa])
    res = linprog(np.zeros(N), A_ub=np.vstack(rows) if rows else None, b_ub=np.concatenate(rhs) if rhs else None,
                  A_eq=A_eq, b_eq=b_eq, bounds=[(-1.0, 1.0)] * N, method="highs")
    if res.status != 0:
        return False
    # the LP answer must really reach the target (re-integrated step by step)
    x = np.array([p0, v0, a0])
    for u in res.x:
        jj = J * u
        x = np.array([x[0] + x[1] * h + x[2] * h * h / 2 + jj * h**3 / 6, x[1] + x[2] * h + jj * h * h / 2, x[2] + jj * h])
    assert abs(x[0] - pf) <= 1e-6 * sp + 1e-9 * abs(pf) and abs(x[1] - vf) <= 1e-6 * sv and abs(x[2] - af) <= 1e-6 * sa
    return True


def test_cases_ruckig_rejects_are_verified():
    """Rows ruckig rejects but we solve (in these random sets: braked starts far outside the
    bounds, long profiles): exact rational re-integration hits the target, the bounds hold
    after the brake, and a fine LP search from the post-brake state finds the main part
    feasible at 1.02 T but at no duration in [0.3, 0.995] T."""
    rows = _random_rows(20000, 0, ext=1.5)
    res = jp.solve_general_batch(*rows, on_error="mask")
    found = []
    for i in np.flatnonzero(res.ok):
        case = tuple(float(x[i]) for x in rows)
        if ruckig_duration(*case) is None:
            found.append((int(i), case))
    assert 0 < len(found) < 20
    for i, case in found[:3]:
        prof = res.profile(i)
        check_profile(prof, case)
        p, v, a = exact_end_state(prof)
        T = prof.final_time
        assert abs(float(p) - case[3]) <= 1e-12 * (abs(case[0]) + abs(case[3]) + max(case[7], -case[8]) * T)
        assert abs(float(v) - case[4]) <= 1e-12 * max(case[7], -case[8])
        nb = int(np.count_nonzero(prof.brake_durations > 0.0))
        start = prof.knots()[1][nb]
        main = (float(start[0]), float(start[1]), float(start[2])) + case[3:]
        Tm = T - prof.brake_time
        lo, hi = case[8] * (1 + 1e-9), case[7] * (1 + 1e-9)
        if not (lo <= start[1] <= hi):
            continue  # the brake left the velocity outside the bounds: no in-bounds LP exists
        assert _lp_feasible(main, Tm * 1.02, N=200), "the LP must find the (slightly longer) profile"
        for frac in np.linspace(0.3, 0.995, 12):
            assert not _lp_feasible(main, Tm * frac, N=200), (case, frac)


def test_lp_fine_search_confirms_optimality():
    """Independent brute-force check of minimality on random in-bounds rows (no brake): the LP
    over piecewise-constant jerks is feasible at 1.02 T and infeasible at every duration in
    [0.3, 0.99] T."""
    rows = _random_rows(400, 17)
    res = jp.solve_general_batch(*rows, on_error="mask")
    idx = [int(i) for i in np.flatnonzero(res.ok & (res.brake_durations.sum(axis=1) == 0.0) & (res.final_time > 0))]
    for i in idx[:3]:
        case = tuple(float(x[i]) for x in rows)
        T = float(res.final_time[i])
        assert _lp_feasible(case, T * 1.02, N=160), case
        for frac in np.linspace(0.3, 0.99, 8):
            assert not _lp_feasible(case, T * frac, N=160), (case, frac)


# --------------------------------------------------------------------------- rest to rest
def test_rest_to_rest_identical_to_the_closed_form():
    """Rest-to-rest rows with symmetric bounds go through the closed form of Eq. 5.33-5.37, bit for bit."""
    rng = np.random.default_rng(3)
    n = 6000
    dist = 10 ** rng.uniform(-3, 2, n)
    jerk = 10 ** rng.uniform(-4, 1, n)
    start = rng.uniform(-10, 10, n)
    target = start + rng.choice([-1.0, 1.0], n) * dist
    tj = np.cbrt(dist / (2 * jerk))
    acc = np.where(rng.random(n) < 0.3, INF, jerk * tj * 10 ** rng.uniform(-3, 0.5, n))
    vel = np.where(rng.random(n) < 0.3, INF, jerk * tj * tj * 10 ** rng.uniform(-3, 0.5, n))
    ref = jp.solve_batch(start, target, jerk, acc, vel)
    gen = jp.solve_general_batch(start, 0.0, 0.0, target, 0.0, 0.0, jerk, vel, None, acc, None)
    np.testing.assert_array_equal(gen.final_time, ref[0])
    np.testing.assert_array_equal(gen.durations, ref[2])
    np.testing.assert_array_equal(gen.code, ref[1])
    assert [s.value for s in jp.STRUCTURES[:4]] == ["bang-bang", "bang-off-bang", "bang-bang-acc", "bang-off-bang-acc"]
    # an asymmetric bound takes the general path: the same times where the other side is inactive
    asym = jp.solve_general_batch(start[:500], 0.0, 0.0, target[:500], 0.0, 0.0, jerk[:500], vel[:500],
                                  -2 * vel[:500], acc[:500], -2 * acc[:500])
    both = ~np.isinf(vel[:500]) | ~np.isinf(acc[:500])
    assert np.all(asym.final_time <= ref[0][:500] * (1 + 1e-12))
    assert np.all(asym.final_time[~both] == pytest.approx(ref[0][:500][~both], rel=1e-12))


def test_sample_at_final_time_is_the_target_for_huge_cruise():
    """T / T_jerk >= 2.5e12 used to give a mid-phase acceleration at t = T."""
    prof = jp.solve_profile(0.0, 1e13, 1.0, velocity_max=1.0)  # Tj = 1 s, cruise ~1e13 s
    assert prof.final_time / prof.durations[0] > 2.5e12
    x = prof.evaluate([prof.final_time])[0]
    assert x.tolist() == [1e13, 0.0, 0.0, 0.0]
    g = jp.solve_general(0.0, 0.0, 0.0, 1e13, 0.0, 0.0, 1.0, 1.0, -2.0, 5.0, -5.0)
    assert g.evaluate([g.final_time])[0].tolist() == [1e13, 0.0, 0.0, 0.0]
    # inside the last arc the time is clamped to the arc: never past the target's acceleration
    t = np.nextafter(g.final_time, 0.0)
    assert abs(g.evaluate([t])[0, 2]) <= 1.0 * 1e-3 * 1.0 + 1e-300 + 5e-3


# --------------------------------------------------------------------------- families, brake, errors
def test_every_family_is_reached():
    rows = _random_rows(6000, 21, ext=1.4)
    res = jp.solve_general_batch(*rows, on_error="mask")
    names = set(res.structure[res.ok].tolist())
    for s in ["bang-bang", "bang-off-bang", "bang-bang-acc", "bang-off-bang-acc", "bang-bang-acc-start",
              "bang-bang-acc-end", "bang-off-bang-acc-start", "bang-off-bang-acc-end", "brake, bang-bang",
              "brake, bang-off-bang"]:
        assert s in names, s


def test_brake_prephase_then_limits():
    case = (0.0, 2.0, 0.2, 1.0, 0.0, 0.0, 1.0, 1.0, -0.8, 0.6, -0.9)  # v0 above v_max
    prof = jp.solve_general(*case)
    assert prof.structure.value.startswith("brake, ")
    assert prof.final_time == pytest.approx(ruckig_duration(*case), rel=1e-9)
    check_profile(prof, case)


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(p0=math.nan), "p0"), (dict(vf=INF), "vf"), (dict(jerk_max=0.0), "jerk_max"),
        (dict(jerk_max=INF), "jerk_max"), (dict(v_max=-1.0), "v_max"), (dict(v_min=0.5), "v_min"),
        (dict(a_max=math.nan), "a_max"), (dict(a_min=1.0), "a_min"), (dict(vf=3.0), "vf"), (dict(af=-5.0), "af"),
    ],
)
def test_invalid_input_names_the_field(kw, field):
    args = dict(p0=0.0, v0=0.0, a0=0.0, pf=1.0, vf=0.0, af=0.0, jerk_max=1.0, v_max=2.0, v_min=-2.0, a_max=1.0, a_min=-1.0)
    args.update(kw)
    with pytest.raises(ProblemError, match=f"`{field}`"):
        jp.solve_general(**args)
    assert issubclass(ProblemError, ValueError)


def test_unrecoverable_and_batch_index():
    # target acceleration that can only be reached after undershooting v_min
    case = (-0.6085, 0.2267, 1.085, 0.1442, -0.2142, 1.5748, 8.113, 0.3407, -0.3597, 1.9624, -5.1642)
    assert ruckig_duration(*case) is None
    with pytest.raises(ProblemError, match="`af` = 1.5748 cannot be reached"):
        jp.solve_general(*case)
    with pytest.raises(ProblemError, match="index 1"):
        jp.solve_general_batch([0.0, 0.0], 0.0, 0.0, 1.0, 0.0, 0.0, [1.0, -1.0], 1.0)
    res = jp.solve_general_batch([0.0, case[0]], [0.0, case[1]], [0.0, case[2]], [1.0, case[3]], [0.0, case[4]],
                                 [0.0, case[5]], [1.0, case[6]], [1.0, case[7]], [-1.0, case[8]], [1.0, case[9]],
                                 [-1.0, case[10]], on_error="mask")
    assert res.ok.tolist() == [True, False] and math.isnan(res.final_time[1])


def test_start_equals_target_is_rest():
    res = jp.solve_general_batch(1.0, 0.5, 0.1, 1.0, 0.5, 0.1, 1.0, 2.0, None, 1.0, None)
    assert res.final_time.tolist() == [0.0] and res.structure.tolist() == ["rest"]


# --------------------------------------------------------------------------- prescribed duration
@settings(max_examples=30, deadline=None)
@given(cases(brake=False), st.floats(1.0, 4.0))
def test_minimum_duration_hits_target_at_T(case, factor):
    try:
        prof = jp.solve_general(*case)
    except ProblemError:
        return
    T = prof.final_time * factor
    try:
        q = jp.minimum_duration(*case, duration=T)
    except ProblemError as err:
        assert "blocked" in str(err)
        return
    assert q.final_time == pytest.approx(T, rel=1e-14)
    check_profile(q, case, end_tol=1e-11)
    if prof.final_time > 0.0:
        with pytest.raises(ProblemError, match="minimum time"):
            jp.minimum_duration(*case, duration=prof.final_time * 0.9)


def test_minimum_duration_families():
    case = (0.0, 0.5, 0.2, 1.0, -0.1, 0.3, 1.0, 1.0, -0.8, 0.6, -0.9)
    tmin = jp.solve_general(*case).final_time
    assert jp.minimum_duration(*case, duration=tmin).structure is Structure.BANG_BANG_ACC_END
    q = jp.minimum_duration(*case, duration=2 * tmin)
    assert q.structure is Structure.BLEND and 0.0 < q.blend < 1.0
    rest = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, None, 1.0, None)
    h = jp.minimum_duration(*rest, duration=10.0)          # a resting target: moves for the whole 10 s,
    assert h.structure is Structure.BLEND and h.final_time == pytest.approx(10.0, rel=1e-15)
    np.testing.assert_allclose(h.knots()[1][-1], [1.0, 0.0, 0.0], atol=1e-14)
    assert h.durations[-1] > 0.0 and h.jerks[-1] != 0.0       # not an early arrival held until T


# --------------------------------------------------------------------------- synchronisation
def test_time_sync_finishes_together():
    rows = _random_rows(200, 8)
    axes = [tuple(float(x[i]) for x in rows) for i in range(200)]
    ok_axes = []
    for ax in axes:
        try:
            jp.solve_general(*ax)
            ok_axes.append(ax)
        except ProblemError:
            pass
    for k in range(0, 30, 3):
        group = ok_axes[k:k + 3]
        s = jp.synchronize(group)
        assert s.mode == "time"
        assert s.duration >= max(jp.solve_general(*ax).final_time for ax in group) * (1 - 1e-12)
        for ax, q in zip(group, s.profiles):
            assert q.final_time == pytest.approx(s.duration, rel=1e-13)
            check_profile(q, ax, end_tol=1e-11)


def test_time_sync_skips_blocked_interval():
    """Axis 2 can take [1.392, 1.765] s or >= 2.452 s (a blocked interval found by the
    candidate/lens analysis); axis 1 needs >= 2.0 s: the common duration is the end of the
    blocked interval, and ruckig's own 2-DoF time synchronisation agrees."""
    ax2 = (0.961, -0.1877, -0.3027, 0.4143, -0.2835, 0.753, 1.6196, 0.1724, -0.4727, 0.9029, -1.9502)
    ax1 = (0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 1.0, 10.0, -10.0, 10.0, -10.0)  # bang-bang, T = (32 D / J)^(1/3) = 2
    ct = jerk_sync.candidate_durations(ax2)
    assert len(ct) == 3 and ct[0] < ct[1] < 2.0 < ct[2]
    assert jerk_sync.feasible_duration(ax2, 0.5 * (ct[0] + ct[1])) and not jerk_sync.feasible_duration(ax2, 2.0)
    s = jp.synchronize([ax1, ax2])
    assert s.duration == pytest.approx(ct[2], rel=1e-12)
    for ax, q in zip((ax1, ax2), s.profiles):
        assert q.final_time == pytest.approx(s.duration, rel=1e-13)
        check_profile(q, ax, end_tol=1e-11)
    inp = ruckig.InputParameter(2)
    axes = (ax1, ax2)
    for name, k in (("current_position", 0), ("current_velocity", 1), ("current_acceleration", 2),
                    ("target_position", 3), ("target_velocity", 4), ("target_acceleration", 5), ("max_jerk", 6),
                    ("max_velocity", 7), ("min_velocity", 8), ("max_acceleration", 9), ("min_acceleration", 10)):
        setattr(inp, name, [ax[k] for ax in axes])
    traj = ruckig.Trajectory(2)
    ruckig.Ruckig(2).calculate(inp, traj)
    assert s.duration == pytest.approx(traj.duration, rel=1e-9)


def test_phase_sync_collinear_and_fallback():
    a = (0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, None, 1.0, None)
    b = (1.0, -0.05, 0.0, 0.5, 0.0, 0.0, 1.0, 1.0, None, 1.0, None)  # = -0.5 x axis a
    s = jp.synchronize([a, b], mode="phase")
    assert s.mode == "phase"
    for ax, q in zip((a, b), s.profiles):
        axn = tuple(x if x is not None else -1.0 for x in ax)
        assert q.final_time == pytest.approx(s.duration, rel=1e-14)
        check_profile(q, axn, end_tol=1e-11)
    x = s.profiles[0].evaluate(np.linspace(0, s.duration, 50))
    y = s.profiles[1].evaluate(np.linspace(0, s.duration, 50))
    np.testing.assert_allclose(y[:, 1:], -0.5 * x[:, 1:], atol=1e-13)
    c = (0.0, 0.0, 0.0, 1.0, 0.3, 0.0, 1.0, 1.0, None, 1.0, None)  # not collinear with a
    s2 = jp.synchronize([a, c], mode="phase")
    assert s2.mode == "time" and "not collinear" in s2.message


def test_one_instant_is_sampled_as_an_array_of_instants() -> None:
    """``Profile.evaluate`` at one instant (a float: computed on Python floats) equals the array
    path's row bit for bit -- at knots, inside arcs, at 0, at and beyond the final time, before 0 --
    for braked, plateau and cruise profiles; and the cached knots are copies, not the cache."""
    rng = np.random.default_rng(8)
    cases = [(0.0, 0.3, 0.1, 1.0, 0.1, 0.0, 1.0, 0.8, -0.8, 0.5, -0.5),  # acceleration plateau
             (0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 1.0, 1.0, -0.5, 2.0, -1.0),  # cruise, asymmetric bounds
             (0.0, 1.3, 0.0, 2.0, 0.2, 0.1, 1.0, 1.0, -1.0, 1.0, -1.0)]  # braked start
    for row in cases:
        prof = jp.solve_general(*row)
        times, _ = prof.knots()
        T = prof.final_time
        instants = np.concatenate((times, rng.uniform(0.0, T, 40), [-1.0, 0.0, T, T * (1 + 1e-15), 2 * T,
                                                                     np.nextafter(T, 0.0)]))
        ref = prof.evaluate(instants)
        for t, want in zip(instants.tolist(), ref):
            np.testing.assert_array_equal(prof.evaluate(t), want[None, :])
            np.testing.assert_array_equal(prof.evaluate(np.float64(t)), want[None, :])
        for chunk in np.array_split(instants, 8):  # a few instants at once take the float path too
            np.testing.assert_array_equal(prof.evaluate(chunk), prof.evaluate(np.tile(chunk, 3))[:chunk.size])
        np.testing.assert_array_equal(prof.evaluate(list(instants[:5])), ref[:5])
        assert prof.evaluate(math.nan).shape == (1, 4) and prof.evaluate([[0.5, 1.0]]).shape == (2, 4)
        k_times, k_states = prof.knots()
        k_states[:] = np.nan  # a caller's copy: the profile's own knots are untouched
        np.testing.assert_array_equal(prof.evaluate(instants), ref)
