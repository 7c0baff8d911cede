"""Active-set polishing of an OSQP iterate that stopped short of its tolerance, with the certificate checked.

For ``min 1/2 w' P w + q' w  s.t.  l <= A w <= u`` an ADMM iterate ``(w, y)`` that has not met
OSQP's termination test usually has the right active set long before its residuals are small.
The rows the iterate holds at a bound (``z - l < -y`` at ``l``, ``u - z < y`` at ``u``, every
equality row) are taken as equalities and the reduced KKT system

.. math::

    \\begin{bmatrix} P & A_a^T \\\\ A_a & 0 \\end{bmatrix}
    \\begin{bmatrix} w \\\\ y_a \\end{bmatrix} = \\begin{bmatrix} -q \\\\ b_a \\end{bmatrix}

is solved (regularised by ``delta`` and refined against the unregularised matrix, as OSQP's own
``polishing`` does after a successful solve); then, one row a round, the row the solution
violates most joins the set or, with none violated, the row whose multiplier has the most wrong
sign leaves it, until neither happens (changes within ``eps_abs`` do not count).  The result is returned only when it carries the certificate OSQP's ``solved``
status claims: primal residual ``||A w - z||_inf``, dual residual ``||P w + q + A' y||_inf`` and
duality gap within ``eps_abs + eps_rel * (scale)`` with OSQP's scales, multipliers of the right
sign (``y <= 0`` at a lower bound, ``y >= 0`` at an upper one) and zero on the free rows
(complementarity by construction).

Why :class:`~fishocp.control.linear_mpc.LinearMPC` needs it: with an exact L1 penalty on
state-box slacks the multipliers of the slack rows are of the size of the penalty weight (the
row ``s >= 0`` of a slack at zero carries ``soft_weight`` minus the box row's multiplier), while
OSQP's primal test asks for residuals of ``eps_rel`` times the states' size on the same rows; its
ADMM then needs far more than its 4000 default iterations to settle those multipliers, though
the active set is long known (measured in ``docs/guide/mpc.md``).
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

__all__ = ["polish", "DELTAS", "REFINE", "ROUNDS"]

DELTAS = (1e-9, 1e-7)
"""Regularisations :meth:`fishocp.LinearMPC.step` tries in turn (the larger one: dependent active rows);
the generated C MPC (:mod:`fishocp.io.codegen.mpc_polish`) uses the same in float64."""
REFINE = 5
"""Iterative-refinement steps against the unregularised KKT matrix (default of :func:`polish`)."""
ROUNDS = 40
"""Active-set corrections at most, one row a round (default of :func:`polish`)."""


def polish(P: sp.spmatrix, q: np.ndarray, A: sp.spmatrix, l: np.ndarray, u: np.ndarray, w: np.ndarray,
           y: np.ndarray, *, eps_abs: float, eps_rel: float, delta: float = DELTAS[0],
           refine: int = REFINE, rounds: int = ROUNDS) -> tuple[np.ndarray, np.ndarray] | None:
    """The KKT point on the active set of ``(w, y)``, or ``None`` when it fails OSQP's certificate.

    Parameters
    ----------
    P
        Full (symmetric) Hessian, (n, n).
    q
        Linear term, (n,).
    A
        Constraint matrix, (m, n).
    l, u
        Bounds, (m,) (``-inf`` / ``inf`` where open; ``l == u`` on equality rows).
    w, y
        OSQP's last primal iterate and multipliers.
    eps_abs, eps_rel
        OSQP's tolerances; the certificate is OSQP's termination test with them.
    delta
        Regularisation of the reduced KKT matrix (refined away where the active rows are
        independent; where they are not, a larger one picks smaller multipliers among the many).
    refine
        Iterative-refinement steps against the unregularised matrix.
    rounds
        Active-set corrections at most, one row a round: the free row the solution violates most
        joins the set, or, with none violated, the row whose multiplier has the most wrong sign
        leaves it (changing every such row at once, a primal-dual active-set step, cycled in
        closed loops of the double integrator of ``docs/guide/mpc.md``).

    Returns
    -------
    tuple or None
        ``(w, y)`` polished, or ``None``.
    """
    import scipy.sparse.linalg as spla

    A = sp.csr_matrix(A)
    z = np.clip(A @ w, l, u)
    eq = l == u
    low = eq | (z - l < -y)
    up = ~low & (u - z < y)
    for _ in range(rounds):
        sol = _solve_reduced(spla, P, A, q, l, u, low, up, delta, refine)
        if sol is None:
            return None
        wp, yp = sol
        Aw = A @ wp
        free = ~low & ~up
        below = np.where(free, l - Aw, 0.0)           # violations of the free rows
        above = np.where(free, Aw - u, 0.0)
        pull = np.where(low & ~eq, yp, 0.0) + np.where(up, -yp, 0.0)   # wrong-sign multipliers
        below[below <= eps_abs] = 0.0                 # within the tolerance the final test allows
        above[above <= eps_abs] = 0.0
        pull[pull <= eps_abs] = 0.0
        if max(below.max(initial=0.0), above.max(initial=0.0), pull.max(initial=0.0)) <= 0.0:
            break
        if max(below.max(initial=0.0), above.max(initial=0.0)) > 0.0:   # one row a round
            if below.max(initial=0.0) >= above.max(initial=0.0):
                low[int(np.argmax(below))] = True
            else:
                up[int(np.argmax(above))] = True
        else:
            i = int(np.argmax(pull))
            low[i] = up[i] = False
    if np.any(yp[low & ~eq] > eps_abs) or np.any(yp[up] < -eps_abs):
        return None                           # a row still pulled off its bound
    zp = np.clip(Aw, l, u)
    Pw, Aty = P @ wp, A.T @ yp
    prim = np.max(np.abs(Aw - zp), initial=0.0)
    dual = np.max(np.abs(Pw + q + Aty), initial=0.0)
    tol_prim = eps_abs + eps_rel * max(np.max(np.abs(Aw), initial=0.0), np.max(np.abs(zp), initial=0.0))
    tol_dual = eps_abs + eps_rel * max(np.max(np.abs(Pw), initial=0.0), np.max(np.abs(Aty), initial=0.0),
                                       np.max(np.abs(q), initial=0.0))
    # OSQP's duality gap w'Pw + q'w + (support function of [l, u] at y): y is zero off the active
    # rows, and on them the support function is y times the bound the row is held at
    support = float(yp @ np.where(low, l, np.where(up, u, 0.0)))
    wPw, qw = float(wp @ Pw), float(q @ wp)
    tol_gap = eps_abs + eps_rel * max(abs(wPw), abs(qw), abs(support))
    if prim > tol_prim or dual > tol_dual or abs(wPw + qw + support) > tol_gap:
        return None
    return wp, yp


def _solve_reduced(spla: Any, P: sp.spmatrix, A: sp.csr_matrix, q: np.ndarray, l: np.ndarray, u: np.ndarray,
                   low: np.ndarray, up: np.ndarray, delta: float, refine: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Solve the KKT system with the rows ``low`` at ``l`` and ``up`` at ``u`` as equalities."""
    n = P.shape[0]
    act = np.flatnonzero(low | up)
    b = np.where(low, l, u)[act]
    Aa = A[act]
    K = sp.bmat([[P, Aa.T], [Aa, None]], format="csc")
    reg = sp.diags(np.concatenate([np.full(n, delta), np.full(act.size, -delta)]), format="csc")
    rhs = np.concatenate([-q, b])
    try:
        lu = spla.splu(sp.csc_matrix(K + reg))
    except RuntimeError:                      # singular even with the regularisation
        return None
    sol = lu.solve(rhs)
    for _ in range(refine):
        sol = sol + lu.solve(rhs - K @ sol)
    if not np.all(np.isfinite(sol)):
        return None
    y = np.zeros(A.shape[0])
    y[act] = sol[n:]
    return sol[:n], y
