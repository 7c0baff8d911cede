"""The row solve of the time-optimal jerk-limited profiles between arbitrary states (flat, validated inputs).

Per row: the brake pre-phase (:mod:`~fishocp.methods.jerk_brake`), then a target at rest with the
start (``rest``), the closed form of a rest-to-rest move with symmetric bounds
(:mod:`~fishocp.methods.jerk_rest`), or the extremal chain (:mod:`~fishocp.methods.jerk_chain`);
then the structure codes and phase jerks.  Two implementations take the same steps: the
compiled twin (``fishocp.methods._jerk_general_c``, one pass per row in C, built by the
package's install) and the vectorised numpy path; they agree bit for bit on every tested row
(tests/test_jerk_compiled.py).
"""
from __future__ import annotations

import numpy as np

from fishocp.core.parallel import run_ranges

from .jerk_brake import after_brake, brake
from .jerk_chain import time_optimal
from .jerk_families import UNIT_JERK
from .jerk_rest import STRUCTURES, Structure, _phase_times

__all__ = ["solve_rows", "codes"]

_BRAKE_OFFSET = 8  # code of "brake, X" = code of X + 8 for the eight seven-phase families
_PLATEAU_CODE = np.array([0, 6, 4, 2], dtype=np.int8)  # (first plateau, second plateau) -> code without cruise
_REST = STRUCTURES.index(Structure.REST)
_KIND_REST, _KIND_REST_TO_REST, _KIND_BRAKED = 1, 2, 4  # the row kinds of the compiled kernel

try:  # the compiled twin of solve_rows, built by the package's install (equal numbers on every tested row)
    from ._jerk_general_c import solve_rows as _rows_kernel
except ImportError:  # pragma: no cover - a build without a C compiler
    _rows_kernel = None


# ---------------------------------------------------------------------------- structure codes
def codes(dur: np.ndarray, braked: np.ndarray) -> np.ndarray:
    """``(n,)`` int8 index into ``list(Structure)`` of rows with phases ``dur`` (n, 7), s, and brake flags ``braked``."""
    code = _PLATEAU_CODE[2 * (dur[:, 1] > 0.0) + (dur[:, 5] > 0.0)] + (dur[:, 3] > 0.0).astype(np.int8)
    return (code + _BRAKE_OFFSET * braked.astype(np.int8)).astype(np.int8)


def solve_rows(cols, *, compiled: bool | None = None, workers: int = 1) -> tuple[np.ndarray, ...]:
    """The rows of :func:`~fishocp.methods.jerk_general.solve_general_batch` from validated flat inputs
    (the 11 arrays of :data:`~fishocp.methods.jerk_general.FIELDS`, as ``prepare`` returns them).

    ``compiled``: ``None`` (default) runs the compiled twin (``fishocp.methods._jerk_general_c``,
    built by the package's install) when it is built, ``False`` the numpy path, ``True`` the twin
    (``ImportError`` when it is not built).  Both take the same steps; their numbers are equal on
    every tested row (the twin takes the cube root that bounds an unbounded bracket from the C
    library, which may move a bracket end in the last bit).

    ``workers``: threads the compiled twin spreads the rows over (it releases the GIL; each row
    is solved alone, so the numbers do not depend on the split).  The numpy path runs in one
    thread.

    Returns
    -------
    tuple
        ``final_time`` (n,) s (``inf`` where no profile reaches the target), ``code`` (n,) int8,
        ``durations`` and ``jerks`` (n, 7), ``brake_durations`` and ``brake_jerks`` (n, 2),
        ``braked`` (n,) bool.
    """
    if compiled and _rows_kernel is None:
        raise ImportError("the compiled kernel fishocp.methods._jerk_general_c is not built")
    with np.errstate(all="ignore"):
        if _rows_kernel is not None and compiled is not False:
            return _rows_compiled(cols, workers)
        return _rows_numpy(cols)


