"""Throughput of ``MinTimeJerk.batch`` between moving states against ruckig, and rest to rest against the memory-write bound.

Run from the repository root::

    python benchmarks/bench_jerk_moving.py --n-mixed 20000 --n-rest 1000000 --repeats 5

1. Mixed set: random non-zero start and target velocities and accelerations (inside the
   bounds, about half of them zero per component), asymmetric velocity and acceleration bounds
   over two decades, positions in -1..1 m.  Only the rows ruckig solves are kept, so neither
   side pays for errors.  ``MinTimeJerk.batch`` is timed on all kept rows (with the compiled
   kernel of the general profiles when the install built it, the header line says which;
   ``--numpy`` times the vectorised numpy path instead);
   ruckig's ``Ruckig(1).calculate`` in the fastest honest Python loop (one reused
   Ruckig/InputParameter/Trajectory, the eleven one-element input lists built beforehand, all
   eleven inputs set per row since all vary, the result checked and the duration read).  The
   two are timed interleaved, repetition by repetition (the machine is shared); the ratio is of
   per-instance throughputs.
2. Rest-to-rest set (that of bench_jerk_batch.py: D 0.01..2 m, J 1e-3..1e-2 m/s^3, V finite for
   half, A = inf): ``MinTimeJerk.batch`` against the memory-write bound, allocating and filling
   the ``(n, 7)`` float64 phase array the result must at least hold.  ``MinTimeJerk.batch`` uses
   the compiled rest-to-rest kernel when the install built it (the header line says which;
   ``--numpy`` again times the numpy fallback).

For scale, ruckig's ``calculate`` is also timed alone on inputs prepared beforehand (one
``InputParameter`` per row): that is its compiled solve plus one Python call, without setting the
inputs, so not a use case, and not the reference of the ratio.  And ruckig's other route from Python
to many independent rows: one ``Ruckig(k)`` call per chunk of ``--dof-chunk`` rows as independent
degrees of freedom (``Synchronization.No``, durations from ``independent_min_durations``).  It pays
the Python call once per chunk, but ruckig refuses some chunks whose rows it solves one by one (the
whole chunk is lost), so it is reported beside the loop, not as the reference.

``--threads N`` also times ``MinTimeJerk.batch(..., workers=N)`` on the mixed set (the compiled
kernel releases the GIL and the rows are shared by N threads), against one thread.

Medians of ``--repeats`` runs are printed with all runs; timings are never asserted.  Exit
status 1 only if durations disagree with ruckig by more than 1e-9 relative.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import ruckig

try:
    from fishocp import MinTimeJerk
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fishocp import MinTimeJerk

RTOL = 1e-9
COLUMNS = ("p0", "v0", "a0", "pf", "vf", "af", "J", "vmax", "vmin", "amax", "amin")


def mixed_set(n: int, seed: int) -> dict[str, np.ndarray]:
    """Random moving boundary states and asymmetric bounds (see the module docstring)."""
    rng = np.random.default_rng(seed)
    decade = lambda: 10.0 ** rng.uniform(-1.0, 1.0, n)  # noqa: E731
    J, vmax, amax = decade(), decade(), decade()
    vmin, amin = -vmax * rng.uniform(0.3, 3.0, n), -amax * rng.uniform(0.3, 3.0, n)

    def moving(bound_hi, bound_lo):
        x = rng.uniform(0.0, 1.0, n) * np.where(rng.random(n) < 0.5, bound_hi, bound_lo)
        return np.where(rng.random(n) < 0.5, 0.0, x)

    return dict(p0=rng.uniform(-1, 1, n), v0=moving(vmax, vmin), a0=moving(amax, amin), pf=rng.uniform(-1, 1, n),
                vf=moving(vmax, vmin), af=moving(amax, amin), J=J, vmax=vmax, vmin=vmin, amax=amax, amin=amin)


def rest_set(n: int, seed: int) -> dict[str, np.ndarray]:
    """The rest-to-rest depth changes of bench_jerk_batch.py."""
    rng = np.random.default_rng(seed)
    dist = 10.0 ** rng.uniform(np.log10(0.01), np.log10(2.0), n)
    start = rng.uniform(0.0, 10.0, n)
    return dict(start=start, target=start + rng.choice([-1.0, 1.0], n) * dist, jerk_max=10.0 ** rng.uniform(-3, -2, n),
                velocity_max=np.where(rng.random(n) < 0.5, rng.uniform(0.005, 0.05, n), np.inf))


def batch_mixed(c: dict[str, np.ndarray], idx=slice(None), on_error: str = "raise", workers: int = 1):
    return MinTimeJerk.batch(c["p0"][idx], c["pf"][idx], c["J"][idx], c["vmax"][idx], c["amax"][idx],
                             start_velocity=c["v0"][idx], start_acceleration=c["a0"][idx],
                             target_velocity=c["vf"][idx], target_acceleration=c["af"][idx],
                             velocity_min=c["vmin"][idx], acceleration_min=c["amin"][idx], on_error=on_error,
                             workers=workers)


def ruckig_rows(c: dict[str, np.ndarray], idx: np.ndarray) -> list[tuple[list[float], ...]]:
    return list(zip(*[[[x] for x in c[k][idx].tolist()] for k in COLUMNS]))


def ruckig_loop(rows) -> tuple[np.ndarray, float]:
    """Durations (NaN where ruckig fails) and the loop's wall time, s."""
    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    calculate, ok = otg.calculate, (ruckig.Result.Working, ruckig.Result.Finished)
    out: list[float] = []
    append = out.append
    t0 = time.perf_counter()
    for p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin in rows:
        inp.current_position, inp.current_velocity, inp.current_acceleration = p0, v0, a0
        inp.target_position, inp.target_velocity, inp.target_acceleration = pf, vf, af
        inp.max_jerk, inp.max_velocity, inp.min_velocity = J, vmax, vmin
        inp.max_acceleration, inp.min_acceleration = amax, amin
        try:
            res = calculate(inp, traj)
        except (ruckig.RuckigError, ValueError):
            res = None
        append(traj.duration if res in ok else np.nan)
    return np.array(out), time.perf_counter() - t0


