"""The event-trigger threshold bound ε of Eq. 4.11-4.13, and a search for the P that maximises it.

With the held-state error ``e = x'(k⁻) - x'(k)``, the loop is ``x'(k+1) = Λ x' + M e`` with
``M = B'K'`` (Eq. 4.10), and for ``V = x'ᵀ P x'`` (Eq. 4.11)

.. math:: δ_V = -x'ᵀQx' + 2 x'ᵀΛᵀPM e + eᵀMᵀPM e,\\qquad Q = P - ΛᵀPΛ.

Under the trigger rule ``‖e‖ ≤ σ‖x'‖`` (Eq. 4.12), Eq. 4.13 bounds
``δ_V ≤ -{λ_min(Q) - 2σ‖ΛᵀPM‖ - σ²‖MᵀPM‖} ‖x'‖²``; the braces are positive for
``0 < σ < ε`` with ε the positive root of the quadratic.  ε does not change when P is scaled,
so maximising it over P is a quasi-convex problem: for a fixed σ, whether some P reaches it is
a linear matrix inequality (normalise ``Q ⪰ I``, then require ``2σ‖ΛᵀPM‖ + σ²‖MᵀPM‖ ≤ 1``),
and bisection on σ finds the best P.  That search needs cvxpy (extra ``fishocp[sdp]``).

Any P with ``P - ΛᵀPΛ ⪰ I`` dominates the Lyapunov solution for ``Q = I`` in the Loewner order,
so that solution already minimises the quadratic term ``‖MᵀPM‖``; the search can only gain by
lowering the cross term, and for loops where the quadratic term dominates (the PETC gains of
Eq. 4.20) it returns the ``Q = I`` matrix itself.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["TriggerBound", "trigger_bound", "lyapunov_difference", "SDPResult", "maximise_trigger_bound"]


@dataclass(frozen=True, kw_only=True)
class TriggerBound:
    """The terms of Eq. 4.13 for one P.

    Attributes
    ----------
    lambda_min_Q
        Smallest eigenvalue of ``Q = P - ΛᵀPΛ``.
    cross_norm
        ``‖ΛᵀP B'K'‖`` (spectral norm).
    quadratic_norm
        ``‖K'ᵀB'ᵀP B'K'‖`` (spectral norm).
    sigma
        ε: the positive root of ``λ_min(Q) - 2σ·cross_norm - σ²·quadratic_norm``
        (``inf`` when ``B'K' = 0``; 0 when ``λ_min(Q) ≤ 0``).
    """

    lambda_min_Q: float
    cross_norm: float
    quadratic_norm: float
    sigma: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary (``sigma`` under the key ``sigma_bound``)."""
        from fishocp.core.serialize import jsonable

        return jsonable({"lambda_min_Q": self.lambda_min_Q, "cross_norm": self.cross_norm,
                         "quadratic_norm": self.quadratic_norm, "sigma_bound": self.sigma})


def _root(c: float, b: float, a: float) -> float:
    """Positive root of ``c - 2bσ - aσ²`` (c > 0, a, b ≥ 0), written to avoid cancellation."""
    if c <= 0:
        return 0.0
    if a == 0 and b == 0:
        return math.inf
    return c / (b + math.sqrt(b * b + a * c))


def trigger_bound(Lam: np.ndarray, M: np.ndarray, P: np.ndarray) -> TriggerBound:
    """ε of Eq. 4.13 for the loop ``x'(k+1) = Λx' + Me`` and the Lyapunov matrix P.

    Parameters
    ----------
    Lam
        Closed-loop matrix Λ = A' + B'K'.
    M
        ``B'K'``.
    P
        Symmetric positive definite matrix.
    """
    Q = P - Lam.T @ P @ Lam
    c = float(np.linalg.eigvalsh((Q + Q.T) / 2).min())
    b = float(np.linalg.norm(Lam.T @ P @ M, 2))
    a = float(np.linalg.norm(M.T @ P @ M, 2))
    return TriggerBound(lambda_min_Q=c, cross_norm=b, quadratic_norm=a, sigma=_root(c, b, a))