def _rows_compiled(cols, workers: int = 1) -> tuple[np.ndarray, ...]:
    P0, PF, J, VMAX, AMAX = cols[0], cols[3], cols[6], cols[7], cols[9]
    n = P0.shape[0]
    final_time, code = np.empty(n), np.empty(n, dtype=np.int8)
    durations, jerks = np.empty((n, 7)), np.empty((n, 7))
    brake_durations, brake_jerks = np.empty((n, 2)), np.empty((n, 2))
    kind = np.empty(n, dtype=np.int8)
    outputs = (final_time, code, durations, jerks, brake_durations, brake_jerks, kind)
    # a broadcast scalar (stride 0) goes in as one value: the kernel repeats it
    inputs = [c[:1] if c.strides == (0,) else np.ascontiguousarray(c, dtype=float) for c in cols]

    def rows(lo: int, hi: int) -> None:
        _rows_kernel(*(c if c.size == 1 else c[lo:hi] for c in inputs), *(o[lo:hi] for o in outputs))

    run_ranges(rows, n, workers)
    row_kind = kind & 3
    r2r = np.flatnonzero(row_kind == _KIND_REST_TO_REST)
    if r2r.size:  # the closed form of the rest-to-rest move, bit for bit (never braked)
        pd = PF[r2r] - P0[r2r]
        tj, ta, tv = _phase_times(np.abs(pd), J[r2r], AMAX[r2r], VMAX[r2r])
        durations[r2r] = np.stack((tj, ta, tj, tv, tj, ta, tj), axis=1)
        final_time[r2r] = 4.0 * tj + 2.0 * ta + tv
        jerks[r2r] = (np.sign(pd) * J[r2r])[:, None] * UNIT_JERK + 0.0
        code[r2r] = codes(durations[r2r], np.zeros(r2r.size, dtype=bool))
    code[row_kind == _KIND_REST] = _REST
    return final_time, code, durations, jerks, brake_durations, brake_jerks, (kind & _KIND_BRAKED) != 0


def _rows_numpy(cols) -> tuple[np.ndarray, ...]:
    P0, V0, A0, PF, VF, AF, J, VMAX, VMIN, AMAX, AMIN = cols
    n = P0.shape[0]
    durations = np.zeros((n, 7))
    sign = np.ones(n)
    T = np.zeros(n)
    tb0, tb1, jb0, jb1 = brake(V0, A0, J, VMAX, VMIN, AMAX, AMIN)
    braked = (tb0 > 0.0) | (tb1 > 0.0)
    if braked.any():
        pb, vs, as_ = after_brake(V0, A0, tb0, tb1, jb0)
        pd = (PF - P0) - pb
    else:
        pd, vs, as_ = PF - P0, V0, A0
    rest = (pd == 0.0) & (vs == VF) & (as_ == AF)
    r2r = ~rest & (vs == 0.0) & (as_ == 0.0) & (VF == 0.0) & (AF == 0.0) & (VMIN == -VMAX) & (AMIN == -AMAX)
    if r2r.any():  # the closed form of the rest-to-rest move, bit for bit
        i = np.flatnonzero(r2r)
        tj, ta, tv = _phase_times(np.abs(pd[i]), J[i], AMAX[i], VMAX[i])
        durations[i] = np.stack((tj, ta, tj, tv, tj, ta, tj), axis=1)
        sign[i] = np.sign(pd[i])
        T[i] = 4.0 * tj + 2.0 * ta + tv
    gen = np.flatnonzero(~rest & ~r2r)
    if gen.size:
        Tg, sg, dg, _ = time_optimal(*(x[gen] for x in (pd, vs, as_, VF, AF, J, VMAX, VMIN, AMAX, AMIN)),
                                     pscale=np.abs(P0[gen]) + np.abs(PF[gen]), compiled=False)
        T[gen], sign[gen], durations[gen] = Tg, sg, dg
    jerks = (sign * J)[:, None] * UNIT_JERK + 0.0
    code = codes(durations, braked)
    code[rest] = _REST
    return (T + tb0 + tb1, code, durations, jerks, np.stack((tb0, tb1), axis=1), np.stack((jb0, jb1), axis=1),
            braked)
