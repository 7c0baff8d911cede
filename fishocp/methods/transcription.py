"""Direct multiple shooting on a uniform grid with free final time.

The final time ``T`` is carried as an extra constant state (``T_{k+1} = T_k``) so
that the NLP is stage-wise structured: variables ``[x_0, T_0, u_0, x_1, T_1, u_1,
..., x_N, T_N]`` and one shooting gap per stage, the layout fatrop's structure
detection expects; IPOPT does not mind.  All variables are scaled by the
problem's typical magnitudes.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from fishocp.models.base import rk4_step

from .min_time_ocp import MinTimeOCP
from .nlp import NLP

__all__ = ["GridTranscription", "transcribe_grid"]


@dataclass(frozen=True, eq=False)
class GridTranscription:
    """A transcribed grid NLP and how to read it back."""

    ocp: MinTimeOCP
    intervals: int
    steps: int
    nlp: NLP
    t_scale: float

    @property
    def _stride(self) -> int:
        return self.ocp.model.nx + 1 + self.ocp.model.nu

    def unpack(self, w: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(T, x (N+1, nx), u (N, nu))`` in physical units from scaled ``w``."""
        nx, n = self.ocp.model.nx, self.intervals
        body = w[: n * self._stride].reshape(n, self._stride)
        last = w[n * self._stride:]
        x = np.vstack([body[:, :nx], last[None, :nx]]) * self.ocp.x_scale
        u = body[:, nx + 1:] * self.ocp.u_scale
        return float(last[nx] * self.t_scale), x, u

    def pack(self, T: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Scaled ``w`` from physical ``T``, ``x`` (N+1, nx), ``u`` (N, nu)."""
        n = self.intervals
        xs = x / self.ocp.x_scale
        us = u / self.ocp.u_scale
        tcol = np.full((n, 1), T / self.t_scale)
        body = np.hstack([xs[:n], tcol, us]).ravel()
        return np.concatenate([body, xs[n], [T / self.t_scale]])

    def initial_guess(self) -> np.ndarray:
        """Scaled ``w0`` from the problem's guess (or a straight line at rest)."""
        ocp, n = self.ocp, self.intervals
        T = ocp.time_guess
        t = np.linspace(0.0, T, n + 1)
        if ocp.guess is not None:
            x, u = ocp.guess(t)
            u = u[:n]
        else:
            s = t / T
            x = ocp.x0 + np.outer(s, ocp.xf - ocp.x0)
            u = np.zeros((n, ocp.model.nu))
        return self.pack(T, x, u)


def transcribe_grid(ocp: MinTimeOCP, intervals: int, steps: int = 1, smoothing: float = 0.0) -> GridTranscription:
    """Multiple shooting with RK4 (``steps`` sub-steps per interval) on ``intervals`` equal intervals.

    ``smoothing > 0`` adds ``smoothing * mean((u_{k+1} - u_k)^2)`` (scaled inputs) to
    the scaled final time.  On a grid, state bounds hold at nodes only, and the
    plain minimum-time optimum chatters along boundary arcs to gain time between
    nodes; the small penalty removes that without moving switches by a grid
    interval (which would cost ~1/N of T).  It is used only when the grid
    solution serves arc detection, never for a reported grid optimum.

    The shooting step is one CasADi Function mapped over the intervals, so the
    NLP graph (MX) stays small however many intervals and sub-steps there are.
    """
    model = ocp.model
    nx, nu = model.nx, model.nu
    xs, us = ocp.x_scale, ocp.u_scale
    t_scale = float(ocp.time_guess)
    # one shooting step, in scaled variables
    xk = ca.SX.sym("x", nx)
    uk = ca.SX.sym("u", nu)
    Tk = ca.SX.sym("T")
    x_next = rk4_step(model.f, xk * xs, uk * us, Tk * t_scale / intervals, steps) / xs
    step = ca.Function("shoot", [xk, Tk, uk], [x_next]).map(intervals)

    X = [ca.MX.sym(f"X{k}", nx) for k in range(intervals + 1)]
    T = [ca.MX.sym(f"T{k}") for k in range(intervals + 1)]
    U = [ca.MX.sym(f"U{k}", nu) for k in range(intervals)]
    w, lbw, ubw = [], [], []
    x_lb, x_ub = ocp.x_lb / xs, ocp.x_ub / xs
    u_lb, u_ub = ocp.u_lb / us, ocp.u_ub / us
    t_lb, t_ub = 1e-6, ocp.time_max / t_scale
    for k in range(intervals + 1):
        w += [X[k], T[k]]
        fixed = ocp.x0 if k == 0 else (ocp.xf if k == intervals else None)
        lbw += [fixed / xs if fixed is not None else x_lb, [t_lb]]
        ubw += [fixed / xs if fixed is not None else x_ub, [t_ub]]
        if k < intervals:
            w.append(U[k])
            lbw.append(u_lb)
            ubw.append(u_ub)
    x_next = step(ca.horzcat(*X[:-1]), ca.horzcat(*T[:-1]), ca.horzcat(*U))
    gaps = ca.vertcat(ca.horzcat(*X[1:]) - x_next, ca.horzcat(*T[1:]) - ca.horzcat(*T[:-1]))
    nlp = NLP(
        w=ca.vertcat(*w),
        f=T[0] + smoothing * ca.sumsqr(ca.horzcat(*U[1:]) - ca.horzcat(*U[:-1])) / max(intervals - 1, 1),
        g=ca.vec(gaps),
        lbw=np.concatenate([np.ravel(v) for v in lbw]),
        ubw=np.concatenate([np.ravel(v) for v in ubw]),
        lbg=np.zeros(intervals * (nx + 1)),
        ubg=np.zeros(intervals * (nx + 1)),
    )
    return GridTranscription(ocp, intervals, steps, nlp, t_scale)
