"""The event-triggered MPC loop for R runs: batched observer, predictor and plan buffer, one QP per run.

Everything around the QP is batched with the per-run operations of
:class:`~fishocp.control.mpc.loop.EventTriggeredMPCLoop` and
:meth:`~fishocp.control.mpc.controller.MPCController.step`: the bound shift ``E x + F u_prev``,
the decode ``T w + S x``, the cost ``rho w.w`` and the state-error and periodic triggers.  The
QP itself is solved per run, each run on its own OSQP workspace
(:meth:`~fishocp.control.mpc.controller.MPCController.fresh`): the per-run loop's numbers are
OSQP's warm-started ADMM iterates at tolerance ``eps``, which a batched QP solver would only
reproduce to that tolerance.

The cost-rise trigger's plan cost is evaluated per run by the controller's own
``plan_cost`` (its Python ``** 2`` is libm ``pow``, which numpy does not reproduce bit for bit);
the other triggers do not use it.  The LQR cost, the ``qpsolvers`` path and trigger objects
other than the three of :mod:`fishocp.control.triggers` run ``MPCController.step`` per run.
"""
from __future__ import annotations

import time

import numpy as np

from fishocp.sim.exact import clip, row_matvec, row_norm

from .batch import BatchObserver, BatchPredictor, _BatchStraight
from .mpc.loop import EventTriggeredMPCLoop
from .mpc.problem import MPCCost
from .triggers import CostRiseTrigger, PeriodicTrigger, StateErrorTrigger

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
        self.per_run_step = not (prob.cost is MPCCost.PETC and ctrl.solver == "osqp"
                                 and type(prob.trigger) in (StateErrorTrigger, PeriodicTrigger, CostRiseTrigger))
        m = ctrl.m
        self.E, self.F, self.l0, self.u0 = m["E"], m["F"], m["l"], m["u"]
        self.T, self.S = m.get("T"), m.get("S")
        self.rho = prob.input_weight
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

    def _remote_split(self, k: int, X: np.ndarray, Xp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R = self.R
        shift = row_matvec(self.E, X) + self.F[None, :] * self.last_u[:, None]
        lo, hi = self.l0[None, :] - shift, self.u0[None, :] - shift
        W = np.zeros((R, self.N))
        ok = np.zeros(R, bool)
        for r in range(R):
            qp = self.ctrls[r].qp
            t0 = time.perf_counter()
            qp.update(l=lo[r], u=hi[r])
            res = qp.solve()
            elapsed = time.perf_counter() - t0
            if not res.status.has_solution or res.x is None:
                self.failures[r] += 1
                continue
            ok[r] = True
            W[r] = res.x
            self.solve_times[r].append(elapsed)
        inputs = row_matvec(self.T, W) + row_matvec(self.S, X)
        cost = self.rho * np.vecdot(W, W)
        if isinstance(self.trigger, PeriodicTrigger):
            fire = np.ones(R, bool)
        else:
            fire = row_norm(Xp - X) > self.trigger.sigma * row_norm(X)
            if isinstance(self.trigger, CostRiseTrigger):
                trig, proto = self.trigger, self.ctrls[0]
                for r in np.flatnonzero(ok & (self.blen > 0)):
                    pc = proto.plan_cost(X[r].copy(), np.array(self.buf[r, :self.blen[r]]))
                    fire[r] = bool(pc - float(cost[r]) > trig.threshold * float(cost[r]) + trig.floor)
        return ok & fire, inputs

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        xbar, q3 = self.obs.xbar, self.obs.q3
        z, q = self.pred.z, self.pred.q
        X = np.concatenate([xbar, q3[:, None]], axis=1)
        Xp = np.concatenate([z, q[:, None]], axis=1)
        want, plans = (self._remote_per_run if self.per_run_step else self._remote_split)(k, X, Xp)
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
