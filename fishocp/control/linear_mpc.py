"""``fishocp.LinearMPC``: linear MPC for any discrete LTI model, one OSQP workspace updated per step.

.. math::

    \\min \\sum_{k=0}^{N-1} \\|x_k - r_k\\|^2_Q + \\|v_k - v^r_k\\|^2_R + \\|x_N - r_N\\|^2_P
    + \\rho \\sum_k \\|s_k\\|_1 + \\rho_2 \\sum_k \\|s_k\\|^2

subject to ``x_{k+1} = A x_k + B u_k``, ``u_lb <= u_k <= u_ub``, ``du_lb <= u_k - u_{k-1} <=
du_ub`` and the soft state box ``x_lb - s_k <= x_k <= x_ub + s_k``, ``s_k >= 0`` (an exact
L1 penalty: a measured state outside the box never makes the QP infeasible; the quadratic
term ``rho_2`` changes nothing while the box can be met and makes the QP strongly convex in the
slacks where it cannot, which OSQP needs to converge there; where its ADMM still stops short,
the last iterate is polished on its active set, see :meth:`LinearMPC.step`).  ``v_k``
is the input ``u_k``, or -- with a pre-stabilising ``feedback`` gain ``K`` (the
closed-loop paradigm) -- the deviation ``c_k = u_k + K x_k`` from the law ``u = -K x``.

``P`` is the discrete Riccati solution by default (the first input then equals the
infinite-horizon LQR input when no bound is active).  The QP is *sparse* (inputs and
states are variables, the dynamics equality rows) or *condensed* (inputs -- or
deviations -- only, states eliminated); it is set up once in OSQP and each
:meth:`LinearMPC.step` only updates the vectors that depend on ``x_0``, ``u_{-1}`` and
the reference, warm-starts and solves.

The steering event-triggered MPC (:class:`~fishocp.control.mpc.EventTriggeredMPC`) is
a configuration of this class on the integrator-augmented model of Eq. 4.6.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import ProblemError
from fishocp.core.exporters import CExport
from fishocp.core.status import Status
from fishocp.core.validation import require_int, require_nonnegative, require_positive
from fishocp.methods.lti.model import DiscreteLTI, as_model, weight_matrix
from fishocp.methods.qp import QPSolver
from fishocp.methods.qp_polish import DELTAS, polish

__all__ = ["LinearMPC", "MPCStep", "LinearPlan"]

_POLISHED = (Status.OPTIMAL_INACCURATE, Status.ITERATION_LIMIT)
"""OSQP outcomes whose last iterate is polished on its active set (:func:`~fishocp.methods.qp_polish.polish`)."""


@dataclass(frozen=True)
class LinearPlan:
    """The predicted plan of one step: ``inputs`` (N, nu), ``states`` (N+1, nx), its ``cost``."""

    inputs: np.ndarray
    states: np.ndarray
    cost: float


@dataclass(frozen=True)
class MPCStep:
    """What :meth:`LinearMPC.step` and :meth:`~fishocp.control.nonlinear_mpc.NonlinearMPC.step` return.

    Attributes
    ----------
    u
        The input to apply now, (nu,) (``nan`` when the solve failed).
    status
        Mapped solver status.
    plan
        The predicted plan, or ``None`` on failure.
    iterations
        Solver iterations (OSQP ADMM iterations, IPOPT/SQP iterations).
    time
        Wall time of the step (update + solve + decode), s.
    """

    u: np.ndarray
    status: Status
    plan: Any
    iterations: int
    time: float

    @property
    def ok(self) -> bool:
        """Whether the step has a usable optimal plan."""
        return self.status.has_solution and not self.status.is_inaccurate


def _box(name: str, value: Any, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``(lb, ub)`` from ``None``, a symmetric scalar bound ``b`` (``-b <= . <= b``) or a pair."""
    if value is None:
        return None
    if np.isscalar(value):
        b = require_positive(name, value, allow_inf=True)
        return np.full(n, -b), np.full(n, b)
    try:
        lo, hi = value
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"`{name}` must be a scalar bound or a pair (lower, upper) (got {value!r})") from exc
    lb = np.broadcast_to(np.asarray(lo, float), (n,)).copy() if np.ndim(lo) <= 1 else None
    ub = np.broadcast_to(np.asarray(hi, float), (n,)).copy() if np.ndim(hi) <= 1 else None
    if lb is None or ub is None or lb.shape != (n,) or ub.shape != (n,):
        raise ProblemError(f"`{name}` bounds must have {n} entries (got {value!r})")
    if np.isnan(lb).any() or np.isnan(ub).any():
        raise ProblemError(f"`{name}` must not contain NaN")
    if np.any(lb > ub):
        raise ProblemError(f"`{name}`: lower bound exceeds upper bound ({lb.tolist()} > {ub.tolist()})")
    return lb, ub


