"""Dropout-aware event-triggered MPC for heading control (extends Sec. 4.2 with Eq. 4.6): the problem.

The remote side solves, at every controller sample, a linear MPC on the
integrator-augmented steering model ``A' = [[A, 0], [C, 1]], B' = [B; 0]`` (Eq. 4.6,
``x' = [x; q]``) from the PETC's own observer state ``x_0' = [x_bar; q_3]``
(Eq. 4.14, 4.17), with the servo bound and an optional rate bound:

.. math::

    \\min_{u_0..u_{N-1}} J \\quad x_{k+1}' = A' x_k' + B' u_k,\\ |u_k| \\le \\delta_{max},\\
    |u_k - u_{k-1}| \\le \\Delta_{max}.

Two costs (:class:`MPCCost`):

* ``"petc"`` (default), the closed-loop paradigm around the PETC law Eq. 4.18:
  ``J = sum_k rho c_k^2`` with ``c_k = u_k + K_a x_k'``, ``K_a = [K, -H]`` (Eq. 4.20).
  Without active bounds ``c = 0`` and the first input is ``u = -K x_bar + H q_3``,
  exactly the PETC's; with the bound active the plan is the feasible input
  sequence closest to the PETC's.  The integral action is therefore the PETC's
  integrator, with the PETC's gain, and inherits its robustness to the plant/model
  mismatch (see :class:`EventTriggeredMPC`, Notes).
* ``"lqr"``: ``J = sum_k (x_k'^T Q x_k' + R u_k^2) + x_N'^T P x_N'`` with ``P`` the
  discrete Riccati solution, so that without active bounds the first input is the
  infinite-horizon LQR ``u = -K_lqr x'``.  It oscillates on the Fish2D plant.

The ``"petc"`` QP is condensed in the deviations ``c`` (Hessian ``2 rho I``, ``N``
servo-bound rows and optionally ``N`` rate rows); the ``"lqr"`` QP is sparse (states
and inputs are variables, dynamics are equality rows).  Either is set up once in
OSQP by :class:`~fishocp.control.mpc.controller.MPCController`, whose ``step`` only
updates the bounds that depend on ``x_0'`` and ``u_{-1}`` and warm-starts.

On a trigger the remote side sends the whole plan; the robot plays it (shifting)
while no packet arrives and falls back to the PETC predictor law Eq. 4.18 when the
buffer runs out (:class:`~fishocp.control.mpc.loop.EventTriggeredMPCLoop`).

The model is any discrete single-input, single-output LTI (``model``, default the
steering model Eq. 4.1); ``n`` below is its state count, ``x'`` has ``n + 1`` entries.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from fishocp.control.petc import PETCGains, siso_matrices
from fishocp.control.triggers import CostRiseTrigger, InputGapTrigger, PeriodicTrigger, StateErrorTrigger
from fishocp.core.errors import ProblemError
from fishocp.core.exporters import CExport
from fishocp.core.validation import require_int, require_nonnegative, require_positive
from fishocp.methods.lti.model import DiscreteLTI, as_model, seed_steering_model

if TYPE_CHECKING:
    from .controller import MPCController

__all__ = ["EventTriggeredMPC", "MPCCost", "augmented_model", "petc_gain"]


class MPCCost(enum.StrEnum):
    """Which cost the MPC minimises."""

    PETC = "petc"
    """Closed-loop paradigm around Eq. 4.18: ``sum_k rho (u_k - u_PETC(x_k'))^2`` (default)."""
    LQR = "lqr"
    """Standard tracking cost with the Riccati terminal cost (first input = LQR when unconstrained)."""


def petc_gain(gains: PETCGains) -> np.ndarray:
    """The PETC law Eq. 4.18 as a gain on ``x' = [x; q]``: ``u = -K_a x'`` with ``K_a = [K, -H]`` (n + 1,)."""
    return np.r_[np.asarray(gains.K, float), -float(gains.H)]


def augmented_model(model: DiscreteLTI | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(A', B')`` of Eq. 4.6, ``A' = [[A, 0], [C, 1]]``, ``B' = [B; 0]``, of a SISO model (default Eq. 4.1)."""
    A, b, c = siso_matrices(model or seed_steering_model())
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, 1))], [c[None, :], np.eye(1)]])
    Ba = np.vstack([b[:, None], np.zeros((1, 1))])
    return Aa, Ba


@dataclass(frozen=True)
class EventTriggeredMPC(CExport):
    """The MPC of this module: what is wanted (weights, horizon, bounds, trigger).

    Parameters
    ----------
    horizon
        Prediction horizon ``N`` in samples (>= 1).
    output_weight
        Weight on ``y^2 = (C x)^2`` (rad^-2); ``"lqr"`` cost only.
    state_weight
        Small weight on ``||x||^2`` keeping ``Q`` positive definite; ``"lqr"`` cost only.
    integral_weight
        Weight on ``q^2``; ``"lqr"`` cost only.
    input_weight
        ``R`` on ``u^2`` (``"lqr"``) or ``rho`` on the deviation ``c^2`` (``"petc"``, where it
        only scales the cost: the plan does not depend on it, the cost-rise trigger's
        ``floor`` does), rad^-2, > 0.
    bias_max
        ``|u| <= bias_max`` rad (the servo limit, Sec. 2.5: 0.5 rad), > 0.
    rate_max
        ``|u_k - u_{k-1}| <= rate_max`` rad per sample, or ``None``.
    trigger
        A trigger object with ``should_update`` (default the state-error rule, sigma 0.2).
    eps
        OSQP absolute and relative tolerance.
    cost
        :class:`MPCCost`.  ``"petc"`` (default) minimises ``sum_k input_weight * c_k^2`` with
        ``c_k = u_k + K_a x_k'`` the deviation from the PETC law Eq. 4.18 (``K_a`` of
        :func:`petc_gain`): without active bounds the first input *is* Eq. 4.18 on the
        observed state, and with the servo bound active the plan is the feasible input
        sequence closest to it (the "closed-loop paradigm" / efficient MPC of Kouvaritakis,
        Rossiter & Schuurmans, IEEE TAC 45(8), 2000).  ``"lqr"`` is the textbook tracking
        cost with ``output_weight``, ``state_weight``, ``integral_weight`` and the Riccati
        terminal cost; on the Fish2D plant it oscillates (see Notes).
    gains
        PETC gains whose ``K, H`` define the ``"petc"`` cost (default Eq. 4.20).
    model
        The discrete single-input, single-output model predicted over the horizon
        (default: the steering model Eq. 4.1).

    Notes
    -----
    Why not the LQR cost: the identified model Eq. 4.1 under-predicts the Fish2D plant's
    turn at small biases by about a factor 2 (a 3-s bias pulse of -0.2 rad turns the
    plant 1.66 rad in 22 s, the model 0.84 rad; at -0.5 rad the ratio is 1.2) and has a
    slightly unstable heading mode (eigenvalue 1.012).  The LQR designed on it (for every
    ``input_weight`` in 0.3..1000 and ``integral_weight`` in 1e-4..0.1) is a low-gain loop
    whose complex closed-loop pair (|0.91|) has too little margin against that gain error:
    with a perfect channel and a periodic trigger the pi/4 step overshoots to 1.3-1.75 rad
    and keeps oscillating with a period of about 14 s.  The PETC gain Eq. 4.20 was tuned on
    the plant (Sec. 4.2.3) and tolerates it; the ``"petc"`` cost inherits that robustness,
    uses the same observer/integrator (Eq. 4.14, 4.17) and only adds constraint handling.
    """

    horizon: int = 20
    output_weight: float = 1.0
    state_weight: float = 1e-3
    integral_weight: float = 1e-3
    input_weight: float = 30.0
    bias_max: float = 0.5
    rate_max: float | None = None
    trigger: StateErrorTrigger | CostRiseTrigger | PeriodicTrigger | InputGapTrigger = field(default_factory=lambda: StateErrorTrigger(0.2))
    eps: float = 1e-4
    cost: MPCCost = MPCCost.PETC
    gains: PETCGains = field(default_factory=PETCGains.seed)
    model: DiscreteLTI = field(default_factory=seed_steering_model)

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "cost", MPCCost(self.cost))
        except ValueError as exc:
            raise ProblemError(f"`cost` must be one of {[c.value for c in MPCCost]} (got {self.cost!r})") from exc
        if not isinstance(self.gains, PETCGains):
            raise ProblemError(f"`gains` must be PETCGains (got {self.gains!r})")
        object.__setattr__(self, "model", as_model(self.model))
        siso_matrices(self.model)
        self.gains.check_model(self.model)
        require_int("horizon", self.horizon, minimum=1)
        for name in ("output_weight", "state_weight", "integral_weight"):
            require_nonnegative(name, getattr(self, name))
        for name in ("input_weight", "bias_max", "eps"):
            require_positive(name, getattr(self, name))
        if self.rate_max is not None:
            require_positive("rate_max", self.rate_max)
        if self.state_weight == 0 and self.output_weight == 0:
            raise ProblemError("`state_weight` and `output_weight` cannot both be 0 (Q would not detect the state)")
        if not hasattr(self.trigger, "should_update"):
            raise ProblemError(f"`trigger` must have a should_update method (got {self.trigger!r})")

    @property
    def Q(self) -> np.ndarray:
        """Stage weight on ``x' = [x; q]``."""
        _, _, c = siso_matrices(self.model)
        n = c.size
        Q = np.zeros((n + 1, n + 1))
        Q[:n, :n] = self.output_weight * np.outer(c, c) + self.state_weight * np.eye(n)
        Q[n, n] = self.integral_weight + self.state_weight
        return Q

    def lqr(self) -> tuple[np.ndarray, np.ndarray]:
        """``(K_lqr, P)``: infinite-horizon LQR gain (``u = -K x'``) and Riccati solution (terminal cost)."""
        import scipy.linalg

        Aa, Ba = augmented_model(self.model)
        R = np.array([[self.input_weight]])
        P = scipy.linalg.solve_discrete_are(Aa, Ba, self.Q, R)
        K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
        return K, P

    def qp_matrices(self) -> dict[str, sp.csc_matrix | np.ndarray]:
        """The QP ``min 1/2 w'Pw  s.t.  l - E x_0' - F u_{-1} <= A w <= u - E x_0' - F u_{-1}``.

        ``"lqr"``: sparse, ``w = [u_0..u_{N-1}, x_1'..x_N']`` with the dynamics as equality rows.
        ``"petc"``: condensed in the deviations, ``w = c = [c_0..c_{N-1}]``: with the PETC
        closed loop ``A_K = A' - B' K_a`` the plan is ``x_k' = A_K^k x_0' + sum_j A_K^{k-1-j} B' c_j``
        and ``u_k = -K_a x_k' + c_k = (T c + S x_0')_k``; the Hessian is ``2 rho I`` and the
        constraint rows are ``T`` (servo bound) and ``D T`` (rate bound), dense lower
        triangular, ``N x N`` each.  ``T, S`` and ``Phi, Gamma`` (``X = Phi x_0' + Gamma c``,
        ``X`` the stacked ``x_0'..x_N'``) decode a solution.

        Returns
        -------
        dict
            ``P`` (upper triangle, CSC), ``P_full``, ``A`` (CSC), ``l``, ``u`` (at ``x_0' = 0``,
            ``u_{-1} = 0``), ``E`` (rows x (n+1)), ``F`` (rows,), and for ``"petc"`` ``T``, ``S``,
            ``Phi``, ``Gamma``.
        """
        N, nx = self.horizon, self.model.n + 1
        Aa, Ba = augmented_model(self.model)
        bmax = self.bias_max * np.ones(N)
        if self.cost is MPCCost.PETC:
            Ka = petc_gain(self.gains)
            AK = Aa - np.outer(Ba[:, 0], Ka)
            Phi = np.zeros(((N + 1) * nx, nx))
            Gamma = np.zeros(((N + 1) * nx, N))
            Phi[:nx] = np.eye(nx)
            for k in range(N):
                Phi[(k + 1) * nx:(k + 2) * nx] = AK @ Phi[k * nx:(k + 1) * nx]
                Gamma[(k + 1) * nx:(k + 2) * nx] = AK @ Gamma[k * nx:(k + 1) * nx]
                Gamma[(k + 1) * nx:(k + 2) * nx, k] = Ba[:, 0]
            Kblk = np.kron(np.eye(N), Ka[None, :])                     # (N, N*nx) picks K_a x_k'
            T = np.eye(N) - Kblk @ Gamma[:N * nx]
            S = -Kblk @ Phi[:N * nx]
            H = sp.eye(N, format="csc") * (2.0 * self.input_weight)
            rows, E, F = [T], [S], [np.zeros(N)]
            lo, hi = [-bmax], [bmax]
            if self.rate_max is not None:
                D = np.eye(N) - np.eye(N, k=-1)
                f = np.zeros(N)
                f[0] = -1.0
                rows.append(D @ T)
                E.append(D @ S)
                F.append(f)
                lo.append(-self.rate_max * np.ones(N))
                hi.append(self.rate_max * np.ones(N))
            A = sp.csc_matrix(np.vstack(rows))
            return {"P": sp.triu(H, format="csc"), "P_full": H, "A": A, "l": np.concatenate(lo),
                    "u": np.concatenate(hi), "E": np.vstack(E), "F": np.concatenate(F), "T": T, "S": S,
                    "Phi": Phi, "Gamma": Gamma}
        _, P_T = self.lqr()
        H = sp.block_diag([sp.eye(N) * self.input_weight] + [sp.csc_matrix(self.Q)] * (N - 1)
                          + [sp.csc_matrix(P_T)], format="csc") * 2.0
        Bu = sp.kron(sp.eye(N), -Ba)
        Ax = sp.eye(N * nx) - sp.kron(sp.eye(N, k=-1), Aa)
        Aeq = sp.hstack([Bu, Ax])
        Abox = sp.hstack([sp.eye(N), sp.csc_matrix((N, N * nx))])
        rows, lo, hi = [Aeq, Abox], [np.zeros(N * nx), -bmax], [np.zeros(N * nx), bmax]
        E = [np.vstack([-Aa, np.zeros(((N - 1) * nx, nx))]), np.zeros((N, nx))]
        F = [np.zeros(N * nx), np.zeros(N)]
        if self.rate_max is not None:
            D = sp.eye(N) - sp.eye(N, k=-1)
            rows.append(sp.hstack([D, sp.csc_matrix((N, N * nx))]))
            f = np.zeros(N)
            f[0] = -1.0
            E.append(np.zeros((N, nx)))
            F.append(f)
            lo.append(-self.rate_max * np.ones(N))
            hi.append(self.rate_max * np.ones(N))
        return {"P": sp.triu(H, format="csc"), "P_full": H.tocsc(), "A": sp.vstack(rows, format="csc"),
                "l": np.concatenate(lo), "u": np.concatenate(hi), "E": np.vstack(E), "F": np.concatenate(F)}

    def decode(self, m: dict, x0: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(inputs (N,), states (N+1, n+1))`` of a QP solution ``w`` at ``x_0'``."""
        N, nx, x0 = self.horizon, self.model.n + 1, np.asarray(x0, float)
        if self.cost is MPCCost.PETC:
            return m["T"] @ w + m["S"] @ x0, (m["Phi"] @ x0 + m["Gamma"] @ w).reshape(N + 1, nx)
        return np.asarray(w[:N]), np.vstack([x0, np.asarray(w[N:]).reshape(N, nx)])

    def qp(self, x0: np.ndarray, u_prev: float = 0.0) -> object:
        """The QP at ``x_0'``, ``u_{-1}`` as a :class:`qpsolvers.Problem` (reference path, tests)."""
        import qpsolvers

        m = self.qp_matrices()
        l, u = self._bounds(m, np.asarray(x0, float), u_prev)
        A = m["A"].tocsr()
        eq = np.isclose(l, u)
        G = sp.vstack([A[~eq], -A[~eq]], format="csc")
        h = np.concatenate([u[~eq], -l[~eq]])
        Aeq, beq = (A[eq].tocsc(), l[eq]) if eq.any() else (None, None)
        return qpsolvers.Problem(m["P_full"], np.zeros(A.shape[1]), G, h, Aeq, beq)

    @staticmethod
    def _bounds(m: dict, x0: np.ndarray, u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        shift = m["E"] @ x0 + m["F"] * u_prev
        return m["l"] - shift, m["u"] - shift

    def compile(self, solver: str = "osqp") -> MPCController:
        """Build the QP once; ``solver`` is ``"osqp"`` (in-place updates, warm start) or ``"qpsolvers"``."""
        from .controller import MPCController

        return MPCController(self, solver)