def ruckig_inputs(rows) -> list:
    """One prepared ``InputParameter`` per row, for timing ``calculate`` alone."""
    out = []
    for p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin in rows:
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = p0, v0, a0
        inp.target_position, inp.target_velocity, inp.target_acceleration = pf, vf, af
        inp.max_jerk, inp.max_velocity, inp.min_velocity = J, vmax, vmin
        inp.max_acceleration, inp.min_acceleration = amax, amin
        out.append(inp)
    return out


def ruckig_calculate_only(inputs) -> float:
    """Wall time, s, of ``calculate`` over prepared inputs (ruckig's compiled solve plus one call each)."""
    otg, traj = ruckig.Ruckig(1), ruckig.Trajectory(1)
    calculate = otg.calculate
    t0 = time.perf_counter()
    for inp in inputs:
        calculate(inp, traj)
    return time.perf_counter() - t0


def ruckig_chunks(c: dict[str, np.ndarray], size: int) -> list[tuple[int, list[list[float]]]]:
    """The rows as chunks of ``size`` degrees of freedom: (count, the eleven input lists) each."""
    out = []
    for start in range(0, next(iter(c.values())).size, size):
        lists = [c[k][start:start + size].tolist() for k in COLUMNS]
        out.append((len(lists[0]), lists))
    return out


def ruckig_unsynchronised(chunks) -> tuple[np.ndarray, float]:
    """Durations (NaN for the rows of a chunk ruckig refuses) and wall time, s, of one
    ``Ruckig(size).calculate`` per chunk with ``Synchronization.No`` (independent degrees of freedom)."""
    made: dict[int, tuple] = {}
    out: list[float] = []
    t0 = time.perf_counter()
    for count, (p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin) in chunks:
        if count not in made:
            inp = ruckig.InputParameter(count)
            inp.synchronization = ruckig.Synchronization.No
            made[count] = (ruckig.Ruckig(count), inp, ruckig.Trajectory(count))
        otg, inp, traj = made[count]
        inp.current_position, inp.current_velocity, inp.current_acceleration = p0, v0, a0
        inp.target_position, inp.target_velocity, inp.target_acceleration = pf, vf, af
        inp.max_jerk, inp.max_velocity, inp.min_velocity = J, vmax, vmin
        inp.max_acceleration, inp.min_acceleration = amax, amin
        try:
            res = otg.calculate(inp, traj)
        except (ruckig.RuckigError, ValueError):
            res = None
        if res in (ruckig.Result.Working, ruckig.Result.Finished):
            out.extend(traj.independent_min_durations)
        else:
            out.extend([np.nan] * count)
    return np.array(out), time.perf_counter() - t0


