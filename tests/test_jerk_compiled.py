"""The compiled twin of the general jerk-limited profiles (``fishocp.methods._jerk_general_c``)
against the numpy path it mirrors: every output equal, on random rows over ten decades and on
the rows where the extremal chain is delicate (one arc from the start, equal invariants, braked
starts, rest, rest to rest, targets without a profile).  The numpy path itself is held to ruckig
by tests/test_min_time_jerk_moving.py and tests/test_jerk_general.py."""
from __future__ import annotations

import numpy as np
import pytest

import fishocp.methods.jerk_chain as jerk_chain
import fishocp.methods.jerk_general as jerk_general
import fishocp.methods.jerk_rows as jerk_rows
from fishocp import MinTimeJerk
from fishocp.core.errors import ProblemError
from fishocp.methods.jerk_brake import after_brake, brake
from fishocp.methods.jerk_general import prepare
from fishocp.methods.jerk_rows import solve_rows

kernel = pytest.importorskip("fishocp.methods._jerk_general_c", reason="the compiled kernel is not built")

OUTPUTS = ("final_time", "code", "durations", "jerks", "brake_durations", "brake_jerks", "braked")


def random_rows(rng: np.random.Generator, n: int, ext: float = 1.4) -> np.ndarray:
    """``(n, 11)`` rows ``p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin``: asymmetric bounds,
    half of each state component zero, starts up to ``ext`` times the bounds (braked), lengths
    scaled over ten decades and times over four (like the ruckig property tests)."""
    L = 10.0 ** rng.uniform(-5.0, 5.0, n)
    tau = 10.0 ** rng.uniform(-2.0, 2.0, n)
    J, vmax, amax = (10.0 ** rng.uniform(-1.0, 1.0, n) for _ in range(3))
    vmin, amin = -vmax * rng.uniform(0.3, 3.0, n), -amax * rng.uniform(0.3, 3.0, n)

    def component(lo, hi, e):
        x = np.where(rng.random(n) < 0.5, hi, lo) * rng.uniform(0.0, e, n)
        return np.where(rng.random(n) < 0.5, 0.0, x)

    v0, a0 = component(vmin, vmax, ext), component(amin, amax, ext)
    vf, af = component(vmin, vmax, 1.0), component(amin, amax, 1.0)
    p0, pf = rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n)
    sv, sa, sj = L / tau, L / tau**2, L / tau**3
    return np.stack((p0 * L, v0 * sv, a0 * sa, pf * L, vf * sv, af * sa, J * sj, vmax * sv, vmin * sv, amax * sa,
                     amin * sa), axis=1)


