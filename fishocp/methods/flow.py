"""Evaluate a shooting solution between its nodes with the transcription's own integrator."""
from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

from fishocp.models.base import Model, rk4_step

__all__ = ["ShootingFlow"]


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
                 laws: Mapping[int, ca.Function] | None = None) -> None:
        self.t, self.x, self.u = t, x, u
        self.laws = dict(laws or {})
        xs, us, hs = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("h")
        self._step = ca.Function("flow_step", [xs, us, hs], [rk4_step(model.f, xs, us, hs, steps)])
        self._closed: dict[int, ca.Function] = {}
        for k, law in self.laws.items():
            key = id(law)
            if key not in self._closed:
                f_cl = ca.Function("f_closed_loop", [xs, us], [model.f(xs, law(xs))])
                self._closed[key] = ca.Function("flow_closed", [xs, hs], [rk4_step(f_cl, xs, ca.DM.zeros(model.nu), hs, steps)])

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)
        n = len(self.t) - 1
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, n - 1)
        tau = np.clip(t - self.t[k], 0.0, self.t[k + 1] - self.t[k])
        x_out = np.empty((t.size, self.x.shape[1]))
        u_out = np.empty((t.size, self.u.shape[1]))
        boundary = np.array([kk in self.laws for kk in k], dtype=bool)
        plain = ~boundary
        if plain.any():
            step = self._step.map(int(plain.sum()))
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
