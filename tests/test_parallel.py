"""Rows spread over threads: fishocp.core.parallel and ``MinTimeJerk.batch(workers=...)``."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from fishocp import MinTimeJerk, ProblemError
from fishocp.core.parallel import available_cores, resolve_workers, run_ranges
from fishocp.methods import jerk_profiles, jerk_rows

FIELDS = ("final_time", "code", "durations", "brake_durations", "ok", "phase_jerks")


def test_ranges_cover_every_row_once_in_order():
    seen = []
    lock = threading.Lock()
    together = threading.Barrier(3, timeout=10)  # passes only if the three ranges run at the same time

    def record(lo, hi):
        with lock:
            seen.append((lo, hi, threading.get_ident()))
        together.wait()
        return hi - lo

    counts = run_ranges(record, 10_001, 3, min_rows=100)
    assert counts == [3333, 3334, 3334] and sum(counts) == 10_001
    spans = sorted((lo, hi) for lo, hi, _ in seen)
    assert spans == [(0, 3333), (3333, 6667), (6667, 10_001)]
    assert len({t for *_, t in seen}) == 3


def test_small_batches_stay_in_the_calling_thread():
    me = threading.get_ident()
    assert run_ranges(lambda lo, hi: (lo, hi, threading.get_ident()), 3000, 8, min_rows=2048) == [(0, 3000, me)]


def test_an_exception_in_a_range_is_raised():
    def fail(lo, hi):
        if lo > 0:
            raise ValueError(f"range {lo}")
        return lo

    with pytest.raises(ValueError, match="range"):
        run_ranges(fail, 100, 4, min_rows=10)


@pytest.mark.parametrize("bad", [0, -2, 1.5, "2", True, None])
def test_workers_validated_by_name(bad):
    with pytest.raises(ProblemError, match="`workers` must be an integer"):
        resolve_workers(bad)
    with pytest.raises(ProblemError, match="`workers` must be an integer"):
        MinTimeJerk.batch(0.0, 1.0, 1.0, workers=bad)


def test_minus_one_is_every_available_core():
    assert resolve_workers(-1) == available_cores() >= 1
    assert resolve_workers(np.int64(3)) == 3


def _moving_rows(n, seed):
    rng = np.random.default_rng(seed)
    decade = lambda: 10.0 ** rng.uniform(-1.0, 1.0, n)  # noqa: E731
    J, vmax, amax = decade(), decade(), decade()
    vmin, amin = -vmax * rng.uniform(0.3, 3.0, n), -amax * rng.uniform(0.3, 3.0, n)
    frac = lambda hi, lo: rng.uniform(0, 1, n) * np.where(rng.random(n) < 0.5, hi, lo)  # noqa: E731
    return dict(start=rng.uniform(-1, 1, n), target=rng.uniform(-1, 1, n), jerk_max=J, velocity_max=vmax,
                acceleration_max=amax, velocity_min=vmin, acceleration_min=amin,
                start_velocity=frac(vmax, vmin), start_acceleration=frac(amax, amin),
                target_velocity=frac(vmax, vmin), target_acceleration=frac(amax, amin), on_error="mask")


@pytest.mark.skipif(jerk_rows._rows_kernel is None, reason="compiled kernel not built")
@pytest.mark.parametrize("workers", [2, 3, -1])
def test_moving_batch_equal_bit_for_bit_on_any_split(workers):
    rows = _moving_rows(9000, 7)
    one = MinTimeJerk.batch(**rows)
    many = MinTimeJerk.batch(**rows, workers=workers)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), err_msg=name)
    assert (~one.ok).sum() < one.ok.sum()  # the set holds both kinds of rows


@pytest.mark.skipif(jerk_rows._rows_kernel is None, reason="compiled kernel not built")
def test_broadcast_scalars_with_threads():
    rows = _moving_rows(6000, 8)
    rows["jerk_max"], rows["velocity_min"] = 0.7, -3.0
    rows["start_velocity"] = np.clip(rows["start_velocity"], -3.0, None)
    rows["target_velocity"] = np.clip(rows["target_velocity"], -3.0, None)
    one, many = MinTimeJerk.batch(**rows), MinTimeJerk.batch(**rows, workers=2)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), err_msg=name)


@pytest.mark.skipif(jerk_profiles._rest_kernel is None, reason="compiled kernel not built")
def test_rest_to_rest_batch_equal_on_any_split():
    rng = np.random.default_rng(9)
    n = 5 * jerk_profiles._BLOCK + 17  # several blocks and a short last one
    start = rng.uniform(0, 10, n)
    target = start + rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-2, 0.3, n)
    args = (start, target, 10.0 ** rng.uniform(-3, -2, n), np.where(rng.random(n) < 0.5, 0.02, np.inf))
    one, many = MinTimeJerk.batch(*args), MinTimeJerk.batch(*args, workers=2)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), err_msg=name)


def test_a_bad_row_is_named_with_threads():
    rows = _moving_rows(6000, 10)
    rows["jerk_max"] = rows["jerk_max"].copy()
    rows["jerk_max"][4321] = -1.0
    with pytest.raises(ProblemError, match=r"`jerk_max`.*index 4321"):
        MinTimeJerk.batch(**rows, workers=2)
