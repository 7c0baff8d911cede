"""Per-run metrics of a heading-control run (Table 4.1 and the usual step-response numbers).

* ``triggers``: packets received by the robot (the seed counts "the reception of
  x_bar(k)" as a trigger, Sec. 4.2.3), per sub-task and in total;
  ``transmissions``: packets sent (including lost ones);
* ``mse``: steady-state mean-square heading error ``mean((psi - psi_d)^2)`` (rad^2) of the
  true heading, from ``steady_after`` seconds into each sub-task to its end; the total
  pools every sub-task's window (Table 4.1);
* ``settling``: seconds from the sub-task start after which ``|psi - psi_d| <= band``
  for good (``nan`` if never);
* ``overshoot``: largest excursion past ``psi_d`` in the direction of the step, rad;
* ``max_abs_bias``: largest commanded ``|delta|``; ``bias_violations``: samples with a
  command beyond the servo limit (the servo saturates them).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .loop import RunTrace

__all__ = ["RunMetrics", "run_metrics", "VIOLATION_TOL"]

VIOLATION_TOL = 1e-3
"""Commands within 1e-3 rad of the servo limit are not violations (the QP tolerance of the MPC, 1e-4, and servo resolution)."""


@dataclass(frozen=True)
class RunMetrics:
    """Metrics of one run; per-sub-task tuples in schedule order."""

    triggers: tuple[int, ...]
    transmissions: int
    mse: tuple[float, ...]
    mse_total: float
    settling: tuple[float, ...]
    overshoot: tuple[float, ...]
    max_abs_bias: float
    bias_violations: int


def run_metrics(trace: RunTrace, n_subtasks: int, sample_time: float, bias_max: float, steady_after: float,
                band: float) -> RunMetrics:
    """Compute :class:`RunMetrics` from a trace (see the module docstring for definitions)."""
    trig, mse, settle, over, pooled = [], [], [], [], []
    for i in range(n_subtasks):
        idx = np.flatnonzero(trace.subtask == i)
        trig.append(int(trace.received[idx].sum()))
        err = trace.psi[idx] - trace.psi_d[idx]
        start = idx[0]
        window = err[trace.t[idx] - trace.t[start] >= steady_after - 1e-9]
        pooled.append(window)
        mse.append(float(np.mean(window**2)) if window.size else math.nan)
        outside = np.flatnonzero(np.abs(err) > band)
        if outside.size == 0:
            settle.append(0.0)
        elif outside[-1] == len(err) - 1:
            settle.append(math.nan)
        else:
            settle.append(float((outside[-1] + 1) * sample_time))
        direction = math.copysign(1.0, trace.psi_d[start] - trace.psi[start])
        over.append(float(max(0.0, np.max(direction * err))))
    allw = np.concatenate(pooled) if pooled else np.zeros(0)
    active = trace.subtask >= 0
    cmd = np.abs(trace.u_cmd[active])
    return RunMetrics(tuple(trig), int(trace.sent.sum()), tuple(mse),  # violation tolerance: VIOLATION_TOL
                      float(np.mean(allw**2)) if allw.size else math.nan, tuple(settle), tuple(over),
                      float(cmd.max()) if cmd.size else 0.0, int(np.sum(cmd > bias_max + VIOLATION_TOL)))
