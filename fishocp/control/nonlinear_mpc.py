"""``fishocp.NonlinearMPC``: multiple-shooting NMPC for any CasADi model, compiled once, stepped many times.

.. math::

    \\min \\sum_{k=0}^{N} \\|x_k - r_k\\|^2_Q + \\sum_{k=0}^{N-1} \\|u_k - u^r_k\\|^2_R
    + \\|\\Delta u_k\\|^2_{R_\\Delta} + \\|x_N - r_N\\|^2_P + \\rho \\sum_k \\|s_k\\|_1

subject to ``x_0 = x`` (the measured state), ``x_{k+1} = F(x_k, u_k)`` (``steps`` RK4 steps of
``dt`` on a continuous model, or the model's own discrete step), the input box, a hard
state box and a soft one (``x_lb - s <= x <= x_ub + s``, exact L1 penalty ``rho`` on the
scaled slack, so that a measured state outside it never makes the NLP infeasible);
``Delta u_0 = u_0 - u_{-1}`` is taken against the previously applied input.

The NLP is built once with the state, the references and the previous input as
parameters; each :meth:`NonlinearMPC.step` warm-starts IPOPT from the shifted previous
solution (primal and dual).  ``rti=True`` runs one SQP iteration per step instead
(real-time iteration; CasADi's ``sqpmethod`` with the ``qrqp`` QP solver), after one
full IPOPT solve for the first step.

Statuses: each step's ``return_status`` goes through the one table of its native solver
(:data:`~fishocp.methods.nlp.IPOPT_STATUS`, :data:`~fishocp.methods.nlp.SQPMETHOD_STATUS`),
then the returned point is checked: a point that violates the constraints of the scaled NLP
by more than :data:`~fishocp.methods.nlp.INFEASIBLE_POINT` is no solution (``solver_error``;
``u`` is ``nan``), whatever the code.  A real-time iteration stops at its one SQP iteration by
design (``Maximum_Iterations_Exceeded``, ``iteration_limit`` in the table): when that iterate
meets the constraints to the same tolerance it is the scheme's usable output, ``feasible`` (no
optimality certificate), otherwise it stays ``iteration_limit``; ``optimal`` only when the
iteration converged (``Solve_Succeeded``: primal and dual infeasibility within ``tol``).

Variables are scaled by ``x_scale`` and ``u_scale`` (``x = x_scale * x_s``).  The BCD depth
NMPC (:class:`~fishocp.applications.bcd.nmpc.DepthNMPC`) is a configuration of this class.
"""
from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.status import Status
from fishocp.core.validation import as_real_array, require_bool, require_int, require_mapping, require_positive
from fishocp.methods.lti.matrices import weight_matrix
from fishocp.methods.nlp import INFEASIBLE_POINT, NLP, constraint_violation, ipopt_options, nlp_status
from fishocp.models.base import rk4_step
from fishocp.problems.ocp_inputs import bounds_pair, read_dynamics, vector

from .linear_mpc import MPCStep

__all__ = ["NonlinearMPC", "NonlinearPlan", "step_status"]


class NonlinearPlan:
    """The predicted plan of one NMPC step: ``inputs`` (N, nu), ``states`` (N+1, nx)."""

    __slots__ = ("inputs", "states", "cost")

    def __init__(self, inputs: np.ndarray, states: np.ndarray, cost: float) -> None:
        self.inputs, self.states, self.cost = inputs, states, cost


def step_status(plugin: str, native: str, violation: float) -> Status:
    """The status of one NMPC step (see the module docstring).

    Parameters
    ----------
    plugin
        ``"ipopt"`` or ``"sqpmethod"`` (a real-time iteration).
    native
        The solver's ``return_status``.
    violation
        Largest constraint violation of the returned point, scaled NLP
        (:func:`~fishocp.methods.nlp.constraint_violation`; ``inf`` for NaN).
    """
    status = nlp_status(plugin, native)
    meets = violation <= INFEASIBLE_POINT
    if plugin == "sqpmethod" and status is Status.ITERATION_LIMIT:
        return Status.FEASIBLE if meets else Status.ITERATION_LIMIT
    if status.has_solution and not meets:
        return Status.SOLVER_ERROR
    return status


