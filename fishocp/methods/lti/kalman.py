"""The finite-horizon (time-varying) Kalman filter: gain schedule from a given initial covariance.

Discrete time, the one-step predictor of Eq. 4.2 with time-varying gain:

.. math:: L_k = A P_k C^T (C P_k C^T + V)^{-1},\\qquad
          P_{k+1} = A P_k A^T + G W G^T - L_k (C P_k C^T + V) L_k^T.

Continuous time, the Kalman-Bucy filter: :math:`L(t) = P(t) C^T V^{-1}` with the Riccati
differential equation :math:`\\dot P = A P + P A^T + G W G^T - P C^T V^{-1} C P`.  Both are the
filters that ``control.create_estimator_iosystem`` runs; here the schedule itself is computed,
so it can be stored, exported and checked against python-control's simulation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.serialize import jsonable

__all__ = ["KalmanSchedule", "kalman_schedule"]


@dataclass(frozen=True, kw_only=True, eq=False)
class KalmanSchedule:
    """A time-varying Kalman gain schedule and the data it was computed from.

    Attributes
    ----------
    times
        Schedule times, s: ``k dt`` for ``k = 0..N`` (discrete) or the grid of a continuous model.
    gains
        ``L`` at each time, shape (len(times), n, p).
    covariances
        ``P`` at each time, shape (len(times), n, n).
    G, W, V, P0
        Noise input matrix, process- and measurement-noise covariances, initial covariance.
    steady_covariance
        The stabilising algebraic Riccati solution the schedule tends to.
    """

    times: np.ndarray
    gains: np.ndarray
    covariances: np.ndarray
    G: np.ndarray
    W: np.ndarray
    V: np.ndarray
    P0: np.ndarray
    steady_covariance: np.ndarray

    @property
    def convergence(self) -> float:
        """``‖P(end) - P∞‖ / ‖P∞‖``: how far the schedule is from the steady state at its end."""
        return float(np.linalg.norm(self.covariances[-1] - self.steady_covariance)
                     / max(np.linalg.norm(self.steady_covariance), 1e-300))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: times, gains, covariances and the convergence at the end."""
        return jsonable({"times": self.times, "gains": self.gains, "covariances": self.covariances,
                         "P0": self.P0, "convergence": self.convergence})


def kalman_schedule(A: np.ndarray, G: np.ndarray, C: np.ndarray, W: np.ndarray, V: np.ndarray, P0: np.ndarray,
                    times: np.ndarray, continuous: bool, steady_covariance: np.ndarray) -> KalmanSchedule:
    """The gain schedule on ``times`` (uniform ``k dt`` for a discrete model).

    The continuous Riccati equation is integrated with ``scipy.integrate.solve_ivp`` (LSODA,
    ``rtol = 1e-10``, ``atol = 1e-12 max|P|``); the discrete one is iterated exactly.
    """
    n, p = A.shape[0], C.shape[0]
    GWG = G @ W @ G.T
    if continuous:
        from scipy.integrate import solve_ivp

        Vinv = np.linalg.inv(V)

        def rhs(_t: float, vec: np.ndarray) -> np.ndarray:
            P = vec.reshape(n, n)
            dP = A @ P + P @ A.T + GWG - P @ C.T @ Vinv @ C @ P
            return ((dP + dP.T) / 2).ravel()

        scale = max(float(np.abs(P0).max()), float(np.abs(steady_covariance).max()), 1e-300)
        sol = solve_ivp(rhs, (float(times[0]), float(times[-1])), P0.ravel(), t_eval=times, method="LSODA",
                        rtol=1e-10, atol=1e-12 * scale)
        if not sol.success:
            raise ArithmeticError(f"Riccati differential equation: {sol.message}")
        Ps = sol.y.T.reshape(len(times), n, n)
        Ls = np.einsum("kij,jl->kil", Ps @ C.T, Vinv)
    else:
        Ps = np.empty((len(times), n, n))
        Ls = np.empty((len(times), n, p))
        P = P0.copy()
        for k in range(len(times)):
            Ps[k] = P
            S = C @ P @ C.T + V
            Ls[k] = A @ P @ C.T @ np.linalg.inv(S)
            P = A @ P @ A.T + GWG - Ls[k] @ S @ Ls[k].T
            P = (P + P.T) / 2
    return KalmanSchedule(times=np.asarray(times, dtype=float), gains=Ls, covariances=Ps, G=G, W=W, V=V, P0=P0,
                          steady_covariance=steady_covariance)