def lyapunov_difference(Lam: np.ndarray, M: np.ndarray, P: np.ndarray, x: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``δ_V = V(Λx + Me) - V(x)`` for states ``x`` and errors ``e`` of shape (N, n) (Eq. 4.10-4.11)."""
    nxt = x @ Lam.T + e @ M.T
    return np.einsum("ij,jk,ik->i", nxt, P, nxt) - np.einsum("ij,jk,ik->i", x, P, x)


@dataclass(frozen=True, kw_only=True)
class SDPResult:
    """Outcome of :func:`maximise_trigger_bound`.

    Attributes
    ----------
    P
        The best P found (scaled so that ``Q ⪰ I``), or None when no SDP succeeded.
    bound
        Eq. 4.13 evaluated for that P by :func:`trigger_bound` (not the solver's value).
    solves
        Number of SDPs solved.
    status
        ``"optimal"`` when the bisection closed to the tolerance, ``"inaccurate"`` when it
        stopped at the iteration limit, otherwise the solver's last status.
    message
        What happened, in words.
    """

    P: np.ndarray | None
    bound: TriggerBound | None
    solves: int
    status: str
    message: str


def maximise_trigger_bound(Lam: np.ndarray, M: np.ndarray, start: float, *, solver: str = "CLARABEL",
                           rtol: float = 1e-4, max_solves: int = 60) -> SDPResult:
    """Search P ≻ 0 maximising ε of Eq. 4.13, by bisection on σ over LMI feasibility problems.

    For fixed σ: minimise ``2σ t_b + σ² t_a`` over P, ``t_a``, ``t_b`` subject to
    ``P - ΛᵀPΛ ⪰ I``, ``MᵀPM ⪯ t_a I`` and ``[[t_b I, ΛᵀPM], [MᵀPΛ, t_b I]] ⪰ 0``
    (``‖ΛᵀPM‖ ≤ t_b``); σ is reachable iff the optimum is ≤ 1.  Each P the solver returns is
    re-evaluated with :func:`trigger_bound`, so the reported ε never relies on solver accuracy.

    Parameters
    ----------
    Lam, M
        Loop matrices (Λ Schur stable).
    start
        A σ known to be reachable (ε of the Lyapunov P with Q = I), the lower end of the bisection.
    solver
        cvxpy solver name (an open SDP solver: ``"CLARABEL"`` or ``"SCS"``).
    rtol
        Relative width of the final bisection bracket.
    max_solves
        Largest number of SDPs.
    """
    import cvxpy as cp

    n = Lam.shape[0]
    r = M.shape[1]
    P = cp.Variable((n, n), symmetric=True)
    ta = cp.Variable(nonneg=True)
    tb = cp.Variable(nonneg=True)
    s1 = cp.Parameter(nonneg=True)
    s2 = cp.Parameter(nonneg=True)
    cross = Lam.T @ P @ M
    block = cp.bmat([[tb * np.eye(n), cross], [cross.T, tb * np.eye(r)]])
    quad = M.T @ P @ M
    constraints = [P - Lam.T @ P @ Lam >> np.eye(n),
                   ta * np.eye(r) - (quad + quad.T) / 2 >> 0,
                   (block + block.T) / 2 >> 0]
    problem = cp.Problem(cp.Minimize(2 * s1 * tb + s2 * ta), constraints)

    best_P: np.ndarray | None = None
    best: TriggerBound | None = None
    lo = max(start, 0.0)
    hi = None
    solves = 0
    last_status = ""

    def attempt(sigma: float) -> bool:
        nonlocal best_P, best, solves, last_status
        s1.value, s2.value = sigma, sigma * sigma
        solves += 1
        try:
            with warnings.catch_warnings():  # inaccuracy is judged below, from P itself
                warnings.simplefilter("ignore", UserWarning)
                problem.solve(solver=solver)
        except cp.error.SolverError as exc:
            last_status = f"solver_error: {exc}"
            return False
        last_status = str(problem.status)
        if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or P.value is None:
            return False
        cand = (P.value + P.value.T) / 2
        if np.linalg.eigvalsh(cand).min() <= 0:
            return False
        bound = trigger_bound(Lam, M, cand)
        if best is None or bound.sigma > best.sigma:
            best_P, best = cand, bound
        return problem.value <= 1.0 + 1e-7

    sigma = max(2 * lo, 1e-6)
    while hi is None and solves < max_solves:
        if attempt(sigma):
            lo = max(sigma, best.sigma if best else sigma)
            sigma = 2 * lo
        else:
            hi = sigma
    while hi is not None and hi - lo > rtol * max(lo, 1e-12) and solves < max_solves:
        mid = 0.5 * (lo + hi)
        if attempt(mid):
            lo = max(mid, best.sigma if best else mid)
            hi = max(hi, lo)
        else:
            hi = mid
    if best is None:
        return SDPResult(P=None, bound=None, solves=solves, status=last_status or "solver_error",
                         message=f"no SDP succeeded ({last_status})")
    closed = hi is not None and hi - lo <= rtol * max(lo, 1e-12)
    return SDPResult(P=best_P, bound=best, solves=solves, status="optimal" if closed else "inaccurate",
                     message=(f"bisection on σ with {solver}: ε in [{lo:.6g}, {hi if hi is not None else math.inf:.6g}] "
                              f"after {solves} SDPs"))