def delicate_rows(rng: np.random.Generator, n: int) -> np.ndarray:
    """Rows where the chain's decisions sit on rounding: targets on (or a hair off) one +-J arc from
    the start, the same moving state shifted, equal arc invariants (or nearly equal ones), infinite
    bounds, rest, rest to rest, and unreachable target accelerations."""
    rows = random_rows(rng, n, ext=1.0)
    p0, v0, a0, J = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 6]
    amax, amin = rows[:, 9], rows[:, 10]
    kind = rng.integers(0, 8, n)
    # one arc of jerk +-J for a time t, exactly or perturbed by 1e-13..1e-6 of the move
    j = np.where(rng.random(n) < 0.5, J, -J)
    t = rng.uniform(0.05, 2.0, n) * (amax - amin) / J
    arc_v, arc_a = v0 + a0 * t + 0.5 * j * t * t, a0 + j * t
    arc_p = p0 + (v0 + (0.5 * a0 + j * t / 6.0) * t) * t
    arc = (kind <= 1) & (arc_a < amax) & (arc_a > amin) & (arc_v < rows[:, 7]) & (arc_v > rows[:, 8])
    perturb = np.where(kind == 1, 10.0 ** rng.uniform(-13.0, -6.0, n) * (np.abs(arc_p - p0) + 1e-300), 0.0)
    rows[arc, 3], rows[arc, 4], rows[arc, 5] = (arc_p + perturb)[arc], arc_v[arc], arc_a[arc]
    same = kind == 2  # the same moving state, shifted in position
    rows[same, 4], rows[same, 5] = v0[same], a0[same]
    inv = kind == 3  # equal invariants v - a^2/2J of the first and last arcs
    rows[inv, 4] = (v0 - a0 * a0 / (2.0 * J) + rows[:, 5] ** 2 / (2.0 * J))[inv]
    near = kind == 7  # invariants 8-16 ulp of the velocity scale apart: next to the snap of jerk_families.Frame
    scale = np.abs(v0) + np.abs(rows[:, 4]) + (a0 * a0 + rows[:, 5] ** 2) / (2.0 * J)
    offset = rng.uniform(8.0, 16.0, n) * np.finfo(float).eps * scale * np.where(rng.random(n) < 0.5, 1.0, -1.0)
    rows[near, 4] = (v0 - a0 * a0 / (2.0 * J) + rows[:, 5] ** 2 / (2.0 * J) + offset)[near]
    ok = (rows[:, 4] <= rows[:, 7]) & (rows[:, 4] >= rows[:, 8])
    rows[(inv | near) & ~ok, 4] = v0[(inv | near) & ~ok]
    unbounded = kind == 4  # no velocity bound, or no acceleration bound
    half = rng.random(n) < 0.5
    rows[unbounded & half, 7], rows[unbounded & half, 8] = np.inf, -np.inf
    rows[unbounded & ~half, 9], rows[unbounded & ~half, 10] = np.inf, -np.inf
    rest = kind == 5  # target = start: rest, moving or not
    rows[rest, 3:6] = rows[rest, 0:3]
    r2r = kind == 6  # rest to rest with symmetric bounds: the closed form
    rows[np.ix_(r2r, [1, 2, 4, 5])] = 0.0
    rows[r2r, 8], rows[r2r, 10] = -rows[r2r, 7], -rows[r2r, 9]
    return rows


def assert_same(a: tuple, b: tuple, names=OUTPUTS) -> None:
    for name, x, y in zip(names, a, b):
        differ = ~((x == y) | (np.isnan(x) & np.isnan(y))) if x.dtype.kind == "f" else x != y
        rows = np.flatnonzero(differ if differ.ndim == 1 else differ.any(axis=1))
        assert rows.size == 0, f"{name}: {rows.size} rows differ, first {rows[:5]}"


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("sample", ["random", "delicate"])
def test_compiled_rows_are_the_numpy_rows(seed, sample) -> None:
    rng = np.random.default_rng(seed)
    rows = (random_rows if sample == "random" else delicate_rows)(rng, 4000)
    _, cols = prepare(*rows.T.copy())
    ours, ref = solve_rows(cols, compiled=True), solve_rows(cols, compiled=False)
    assert_same(ours, ref)
    solved = np.isfinite(ref[0])
    # the sets reach every kind of row: braked, without a profile, rest, rest to rest
    assert ref[6].any() and solved.mean() > 0.5
    if sample == "delicate":
        assert (~solved).any() and (ref[1] == jerk_rows._REST).any() and (ref[1] == 0).any()


def test_compiled_time_optimal_is_the_numpy_path() -> None:
    """The chain alone (no brake): times, signs, phases and families."""
    rows = random_rows(np.random.default_rng(7), 3000)
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = rows.T.copy()
    with np.errstate(all="ignore"):
        t0, t1, j0, _ = brake(v0, a0, J, vmax, vmin, amax, amin)
        pb, vs, as_ = after_brake(v0, a0, t0, t1, j0)
    args = ((pf - p0) - pb, vs, as_, vf, af, J, vmax, vmin, amax, amin)
    ours = jerk_chain.time_optimal(*args, pscale=np.abs(p0) + np.abs(pf), compiled=True)
    ref = jerk_chain.time_optimal(*args, pscale=np.abs(p0) + np.abs(pf), compiled=False)
    assert_same(ours, ref, ("T", "sign", "durations", "family"))
    assert np.isfinite(ref[0]).mean() > 0.5


