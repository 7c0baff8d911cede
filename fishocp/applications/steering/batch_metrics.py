"""Per-run metrics of a batch: :func:`~fishocp.applications.steering.metrics.run_metrics` for R runs.

Same definitions and the same reductions: sub-task index sets are common to all runs, and the
means are ``np.mean(..., axis=1)`` over C-contiguous rows -- the pairwise summation the per-run
1-D ``np.mean`` performs -- so run ``r``'s numbers equal the per-run ones bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from .batch_loop import BatchTrace
from .metrics import VIOLATION_TOL, RunMetrics

__all__ = ["batch_metrics", "metrics_of_run", "METRIC_ARRAYS"]

METRIC_ARRAYS = ("triggers", "transmissions", "mse", "mse_total", "settling", "overshoot", "max_abs_bias",
                 "bias_violations")
"""Keys of :func:`batch_metrics`, in the order of :class:`RunMetrics`' fields."""


def batch_metrics(trace: BatchTrace, n_subtasks: int, sample_time: float, bias_max: float, steady_after: float,
                  band: float) -> dict[str, np.ndarray]:
    """Per-run metrics of a :class:`BatchTrace` as arrays.

    Returns
    -------
    dict
        ``triggers`` (R, S) int, ``transmissions`` (R,) int, ``mse`` (R, S) rad^2, ``mse_total`` (R,)
        rad^2, ``settling`` (R, S) s (``nan``: never settled), ``overshoot`` (R, S) rad,
        ``max_abs_bias`` (R,) rad, ``bias_violations`` (R,) int; S is the number of sub-tasks.
    """
    R = trace.runs
    trig, mse, settle, over, pooled = [], [], [], [], []
    for i in range(n_subtasks):
        idx = np.flatnonzero(trace.subtask == i)
        trig.append(trace.received[:, idx].sum(axis=1).astype(int))
        err = trace.psi[:, idx] - trace.psi_d[idx][None, :]
        start = idx[0]
        cols = np.flatnonzero(trace.t[idx] - trace.t[start] >= steady_after - 1e-9)
        window = np.ascontiguousarray(err[:, cols])
        pooled.append(window)
        mse.append(np.mean(window**2, axis=1) if window.shape[1] else np.full(R, math.nan))
        outside = np.abs(err) > band
        m = err.shape[1]
        any_out = outside.any(axis=1)
        last = m - 1 - np.argmax(outside[:, ::-1], axis=1)
        st = np.where(any_out, (last + 1) * sample_time, 0.0)
        settle.append(np.where(any_out & (last == m - 1), math.nan, st).astype(float))
        direction = np.copysign(1.0, trace.psi_d[start] - trace.psi[:, start])
        over.append(np.maximum(0.0, np.max(direction[:, None] * err, axis=1)))
    allw = np.ascontiguousarray(np.concatenate(pooled, axis=1)) if pooled else np.zeros((R, 0))
    active = trace.subtask >= 0
    cmd = np.abs(trace.u_cmd[:, active])
    return {
        "triggers": np.stack(trig, axis=1), "transmissions": trace.sent.sum(axis=1).astype(int),
        "mse": np.stack(mse, axis=1),
        "mse_total": np.mean(allw**2, axis=1) if allw.shape[1] else np.full(R, math.nan),
        "settling": np.stack(settle, axis=1), "overshoot": np.stack(over, axis=1),
        "max_abs_bias": cmd.max(axis=1) if cmd.shape[1] else np.zeros(R),
        "bias_violations": np.sum(cmd > bias_max + VIOLATION_TOL, axis=1).astype(int),
    }


def metrics_of_run(m: dict[str, np.ndarray], r: int) -> RunMetrics:
    """Run ``r`` of :func:`batch_metrics` as a :class:`RunMetrics`."""
    return RunMetrics(tuple(int(v) for v in m["triggers"][r]), int(m["transmissions"][r]),
                      tuple(float(v) for v in m["mse"][r]), float(m["mse_total"][r]),
                      tuple(float(v) for v in m["settling"][r]), tuple(float(v) for v in m["overshoot"][r]),
                      float(m["max_abs_bias"][r]), int(m["bias_violations"][r]))
