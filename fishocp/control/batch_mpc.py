"""The event-triggered MPC loop for R runs: batched observer, predictor and plan buffer, one MPC step per run.

The observer, the predictors and the robot's plan buffer are batched with the per-run
operations of :class:`~fishocp.control.mpc.loop.EventTriggeredMPCLoop`; each run's MPC step
(:meth:`~fishocp.control.mpc.controller.MPCController.step`: the QP and the trigger) runs on
its own OSQP workspace (:meth:`~fishocp.control.mpc.controller.MPCController.fresh`), because
the per-run loop's numbers are OSQP's warm-started ADMM iterates at tolerance ``eps``, which a
batched QP solver would only reproduce to that tolerance.
"""
from __future__ import annotations

import numpy as np

from fishocp.sim.exact import clip, row_norm

from .batch import BatchObserver, BatchPredictor, _BatchStraight
from .mpc.loop import EventTriggeredMPCLoop, remote_plan
from .triggers import InputGapTrigger

__all__ = ["BatchMPC"]


class BatchMPC:
    """:class:`~fishocp.control.mpc.loop.EventTriggeredMPCLoop` for R runs (protocol of :mod:`fishocp.control.batch`).

    Parameters
    ----------
    proto
        A fresh per-run loop controller (after its ``use_channel``); its compiled MPC is copied
        once per run with a new workspace.
    runs, samples
        Runs R and controller samples per run.
    """

    def __init__(self, proto: EventTriggeredMPCLoop, runs: int, samples: int) -> None:
        ctrl = proto.ctrl
        prob = ctrl.problem
        self.R, self.N = runs, ctrl.N
        self.dt = proto.model.dt
        self.ctrls = [ctrl.fresh() for _ in range(runs)]
        self.bmax = prob.bias_max
        self.trigger = prob.trigger
        self.gap_trigger = isinstance(prob.trigger, InputGapTrigger)
        self.sigma = float(getattr(prob.trigger, "sigma", np.nan))
        self.delay, self.compensate, self.p_deliver = proto.delay, proto.compensate, proto.p_deliver
        self.straight = _BatchStraight(proto.model)
        self.obs = BatchObserver(runs, proto.gains, proto.model)
        self.pred = BatchPredictor(runs, samples, proto.gains, proto.model)
        side = proto.mirror.pred  # the per-run predictor law, for the roll-outs
        self.side = (side.A, side.B, side.C, side.K, side.H, self.bmax)
        self.width = self.N + self.compensate
        self.buf, self.blen = np.zeros((runs, self.width)), np.zeros(runs, int)
        self.last_u = np.zeros(runs)
        self.failures = np.zeros(runs, int)
        self.solve_times: list[list[float]] = [[] for _ in range(runs)]
        self.payload: dict[int, tuple[np.ndarray, ...]] = {}
        self.inflight: list[list[tuple[int, tuple[float, ...]]]] = [[] for _ in range(runs)]

    def reset(self, k: int, y: np.ndarray) -> None:
        x0 = self.straight(y)
        self.obs.reset(x0)
        self.pred.reset(k, x0)
        self.blen = np.zeros(self.R, int)
        self.inflight = [[] for _ in range(self.R)]

    def _remote_per_run(self, k: int, X: np.ndarray, Xp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        want, plans, gaps = np.zeros(self.R, bool), np.zeros((self.R, self.width)), np.full(self.R, np.nan)
        d = self.compensate
        for r in range(self.R):
            self.inflight[r] = [(ks, plan) for ks, plan in self.inflight[r] if ks + self.delay >= k]
            buffer = list(self.buf[r, :self.blen[r]])
            pending = float(self.pred.pend[r]) if self.pred.has_pend[r] else None
            res, robot, gaps[r] = remote_plan(self.ctrls[r], k, X[r].copy(), Xp[r].copy(), float(self.last_u[r]),
                                              buffer, (self.pred.z[r].copy(), float(self.pred.q[r]), pending),
                                              self.side, inflight=self.inflight[r], delay=self.delay, compensate=d,
                                              p_deliver=self.p_deliver)
            if res.solution is None:
                self.failures[r] += 1
                continue
            self.solve_times[r].append(res.solution.time)
            if res.triggered:
                want[r] = True
                plans[r, :d] = robot[:d] if d else ()
                plans[r, d:] = res.solution.inputs
        return want, plans, gaps

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        xbar, q3 = self.obs.xbar, self.obs.q3
        z, q = self.pred.z, self.pred.q
        X = np.concatenate([xbar, q3[:, None]], axis=1)
        Xp = np.concatenate([z, q[:, None]], axis=1)
        want, plans, gaps = self._remote_per_run(k, X, Xp)
        if self.gap_trigger:
            err, bound = gaps, np.full(self.R, float(self.trigger.floor))
        else:
            err, bound = row_norm(z - xbar), self.sigma * row_norm(xbar)
        self.payload[k] = (xbar.copy(), q3.copy(), y.copy(), plans)
        return want, (err, bound)

    def on_sent(self, mask: np.ndarray, k: int) -> None:
        """The runs of ``mask`` put their packet on the channel at ``k``."""
        if self.delay:
            plans = self.payload[k][3]
            for r in np.flatnonzero(mask):
                self.inflight[r].append((k, tuple(float(v) for v in plans[r])))

    def deliver(self, mask: np.ndarray, k: int, ks: int) -> None:
        xbar, q3, y, plans = self.payload[ks]
        self.pred.receive(mask, k, ks, xbar, q3, y)
        d = k - ks
        keep = max(self.width - d, 0)
        self.buf[mask] = 0.0
        if keep:
            self.buf[np.ix_(mask, np.arange(keep))] = plans[mask][:, d:]
        self.blen = np.where(mask, keep, self.blen)

    def robot_input(self) -> np.ndarray:
        fallback = clip(self.pred.control(), self.bmax)
        return np.where(self.blen > 0, self.buf[:, 0], fallback)

    mirror_input = robot_input

    def advance(self, u: np.ndarray, um: np.ndarray, y: np.ndarray) -> None:
        self.pred.advance(u)
        self.last_u = um.copy()
        has = self.blen > 0
        if has.any():
            self.buf[has, :-1] = self.buf[has, 1:]
            self.buf[has, -1] = 0.0
            self.blen = np.where(has, self.blen - 1, self.blen)
        self.obs.update(um, y)

    def stats(self) -> dict[str, np.ndarray]:
        """Per-run solver failures and median solve time (s), as the per-run loop's ``stats()``."""
        return {"solver_failures": self.failures.copy(),
                "median_solve_time": np.array([float(np.median(s)) if s else float("nan") for s in self.solve_times])}
