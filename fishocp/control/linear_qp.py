"""The QP of :class:`~fishocp.control.linear_mpc.LinearMPC`: bounds, terminal weight, assembly, decoding.

:class:`LinearQP` builds, once, the matrices of the QP the module docstring of
:mod:`fishocp.control.linear_mpc` states -- *sparse* (inputs and states as variables, the dynamics
as equality rows) or *condensed* (inputs, or deviations from ``u = -K x``, only) -- with the soft
state box as slack rows (an exact L1 penalty plus a quadratic one), and the dependence of the
bounds on ``x_0`` (``E``) and ``u_{-1}`` (``F``); per step it forms the linear term, decodes the
solution into the plan and adds the constant terms to the cost.  :class:`LinearMPC` is the
controller on top (OSQP workspace, warm start, polish, step results).
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_positive
from fishocp.methods.lti.model import weight_matrix

__all__ = ["LinearQP", "box_bounds"]

def box_bounds(name: str, value: Any, n: int) -> tuple[np.ndarray, np.ndarray] | None:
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
    sides = []
    for side in (lo, hi):
        a = as_real_array(name, side, finite=False)  # NaN, strings, complex and ragged entries refused by name
        if a.ndim > 1 or a.size not in (1, n):
            raise ProblemError(f"`{name}` bounds must have {n} entries (got {value!r})")
        sides.append(np.broadcast_to(a.reshape(-1), (n,)).copy())
    lb, ub = sides
    if np.any(lb > ub):
        raise ProblemError(f"`{name}`: lower bound exceeds upper bound ({lb.tolist()} > {ub.tolist()})")
    return lb, ub


class LinearQP:
    """Assembly of the linear MPC's QP (a mixin of :class:`~fishocp.control.linear_mpc.LinearMPC`).

    Reads the attributes ``A, B, nx, nu, N, Q, R, P, K, formulation, u_box, du_box, x_box,
    soft_weight, soft_quadratic_weight`` that :class:`LinearMPC` sets, and sets ``_H, _Acon,
    _l0, _u0, _E, _F, _q_lin, _rate_first, _soft`` (and the condensed ``_Phi, _Gam, _T, _S,
    _Qbar``).
    """

    A: np.ndarray
    B: np.ndarray
    nx: int
    nu: int
    N: int
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    K: np.ndarray | None
    formulation: str
    u_box: tuple[np.ndarray, np.ndarray] | None
    du_box: tuple[np.ndarray, np.ndarray] | None
    x_box: tuple[np.ndarray, np.ndarray] | None
    soft_weight: float
    soft_quadratic_weight: float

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

    def _first_input(self, w: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The first planned input ``u_0`` of the QP's solution ``w`` (what :meth:`_decode` gives first)."""
        nu = self.nu
        if self.formulation == "condensed":
            return self._T[:nu] @ w[:self.N * nu] + self._S[:nu] @ x
        return w[:nu]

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
