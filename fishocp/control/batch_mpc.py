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
from .mpc.loop import EventTriggeredMPCLoop

__all__ = ["BatchMPC"]


class BatchMPC:
    """:class:`~fishocp.control.mpc.loop.EventTriggeredMPCLoop` for R runs (protocol of :mod:`fishocp.control.batch`).

    Parameters
    ----------
    proto
        A fresh per-run loop controller; its compiled MPC is copied once per run with a new workspace.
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
        self.sigma = float(getattr(prob.trigger, "sigma", np.nan))
        self.straight = _BatchStraight(proto.model)
        self.obs = BatchObserver(runs, proto.gains, proto.model)
        self.pred = BatchPredictor(runs, samples, proto.gains, proto.model)
        self.buf, self.blen = np.zeros((runs, self.N)), np.zeros(runs, int)
        self.last_u = np.zeros(runs)
        self.failures = np.zeros(runs, int)
        self.solve_times: list[list[float]] = [[] for _ in range(runs)]
        self.payload: dict[int, tuple[np.ndarray, ...]] = {}

    def reset(self, k: int, y: np.ndarray) -> None:
        x0 = self.straight(y)
        self.obs.reset(x0)
        self.pred.reset(k, x0)
        self.blen = np.zeros(self.R, int)

    def _remote_per_run(self, k: int, X: np.ndarray, Xp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        want, plans = np.zeros(self.R, bool), np.zeros((self.R, self.N))
        for r in range(self.R):
            buffered = np.array(self.buf[r, :self.blen[r]]) if self.blen[r] else None
            res = self.ctrls[r].step(X[r].copy(), self.last_u[r], k * self.dt, x_pred=Xp[r].copy(), buffered=buffered)
            if res.solution is None:
                self.failures[r] += 1
                continue
            self.solve_times[r].append(res.solution.time)
            if res.triggered:
                want[r], plans[r] = True, res.solution.inputs
        return want, plans

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        xbar, q3 = self.obs.xbar, self.obs.q3
        z, q = self.pred.z, self.pred.q
        X = np.concatenate([xbar, q3[:, None]], axis=1)
        Xp = np.concatenate([z, q[:, None]], axis=1)
        want, plans = self._remote_per_run(k, X, Xp)
        err, bound = row_norm(z - xbar), self.sigma * row_norm(xbar)
        self.payload[k] = (xbar.copy(), q3.copy(), y.copy(), plans)
        return want, (err, bound)

    def deliver(self, mask: np.ndarray, k: int, ks: int) -> None:
        xbar, q3, y, plans = self.payload[ks]
        self.pred.receive(mask, k, ks, xbar, q3, y)
        d = k - ks
        keep = max(self.N - d, 0)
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