def test_min_time_jerk_batch_is_the_same_without_the_compiled_kernel(monkeypatch) -> None:
    rows = random_rows(np.random.default_rng(3), 500)
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = rows.T.copy()
    kw = dict(start_velocity=v0, start_acceleration=a0, target_velocity=vf, target_acceleration=af,
              velocity_min=vmin, acceleration_min=amin)
    ours = MinTimeJerk.batch(p0, pf, J, vmax, amax, on_error="mask", **kw)
    bad = int(np.flatnonzero(~ours.ok)[0])
    with pytest.raises(ProblemError) as compiled_error:
        MinTimeJerk.batch(p0, pf, J, vmax, amax, **kw)
    monkeypatch.setattr(jerk_rows, "_rows_kernel", None)
    monkeypatch.setattr(jerk_chain, "_chain_kernel", None)
    ref = MinTimeJerk.batch(p0, pf, J, vmax, amax, on_error="mask", **kw)
    for name in ("final_time", "code", "durations", "brake_durations", "ok", "phase_jerks"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(ref, name), err_msg=name)
    with pytest.raises(ProblemError) as numpy_error:
        MinTimeJerk.batch(p0, pf, J, vmax, amax, **kw)
    assert str(compiled_error.value) == str(numpy_error.value)
    assert f"index {bad}" in str(numpy_error.value)
    with pytest.raises(ImportError, match="not built"):
        solve_rows(prepare(*rows.T.copy())[1], compiled=True)
    with pytest.raises(ImportError, match="not built"):
        jerk_chain.time_optimal(*rows[:, :10].T.copy(), compiled=True)


def test_kernel_refuses_wrong_buffers() -> None:
    n = 3
    cols = [np.ones(n) for _ in range(11)]
    outs = [np.empty(n), np.empty(n, dtype=np.int8), np.empty((n, 7)), np.empty((n, 7)), np.empty((n, 2)),
            np.empty((n, 2)), np.empty(n, dtype=np.int8)]
    with pytest.raises(ValueError, match="durations"):
        kernel.solve_rows(*cols, *outs[:2], np.empty((n, 6)), *outs[3:])
    with pytest.raises(ValueError, match="v0"):
        kernel.solve_rows(cols[0], np.ones(n + 1), *cols[2:], *outs)
    with pytest.raises(ValueError, match="code"):
        kernel.solve_rows(*cols, outs[0], np.empty(n), *outs[2:])
    with pytest.raises(ValueError, match="read-only"):
        ro = np.empty(n)
        ro.flags.writeable = False
        kernel.solve_rows(*cols, ro, *outs[1:])
    row = (0.0, 0.3, 0.1, 1.0, 0.1, 0.0, 1.0, 0.8, -0.8, 0.5, -0.5)
    with pytest.raises(ValueError, match="out"):
        kernel.solve_one(np.empty(23), *row)
    with pytest.raises(TypeError, match="11 floats"):
        kernel.solve_one(np.empty(24), *row[:10])
    with pytest.raises(TypeError):
        kernel.solve_one(np.empty(24), *row[:10], "x")


def test_broadcast_bounds_are_the_full_columns() -> None:
    """Scalar bounds reach the kernel as one value (stride 0): the same rows as full columns."""
    rng = np.random.default_rng(11)
    p0, pf = rng.uniform(-1.0, 1.0, (2, 1000))
    v0, vf = rng.uniform(-0.4, 0.6, (2, 1000))  # starts beyond v_min = -0.3 are braked
    a0, af = rng.uniform(-2.0, 1.4, (2, 1000))
    scalar = [p0, v0, a0, pf, np.clip(vf, -0.3, 0.5), af, 2.0, 0.5, -0.3, 1.5, -2.5]
    full = [np.broadcast_to(np.asarray(c, dtype=float), (1000,)).copy() for c in scalar]
    assert_same(solve_rows(prepare(*scalar)[1]), solve_rows(prepare(*full)[1]))
    assert_same(solve_rows(prepare(*scalar)[1]), solve_rows(prepare(*full)[1], compiled=False))


