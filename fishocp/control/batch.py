"""Batched twins of the heading controllers: R independent runs of PETC, OSFC, PID and AHC as arrays.

Each twin holds the state of R per-run controllers in arrays of shape (R,) and (R, n) and
replays their arithmetic with the same IEEE operations in the same order, so run ``r`` of a
twin equals the per-run controller fed with run ``r``'s data, bit for bit (the products that
are BLAS calls per run go through :mod:`fishocp.sim.exact`).

A twin speaks the batched loop's protocol
(:func:`~fishocp.applications.steering.batch_loop.run_loop_batch`):

``reset(k, y)``
    task divider (Sec. 4.2.2), ``y`` (R,) heading errors;
``remote(k, y) -> (want, (err, bound))``
    which runs want to send at sample ``k`` and the trigger quantities of Eq. 4.19;
``deliver(mask, k, ks)``
    the packets sent at ``ks`` arrive at ``k`` in the runs of ``mask``;
``robot_input()``, ``mirror_input()``
    the robot's input before the servo limit and its remote clone, (R,) rad;
``advance(u, um, y)``
    one sample with the applied inputs.

Robot and mirror receive the same packets (delivery is acknowledged, :mod:`fishocp.sim.channels`)
and are stepped with the same clipped inputs, so they are one array here: the mirror gap is 0,
as in the per-run loop.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_int, require_size
from fishocp.methods.lti.model import DiscreteLTI
from fishocp.sim.exact import row_dot, row_matvec, row_norm

from .osfc import OSFC, OSFC43
from .petc import PETC, PETCGains, siso_matrices
from .pid import _ErrorFeedback

__all__ = ["BatchPETC", "BatchOSFC", "BatchOSFC43", "BatchErrorFeedback", "BatchObserver", "BatchPredictor",
           "batch_controller"]


class _BatchStraight:
    """:func:`~fishocp.control.petc.straight_state` for arrays of heading errors."""

    def __init__(self, model: DiscreteLTI) -> None:
        A, _, C = siso_matrices(model)
        w, v = np.linalg.eig(A)
        i = int(np.argmin(np.abs(w - 1.0)))
        self.vec = np.real(v[:, i])
        self.cvec = float(C @ self.vec)

    def __call__(self, y: np.ndarray) -> np.ndarray:
        return self.vec[None, :] * (y / self.cvec)[:, None]


class BatchObserver:
    """Observer Eq. 4.14 and Integrator-3 Eq. 4.17 for R runs: ``xbar`` (R, n), ``q3`` (R,)."""

    def __init__(self, runs: int, gains: PETCGains, model: DiscreteLTI) -> None:
        self.A, self.B, self.C = siso_matrices(model)
        self.L = np.asarray(gains.L, float)
        self.xbar, self.q3 = np.zeros((runs, model.n)), np.zeros(runs)

    def reset(self, x0: np.ndarray) -> None:
        """Restart at ``x0`` (R, n) with ``q3 = 0``."""
        self.xbar, self.q3 = np.array(x0, float), np.zeros(len(x0))

    def update(self, u: np.ndarray, y: np.ndarray) -> None:
        """``x_bar(k+1) = A x_bar + B u + L (y - C x_bar)``; ``q_3(k+1) = q_3 + y``."""
        xb = self.xbar
        self.xbar = ((row_matvec(self.A, xb) + self.B[None, :] * u[:, None])
                     + self.L[None, :] * (y - row_dot(xb, self.C))[:, None])
        self.q3 = self.q3 + y


class BatchPredictor:
    """Predictor and integrator (Eq. 4.15-4.18) for R runs; ``hist`` (n_samples, R) keeps the applied inputs."""

    def __init__(self, runs: int, samples: int, gains: PETCGains, model: DiscreteLTI) -> None:
        self.A, self.B, self.C = siso_matrices(model)
        self.mK, self.H = -np.asarray(gains.K, float), float(gains.H)
        self.z, self.q = np.zeros((runs, model.n)), np.zeros(runs)
        self.pend, self.has_pend = np.zeros(runs), np.zeros(runs, bool)
        self.hist = np.zeros((samples, runs))
        self.k = 0

    def reset(self, k: int, z: np.ndarray) -> None:
        """Task divider: restart at ``z`` (R, n) with ``q = 0`` at sample ``k``."""
        self.k, self.z, self.q = k, np.array(z, float), np.zeros(len(z))
        self.has_pend = np.zeros(len(z), bool)

    def receive(self, mask: np.ndarray, k: int, ks: int, xbar: np.ndarray, q3: np.ndarray, y: np.ndarray) -> None:
        """Runs in ``mask`` get the packet ``(xbar, q3, y)`` sent at ``ks <= k``, propagated to ``k``."""
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        z, q, yy = xbar[idx].copy(), q3[idx].copy(), y[idx]
        for j in range(ks, k):
            q = q + (yy if j == ks else row_dot(z, self.C))
            z = row_matvec(self.A, z) + self.B[None, :] * self.hist[j, idx][:, None]
        self.z[idx], self.q[idx] = z, q
        if ks == k:
            self.pend[idx] = yy
            self.has_pend[idx] = True
        else:
            self.has_pend[idx] = False

    def control(self) -> np.ndarray:
        """Eq. 4.18: ``u = -K z + H q``, (R,) rad."""
        return row_dot(self.z, self.mK) + self.H * self.q

    def advance(self, u: np.ndarray) -> None:
        """``z(k+1) = A z + B u``; ``q(k+1) = q + C z``, or ``q_3(k) + y(k)`` right after a fresh packet."""
        self.hist[self.k] = u
        cz = row_dot(self.z, self.C)
        self.q = self.q + np.where(self.has_pend, self.pend, cz)
        self.z = row_matvec(self.A, self.z) + self.B[None, :] * u[:, None]
        self.has_pend = np.zeros_like(self.has_pend)
        self.k += 1


class BatchPETC:
    """PETC (Eq. 4.14-4.19) for R runs; see :class:`~fishocp.control.petc.PETC`."""

    def __init__(self, proto: PETC, runs: int, samples: int) -> None:
        self.sigma = proto.sigma
        self.initial_send = proto.initial_send
        self.fresh = False
        self.straight = _BatchStraight(proto.model)
        self.obs = BatchObserver(runs, proto.gains, proto.model)
        self.pred = BatchPredictor(runs, samples, proto.gains, proto.model)
        self.payload: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def reset(self, k: int, y: np.ndarray) -> None:
        x0 = self.straight(y)
        self.obs.reset(x0)
        self.pred.reset(k, x0)
        self.fresh = self.initial_send

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        xbar = self.obs.xbar
        err = row_norm(self.pred.z - xbar)
        bound = self.sigma * row_norm(xbar)
        self.payload[k] = (xbar.copy(), self.obs.q3.copy(), y.copy())
        fresh, self.fresh = self.fresh, False
        return (err > bound) | fresh, (err, bound)

    def deliver(self, mask: np.ndarray, k: int, ks: int) -> None:
        self.pred.receive(mask, k, ks, *self.payload[ks])

    def robot_input(self) -> np.ndarray:
        return self.pred.control()

    mirror_input = robot_input

    def advance(self, u: np.ndarray, um: np.ndarray, y: np.ndarray) -> None:
        self.pred.advance(u)
        self.obs.update(um, y)


class _BatchHeld:
    """:class:`~fishocp.control.osfc.HeldInput` for R runs: the robot holds the last received bias."""

    def __init__(self, runs: int) -> None:
        self.R = runs
        self.held = np.zeros(runs)
        self.payload: dict[int, np.ndarray] = {}

    def deliver(self, mask: np.ndarray, k: int, ks: int) -> None:
        self.held = np.where(mask, self.payload[ks], self.held)

    def robot_input(self) -> np.ndarray:
        return self.held

    mirror_input = robot_input

    def _event(self) -> tuple[np.ndarray, np.ndarray]:
        z = np.zeros(self.R)
        return z, z


class BatchOSFC(_BatchHeld):
    """OSFC (Eq. 4.21) for R runs; see :class:`~fishocp.control.osfc.OSFC`."""

    def __init__(self, proto: OSFC, runs: int, samples: int) -> None:
        super().__init__(runs)
        self.mK, self.H = -np.array(proto.gains.K), proto.gains.H
        self.straight = _BatchStraight(proto.model)
        self.obs = BatchObserver(runs, proto.gains, proto.model)

    def reset(self, k: int, y: np.ndarray) -> None:
        self.obs.reset(self.straight(y))

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        self.payload[k] = row_dot(self.obs.xbar, self.mK) + self.H * self.obs.q3
        return np.ones(self.R, bool), self._event()

    def advance(self, u: np.ndarray, um: np.ndarray, y: np.ndarray) -> None:
        self.obs.update(um, y)


class BatchOSFC43(_BatchHeld):
    """OSFC of Eq. 4.2-4.3 for R runs; see :class:`~fishocp.control.osfc.OSFC43`."""

    def __init__(self, proto: OSFC43, runs: int, samples: int) -> None:
        super().__init__(runs)
        self.K, self.Kd = np.array(proto.gains.K), proto.gains.Kd
        self.straight = _BatchStraight(proto.model)
        self.obs = BatchObserver(runs, proto.gains.observer_gains(), proto.model)
        self.psi_d = 0.0
        self.started = False

    def set_reference(self, psi_d: float) -> None:
        self.psi_d = float(psi_d)

    def reset(self, k: int, y: np.ndarray) -> None:
        if not self.started:
            self.obs.reset(self.straight(y + self.psi_d))
            self.started = True

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        self.payload[k] = row_dot(self.obs.xbar, self.K) + self.Kd * self.psi_d
        return np.ones(self.R, bool), self._event()

    def advance(self, u: np.ndarray, um: np.ndarray, y: np.ndarray) -> None:
        self.obs.update(um, y + self.psi_d)


class BatchErrorFeedback(_BatchHeld):
    """PID (Sec. 4.2.4) and AHC (Eq. 6.18) for R runs; see :mod:`fishocp.control.pid`."""

    def __init__(self, proto: _ErrorFeedback, runs: int, samples: int) -> None:
        super().__init__(runs)
        self.kp, self.ki, self.kd, self.sign = proto.kp, proto.ki, proto.kd, proto.sign
        self.integral, self.previous = np.zeros(runs), np.zeros(runs)
        self.has_previous = np.zeros(runs, bool)

    def reset(self, k: int, y: np.ndarray) -> None:
        self.integral, self.has_previous = np.zeros(self.R), np.zeros(self.R, bool)

    def remote(self, k: int, y: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        e = self.sign * y
        de = np.where(self.has_previous, e - self.previous, 0.0)
        self.payload[k] = self.kp * e + self.ki * (self.integral + e) + self.kd * de
        return np.ones(self.R, bool), self._event()

    def advance(self, u: np.ndarray, um: np.ndarray, y: np.ndarray) -> None:
        e = self.sign * y
        self.integral = self.integral + e
        self.previous = e
        self.has_previous = np.ones(self.R, bool)


MAX_HISTORY = 1_000_000_000
"""Largest ``runs x samples`` a batched twin keeps histories for (one float64 history is then 8 GB)."""


def batch_controller(proto: Any, runs: int, samples: int) -> Any:
    """The batched twin of the fresh per-run loop controller ``proto`` for ``runs`` runs of ``samples`` samples.

    Raises
    ------
    ProblemError
        ``proto`` has no batched twin (a controller class other than PETC, OSFC, OSFC43, PID, AHC
        and the event-triggered MPC loop); ``runs`` or ``samples`` not an integer >= 1, or
        ``runs x samples`` above :data:`MAX_HISTORY`.
    """
    from .batch_mpc import BatchMPC
    from .mpc.loop import EventTriggeredMPCLoop
    from .pid import AHC, PID

    # exact classes: a subclass may change the law, and its twin would silently differ
    twins = {EventTriggeredMPCLoop: BatchMPC, PETC: BatchPETC, OSFC: BatchOSFC, OSFC43: BatchOSFC43,
             PID: BatchErrorFeedback, AHC: BatchErrorFeedback}
    twin = twins.get(type(proto))
    if twin is not None:
        runs = require_int("runs", runs, minimum=1)
        samples = require_int("samples", samples, minimum=1)
        require_size("`runs` x `samples`", runs * samples, MAX_HISTORY, "history entries")
        return twin(proto, runs, samples)
    raise ProblemError(f"no batched twin for controller {type(proto).__name__}; use engine='loop'")