def _weight(name: str, value: Any, n: int) -> np.ndarray:
    """A positive semidefinite weight (scalar x I, diagonal or n x n matrix); ``None`` is zero."""
    return np.zeros((n, n)) if value is None else weight_matrix(name, value, n, definite=False)


class NonlinearMPC:
    """Nonlinear MPC on any CasADi model (see the module docstring).

    Parameters
    ----------
    dynamics
        A :class:`~fishocp.models.base.Model`, a ``casadi.Function`` ``f(x, u)``, or an import path.
    dt
        Control interval, s (> 0).
    horizon
        Number of intervals ``N``.
    Q, R, P, R_rate
        Weights on the state error (nodes 0..N), the input error, the terminal state error
        (in addition to ``Q`` at node N) and the input rate; scalars, diagonals or matrices.
    u_bounds
        ``(lb, ub)`` of the input (finite).
    x_bounds
        Hard state box ``(lb, ub)`` (``inf`` entries open).
    soft_x_bounds, soft_weight
        Soft state box and the L1 weight of its scaled violation.
    x_scale, u_scale
        Typical magnitudes of states and inputs (default: from the bounds, else 1).
    steps
        RK4 sub-steps per interval (continuous models).
    discrete
        ``dynamics`` is a discrete step of ``dt`` seconds.
    rti
        One SQP iteration per step (after a full first solve).
    tol, max_iter
        IPOPT tolerance and iteration limit per step.
    solver_options
        IPOPT options overriding fishocp's warm-start defaults, by name.
    """

    def __init__(self, dynamics: Any, dt: float, horizon: int, *, Q: Any = None, R: Any = None, P: Any = None,
                 R_rate: Any = None, u_bounds: Any, x_bounds: Any = None, soft_x_bounds: Any = None,
                 soft_weight: float = 1e3, x_scale: Any = None, u_scale: Any = None, steps: int = 2,
                 discrete: bool = False, rti: bool = False, tol: float = 1e-8, max_iter: int = 200,
                 solver_options: dict[str, Any] | None = None) -> None:
        d = read_dynamics(dynamics)
        if d.np:
            raise ProblemError("`dynamics` with parameters p: bind them first (NonlinearMPC takes f(x, u))")
        self.dynamics = d
        nx, nu = d.nx, d.nu
        self.nx, self.nu = nx, nu
        self.dt = require_positive("dt", dt)
        self.N = N = require_int("horizon", horizon, minimum=1, maximum=100_000)
        require_int("steps", steps, minimum=1, maximum=10_000)
        self.discrete = require_bool("discrete", discrete)
        self.rti = require_bool("rti", rti)
        require_positive("tol", tol)
        require_int("max_iter", max_iter, minimum=1)
        self.Q, self.R = _weight("Q", Q, nx), _weight("R", R, nu)
        self.P, self.R_rate = _weight("P", P, nx), _weight("R_rate", R_rate, nu)
        self.u_lb, self.u_ub = bounds_pair("u_bounds", u_bounds, nu, need_finite=True)
        self.x_lb, self.x_ub = bounds_pair("x_bounds", x_bounds, nx)
        soft = bounds_pair("soft_x_bounds", soft_x_bounds, nx) if soft_x_bounds is not None else None
        self.soft_weight = require_positive("soft_weight", soft_weight)
        self.x_scale = self._scale("x_scale", x_scale, nx, self.x_lb, self.x_ub)
        self.u_scale = self._scale("u_scale", u_scale, nu, self.u_lb, self.u_ub)
        xs, us = self.x_scale, self.u_scale
        self._soft_idx = [] if soft is None else [i for i in range(nx) if np.isfinite(soft[0][i]) or np.isfinite(soft[1][i])]
        ns = len(self._soft_idx)
        # the step, in scaled variables
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        f2 = ca.Function("f", [x, u], [d.F(x, u, ca.DM.zeros(0))])
        if self.discrete:
            x_next = f2(x * xs, u * us) / xs
        else:
            x_next = rk4_step(f2, x * xs, u * us, self.dt, steps) / xs
        step = ca.Function("step", [x, u], [x_next]).map(N)
        X = ca.MX.sym("X", nx, N + 1)
        U = ca.MX.sym("U", nu, N)
        S = ca.MX.sym("S", ns, N + 1)
        Pm = ca.MX.sym("P", nx + nx * (N + 1) + nu * N + nu)   # x0 | r (N+1 x nx) | u_ref (N x nu) | u_prev
        x0 = Pm[:nx]
        r = ca.reshape(Pm[nx:nx + nx * (N + 1)], nx, N + 1)
        u_ref = ca.reshape(Pm[nx + nx * (N + 1):nx + nx * (N + 1) + nu * N], nu, N)
        u_prev = Pm[nx + nx * (N + 1) + nu * N:] / us
        cost = 0
        for i in range(nx):                      # diagonal weights term by term (scaled), cross terms below
            if self.Q[i, i] > 0:
                cost = cost + self.Q[i, i] * xs[i] ** 2 * ca.sumsqr(X[i, :] - r[i, :] / xs[i])
            if self.P[i, i] > 0:
                cost = cost + self.P[i, i] * xs[i] ** 2 * ca.sumsqr(X[i, N] - r[i, N] / xs[i])
        E = (X - r / np.asarray(xs)[:, None]) * np.asarray(xs)[:, None]
        for Wm, cols in ((self.Q, slice(None)), (self.P, slice(N, N + 1))):
            off = Wm - np.diag(np.diag(Wm))
            if np.any(off):
                Ec = E[:, cols]
                cost = cost + ca.sum2(ca.sum1(Ec * ca.mtimes(ca.DM(off), Ec)))
        Ue = U - u_ref / np.asarray(us)[:, None]                     # scaled input error
        du = ca.horzcat(U[:, 0] - u_prev, U[:, 1:] - U[:, :-1])       # scaled input rate
        for Wm, M in ((self.R, Ue), (self.R_rate, du)):
            for i in range(nu):
                if Wm[i, i] > 0:
                    cost = cost + Wm[i, i] * us[i] ** 2 * ca.sumsqr(M[i, :])
            off = Wm - np.diag(np.diag(Wm))
            if np.any(off):
                Mp = M * np.asarray(us)[:, None]
                cost = cost + ca.sum2(ca.sum1(Mp * ca.mtimes(ca.DM(off), Mp)))
        if ns:
            cost = cost + self.soft_weight * ca.sum2(ca.sum1(S))
        g = [ca.vec(X[:, 0] - x0 / xs), ca.vec(X[:, 1:] - step(X[:, :-1], U))]
        lbg = [np.zeros(nx * (N + 1))]
        ubg = [np.zeros(nx * (N + 1))]
        if ns:
            idx = self._soft_idx
            Xs = ca.vertcat(*[X[i, :] for i in idx])
            lo_s = np.array([soft[0][i] / xs[i] for i in idx])
            hi_s = np.array([soft[1][i] / xs[i] for i in idx])
            g += [ca.vec(Xs - S), ca.vec(Xs + S)]
            lbg += [np.full(ns * (N + 1), -np.inf), np.tile(lo_s, N + 1)]
            ubg += [np.tile(hi_s, N + 1), np.full(ns * (N + 1), np.inf)]
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        w = ca.veccat(X, U, S)
        self._nw = (nx * (N + 1), nu * N, ns * (N + 1))
        self._lbw = np.concatenate([np.tile(self.x_lb / xs, N + 1), np.tile(self.u_lb / us, N), np.zeros(ns * (N + 1))])
        self._ubw = np.concatenate([np.tile(self.x_ub / xs, N + 1), np.tile(self.u_ub / us, N),
                                    np.full(ns * (N + 1), np.inf)])
        self._nlp = {"x": w, "p": Pm, "f": cost, "g": ca.vertcat(*g)}
        self._bounds = NLP(w=w, f=cost, g=self._nlp["g"], lbw=self._lbw, ubw=self._ubw, lbg=self._lbg, ubg=self._ubg)
        self._max_iter, self._tol = max_iter, tol
        self._extra = require_mapping("solver_options", solver_options)
        base = dict(mu_strategy="monotone", acceptable_tol=1e-6, bound_relax_factor=1e-8)
        opts = ipopt_options(tol, max_iter, warm_start=True, bound_push=1e-8, mu_init=1e-4, **{**base, **self._extra})
        self._solver = self._nlpsol("nmpc", "ipopt", opts)
        self._cold_solver: ca.Function | None = None
        self._rti_solver: ca.Function | None = None
        self.reset()

    def _nlpsol(self, name: str, plugin: str, opts: dict[str, Any]) -> ca.Function:
        """``casadi.nlpsol`` on the NMPC's NLP; IPOPT refusing an option is a ConfigError naming it."""
        try:
            return ca.nlpsol(name, plugin, self._nlp, opts)
        except RuntimeError as exc:
            given = sorted(self._extra)
            raise ConfigError(f"`solver_options` {given} were refused by {plugin}: {str(exc).splitlines()[-1]}") from None

    @staticmethod
    def _scale(name: str, value: Any, n: int, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
        if value is not None:
            arr = vector(name, value, n, allow_none=False, finite=True)
            if np.any(arr <= 0):
                raise ProblemError(f"`{name}` entries must be > 0 (got {arr.tolist()})")
            return arr
        out = np.ones(n)
        for i in range(n):
            mags = [abs(v) for v in (lb[i], ub[i]) if np.isfinite(v) and v != 0]
            out[i] = max(mags) if mags else 1.0
        return out

    def reset(self) -> None:
        """Forget the warm start and the previously applied input."""
        self._w = self._lam_g = self._lam_w = None
        self._u_prev = np.zeros(self.nu)

    def _refs(self, r: Any, u_ref: Any) -> tuple[np.ndarray, np.ndarray]:
        N, nx, nu = self.N, self.nx, self.nu
        if r is None:
            R_ = np.zeros((N + 1, nx))
        else:
            R_ = as_real_array("r", r)
            if R_.shape == (nx,):
                R_ = np.tile(R_, (N + 1, 1))
            elif R_.shape != (N + 1, nx):
                raise ProblemError(f"`r` must have shape ({nx},) or ({N + 1}, {nx}) (got {R_.shape})")
        if u_ref is None:
            U_ = np.zeros((N, nu))
        else:
            U_ = as_real_array("u_ref", u_ref)
            if U_.shape == (nu,):
                U_ = np.tile(U_, (N, 1))
            elif U_.shape != (N, nu):
                raise ProblemError(f"`u_ref` must have shape ({nu},) or ({N}, {nu}) (got {U_.shape})")
        return R_, U_

    def _initial(self, x: np.ndarray, R_: np.ndarray, U_: np.ndarray) -> np.ndarray:
        N = self.N
        tracked = (np.diag(self.Q) > 0) | (np.diag(self.P) > 0)
        X = np.where(tracked[None, :], R_ / self.x_scale, np.tile(x / self.x_scale, (N + 1, 1)))
        X[0] = x / self.x_scale
        Us = np.clip(U_ / self.u_scale, self.u_lb / self.u_scale, self.u_ub / self.u_scale)
        return np.concatenate([X.ravel(), Us.ravel(), np.zeros(self._nw[2])])

    def step(self, x: Any, r: Any = None, u_ref: Any = None, *, cold: bool = False) -> MPCStep:
        """Solve at the measured state ``x`` with references ``r`` ((nx,) or (N+1, nx)) and ``u_ref``.

        ``cold=True`` solves from the reference-based initial point without warm start
        (for benchmarking the warm start; the warm start is left untouched).
        """
        t0 = time.perf_counter()
        x = as_real_array("x", x).ravel()
        if x.shape != (self.nx,):
            raise ProblemError(f"`x` must have {self.nx} entries (got {x.shape})")
        R_, U_ = self._refs(r, u_ref)
        p = np.concatenate([x, R_.ravel(), U_.ravel(), self._u_prev])
        args = dict(p=p, lbx=self._lbw, ubx=self._ubw, lbg=self._lbg, ubg=self._ubg)
        rti = self.rti and not cold and self._w is not None
        solver = self._cold() if cold else (self._rti() if rti else self._solver)
        if cold or self._w is None:
            args["x0"] = self._initial(x, R_, U_)
        else:
            args.update(x0=self._shift(self._w), lam_g0=self._lam_g, lam_x0=self._lam_w)
        out = solver(**args)
        stats = solver.stats()
        native = str(stats.get("return_status"))
        w = np.asarray(out["x"]).ravel()
        violation = constraint_violation(self._bounds, w, np.asarray(out["g"]).ravel())
        status = step_status("sqpmethod" if rti else "ipopt", native, violation)
        if not cold:
            self._w, self._lam_g, self._lam_w = w, np.asarray(out["lam_g"]).ravel(), np.asarray(out["lam_x"]).ravel()
        nxw, nuw, _ = self._nw
        X = w[:nxw].reshape(self.N + 1, self.nx) * self.x_scale
        U = w[nxw:nxw + nuw].reshape(self.N, self.nu) * self.u_scale
        u0 = np.clip(U[0], self.u_lb, self.u_ub)
        if not cold and status.has_solution:
            self._u_prev = u0.copy()
        iterations = int(stats.get("iter_count", 0) or 0)
        if not status.has_solution:
            return MPCStep(np.full(self.nu, np.nan), status, None, iterations, time.perf_counter() - t0)
        return MPCStep(u0, status, NonlinearPlan(U, X, float(out["f"])), iterations, time.perf_counter() - t0)

    def _cold(self) -> ca.Function:
        """The same NLP with IPOPT's default (cold) start options."""
        if self._cold_solver is None:
            base = dict(mu_strategy="monotone", acceptable_tol=1e-6, bound_relax_factor=1e-8)
            opts = ipopt_options(self._tol, self._max_iter, **{**base, **self._extra})
            self._cold_solver = self._nlpsol("nmpc_cold", "ipopt", opts)
        return self._cold_solver

    def _rti(self) -> ca.Function:
        """One SQP iteration (exact Hessian, regularised; qrqp), from the shifted previous solution."""
        if self._rti_solver is None:
            opts = {"qpsol": "qrqp", "max_iter": 1, "print_header": False, "print_iteration": False,
                    "print_status": False, "print_time": False, "error_on_fail": False,
                    "convexify_strategy": "regularize", "tol_pr": self._tol, "tol_du": self._tol,
                    "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                      "error_on_fail": False}}
            self._rti_solver = self._nlpsol("nmpc_rti", "sqpmethod", opts)
        return self._rti_solver

    def _shift(self, w: np.ndarray) -> np.ndarray:
        nxw, nuw, nsw = self._nw
        nx, nu, N = self.nx, self.nu, self.N
        X = w[:nxw].reshape(N + 1, nx)
        U = w[nxw:nxw + nuw].reshape(N, nu)
        parts = [np.vstack([X[1:], X[-1:]]).ravel(), np.vstack([U[1:], U[-1:]]).ravel()]
        if nsw:
            S = w[nxw + nuw:].reshape(N + 1, -1)
            parts.append(np.vstack([S[1:], S[-1:]]).ravel())
        return np.concatenate(parts)

    def __repr__(self) -> str:
        return f"NonlinearMPC(nx={self.nx}, nu={self.nu}, horizon={self.N}, dt={self.dt}, rti={self.rti})"