class LinearMPC(CExport):
    """Linear MPC on a discrete LTI model (see the module docstring).

    Parameters
    ----------
    model
        A :class:`~fishocp.methods.lti.model.DiscreteLTI`, a ``control.StateSpace`` /
        ``TransferFunction`` with a numeric ``dt > 0`` (``dt=True`` is refused), a preset name
        or a table of ``A, B, C, dt``.  States are the model's state vector.
    horizon
        Prediction horizon ``N`` (>= 1).
    Q, R
        Stage weights: ``Q`` (nx x nx, positive semidefinite; scalar or diagonal accepted),
        ``R`` (nu x nu, positive definite).
    P
        Terminal weight: ``"dare"`` (default: the discrete Riccati solution for ``Q``, ``R``;
        with ``feedback``, that of the closed loop ``A - B K``), ``None`` / ``0`` for none,
        or a matrix.
    u_bounds
        ``|u| <= b`` (a scalar) or ``(lb, ub)``.
    du_bounds
        Rate bound ``|u_k - u_{k-1}| <= b`` or ``(lb, ub)`` per step.
    x_bounds
        Soft state box ``(lb, ub)`` (``inf`` entries are open), with L1 weight ``soft_weight``.
        Write open entries as ``inf``, not as a large number: on ``problems/steering_linear_mpc.toml``
        with ``|x_1| <= 0.2`` (``soft_weight = 1e3``, ``soft_quadratic_weight = 10``), open entries
        given as ``1e9`` made 38 of 40 steps fail at OSQP's iteration limit without the active-set
        polish of :meth:`step` and 1 with it (the slack rows of those states wreck OSQP's
        scaling); given as ``inf``, none.
    soft_weight
        Weight of the L1 penalty on state-box violations (per unit of the state).
    soft_quadratic_weight
        Weight of the quadratic penalty on the same violations (per unit of the state squared);
        ``None``: ``soft_weight``.  With ``0`` (the L1 penalty alone) OSQP's ADMM converges slowly
        once the box must be violated.  Measured on a double integrator started up to 2x outside
        its velocity box (200 states, ``tests/test_linear_mpc_soft.py``), solves that OSQP alone
        brought to ``optimal`` within the default 4000 iterations: condensed 30 with ``0``, 197
        with the default; sparse 24 and 62.  With the active-set polish of OSQP's last iterate
        (see :meth:`step`): condensed 182 and 200, sparse 188 and 200 (in five 40-step closed
        loops from outside the box, sparse 196 of 200, OSQP alone 116).  Those sparse steps
        still run the 4000 iterations first (median 15 ms a step against 4 ms condensed), so
        prefer ``formulation = "condensed"`` for such problems when time counts.
    feedback
        Pre-stabilising gain ``K`` (nu x nx): the decision variables become the deviations
        ``c = u + K x`` and ``R`` weighs them (condensed formulation only).
    formulation
        ``"sparse"`` (default) or ``"condensed"``.
    eps
        OSQP absolute and relative tolerance.
    max_iter
        OSQP iteration limit per step.
    """

    def __init__(self, model: Any, horizon: int, Q: Any, R: Any, *, P: Any = "dare", u_bounds: Any = None,
                 du_bounds: Any = None, x_bounds: Any = None, soft_weight: float = 1e4,
                 soft_quadratic_weight: float | None = None, feedback: Any = None,
                 formulation: str = "sparse", eps: float = 1e-6, max_iter: int = 4000) -> None:
        self.model: DiscreteLTI = as_model(model)
        A, B, _, _ = self.model.matrices()
        nx, nu = B.shape
        self.A, self.B, self.nx, self.nu = A, B, nx, nu
        self.N = require_int("horizon", horizon, minimum=1, maximum=100_000)
        self.Q = weight_matrix("Q", Q, nx, definite=False)
        self.R = weight_matrix("R", R, nu, definite=True)
        if formulation not in ("sparse", "condensed"):
            raise ProblemError(f"`formulation` must be 'sparse' or 'condensed' (got {formulation!r})")
        self.formulation = formulation
        self.K = None
        if feedback is not None:
            K = np.atleast_2d(np.asarray(feedback, float))
            if K.shape != (nu, nx) or not np.all(np.isfinite(K)):
                raise ProblemError(f"`feedback` must be a finite {nu}x{nx} gain (got shape {K.shape})")
            if formulation != "condensed":
                raise ProblemError("`feedback` (deviations from u = -K x) needs `formulation = 'condensed'`")
            self.K = K
        self.P = self._terminal(P)
        self.u_box = _box("u_bounds", u_bounds, nu)
        self.du_box = _box("du_bounds", du_bounds, nu)
        self.x_box = _box("x_bounds", x_bounds, nx)
        self.soft_weight = require_positive("soft_weight", soft_weight)
        self.soft_quadratic_weight = require_nonnegative(
            "soft_quadratic_weight", self.soft_weight if soft_quadratic_weight is None else soft_quadratic_weight)
        self.eps = require_positive("eps", eps)
        self.max_iter = require_int("max_iter", max_iter, minimum=1)
        self._build()
        self.qp = QPSolver(self._H, self._q0, self._Acon, self._l0, self._u0, eps_abs=eps, eps_rel=eps,
                           max_iter=max_iter)
        self._q_dirty = False

    # ------------------------------------------------------------------ setup
    def _terminal(self, P: Any) -> np.ndarray:
        nx = self.nx
        if isinstance(P, str):
            if P != "dare":
                raise ProblemError(f"`P` must be 'dare', None or a matrix (got {P!r})")
            import scipy.linalg

            A = self.A if self.K is None else self.A - self.B @ self.K
            try:
                if self.K is None:
                    return scipy.linalg.solve_discrete_are(A, self.B, self.Q, self.R)
                Qk = self.Q + self.K.T @ self.R @ self.K
                return scipy.linalg.solve_discrete_lyapunov(A.T, Qk)
            except (np.linalg.LinAlgError, ValueError) as exc:
                raise ProblemError(f"`P` = 'dare': the Riccati equation has no stabilising solution for this "
                                   f"model and Q, R ({exc}); give P explicitly") from exc
        if P is None or (np.isscalar(P) and P == 0):
            return np.zeros((nx, nx))
        return weight_matrix("P", P, nx, definite=False)

    def _build(self) -> None:
        A, B, Q, R, P, N, nx, nu = self.A, self.B, self.Q, self.R, self.P, self.N, self.nx, self.nu
        rows: list[Any] = []
        lo: list[np.ndarray] = []
        hi: list[np.ndarray] = []
        E: list[np.ndarray] = []        # rows' dependence on x_0 (bounds are l - E x0)
        F: list[np.ndarray] = []        # and on u_{-1}
        self._rate_first = None
        if self.formulation == "condensed":
            AK = A if self.K is None else A - B @ self.K
            Phi = np.zeros(((N + 1) * nx, nx))
            Gam = np.zeros(((N + 1) * nx, N * nu))
            Phi[:nx] = np.eye(nx)
            for k in range(N):
                Phi[(k + 1) * nx:(k + 2) * nx] = AK @ Phi[k * nx:(k + 1) * nx]
                Gam[(k + 1) * nx:(k + 2) * nx] = AK @ Gam[k * nx:(k + 1) * nx]
                Gam[(k + 1) * nx:(k + 2) * nx, k * nu:(k + 1) * nu] = B
            if self.K is None:
                T, S = np.eye(N * nu), np.zeros((N * nu, nx))
            else:
                Kb = np.kron(np.eye(N), self.K)
                T = np.eye(N * nu) - Kb @ Gam[:N * nx]
                S = -Kb @ Phi[:N * nx]
            Qbar = sp.block_diag([Q] * (N - 1) + [P]).toarray() if N > 1 else P.copy()
            G1 = Gam[nx:]
            H = 2.0 * (G1.T @ Qbar @ G1 + np.kron(np.eye(N), R))
            self._Phi, self._Gam, self._T, self._S, self._Qbar = Phi, Gam, T, S, Qbar
            nv = N * nu
            if self.u_box is not None:
                rows.append(T)
                E.append(S)
                F.append(np.zeros((N * nu, nu)))
                lo.append(np.tile(self.u_box[0], N))
                hi.append(np.tile(self.u_box[1], N))
            if self.du_box is not None:
                D = np.eye(N * nu) - np.eye(N * nu, k=-nu)
                f = np.zeros((N * nu, nu))
                f[:nu] = -np.eye(nu)
                self._rate_first = (sum(r.shape[0] for r in rows), nu)
                rows.append(D @ T)
                E.append(D @ S)
                F.append(f)
                lo.append(np.tile(self.du_box[0], N))
                hi.append(np.tile(self.du_box[1], N))
            self._soft = None
            if self.x_box is not None:
                keep = np.tile(np.isfinite(self.x_box[0]) | np.isfinite(self.x_box[1]), N)
                Gx = G1[keep]
                ns = int(keep.sum())
                self._soft = (ns, keep)
                rows = [np.hstack([r, np.zeros((r.shape[0], ns))]) for r in rows]
                rows.append(np.hstack([Gx, np.eye(ns)]))
                rows.append(np.hstack([Gx, -np.eye(ns)]))
                rows.append(np.hstack([np.zeros((ns, nv)), np.eye(ns)]))
                Px = Phi[nx:][keep]
                E += [Px, Px, np.zeros((ns, nx))]
                F += [np.zeros((ns, nu))] * 3
                xl = np.tile(self.x_box[0], N)[keep]
                xu = np.tile(self.x_box[1], N)[keep]
                lo += [xl, np.full(ns, -np.inf), np.zeros(ns)]
                hi += [np.full(ns, np.inf), xu, np.full(ns, np.inf)]
                H = sp.block_diag([H, 2.0 * self.soft_quadratic_weight * sp.eye(ns)]).toarray()
            n_var = H.shape[0]
            self._H = sp.csc_matrix(H)
            self._Hd = H
            self._q_lin = np.zeros(n_var)
            if self._soft is not None:
                self._q_lin[nv:] = self.soft_weight
            Acon = np.vstack(rows) if rows else np.zeros((0, n_var))
            self._Acon = sp.csc_matrix(Acon)
        else:
            nv_u, nv_x = N * nu, N * nx
            H = sp.block_diag([sp.kron(sp.eye(N), R)] + [sp.csc_matrix(Q)] * (N - 1) + [sp.csc_matrix(P)],
                              format="csc") * 2.0
            Bu = sp.kron(sp.eye(N), -B)
            Ax = sp.eye(nv_x) - sp.kron(sp.eye(N, k=-1), A)
            rows = [sp.hstack([Bu, Ax])]
            lo, hi = [np.zeros(nv_x)], [np.zeros(nv_x)]
            E = [np.vstack([-A, np.zeros(((N - 1) * nx, nx))])]
            F = [np.zeros((nv_x, nu))]
            if self.u_box is not None:
                rows.append(sp.hstack([sp.eye(nv_u), sp.csc_matrix((nv_u, nv_x))]))
                lo.append(np.tile(self.u_box[0], N))
                hi.append(np.tile(self.u_box[1], N))
                E.append(np.zeros((nv_u, nx)))
                F.append(np.zeros((nv_u, nu)))
            if self.du_box is not None:
                D = sp.eye(nv_u) - sp.eye(nv_u, k=-nu)
                f = np.zeros((nv_u, nu))
                f[:nu] = -np.eye(nu)
                self._rate_first = (sum(r.shape[0] for r in rows), nu)
                rows.append(sp.hstack([D, sp.csc_matrix((nv_u, nv_x))]))
                lo.append(np.tile(self.du_box[0], N))
                hi.append(np.tile(self.du_box[1], N))
                E.append(np.zeros((nv_u, nx)))
                F.append(f)
            self._soft = None
            n_var = nv_u + nv_x
            if self.x_box is not None:
                keep = np.tile(np.isfinite(self.x_box[0]) | np.isfinite(self.x_box[1]), N)
                ns = int(keep.sum())
                self._soft = (ns, keep)
                Sx = sp.csc_matrix(np.eye(nv_x)[keep])
                rows = [sp.hstack([r, sp.csc_matrix((r.shape[0], ns))]) for r in rows]
                zu = sp.csc_matrix((ns, nv_u))
                rows.append(sp.hstack([zu, Sx, sp.eye(ns)]))
                rows.append(sp.hstack([zu, Sx, -sp.eye(ns)]))
                rows.append(sp.hstack([sp.csc_matrix((ns, n_var)), sp.eye(ns)]))
                E += [np.zeros((ns, nx))] * 3
                F += [np.zeros((ns, nu))] * 3
                xl = np.tile(self.x_box[0], N)[keep]
                xu = np.tile(self.x_box[1], N)[keep]
                lo += [xl, np.full(ns, -np.inf), np.zeros(ns)]
                hi += [np.full(ns, np.inf), xu, np.full(ns, np.inf)]
                H = sp.block_diag([H, 2.0 * self.soft_quadratic_weight * sp.eye(ns)], format="csc")
            self._H = sp.csc_matrix(H)
            self._Hd = None
            self._q_lin = np.zeros(self._H.shape[0])
            if self._soft is not None:
                self._q_lin[n_var:] = self.soft_weight
            self._Acon = sp.vstack(rows, format="csc")
        self._l0 = np.concatenate(lo) if lo else np.zeros(0)
        self._u0 = np.concatenate(hi) if hi else np.zeros(0)
        self._E = np.vstack(E) if E else np.zeros((0, self.nx))
        self._F = np.vstack(F) if F else np.zeros((0, self.nu))
        self._q0 = self._q_lin.copy()
        self._last_q = self._q0.copy()
        self._q_now = self._q_lin

    # ------------------------------------------------------------------ per step
    def _references(self, r: Any, u_ref: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
        N, nx, nu = self.N, self.nx, self.nu
        R_ = None
        if r is not None:
            ra = np.asarray(r, float)
            if ra.shape == (nx,):
                R_ = np.tile(ra, (N + 1, 1))
            elif ra.shape == (N + 1, nx):
                R_ = ra
            else:
                raise ProblemError(f"`r` must have shape ({nx},) or ({N + 1}, {nx}) (got {ra.shape})")
        U_ = None
        if u_ref is not None:
            ua = np.asarray(u_ref, float)
            if ua.shape == (nu,):
                U_ = np.tile(ua, (N, 1))
            elif ua.shape == (N, nu):
                U_ = ua
            else:
                raise ProblemError(f"`u_ref` must have shape ({nu},) or ({N}, {nu}) (got {ua.shape})")
        return R_, U_

    def step(self, x: Any, r: Any = None, *, u_prev: Any = None, u_ref: Any = None) -> MPCStep:
        """Solve at state ``x`` (nx,) with reference ``r`` ((nx,) or (N+1, nx)); return the first input.

        Parameters
        ----------
        x
            Current state.
        r
            State reference, constant or over the horizon (default 0).
        u_prev
            The input applied at the previous step (for the rate bound on ``u_0``; ``None``
            leaves ``u_0``'s rate free).
        u_ref
            Input reference (nu,) or (N, nu) (default 0; deviation reference with ``feedback``).

        Notes
        -----
        When OSQP stops short of its tolerance (``optimal_inaccurate``, ``iteration_limit``) --
        typically with a soft state box, whose slack rows carry multipliers of the size of
        ``soft_weight`` -- the KKT system is solved on the active set of its last iterate
        (:func:`fishocp.methods.qp_polish.polish`); the step is ``optimal`` only if that point
        passes OSQP's own termination test, and the next solve starts from it.  ``iterations``
        stays OSQP's count.
        """
        t0 = time.perf_counter()
        x = np.asarray(x, float).ravel()
        if x.shape != (self.nx,):
            raise ProblemError(f"`x` must have {self.nx} entries (got {x.shape})")
        R_, U_ = (None, None) if r is None and u_ref is None else self._references(r, u_ref)
        shift = self._E @ x
        if self._rate_first is not None:
            if u_prev is None:
                start, n = self._rate_first
                shift = shift.copy()
                lo, hi = self._l0.copy(), self._u0.copy()
                lo[start:start + n], hi[start:start + n] = -np.inf, np.inf
            else:
                up = np.atleast_1d(np.asarray(u_prev, float))
                shift = shift + self._F @ up
                lo, hi = self._l0, self._u0
        else:
            lo, hi = self._l0, self._u0
        q = self._linear_term(x, R_, U_)
        if q is None and self._q_dirty:          # back to no reference after one
            q = self._q_lin
        self._q_dirty = q is not None and q is not self._q_lin
        lo, hi = lo - shift, hi - shift
        if q is not None:
            self._q_now = q
            self.qp.update(q=q, l=lo, u=hi)
        else:
            self.qp.update_bounds(lo, hi)
        res = self.qp.solve()
        w, status, objective = res.x, res.status, res.objective
        if status in _POLISHED and w is not None and res.y is not None:
            polished = None
            for delta in DELTAS:      # the larger regularisation: dependent active rows
                polished = polish(self._H, self._q_now, self._Acon, lo, hi, w, res.y, eps_abs=self.eps,
                                  eps_rel=self.eps, delta=delta)
                if polished is not None:
                    break
            if polished is not None:
                w, status = polished[0], Status.OPTIMAL
                self.qp.warm_start(x=w, y=polished[1])     # the next step starts from the KKT point
                objective = float(0.5 * w @ (self._H @ w) + self._q_now @ w)
        if not status.has_solution or w is None:
            return MPCStep(np.full(self.nu, np.nan), status, None, res.iterations, time.perf_counter() - t0)
        inputs, states = self._decode(x, w)
        cost = self._cost(x, w, objective, R_, U_)
        return MPCStep(inputs[0].copy(), status, LinearPlan(inputs, states, cost), res.iterations,
                       time.perf_counter() - t0)

    def _linear_term(self, x: np.ndarray, R_: np.ndarray | None, U_: np.ndarray | None) -> np.ndarray | None:
        N, nx, nu = self.N, self.nx, self.nu
        if self.formulation == "condensed":
            if not self.Q.any() and not self.P.any() and U_ is None:
                return None     # no state cost: q does not depend on x_0 or r
            e = self._Phi[nx:] @ x
            if R_ is not None:
                e = e - R_[1:].ravel()
            q = self._q_lin.copy()
            q[:N * nu] = 2.0 * self._Gam[nx:].T @ (self._Qbar @ e)
            if U_ is not None:
                q[:N * nu] -= 2.0 * np.kron(np.eye(N), self.R) @ U_.ravel()
            return q
        if R_ is None and U_ is None:
            return None
        q = self._q_lin.copy()
        if U_ is not None:
            q[:N * nu] = -2.0 * (U_ @ self.R).ravel()
        if R_ is not None:
            W = np.concatenate([(R_[1:N] @ self.Q).ravel(), R_[N] @ self.P])
            q[N * nu:N * nu + N * nx] = -2.0 * W
        return q

    def _decode(self, x: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        N, nx, nu = self.N, self.nx, self.nu
        if self.formulation == "condensed":
            c = w[:N * nu]
            inputs = (self._T @ c + self._S @ x).reshape(N, nu)
            states = (self._Phi @ x + self._Gam @ c).reshape(N + 1, nx)
            return inputs, states
        states = np.empty((N + 1, nx))
        states[0] = x
        states[1:] = w[N * nu:N * nu + N * nx].reshape(N, nx)
        return w[:N * nu].reshape(N, nu), states

    def _cost(self, x: np.ndarray, w: np.ndarray, objective: float, R_: np.ndarray | None,
              U_: np.ndarray | None) -> float:
        """The MPC objective at the solution, with the constant terms the QP leaves out."""
        r0 = np.zeros(self.nx) if R_ is None else R_[0]
        c = float((x - r0) @ self.Q @ (x - r0)) + objective
        N, nx = self.N, self.nx
        if self.formulation == "condensed":
            if self.Q.any() or self.P.any():
                e = self._Phi[nx:] @ x - (0.0 if R_ is None else R_[1:].ravel())
                c += float(e @ self._Qbar @ e)
        elif R_ is not None:
            rr = R_[1:]
            c += sum(float(rr[k] @ self.Q @ rr[k]) for k in range(N - 1)) + float(rr[-1] @ self.P @ rr[-1])
        if U_ is not None:
            c += sum(float(U_[k] @ self.R @ U_[k]) for k in range(N))
        return c

    # ------------------------------------------------------------------ the QP as data
    def affine_qp(self) -> dict[str, Any]:
        """The QP with its vectors affine in the parameters, for code generation (:func:`fishocp.export_c`).

        The parameter vector stacks ``x0`` (nx), ``u_prev`` (nu, with a rate bound), and the
        constant references ``r`` (nx) and ``u_ref`` (nu) -- :meth:`step` with ``r`` and
        ``u_ref`` of shape (nx,) / (nu,) and ``u_prev`` given.  ``q = q0 + Gq p``,
        ``l = l0 + Gl p``, ``u = u0 + Gu p``; the outputs are the planned inputs
        ``u_0..u_{N-1}`` (``N nu`` entries, ``Ow w + Op p``).

        Returns
        -------
        dict
            The fields of :class:`fishocp.io.codegen.mpc.AffineQP`.
        """
        N, nx, nu = self.N, self.nx, self.nu
        n_var = self._H.shape[0]
        blocks = [("x0", nx)] + ([("u_prev", nu)] if self._rate_first is not None else []) + [("r", nx), ("u_ref", nu)]
        npar = sum(s for _, s in blocks)
        col = {}
        off = 0
        for name, size in blocks:
            col[name] = slice(off, off + size)
            off += size
        Gb = np.zeros((self._Acon.shape[0], npar))
        Gb[:, col["x0"]] = -self._E
        if "u_prev" in col:
            Gb[:, col["u_prev"]] = -self._F
        Gq = np.zeros((n_var, npar))
        tile_x = np.kron(np.ones((N, 1)), np.eye(nx))            # constant r over x_1..x_N
        tile_u = np.kron(np.ones((N, 1)), np.eye(nu))
        Rb = np.kron(np.eye(N), self.R)
        Ow = np.zeros((N * nu, n_var))
        Op = np.zeros((N * nu, npar))
        if self.formulation == "condensed":
            G1, Qbar = self._Gam[nx:], self._Qbar
            Gq[:N * nu, col["x0"]] = 2.0 * G1.T @ Qbar @ self._Phi[nx:]
            Gq[:N * nu, col["r"]] = -2.0 * G1.T @ Qbar @ tile_x
            Gq[:N * nu, col["u_ref"]] = -2.0 * Rb @ tile_u
            Ow[:, :N * nu] = self._T
            Op[:, col["x0"]] = self._S
        else:
            Gq[:N * nu, col["u_ref"]] = -2.0 * Rb @ tile_u
            W = sp.block_diag([self.Q] * (N - 1) + [self.P]).toarray()     # weights of x_1..x_N
            Gq[N * nu:N * nu + N * nx, col["r"]] = -2.0 * W @ tile_x
            Ow[:, :N * nu] = np.eye(N * nu)
        outputs = tuple(f"u{k}" if nu == 1 else f"u{k}_{i}" for k in range(N) for i in range(nu))
        return {"P": self._H, "A": self._Acon, "q0": self._q_lin.copy(), "l0": self._l0.copy(),
                "u0": self._u0.copy(), "Gq": Gq, "Gl": Gb, "Gu": Gb.copy(), "Ow": Ow, "Op": Op,
                "params": tuple(blocks), "outputs": outputs,
                "settings": {"eps_abs": self.eps, "eps_rel": self.eps, "max_iter": self.max_iter,
                             "polishing": False, "warm_starting": True},
                "description": f"LinearMPC ({self.formulation}, horizon {N}, {nx} states, {nu} inputs)"}

    def __repr__(self) -> str:
        return (f"LinearMPC(nx={self.nx}, nu={self.nu}, horizon={self.N}, formulation={self.formulation!r}, "
                f"feedback={'yes' if self.K is not None else 'no'})")
