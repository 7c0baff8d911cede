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

The QP's assembly (bounds, terminal weight, sparse and condensed matrices, linear term, decoding)
is :class:`~fishocp.control.linear_qp.LinearQP`, a mixin of this class; this module is the controller
(OSQP workspace, step, polish, the QP as data for code generation).

The steering event-triggered MPC (:class:`~fishocp.control.mpc.EventTriggeredMPC`) is
a configuration of this class on the integrator-augmented model of Eq. 4.6.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.exporters import CExport
from fishocp.core.status import Status
from fishocp.core.validation import as_real_array, require_int, require_nonnegative, require_positive
from fishocp.methods.lti.model import DiscreteLTI, as_model, weight_matrix
from fishocp.methods.qp import OSQP_INFTY, QPSolver
from fishocp.methods.qp_polish import DELTAS, polish

from .linear_qp import LinearQP, box_bounds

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


class LinearMPC(LinearQP, CExport):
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
            K = np.atleast_2d(as_real_array("feedback", feedback))
            if K.shape != (nu, nx) or not np.all(np.isfinite(K)):
                raise ProblemError(f"`feedback` must be a finite {nu}x{nx} gain (got shape {K.shape})")
            if formulation != "condensed":
                raise ProblemError("`feedback` (deviations from u = -K x) needs `formulation = 'condensed'`")
            self.K = K
        self.P = self._terminal(P)
        self.u_box = box_bounds("u_bounds", u_bounds, nu)
        self.du_box = box_bounds("du_bounds", du_bounds, nu)
        self.x_box = box_bounds("x_bounds", x_bounds, nx)
        self.soft_weight = require_positive("soft_weight", soft_weight)
        self.soft_quadratic_weight = require_nonnegative(
            "soft_quadratic_weight", self.soft_weight if soft_quadratic_weight is None else soft_quadratic_weight)
        self.eps = require_positive("eps", eps)
        self.max_iter = require_int("max_iter", max_iter, minimum=1)
        self._build()
        try:
            self.qp = QPSolver(self._H, self._q0, self._Acon, self._l0, self._u0, eps_abs=eps, eps_rel=eps,
                               max_iter=max_iter)
        except ConfigError as exc:  # the data, not a setting: OSQP refuses what the weights made of the QP
            weights = np.abs(self._H.data[self._H.data != 0]) if sp.issparse(self._H) else np.abs(self._H[self._H != 0])
            span = f" (its Hessian's entries span {weights.min():.3g} to {weights.max():.3g})" if weights.size else ""
            raise ProblemError(f"the weights `Q`, `R`, `P` and `soft_weight` give a QP OSQP cannot set up{span}: "
                               f"{exc}") from exc
        self._q_dirty = False

    # ------------------------------------------------------------------ per step
    def _references(self, r: Any, u_ref: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
        N, nx, nu = self.N, self.nx, self.nu
        R_ = None
        if r is not None:
            ra = as_real_array("r", r)
            if ra.shape == (nx,):
                R_ = np.tile(ra, (N + 1, 1))
            elif ra.shape == (N + 1, nx):
                R_ = ra
            else:
                raise ProblemError(f"`r` must have shape ({nx},) or ({N + 1}, {nx}) (got {ra.shape})")
        U_ = None
        if u_ref is not None:
            ua = as_real_array("u_ref", u_ref)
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
        stays OSQP's count.  The generated C (:func:`fishocp.export_c`) polishes the same way
        (:mod:`fishocp.io.codegen.mpc_polish`).
        """
        t0 = time.perf_counter()
        x = as_real_array("x", x).ravel()  # a NaN or inf state is refused, not solved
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
                up = np.atleast_1d(as_real_array("u_prev", u_prev)).ravel()
                if up.shape != (self.nu,):
                    raise ProblemError(f"`u_prev` must have {self.nu} entries (got {up.shape})")
                shift = shift + self._F @ up
                lo, hi = self._l0, self._u0
        else:
            lo, hi = self._l0, self._u0
        q = self._linear_term(x, R_, U_)
        if q is None and self._q_dirty:          # back to no reference after one
            q = self._q_lin
        self._q_dirty = q is not None and q is not self._q_lin
        lo, hi = lo - shift, hi - shift
        # OSQP clamps bounds to +-OSQP_INFTY and keeps its old data when that breaks l <= u: a state whose
        # prediction leaves that range would be answered with the previous step's QP
        if not ((q is None or np.abs(q).max(initial=0.0) < OSQP_INFTY)
                and (np.maximum(lo, -OSQP_INFTY) <= np.minimum(hi, OSQP_INFTY)).all()):
            raise ProblemError(f"`x` = {x.tolist()!r} is too large for this MPC: the prediction of the state over the "
                               f"horizon or its cost leaves OSQP's range (+-{OSQP_INFTY:g})")
        if q is not None:
            self._q_now = q
            self.qp.update(q=q, l=lo, u=hi)
        else:
            self.qp.update_bounds(lo, hi)
        res = self.qp.solve()
        w, status, objective = res.x, res.status, res.objective
        # OSQP's tolerances are relative to the size of the QP's vectors: for a large state its "solved" first
        # input may leave the hard input box by far more than eps; polish that step too
        loose = status is Status.OPTIMAL and w is not None and self.u_box is not None and not _within(
            self._first_input(w, x), *self.u_box, 100.0 * self.eps)
        if (status in _POLISHED or loose) and w is not None and res.y is not None:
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
        if self.u_box is not None and not _within(inputs[0], *self.u_box, 100.0 * self.eps):
            # still outside the hard input box (the polish did not certify a point): never applied, and
            # the next solve starts cold
            self.qp.warm_start(x=np.zeros(self._H.shape[0]), y=np.zeros(self._Acon.shape[0]))
            return MPCStep(np.full(self.nu, np.nan), Status.SOLVER_ERROR, None, res.iterations,
                           time.perf_counter() - t0)
        cost = self._cost(x, w, objective, R_, U_)
        return MPCStep(inputs[0].copy(), status, LinearPlan(inputs, states, cost), res.iterations,
                       time.perf_counter() - t0)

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


def _within(u: np.ndarray, lb: np.ndarray, ub: np.ndarray, tol: float) -> bool:
    """``lb <= u <= ub`` to ``tol`` relative to ``1 + |bound|`` (an infinite bound always holds)."""
    with np.errstate(invalid="ignore"):
        return bool(np.all(u >= lb - tol * (1.0 + np.abs(lb))) and np.all(u <= ub + tol * (1.0 + np.abs(ub))))