PROFILE_ARRAYS = ("start", "target", "durations", "jerks", "brake_durations", "brake_jerks")


def batch_profile(row) -> object:
    """Row ``row`` through the batch path (the fast path of one row bypassed: inputs as 1-element arrays)."""
    res = jerk_general.solve_general_batch(*(np.array([x]) for x in row), on_error="mask")
    return res.profile(0) if res.ok[0] else None


@pytest.mark.parametrize("sample", ["random", "delicate"])
def test_one_row_fast_path_is_the_batch_row(sample) -> None:
    """``solve_general`` on plain floats goes straight to the kernel: the same profile as the batch
    path, bit for bit, on every kind of row (rest-to-rest rows and rows without a profile take the
    batch path; their error is the batch path's)."""
    rows = (random_rows if sample == "random" else delicate_rows)(np.random.default_rng(5), 600)
    fast = 0
    for row in rows.tolist():
        ref = batch_profile(row)
        if ref is None:
            with pytest.raises(ProblemError, match="no profile|cannot be reached"):
                jerk_general.solve_general(*row)
            continue
        prof = jerk_general.solve_general(*row)
        fast += type(prof.durations.base) is np.ndarray  # the fast path's views of one buffer
        assert prof.structure == ref.structure
        assert (prof.jerk_max, prof.v_max, prof.v_min, prof.a_max, prof.a_min) == (
            ref.jerk_max, ref.v_max, ref.v_min, ref.a_max, ref.a_min)
        for name in PROFILE_ARRAYS:
            np.testing.assert_array_equal(getattr(prof, name), getattr(ref, name), err_msg=name)
            assert type(getattr(prof, name)[0]) is np.float64
    assert fast > 300


def test_one_row_fast_path_takes_what_the_batch_path_takes() -> None:
    """ints, numpy float64 scalars and omitted lower bounds give the float result; other types
    (bool, strings, 0-d arrays) go the general way; bad values raise the batch path's message."""
    row = (0.0, 0.3, 0.1, 1.0, 0.1, 0.0, 1.0, 0.8, -0.8, 0.5, -0.5)
    ref = jerk_general.solve_general(*row)
    variants = [(0, 0.3, 0.1, 1, 0.1, 0, 1, 0.8, -0.8, 0.5, -0.5), tuple(np.float64(x) for x in row),
                row[:8] + (None,) + row[9:10] + (None,), tuple(np.asarray(x) for x in row),
                row[:6] + (True,) + row[7:]]
    for args in variants:
        prof = jerk_general.solve_general(*args)
        for name in PROFILE_ARRAYS:
            np.testing.assert_array_equal(getattr(prof, name), getattr(ref, name), err_msg=name)
        assert type(prof.jerk_max) is float and type(prof.v_min) is float
    bad = [(0, np.nan), (1, np.inf), (6, 0.0), (6, np.inf), (7, -1.0), (8, 0.5), (9, 0.0), (10, 1.0), (4, 0.9),
           (5, -0.6), (3, -np.inf)]
    for k, value in bad:
        args = list(row)
        args[k] = value
        with pytest.raises(ProblemError) as fast:
            jerk_general.solve_general(*args)
        with pytest.raises(ProblemError) as general:
            jerk_general.solve_general_batch(*(np.array(x) for x in args))
        assert str(fast.value) == str(general.value), k
    with pytest.raises(ProblemError, match="must be a number"):
        jerk_general.solve_general(*row[:3], "far", *row[4:])
    with pytest.raises(ProblemError, match="`p0` must be a number"):  # an int beyond the float range
        jerk_general.solve_general(10**400, *row[1:])
    with pytest.raises(ProblemError, match="`v_max` must be a number"):
        jerk_general.solve_general_batch(*row[:7], [1.0, 10**400], None, *row[9:])
