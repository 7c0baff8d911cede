"""Evaluate a shooting solution between its nodes with the transcription's own integrator."""
from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

from fishocp.models.base import Model, rk4_step

__all__ = ["ShootingFlow", "CollocationFlow", "DiscreteFlow", "IntegratorFlow"]


class ShootingFlow:
    """``flow(t) -> (x, u)`` for a multiple-shooting solution.

    Between nodes ``t_k`` and ``t_{k+1}`` the state is the RK4 flow from node
    ``k`` (``steps`` sub-steps over the elapsed time) under the interval's input:
    the constant ``u_k``, or a state feedback ``law(x)`` on boundary arcs.

    Parameters
    ----------
    model
        The model whose ``f`` was transcribed.
    t, x, u
        Nodes (n,), (n, nx), (n, nu).
    steps
        RK4 sub-steps per interval used in the transcription.
    laws
        Interval index -> CasADi Function ``u_b(x)`` for intervals on boundary arcs.
    """

    def __init__(self, model: Model, t: np.ndarray, x: np.ndarray, u: np.ndarray, steps: int = 1,
                 laws: Mapping[int, ca.Function] | None = None, step: ca.Function | None = None) -> None:
        self.t, self.x, self.u = t, x, u
        self.laws = dict(laws or {})
        self._step = step if step is not None else ShootingFlow.step_function(model, steps)
        self._maps: dict[int, ca.Function] = {}
        self._closed: dict[int, ca.Function] = {}
        if self.laws:
            xs, us, hs = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("h")
        for k, law in self.laws.items():
            key = id(law)
            if key not in self._closed:
                f_cl = ca.Function("f_closed_loop", [xs, us], [model.f(xs, law(xs))])
                self._closed[key] = ca.Function("flow_closed", [xs, hs], [rk4_step(f_cl, xs, ca.DM.zeros(model.nu), hs, steps)])

    @staticmethod
    def step_function(model: Model, steps: int) -> ca.Function:
        """``step(x, u, h)``: ``steps`` RK4 steps of total length ``h`` (what the flow evaluates)."""
        xs, us, hs = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("h")
        return ca.Function("flow_step", [xs, us, hs], [rk4_step(model.f, xs, us, hs, steps)])

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)
        n = len(self.t) - 1
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, n - 1)
        tau = np.clip(t - self.t[k], 0.0, self.t[k + 1] - self.t[k])
        x_out = np.empty((t.size, self.x.shape[1]))
        u_out = np.empty((t.size, self.u.shape[1]))
        boundary = np.array([kk in self.laws for kk in k], dtype=bool) if self.laws else np.zeros(t.size, bool)
        plain = ~boundary
        if plain.any():
            m = int(plain.sum())
            if m not in self._maps:
                self._maps[m] = self._step.map(m)
            step = self._maps[m]
            x_out[plain] = np.asarray(step(self.x[k[plain]].T, self.u[k[plain]].T, tau[plain][None, :])).T
            u_out[plain] = self.u[k[plain]]
        for idx in np.flatnonzero(boundary):
            law = self.laws[int(k[idx])]
            x_out[idx] = np.asarray(self._closed[id(law)](self.x[k[idx]], tau[idx]), float).ravel()
            u_out[idx] = np.asarray(law(x_out[idx]), float).ravel()
        after = t >= self.t[-1]
        x_out[after] = self.x[-1]
        u_out[after] = 0.0
        before = t < self.t[0]
        x_out[before] = self.x[0]
        u_out[before] = 0.0
        return x_out, u_out


class CollocationFlow:
    """``flow(t) -> (x, u)`` of a collocation solution: the collocation polynomial of each interval.

    Parameters
    ----------
    t
        Nodes (N+1,).
    x
        Node states (N+1, nx).
    xc
        Collocation states (N, d, nx) at ``tau[1:]``.
    u
        Inputs (N+1, nu) (piecewise constant; the last row repeats).
    tau
        ``[0, tau_1..tau_d]`` on ``[0, 1]``.
    """

    def __init__(self, t: np.ndarray, x: np.ndarray, xc: np.ndarray, u: np.ndarray, tau: np.ndarray) -> None:
        self.t, self.x, self.xc, self.u, self.tau = t, x, xc, u, np.asarray(tau, float)
        self.laws: dict[int, ca.Function] = {}

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)
        n = len(self.t) - 1
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, n - 1)
        h = self.t[k + 1] - self.t[k]
        s = np.clip((t - self.t[k]) / np.where(h > 0, h, 1.0), 0.0, 1.0)
        pts = np.concatenate([self.x[:-1, None, :], self.xc], axis=1)      # (N, d+1, nx)
        tau = self.tau
        basis = np.ones((t.size, tau.size))
        for j in range(tau.size):
            for r in range(tau.size):
                if r != j:
                    basis[:, j] *= (s - tau[r]) / (tau[j] - tau[r])
        x_out = np.einsum("nj,njx->nx", basis, pts[k])
        u_out = self.u[k].copy()
        after = t >= self.t[-1]
        x_out[after] = self.x[-1]
        u_out[after] = 0.0
        before = t < self.t[0]
        x_out[before] = self.x[0]
        u_out[before] = 0.0
        return x_out, u_out


class DiscreteFlow:
    """``flow(t) -> (x, u)`` of a discrete-time solution: the state and input of the step containing ``t``."""

    def __init__(self, t: np.ndarray, x: np.ndarray, u: np.ndarray) -> None:
        self.t, self.x, self.u = t, x, u
        self.laws: dict[int, ca.Function] = {}

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)
        k = np.clip(np.searchsorted(self.t, t + 1e-12 * max(1.0, float(self.t[-1])), side="right") - 1,
                    0, len(self.t) - 1)
        return self.x[k].copy(), self.u[np.minimum(k, len(self.u) - 1)].copy()


class IntegratorFlow:
    """``flow(t) -> (x, u)`` of a multiple-shooting solution integrated by CVODES (as transcribed)."""

    def __init__(self, model: Model, t: np.ndarray, x: np.ndarray, u: np.ndarray) -> None:
        self.t, self.x, self.u = t, x, u
        self.laws: dict[int, ca.Function] = {}
        xs, us, hs = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("h")
        dae = {"x": xs, "p": ca.vertcat(us, hs), "ode": hs * model.f(xs, us)}
        self._F = ca.integrator("flow_cvodes", "cvodes", dae, 0.0, 1.0, {"reltol": 1e-10, "abstol": 1e-10})

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)
        n = len(self.t) - 1
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, n - 1)
        tau = np.clip(t - self.t[k], 0.0, self.t[k + 1] - self.t[k])
        F = self._F.map(t.size)
        x_out = np.asarray(F(x0=self.x[k].T, p=np.vstack([self.u[k].T, tau[None, :]]))["xf"]).T
        u_out = self.u[k].copy()
        after = t >= self.t[-1]
        x_out[after] = self.x[-1]
        u_out[after] = 0.0
        return x_out, u_out
