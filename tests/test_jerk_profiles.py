"""Tests of the closed-form rest-to-rest jerk-limited profiles (fishocp.methods.jerk_profiles)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import ruckig
from hypothesis import given, settings
from hypothesis import strategies as st

from fishocp.methods import jerk_profiles as jp
from fishocp.methods.jerk_profiles import JerkProfile, Structure, solve_batch, solve_profile

INF = math.inf
RTOL = 1e-12
N_ARCS = {Structure.BANG_BANG: 3, Structure.BANG_OFF_BANG: 5, Structure.BANG_BANG_ACC: 5, Structure.BANG_OFF_BANG_ACC: 7}


# --------------------------------------------------------------------------- strategies
# Size caps: distances 1e-3..1e2 m and J in 1e-4..10 m/s^3 span the buoyancy-device use
# (J ~ 4e-3, D ~ 0.01..2 m) with margin on both sides.  A and V are drawn *relative* to the
# peaks of the unconstrained bang-bang profile, with factors 1e-3..3: below 1e-3 the
# plateau/cruise is > 1e3 times the jerk phase and the profile degenerates towards a
# velocity step, which adds nothing; above 1 the bound is inactive, so factors up to 3
# (and inf) exercise both sides of every switch of structure.  Absolute values then stay
# within ~1e-10..1e3, far from overflow/underflow in the cubes of the formulas.
def _free_peaks(dist: float, jerk: float) -> tuple[float, float]:
    """Peak |v| (m/s) and |a| (m/s^2) of the profile with no A/V bound: Tj = (D / 2J)^(1/3)."""
    tj = (dist / (2.0 * jerk)) ** (1.0 / 3.0)
    return jerk * tj * tj, jerk * tj


@st.composite
def instances(draw: st.DrawFn) -> tuple[float, float, float, float, float]:
    dist = 10.0 ** draw(st.floats(-3.0, 2.0))
    jerk = 10.0 ** draw(st.floats(-4.0, 1.0))
    start = draw(st.one_of(st.just(0.0), st.floats(-100.0, 100.0)))
    target = start + draw(st.sampled_from([1.0, -1.0])) * dist
    if target == start:  # cannot happen with these ranges; guards the precondition
        target = start + dist
    v_free, a_free = _free_peaks(dist, jerk)
    factor = st.one_of(st.just(INF), st.floats(-3.0, 0.5).map(lambda e: 10.0**e))
    return start, target, jerk, a_free * draw(factor), v_free * draw(factor)


def _scales(prof: JerkProfile) -> tuple[float, float, float]:
    """Error scales for position (m), velocity (m/s) and acceleration (m/s^2)."""
    dist = abs(prof.target - prof.start)
    return max(dist, abs(prof.start), abs(prof.target)), abs(prof.peak_velocity), abs(prof.peak_acceleration)


# --------------------------------------------------------------------------- boundary conditions and bounds
@settings(max_examples=300, deadline=None)
@given(instances())
def test_boundary_conditions_and_bounds(case: tuple[float, float, float, float, float]) -> None:
    start, target, jerk, acc, vel = case
    prof = solve_profile(start, target, jerk, acc, vel)
    sp, sv, sa = _scales(prof)
    times, states = prof.knots()

    assert np.all(prof.durations > 0.0)
    assert prof.durations.size == prof.jerks.size == N_ARCS[prof.structure]
    np.testing.assert_array_equal(np.abs(prof.jerks[prof.jerks != 0.0]), jerk)
    assert states[0].tolist() == [start, 0.0, 0.0]
    assert abs(states[-1, 0] - target) <= RTOL * sp
    assert abs(states[-1, 1]) <= RTOL * sv
    assert abs(states[-1, 2]) <= RTOL * sa
    assert times[-1] == pytest.approx(prof.final_time, rel=1e-15)

    t = np.concatenate((np.linspace(0.0, prof.final_time, 2001), times, [prof.final_time / 2]))
    x = prof.evaluate(t)
    sign = math.copysign(1.0, target - start)
    assert np.max(np.abs(x[:, 1])) <= vel * (1 + RTOL)
    assert np.max(np.abs(x[:, 2])) <= acc * (1 + RTOL)
    assert np.max(np.abs(x[:, 3])) == jerk
    assert np.min(sign * x[:, 1]) >= -RTOL * sv  # rest-to-rest optimum never reverses
    assert abs(prof.peak_velocity) <= vel * (1 + RTOL) and abs(prof.peak_acceleration) <= acc * (1 + RTOL)
    assert abs(x[-1, 1]) == pytest.approx(abs(prof.peak_velocity), rel=1e-12)  # v(T/2) is the peak

    # Structure names the bounds that are active.
    reached_v = abs(prof.peak_velocity) >= vel * (1 - 1e-9)
    reached_a = abs(prof.peak_acceleration) >= acc * (1 - 1e-9)
    if prof.structure in (Structure.BANG_OFF_BANG, Structure.BANG_OFF_BANG_ACC):
        assert reached_v
    if prof.structure in (Structure.BANG_BANG_ACC, Structure.BANG_OFF_BANG_ACC):
        assert reached_a
    if prof.structure is Structure.BANG_BANG:
        assert prof.durations.size == 3


# --------------------------------------------------------------------------- agreement with ruckig
def _ruckig(start: float, target: float, jerk: float, acc: float, vel: float) -> ruckig.Trajectory:
    """Ruckig's time-optimal trajectory.  Ruckig needs finite limits: an inf bound is passed
    as 10x the corresponding peak of the unconstrained profile, which no constrained optimum
    exceeds (adding a bound only lowers the peaks), so the stand-in is never active."""
    v_free, a_free = _free_peaks(abs(target - start), jerk)
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [start], [target]
    inp.current_velocity = inp.current_acceleration = [0.0]
    inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity = [vel if math.isfinite(vel) else 10.0 * v_free]
    inp.max_acceleration = [acc if math.isfinite(acc) else 10.0 * a_free]
    inp.max_jerk = [jerk]
    traj = ruckig.Trajectory(1)
    try:
        result = ruckig.Ruckig(1).calculate(inp, traj)
    except ruckig.RuckigError:
        # ruckig 0.19.4 fails ("error in step 1") in ~13 % of the instances whose A equals the
        # unconstrained peak acceleration to the last bit (2 A^3 / J^2 == D).  Retry with A
        # widened by 1e-14 relative; T is Lipschitz in A, so it moves by ~1e-14 << 1e-9.
        if not abs(acc - a_free) <= 1e-12 * a_free:
            raise
        inp.max_acceleration = [acc * (1 + 1e-14)]
        result = ruckig.Ruckig(1).calculate(inp, traj)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished), result
    return traj


@settings(max_examples=300, deadline=None)
@given(instances())
def test_matches_ruckig(case: tuple[float, float, float, float, float]) -> None:
    prof = solve_profile(*case)
    traj = _ruckig(*case)
    assert prof.final_time == pytest.approx(traj.duration, rel=1e-9, abs=0)
    # The optimum is unique, so the whole trajectory must agree, not only its length.
    sp, sv, sa = _scales(prof)
    t = np.linspace(0.0, prof.final_time, 23)
    ours = prof.evaluate(t)
    theirs = np.array([np.ravel(traj.at_time(float(ti))) for ti in t])
    np.testing.assert_allclose(ours[:, 0], theirs[:, 0], rtol=0, atol=1e-9 * sp)
    np.testing.assert_allclose(ours[:, 1], theirs[:, 1], rtol=0, atol=1e-8 * sv)
    np.testing.assert_allclose(ours[:, 2], theirs[:, 2], rtol=0, atol=1e-8 * sa)


# --------------------------------------------------------------------------- seed cases (dissertation)
P_ATM, RHO, G, MASS, U_MAX, K_S = 101325.0, 997.0, 9.8, 0.5, 1e-6, 0.3
V_SEED = 0.0208  # m/s, velocity bound of Eq. 5.24


def _seed_jerk(z0: float) -> float:
    """Jerk bound of Eq. 5.27, J = K_s c1 u_max / (P_atm + rho g z0), c1 = P_atm rho g / m."""
    c1 = P_ATM * RHO * G / MASS
    return K_S * c1 * U_MAX / (P_ATM + RHO * G * z0)


def test_seed_bang_bang() -> None:
    """Depth change 5 -> 5.05 m of the buoyancy device, no acceleration bound.

    c1 = 101325 * 997 * 9.8 / 0.5 = 1.98001e9, so at z0 = 5 m
    J = 0.3 * 1.98001e9 * 1e-6 / (101325 + 997 * 9.8 * 5) = 594.0 / 150178 = 3.9553e-3 m/s^3
    (quoted as ~3.957e-3).  The unconstrained peak velocity is
    vp = (D sqrt(J) / 2)^(2/3) = (0.05 * 0.06289 / 2)^(2/3) = 0.01352 m/s < V = 0.0208 m/s,
    so the profile is bang-bang with 4 Tj = 4 (D / 2J)^(1/3), i.e. T = (32 D / J)^(1/3) = 7.396 s.
    """
    jerk = _seed_jerk(5.0)
    assert jerk == pytest.approx(3.957e-3, rel=1e-3)
    dist = 0.05
    assert (dist * math.sqrt(jerk) / 2) ** (2 / 3) < V_SEED
    for start, target in ((5.0, 5.05), (5.05, 5.0)):
        prof = solve_profile(start, target, jerk, velocity_max=V_SEED)
        assert prof.structure is Structure.BANG_BANG
        assert prof.final_time == pytest.approx((32 * dist / jerk) ** (1 / 3), rel=1e-14)
        tj = (dist / (2 * jerk)) ** (1 / 3)
        np.testing.assert_allclose(prof.durations, [tj, 2 * tj, tj], rtol=1e-14)
        np.testing.assert_array_equal(prof.jerks, math.copysign(jerk, target - start) * np.array([1, -1, 1]))


def test_seed_bang_off_bang() -> None:
    """Depth change 5 -> 6 m, same J; the velocity bound V = 0.0208 m/s is reached (Eq. 5.37).

    Unconstrained vp = (1 * 0.06289 / 2)^(2/3) = 0.0996 m/s > V, so the profile cruises at V:
    Tj = sqrt(V / J) = 2.293 s, the ramps cover V * 2 Tj = 0.0954 m, the cruise lasts
    Tv = D / V - 2 Tj = 43.49 s, and T = 4 Tj + Tv = D / V + 2 sqrt(V / J) = 52.66 s.
    """
    jerk, dist = _seed_jerk(5.0), 1.0
    assert (dist * math.sqrt(jerk) / 2) ** (2 / 3) > V_SEED
    tj = math.sqrt(V_SEED / jerk)
    for start, target in ((5.0, 6.0), (6.0, 5.0)):
        prof = solve_profile(start, target, jerk, velocity_max=V_SEED)
        assert prof.structure is Structure.BANG_OFF_BANG
        assert prof.final_time == pytest.approx(dist / V_SEED + 2 * tj, rel=1e-14)
        np.testing.assert_allclose(prof.durations, [tj, tj, dist / V_SEED - 2 * tj, tj, tj], rtol=1e-13)
        np.testing.assert_array_equal(prof.jerks, math.copysign(jerk, target - start) * np.array([1, -1, 0, -1, 1]))
        assert abs(prof.peak_velocity) == pytest.approx(V_SEED, rel=1e-14)


# --------------------------------------------------------------------------- other structures, boundaries
def test_acceleration_plateau_structures() -> None:
    """J = 1, A = 0.3, D = 1: 2 A^3 / J^2 = 0.054 < D so the plateau appears; the quadratic
    vp^2 / A + vp A / J = D gives vp = 0.5046 m/s, so V = 0.2 cruises and V = 1 does not."""
    vp = 0.3 * (-0.3 + math.sqrt(0.09 + 4 / 0.3)) / 2
    prof = solve_profile(0.0, 1.0, 1.0, 0.3, 1.0)
    assert prof.structure is Structure.BANG_BANG_ACC
    np.testing.assert_allclose(prof.durations, [0.3, vp / 0.3 - 0.3, 0.6, vp / 0.3 - 0.3, 0.3], rtol=1e-14)
    prof = solve_profile(0.0, 1.0, 1.0, 0.3, 0.2)
    assert prof.structure is Structure.BANG_OFF_BANG_ACC
    ta, ramp = 0.2 / 0.3 - 0.3, 0.2 * (0.6 + (0.2 / 0.3 - 0.3))
    np.testing.assert_allclose(prof.durations, [0.3, ta, 0.3, (1 - ramp) / 0.2, 0.3, ta, 0.3], rtol=1e-14)


@pytest.mark.parametrize("which", ["acc", "vel", "vel-plateau", "corner"])
def test_continuous_across_switch(which: str) -> None:
    """Exactly at a switching distance the structure is the simpler one, no zero-length arc
    appears, and the durations move by O(delta) when the distance is perturbed by delta."""
    jerk, acc, vel = 2.0, 0.5, INF
    expected = Structure.BANG_BANG
    if which == "acc":  # D = 2 A^3 / J^2 touches |a| = A
        dist = 2 * acc**3 / jerk**2
    elif which == "vel":  # D = 2 V^(3/2) / sqrt(J) touches |v| = V (no plateau)
        acc, vel = INF, 0.1
        dist = 2 * vel**1.5 / math.sqrt(jerk)
    elif which == "vel-plateau":  # D = V (A / J + V / A) touches |v| = V with a plateau
        vel = 0.4
        dist = vel * (acc / jerk + vel / acc)
        expected = Structure.BANG_BANG_ACC
    else:  # V = A^2 / J and D = 2 A^3 / J^2: all three bounds touched at once
        vel = acc**2 / jerk
        dist = 2 * acc**3 / jerk**2
    delta = 1e-9
    profs = [solve_profile(0.0, dist * (1 + s * delta), jerk, acc, vel) for s in (-1, 0, 1)]
    assert profs[1].structure is expected and np.all(profs[1].durations > 0)
    times = [p.final_time for p in profs]
    assert abs(times[2] - times[0]) <= 10 * delta * times[1]
    _, states = profs[1].knots()
    assert abs(states[-1, 0] - dist) <= RTOL * dist and abs(states[-1, 1]) <= RTOL * abs(profs[1].peak_velocity)
    t = np.linspace(0, times[1], 101)
    np.testing.assert_allclose(profs[0].evaluate(t)[:, :3], profs[1].evaluate(t)[:, :3], atol=1e-7 * dist)


# --------------------------------------------------------------------------- batch
def test_batch_matches_scalar() -> None:
    rng = np.random.default_rng(12345)
    n = 3000
    dist = 10 ** rng.uniform(-3, 2, n)
    jerk = 10 ** rng.uniform(-4, 1, n)
    start = rng.uniform(-10, 10, n)
    target = start + rng.choice([-1.0, 1.0], n) * dist
    v_free, a_free = _free_peaks(dist, jerk)
    acc = np.where(rng.random(n) < 0.3, INF, a_free * 10 ** rng.uniform(-3, 0.5, n))
    vel = np.where(rng.random(n) < 0.3, INF, v_free * 10 ** rng.uniform(-3, 0.5, n))
    final_time, code, slots = solve_batch(start, target, jerk, acc, vel)
    assert final_time.shape == code.shape == (n,) and slots.shape == (n, 7) and code.dtype == np.int8
    codes = list(Structure)
    for i in range(n):
        prof = solve_profile(start[i], target[i], jerk[i], acc[i], vel[i])
        assert codes[code[i]] is prof.structure
        assert final_time[i] == pytest.approx(prof.final_time, rel=1e-12)
        assert slots[i].sum() == pytest.approx(final_time[i], rel=1e-12)
        # Rebuild the arcs from the 7-slot layout: drop empty slots, merge equal neighbours.
        arcs: list[list[float]] = []
        for d, u in zip(slots[i], [1, 0, -1, 0, -1, 0, 1]):
            if d > 0 and arcs and arcs[-1][1] == u:
                arcs[-1][0] += d
            elif d > 0:
                arcs.append([d, u])
        np.testing.assert_allclose([a[0] for a in arcs], prof.durations, rtol=1e-12)
        np.testing.assert_array_equal(np.sign(target[i] - start[i]) * np.array([a[1] for a in arcs]), np.sign(prof.jerks))
    assert set(code.tolist()) == {0, 1, 2, 3}  # every structure is exercised


def test_batch_broadcasts() -> None:
    final_time, code, slots = solve_batch(np.zeros((2, 3)), [[1.0], [-2.0]], 0.5, velocity_max=[INF, 0.3, 0.1])
    assert final_time.shape == (6,)
    for k, (p1, v) in enumerate([(p1, v) for p1 in (1.0, -2.0) for v in (INF, 0.3, 0.1)]):
        assert final_time[k] == pytest.approx(solve_profile(0.0, p1, 0.5, velocity_max=v).final_time, rel=1e-12)
    t0, c0, s0 = solve_batch(1.0, 1.0, 1.0)  # start == target: documented zero profile
    assert t0.tolist() == [0.0] and c0.tolist() == [0] and not s0.any()


@pytest.mark.parametrize("compiled", [None, False], ids=["default", "numpy"])
def test_batch_blocks_equal_whole_batch_formulas(compiled) -> None:
    """solve_batch works in blocks and skips the plateau formulas where every A is inf; the
    numbers must be exactly those of the formulas evaluated on the whole batch at once, for
    blocks of either kind, a block that mixes them, the short last block, and rows with
    inf/NaN bounds or start == target."""
    rng = np.random.default_rng(7)
    block = jp._BLOCK
    n = 3 * block + 123  # the last block is short
    dist = 10 ** rng.uniform(-3, 2, n)
    dist[::997] = 0.0
    jerk = 10 ** rng.uniform(-4, 1, n)
    start = rng.uniform(-10, 10, n)
    target = start + rng.choice([-1.0, 1.0], n) * dist
    v_free, a_free = _free_peaks(np.abs(target - start), jerk)
    acc = a_free * 10 ** rng.uniform(-3, 0.5, n)
    acc[: 2 * block] = INF  # blocks 0 and 1 take the A = inf path ...
    acc[block: block + 5] = (1e-3, 1e-2, 1e-1, math.nan, -INF)  # ... but block 1 mixes in a few finite A
    acc[rng.random(n) < 0.3] = INF  # block 2 and the short block mix inf and finite A
    acc[rng.random(n) < 0.01] = math.nan
    vel = np.where(rng.random(n) < 0.3, INF, v_free * 10 ** rng.uniform(-3, 0.5, n))
    vel[rng.random(n) < 0.01] = math.nan
    final_time, code, slots = solve_batch(start, target, jerk, acc, vel, compiled=compiled)

    tj, ta, tv = jp._phase_times(np.abs(target - start), jerk, acc, vel)
    np.testing.assert_array_equal(final_time, 4.0 * tj + 2.0 * ta + tv)
    np.testing.assert_array_equal(code, ((tv > 0.0) + 2 * (ta > 0.0)).astype(np.int8))
    np.testing.assert_array_equal(slots, np.stack((tj, ta, tj, tv, tj, ta, tj), axis=1))
    assert not np.signbit(slots[slots == 0.0]).any()  # empty slots are +0.0, never -0.0
    assert slots.flags.c_contiguous and final_time.dtype == slots.dtype == np.float64
    # Scalar (broadcast) bounds and an empty batch.
    ft_scalar, _, _ = solve_batch(start, target, jerk, INF, 0.02, compiled=compiled)
    tj, ta, tv = jp._phase_times(np.abs(target - start), jerk, np.full(n, INF), np.full(n, 0.02))
    np.testing.assert_array_equal(ft_scalar, 4.0 * tj + 2.0 * ta + tv)
    empty = solve_batch(np.zeros(0), np.zeros(0), 1.0, compiled=compiled)
    assert [a.shape for a in empty] == [(0,), (0,), (0, 7)]


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x).view(np.int64 if x.dtype == np.float64 else np.int8)


@pytest.mark.parametrize("n", [1, 2, 7, 3 * jp._BLOCK + 5])
def test_compiled_kernel_is_the_numpy_path_bit_for_bit(n) -> None:
    """The compiled kernel (built by the package's install) against the numpy path: every output
    bit for bit, with A = inf throughout (its two-rows-per-step loop and the odd tail), with
    finite, inf, NaN and negative bounds mixed, broadcast scalars and a partial broadcast."""
    pytest.importorskip("fishocp.methods._jerk_rest_c")
    rng = np.random.default_rng(n)
    dist = 10 ** rng.uniform(-3, 2, n)
    dist[::5] = 0.0
    jerk = 10 ** rng.uniform(-4, 1, n)
    start = rng.uniform(-10, 10, n)
    target = start + rng.choice([-1.0, 1.0], n) * dist
    v_free, a_free = _free_peaks(np.abs(target - start), jerk)
    vel = np.where(rng.random(n) < 0.3, INF, v_free * 10 ** rng.uniform(-3, 0.5, n))
    acc = np.where(rng.random(n) < 0.3, INF, a_free * 10 ** rng.uniform(-3, 0.5, n))
    odd = acc.copy()
    odd[rng.random(n) < 0.05] = math.nan
    odd[rng.random(n) < 0.05] = -1.0
    cases = [(start, target, jerk, INF, vel), (start, target, jerk, acc, vel), (start, target, jerk, odd, vel),
             (start, target, jerk, np.full(n, INF), vel), (0.0, target, 0.01, INF, 0.02),
             (start, target, jerk, acc, INF)]
    if n == 7:  # a partial broadcast: (7, 1) against (1, 3)
        cases.append((start[:, None], target[:, None], jerk[:, None], [INF, 1.0, 0.1], [[0.02, INF, 1.0]]))
    for args in cases:
        ours = solve_batch(*args, checks=True, compiled=True)
        ref = solve_batch(*args, checks=True, compiled=False)
        for x, y in zip(ours[:4], ref[:4]):
            assert x.shape == y.shape and x.dtype == y.dtype
            np.testing.assert_array_equal(_bits(x), _bits(y))
        assert ours[4] == ref[4]


def test_batch_flags_name_each_rule() -> None:
    """``checks=True`` flags each broken rule (the bits of KERNEL_FLAGS), on either path."""
    ok = dict(start=[0.0, 1.0, 2.0], target=[1.0, 0.0, 3.0], jerk_max=[1.0, 2.0, 3.0], acceleration_max=INF,
              velocity_max=[1.0, INF, 0.5])
    bad = [("start", [0.0, math.nan, 2.0]), ("jerk_max", [1.0, 0.0, 3.0]), ("acceleration_max", [1.0, -1.0, INF]),
           ("velocity_max", [1.0, math.nan, 1.0]), ("target", [1.0, 1.0, 3.0])]
    for compiled in ([None, False] if jp._rest_kernel is not None else [False]):
        assert solve_batch(*ok.values(), checks=True, compiled=compiled)[4] == 0
        for k, (name, value) in enumerate(bad):
            args = dict(ok, **{name: value})
            flags = solve_batch(*args.values(), checks=True, compiled=compiled)[4]
            assert flags & ~jp.RANGE_FLAG == 1 << k, (name, compiled)  # an invalid row may be out of range too


# --------------------------------------------------------------------------- evaluate
@settings(max_examples=100, deadline=None)
@given(instances())
def test_evaluate_continuity_and_jerk(case: tuple[float, float, float, float, float]) -> None:
    prof = solve_profile(*case)
    times, states = prof.knots()
    sp, sv, sa = _scales(prof)
    # Floating error of the states, plus the change over the one-ulp step to either side
    # (|p'| <= vp, |v'| <= ap, |a'| <= J): the step alone moves a by J ulp(T), which is far
    # above 1e-12 ap when the cruise is much longer than the jerk phase.
    step = 2 * np.spacing(times)[:, None] * np.array([sv, sa, prof.jerk_max])
    tol = 1e-12 * (np.array([sp, sv, sa]) + np.abs(states))
    left = prof.evaluate(np.nextafter(times, -np.inf))[:, :3]
    right = prof.evaluate(np.nextafter(times, np.inf))[:, :3]
    at = prof.evaluate(times)[:, :3]
    assert np.all(np.abs(at - states) <= tol + step)  # T - t_last differs from the last duration by ~ulp(T)
    for x in (left, right):
        assert np.all(np.abs(x - states) <= tol + step)
    mid = (times[:-1] + times[1:]) / 2
    np.testing.assert_array_equal(prof.evaluate(mid)[:, 3], prof.jerks)
    outside = prof.evaluate([-1.0, times[-1] * (1 + 1e-9) + 1e-300, 2 * times[-1]])
    np.testing.assert_array_equal(outside[0], [prof.start, 0, 0, 0])
    np.testing.assert_array_equal(outside[1:], [[prof.target, 0, 0, 0]] * 2)
    np.testing.assert_allclose(prof.switch_times, times[1:-1], rtol=1e-15)


def test_evaluate_derivatives() -> None:
    """Central differences of p, v, a reproduce v, a, j inside the arcs."""
    prof = solve_profile(0.0, 1.0, 1.0, 0.3, 0.2)
    times, _ = prof.knots()
    h = 1e-5
    t = np.concatenate([np.linspace(a + 2 * h, b - 2 * h, 7) for a, b in zip(times[:-1], times[1:])])
    x, xp, xm = prof.evaluate(t), prof.evaluate(t + h), prof.evaluate(t - h)
    np.testing.assert_allclose((xp[:, :3] - xm[:, :3]) / (2 * h), x[:, 1:], atol=1e-6)


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "args",
    [
        (1.0, 1.0, 1.0, INF, INF),
        (0.0, 1.0, 0.0, INF, INF),
        (0.0, 1.0, -1.0, INF, INF),
        (0.0, 1.0, INF, INF, INF),
        (0.0, 1.0, math.nan, INF, INF),
        (0.0, 1.0, 1.0, 0.0, INF),
        (0.0, 1.0, 1.0, math.nan, INF),
        (0.0, 1.0, 1.0, INF, -2.0),
        (0.0, 1.0, 1.0, INF, math.nan),
        (math.nan, 1.0, 1.0, INF, INF),
        (0.0, INF, 1.0, INF, INF),
    ],
)
def test_invalid_input_raises(args: tuple[float, ...]) -> None:
    with pytest.raises(ValueError):
        solve_profile(*args)


def test_profile_is_read_only() -> None:
    prof = solve_profile(0.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        prof.durations[0] = 1.0
    with pytest.raises(AttributeError):
        prof.start = 2.0  # type: ignore[misc]


def test_min_time_jerk_batch_is_the_same_without_the_compiled_kernel(monkeypatch) -> None:
    """``MinTimeJerk.batch`` rest to rest with the kernel and with the numpy fallback (as on an
    install without a C compiler): identical outputs and the same error for a bad row."""
    from fishocp import MinTimeJerk, ProblemError

    rng = np.random.default_rng(3)
    n = 2 * jp._BLOCK + 3
    start = rng.uniform(0.0, 10.0, n)
    target = start + rng.choice([-1.0, 1.0], n) * 10 ** rng.uniform(-2, 0.3, n)
    args = (start, target, 10 ** rng.uniform(-3, -2, n), np.where(rng.random(n) < 0.5, 0.02, INF))
    runs, errors = [], []
    for kernel in (jp._rest_kernel, None):
        monkeypatch.setattr(jp, "_rest_kernel", kernel)
        res = MinTimeJerk.batch(*args)
        runs.append((res.final_time, res.code, res.durations, res.brake_durations, res.ok, res.phase_jerks))
        with pytest.raises(ProblemError) as err:
            MinTimeJerk.batch(start, np.where(np.arange(n) == 5, start, target), *args[2:])
        errors.append(str(err.value))
    for x, y in zip(*runs):
        np.testing.assert_array_equal(_bits(x) if x.dtype != bool else x, _bits(y) if y.dtype != bool else y)
    assert errors[0] == errors[1] and "index 5" in errors[0] and "`target`" in errors[0]