def fmt(runs: list[float], scale: float, unit: str) -> str:
    return f"[all runs, {unit}: {', '.join(f'{t * scale:.1f}' for t in runs)}]"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-mixed", type=int, default=20_000, help="rows of the mixed set before filtering")
    ap.add_argument("--n-rest", type=int, default=1_000_000, help="rows of the rest-to-rest set")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--numpy", action="store_true", help="time the numpy paths, not the compiled kernels")
    ap.add_argument("--threads", type=int, default=0,
                    help="also time the mixed set with MinTimeJerk.batch(workers=N) (the kernel releases the GIL)")
    ap.add_argument("--dof-chunk", type=int, default=100,
                    help="degrees of freedom per call of ruckig's unsynchronised multi-DoF timing")
    a = ap.parse_args()
    from fishocp.methods import jerk_chain, jerk_profiles, jerk_rows
    if a.numpy:
        jerk_profiles._rest_kernel = jerk_rows._rows_kernel = jerk_chain._chain_kernel = None
    rest_path = "numpy" if jerk_profiles._rest_kernel is None else "compiled kernel"
    mixed_path = "numpy" if jerk_rows._rows_kernel is None else "compiled kernel"
    print(f"python {platform.python_version()}, numpy {np.__version__}, ruckig {ruckig.__version__ if hasattr(ruckig, '__version__') else '?'}, "
          f"{os.cpu_count()} cpus, load average {os.getloadavg()[0]:.1f}, mixed path: {mixed_path}, "
          f"rest-to-rest path: {rest_path}")

    # ---- mixed set
    c = mixed_set(a.n_mixed, a.seed)
    everything = np.arange(a.n_mixed)
    t_r, _ = ruckig_loop(ruckig_rows(c, everything))
    keep = np.flatnonzero(np.isfinite(t_r))
    c = {k: v[keep] for k, v in c.items()}
    rows = ruckig_rows(c, np.arange(keep.size))
    res = batch_mixed(c)  # warm-up and the reference
    inputs = ruckig_inputs(rows)
    chunks = ruckig_chunks(c, a.dof_chunk)
    ours, theirs, core, unsync = [], [], [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        batch_mixed(c)
        ours.append(time.perf_counter() - t0)
        durations, elapsed = ruckig_loop(rows)
        theirs.append(elapsed)
        core.append(ruckig_calculate_only(inputs))
        unsync_durations, elapsed = ruckig_unsynchronised(chunks)
        unsync.append(elapsed)
    n = keep.size
    m_ours, m_theirs, m_core = statistics.median(ours) / n, statistics.median(theirs) / n, statistics.median(core) / n
    m_unsync = statistics.median(unsync) / n
    refused = int(np.count_nonzero(np.isnan(unsync_durations)))
    rel_unsync = np.abs(unsync_durations - durations) / durations
    rel = np.abs(res.final_time - durations) / durations
    moving = np.count_nonzero((c["v0"] != 0) | (c["a0"] != 0) | (c["vf"] != 0) | (c["af"] != 0))
    braked = int(np.count_nonzero(res.brake_durations.sum(axis=1) > 0))
    print(f"mixed set: {a.n_mixed} random rows, {n} solved by ruckig (kept; {moving} with a moving start or target, "
          f"{braked} braked first)")
    print(f"  {'MinTimeJerk.batch (' + mixed_path + ')':<35}: {m_ours * 1e9:9.1f} ns/row {fmt(ours, 1e3, 'ms')}")
    print(f"  {'ruckig Ruckig(1).calculate loop':<35}: {m_theirs * 1e9:9.1f} ns/row {fmt(theirs, 1e3, 'ms')}")
    print(f"  -> throughput ratio batch / ruckig: {m_theirs / m_ours:.2f}x  (target >= 20x)")
    print(f"  {'ruckig calculate alone':<35}: {m_core * 1e9:9.1f} ns/row {fmt(core, 1e3, 'ms')}  (inputs prepared "
          f"beforehand, not a use case: the compiled solve plus one call; batch is {m_core / m_ours:.2f}x faster)")
    print(f"  {'ruckig unsynchronised, ' + str(a.dof_chunk) + ' DoFs per call':<35}: {m_unsync * 1e9:9.1f} ns/row "
          f"{fmt(unsync, 1e3, 'ms')}  (Synchronization.No: {refused} of {n} rows in refused calls; batch is "
          f"{m_unsync / m_ours:.2f}x faster; solved rows agree with the loop to "
          f"{np.nanmax(rel_unsync) if refused < n else np.nan:.1e})")
    print(f"  durations vs ruckig: max relative difference {np.max(rel):.2e}, rows > {RTOL:g}: "
          f"{int(np.count_nonzero(rel > RTOL))}")

    if a.threads > 1:
        one, many = [], []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            batch_mixed(c)
            one.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            batch_mixed(c, workers=a.threads)
            many.append(time.perf_counter() - t0)
        m_one, m_many = statistics.median(one), statistics.median(many)
        print(f"  MinTimeJerk.batch(workers={a.threads}): {m_many / n * 1e9:.1f} ns/row {fmt(many, 1e3, 'ms')} against "
              f"one thread {m_one / n * 1e9:.1f} ns/row {fmt(one, 1e3, 'ms')}: {m_one / m_many:.2f}x; "
              f"{m_theirs / (m_many / n):.2f}x ruckig's one-thread loop (the ratio above is one thread against one)")

    # ---- rest-to-rest set
    r = rest_set(a.n_rest, a.seed)
    MinTimeJerk.batch(**r)
    ours, bound = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        MinTimeJerk.batch(**r)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out = np.empty((a.n_rest, 7))
        out.fill(1.0)
        bound.append(time.perf_counter() - t0)
    m_ours, m_bound = statistics.median(ours) / a.n_rest, statistics.median(bound) / a.n_rest
    print(f"rest-to-rest set: n = {a.n_rest}")
    print(f"  MinTimeJerk.batch ({rest_path})  : {m_ours * 1e9:7.1f} ns/row {fmt(ours, 1e3, 'ms')}")
    print(f"  write bound (empty + fill (n, 7)): {m_bound * 1e9:7.1f} ns/row {fmt(bound, 1e3, 'ms')}")
    print(f"  -> ratio batch / write bound: {m_ours / m_bound:.2f}x  (target <= 3x)")
    return 1 if np.max(rel) > RTOL else 0


if __name__ == "__main__":
    raise SystemExit(main())
