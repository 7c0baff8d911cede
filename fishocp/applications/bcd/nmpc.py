"""Nonlinear MPC tracking a planned depth trajectory on the BCD: a configuration of :class:`fishocp.NonlinearMPC`.

The NLP is built once with the initial state and the reference over the horizon
as parameters; every :meth:`DepthNMPC.step` updates them, warm-starts from the
shifted previous solution (primal and dual) and returns the first input.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fishocp.control.nonlinear_mpc import NonlinearMPC
from fishocp.core.errors import ProblemError
from fishocp.core.status import Status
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
    beyond it does not make the NLP infeasible; the depth stays ``>= 0``.

    This is :class:`~fishocp.control.nonlinear_mpc.NonlinearMPC` with ``Q = diag(1/s_z^2,
    w_v/(0.1 v_bound)^2, 0)``, ``R = w_u / u_bound^2``, ``R_rate = w_du / u_bound^2``, the soft
    box ``|zdot| <= v_bound`` (weight 1e3 on the slack in units of ``v_bound``) and scales
    ``(1 m, v_bound, u_bound dt N)``.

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
        inf = np.inf
        self.mpc = NonlinearMPC(
            model, dt, horizon,
            Q=np.diag([1.0 / depth_scale**2, velocity_weight / (0.1 * v_bound) ** 2, 0.0]),
            R=input_weight / u_bound**2, R_rate=rate_weight / u_bound**2,
            u_bounds=([-u_bound], [u_bound]), x_bounds=([0.0, -inf, -inf], [inf, inf, inf]),
            soft_x_bounds=([-inf, -v_bound, -inf], [inf, v_bound, inf]), soft_weight=1e3,
            x_scale=[1.0, v_bound, max(u_bound * dt * horizon, 1e-9)], u_scale=[u_bound], steps=steps,
            max_iter=max_iter)

    def reset(self) -> None:
        """Forget the warm start and the previously applied input."""
        self.mpc.reset()

    def step(self, x: np.ndarray, z_ref: np.ndarray, v_ref: np.ndarray, u_ref: np.ndarray, *, cold: bool = False) -> NMPCStep:
        """Solve for the current state ``x`` and references over the horizon (``N+1``, ``N+1``, ``N`` samples).

        ``cold=True`` solves from the reference-based initial point without warm start
        (for benchmarking the warm start).
        """
        N = self.horizon
        r = np.column_stack([z_ref, v_ref, np.zeros(N + 1)])
        res = self.mpc.step(x, r, np.asarray(u_ref, float).reshape(N, 1), cold=cold)
        u = float(res.u[0]) if res.status.has_solution else float("nan")
        return NMPCStep(u, res.status, res.iterations, res.time)
