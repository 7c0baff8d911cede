"""Nonlinear MPC tracking a planned depth trajectory on the BCD (compile once, step many).

The NLP is built once with the initial state and the reference over the horizon
as parameters; every :meth:`DepthNMPC.step` updates them, warm-starts from the
shifted previous solution (primal and dual) and returns the first input.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.status import Status
from fishocp.methods.nlp import ipopt_options, nlp_status
from fishocp.models.base import rk4_step
from fishocp.models.bcd import BCD

__all__ = ["DepthNMPC", "NMPCStep"]


@dataclass(frozen=True)
class NMPCStep:
    """What one MPC step returns.

    Attributes
    ----------
    u
        Gas rate to apply now, m^3/s.
    status
        Solver status of this step.
    iterations
        IPOPT iterations.
    solve_time
        Wall time of the solve, s.
    """

    u: float
    status: Status
    iterations: int
    solve_time: float


class DepthNMPC:
    """Multiple-shooting NMPC on Eq. 5.16 with ``|u| <= u_bound`` and ``|zdot| <= v_bound``.

    Stage cost ``((z - z_ref)/s_z)^2 + w_v ((zdot - v_ref)/(0.1 v_bound))^2 + w_u ((u - u_ref)/u_bound)^2
    + w_du (Delta u / u_bound)^2`` with ``s_z = depth_scale`` (the rate term, against the previously
    applied input too, keeps sensor noise from making the gas rate chatter between its bounds);
    the velocity bound is soft (an exact L1 penalty) so that a measured state
    beyond it does not make the NLP infeasible.

    Parameters
    ----------
    model
        The BCD (its ``f`` is discretised by RK4 with ``steps`` sub-steps).
    dt
        Control interval, s.
    horizon
        Number of intervals ``N``.
    u_bound, v_bound
        Input bound (m^3/s) and velocity bound (m/s).
    velocity_weight, input_weight, rate_weight
        Relative weights of the velocity tracking, input tracking and input-rate terms.
    """

    def __init__(self, model: BCD, dt: float, horizon: int, u_bound: float, v_bound: float, *,
                 velocity_weight: float = 0.1, input_weight: float = 1e-3, rate_weight: float = 1.0,
                 steps: int = 2, depth_scale: float = 0.01,
                 max_iter: int = 200) -> None:
        if horizon < 1:
            raise ProblemError(f"`horizon` must be >= 1 (got {horizon!r})")
        if not dt > 0:
            raise ProblemError(f"`dt` must be > 0 (got {dt!r})")
        self.model, self.dt, self.horizon = model, dt, horizon
        self.u_bound, self.v_bound = u_bound, v_bound
        nx, N = model.nx, horizon
        xs = np.array([1.0, v_bound, max(u_bound * dt * N, 1e-9)])
        self._xs = xs
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u")
        step = ca.Function("step", [x, u], [rk4_step(model.f, x * xs, u * u_bound, dt, steps) / xs]).map(N)
        X = ca.MX.sym("X", nx, N + 1)
        U = ca.MX.sym("U", 1, N)
        S = ca.MX.sym("S", 1, N + 1)          # velocity-bound slack (scaled)
        P = ca.MX.sym("P", nx + 3 * N + 3)    # x0 (physical) | z_ref (N+1) | v_ref (N+1) | u_ref (N) | u_prev
        x0 = P[:nx]
        z_ref = P[nx:nx + N + 1].T
        v_ref = P[nx + N + 1:nx + 2 * N + 2].T
        u_ref = P[nx + 2 * N + 2:nx + 3 * N + 2].T
        u_prev = P[nx + 3 * N + 2] / u_bound
        du = ca.horzcat(U[0] - u_prev, U[1:] - U[:-1])
        cost = (ca.sumsqr((X[0, :] - z_ref) / depth_scale)
                + velocity_weight * ca.sumsqr((X[1, :] - v_ref / v_bound) / 0.1)
                + input_weight * ca.sumsqr(U - u_ref / u_bound) + rate_weight * ca.sumsqr(du) + 1e3 * ca.sum2(S))
        g = [ca.vec(X[:, 0] - x0 / xs), ca.vec(X[:, 1:] - step(X[:, :-1], U)),
             ca.vec(X[1, :] - S), ca.vec(X[1, :] + S)]
        self._ng = [nx, nx * N, N + 1, N + 1]
        w = ca.veccat(X, U, S)
        self._nw = (nx * (N + 1), N, N + 1)
        lbw = np.concatenate([np.tile([0.0, -np.inf, -np.inf], N + 1), -np.ones(N), np.zeros(N + 1)])
        ubw = np.concatenate([np.full(nx * (N + 1), np.inf), np.ones(N), np.full(N + 1, np.inf)])
        self._lbw, self._ubw = lbw, ubw
        self._lbg = np.concatenate([np.zeros(nx * (N + 1)), np.full(N + 1, -np.inf), -np.ones(N + 1)])
        self._ubg = np.concatenate([np.zeros(nx * (N + 1)), np.ones(N + 1), np.full(N + 1, np.inf)])
        opts = ipopt_options(1e-8, max_iter, warm_start=True, bound_push=1e-8, mu_init=1e-4,
                             mu_strategy="monotone", acceptable_tol=1e-6, bound_relax_factor=1e-8)
        self._nlp = {"x": w, "p": P, "f": cost, "g": ca.vertcat(*g)}
        self._max_iter = max_iter
        self._solver = ca.nlpsol("depth_nmpc", "ipopt", self._nlp, opts)
        self._cold_solver: ca.Function | None = None  # built on first use (benchmarks only)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and the previously applied input."""
        self._w = self._lam_g = self._lam_w = None
        self._u_prev = 0.0

    def _params(self, x: np.ndarray, z_ref: np.ndarray, v_ref: np.ndarray, u_ref: np.ndarray) -> np.ndarray:
        return np.concatenate([x, z_ref, v_ref, u_ref, [self._u_prev]])

    def _initial(self, x: np.ndarray, z_ref: np.ndarray, v_ref: np.ndarray, u_ref: np.ndarray) -> np.ndarray:
        N = self.horizon
        X = np.column_stack([z_ref, v_ref / self.v_bound, np.full(N + 1, x[2] / self._xs[2])])
        X[0] = x / self._xs
        return np.concatenate([X.ravel(), np.clip(u_ref / self.u_bound, -1, 1), np.zeros(N + 1)])

    def step(self, x: np.ndarray, z_ref: np.ndarray, v_ref: np.ndarray, u_ref: np.ndarray, *, cold: bool = False) -> NMPCStep:
        """Solve for the current state ``x`` and references over the horizon (``N+1``, ``N+1``, ``N`` samples).

        ``cold=True`` solves from the reference-based initial point without warm start
        (for benchmarking the warm start).
        """
        p = self._params(np.asarray(x, float), z_ref, v_ref, u_ref)
        args = dict(p=p, lbx=self._lbw, ubx=self._ubw, lbg=self._lbg, ubg=self._ubg)
        solver = self._cold() if cold else self._solver
        if cold or self._w is None:
            args["x0"] = self._initial(np.asarray(x, float), z_ref, v_ref, u_ref)
        else:
            args.update(x0=self._shift(self._w), lam_g0=self._lam_g, lam_x0=self._lam_w)
        start = time.perf_counter()
        out = solver(**args)
        elapsed = time.perf_counter() - start
        stats = solver.stats()
        status = nlp_status("ipopt", str(stats.get("return_status")))
        w = np.asarray(out["x"]).ravel()
        if not cold:
            self._w, self._lam_g, self._lam_w = w, np.asarray(out["lam_g"]).ravel(), np.asarray(out["lam_x"]).ravel()
        nxw = self._nw[0]
        u0 = float(np.clip(w[nxw] * self.u_bound, -self.u_bound, self.u_bound))
        if not cold and status.has_solution:
            self._u_prev = u0
        return NMPCStep(u0 if status.has_solution else float("nan"), status, int(stats.get("iter_count", 0)), elapsed)

    def _cold(self) -> ca.Function:
        """The same NLP with IPOPT's default (cold) start options."""
        if self._cold_solver is None:
            opts = ipopt_options(1e-8, self._max_iter, mu_strategy="monotone", acceptable_tol=1e-6,
                                 bound_relax_factor=1e-8)
            self._cold_solver = ca.nlpsol("depth_nmpc_cold", "ipopt", self._nlp, opts)
        return self._cold_solver

    def _shift(self, w: np.ndarray) -> np.ndarray:
        nx, N = self.model.nx, self.horizon
        X = w[: nx * (N + 1)].reshape(N + 1, nx)
        U = w[nx * (N + 1): nx * (N + 1) + N]
        S = w[nx * (N + 1) + N:]
        return np.concatenate([np.vstack([X[1:], X[-1:]]).ravel(), np.append(U[1:], U[-1]), np.append(S[1:], S[-1])])
