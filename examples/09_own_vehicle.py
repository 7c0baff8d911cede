"""Your own vehicle: a planar AUV with quadratic drag, not from the dissertation, through fishocp's generic tools
==============================================================================================================

The vehicle: position ``(x, y)`` m, heading ``psi`` rad, surge speed ``v`` m/s; inputs thrust
``T`` N (``|T| <= 20``) and yaw rate ``r`` rad/s (``|r| <= 0.8``)::

    x' = v cos(psi),  y' = v sin(psi),  psi' = r,  m v' = T - d v |v|     (m = 10 kg, d = 5 kg/m)

1. **Minimum time** from rest at the origin to rest at (6, 2) m (heading free) around a
   round obstacle (a nonlinear path constraint), by ``fishocp.OCP``;
2. **tracking** a circle of radius 2 m at 0.8 m/s (``Q``/``R`` reference tracking with an
   input-rate penalty) over a fixed horizon;
3. **closed loop**: ``fishocp.NonlinearMPC`` follows the minimum-time path on the nonlinear
   vehicle; ``fishocp.LinearMPC`` on the model linearised in straight cruise at 1 m/s
   (discretised with python-control) brings a 1 m lateral offset back onto a straight line.

PNGs go to ``examples/out/``.  Run: ``python examples/09_own_vehicle.py``
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import casadi as ca  # noqa: E402
import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import fishocp  # noqa: E402
from fishocp.models import Model, rk4_step  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
MASS, DRAG, THRUST, YAW_RATE = 10.0, 5.0, 20.0, 0.8
OBSTACLE, RADIUS = (3.0, 1.0), 1.0


class AUV(Model):
    """The planar AUV above, as a fishocp Model (one CasADi Function)."""

    state_names = ("x", "y", "psi", "v")
    state_units = ("m", "m", "rad", "m/s")
    input_names = ("thrust", "yaw_rate")
    input_units = ("N", "rad/s")

    def _rhs(self, s, u):
        return ca.vertcat(s[3] * ca.cos(s[2]), s[3] * ca.sin(s[2]), u[1],
                          (u[0] - DRAG * s[3] * ca.sqrt(s[3] ** 2 + 1e-6)) / MASS)


def obstacle(s, u):
    """``RADIUS^2 - |p - c|^2 <= 0``: stay outside the round obstacle."""
    return RADIUS**2 - (s[0] - OBSTACLE[0]) ** 2 - (s[1] - OBSTACLE[1]) ** 2


def min_time(auv: AUV) -> fishocp.TrajectorySolution:
    problem = fishocp.OCP(
        dynamics=auv, x0=[0, 0, 0, 0], xf=[6, 2, None, 0],
        u_bounds=([-THRUST, -YAW_RATE], [THRUST, YAW_RATE]), path=obstacle, objective="min_time",
        time_guess=6.0, intervals=60, method="collocation", degree=3,
        guess=lambda t: (np.column_stack([t, t / 3, np.zeros_like(t), np.ones_like(t)]), np.zeros((len(t), 2))))
    return problem.solve("ipopt").raise_for_status()


def circle_tracking(auv: AUV) -> fishocp.TrajectorySolution:
    w, R = 0.8 / 2.0, 2.0

    def reference(t):  # a circle centred at (0, 2), started at the origin heading +x
        return [R * ca.sin(w * t), R - R * ca.cos(w * t), w * t, 0.8]

    problem = fishocp.OCP(
        dynamics=auv, x0=[0, 0, 0, 0.8], u_bounds=([-THRUST, -YAW_RATE], [THRUST, YAW_RATE]),
        Q=np.diag([10.0, 10.0, 1.0, 1.0]), R=np.diag([1e-3, 1e-2]), reference=reference, input_rate_weight=1e-2,
        final_time=2 * np.pi / w, intervals=80)
    return problem.solve("ipopt").raise_for_status()


def nmpc_follow(auv: AUV, plan: fishocp.TrajectorySolution) -> tuple[np.ndarray, np.ndarray]:
    """NonlinearMPC tracking the minimum-time plan (state and input references from it), on the plant."""
    dt, N = 0.1, 15
    mpc = fishocp.NonlinearMPC(auv, dt, N, Q=np.diag([20.0, 20.0, 1.0, 1.0]), R=np.diag([1e-3, 1e-2]),
                               u_bounds=([-THRUST, -YAW_RATE], [THRUST, YAW_RATE]))
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    plant = ca.Function("plant", [x, u], [rk4_step(auv.f, x, u, dt, 10)])
    steps = int(np.ceil(plan.final_time / dt)) + 20
    t = np.arange(steps + N + 1) * dt
    ref = plan.sample(np.minimum(t, plan.final_time))
    xs, state = [np.array([0.0, 0.0, 0.0, 0.0])], np.array([0.0, 0.0, 0.0, 0.0])
    for k in range(steps):
        step = mpc.step(state, ref.states[k:k + N + 1], ref.inputs[k:k + N])
        state = np.asarray(plant(state, step.u), float).ravel()
        xs.append(state)
    return t[: steps + 1], np.asarray(xs)


def linear_line_keeping(auv: AUV) -> tuple[np.ndarray, np.ndarray]:
    """LinearMPC on (y, psi, v - 1) linearised in straight cruise at 1 m/s, in closed loop on the plant."""
    dt, v0 = 0.1, 1.0
    T0 = DRAG * v0**2
    lin = auv.linearize([0, 0, 0, v0], [T0, 0])
    keep = [1, 2, 3]                                            # y, psi, v (x is the along-track position)
    sys = control.c2d(control.ss(lin.A[np.ix_(keep, keep)], lin.B[keep], np.eye(3), np.zeros((3, 2))), dt)
    mpc = fishocp.LinearMPC(sys, horizon=30, Q=np.diag([4.0, 1.0, 1.0]), R=np.diag([1e-3, 1.0]),
                            u_bounds=([-THRUST - T0, -YAW_RATE], [THRUST - T0, YAW_RATE]), du_bounds=(
                                [-5.0, -0.2], [5.0, 0.2]))
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    plant = ca.Function("plant", [x, u], [rk4_step(auv.f, x, u, dt, 10)])
    state, u_prev = np.array([0.0, 1.0, 0.0, v0]), np.zeros(2)
    xs = [state]
    for _ in range(150):
        dev = np.array([state[1], state[2], state[3] - v0])
        step = mpc.step(dev, u_prev=u_prev)
        u_prev = step.u
        state = np.asarray(plant(state, step.u + np.array([T0, 0.0])), float).ravel()
        xs.append(state)
    return np.arange(151) * dt, np.asarray(xs)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    auv = AUV()
    plan = min_time(auv)
    print(f"minimum time around the obstacle: T = {plan.final_time:.4f} s ({plan.status}, {plan.solver}); "
          f"path violation {plan.residuals().path_violation:.1e}")
    track = circle_tracking(auv)
    print(f"circle tracking: objective {track.objective:.4f} ({track.status})")
    t_n, x_n = nmpc_follow(auv, plan)
    end = plan.sample([plan.final_time]).states[0]
    print(f"NonlinearMPC on the plan: final position error {np.hypot(*(x_n[-1, :2] - end[:2])):.2e} m")
    t_l, x_l = linear_line_keeping(auv)
    print(f"LinearMPC line keeping: lateral offset 1 m -> {abs(x_l[-1, 1]):.2e} m after {t_l[-1]:.0f} s")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    s = plan.sample(np.linspace(0, plan.final_time, 400))
    ax[0].add_patch(plt.Circle(OBSTACLE, RADIUS, color="gray", alpha=0.4, label="obstacle"))
    ax[0].plot(s.x, s.y, label=f"minimum time, T = {plan.final_time:.2f} s")
    ax[0].plot(x_n[:, 0], x_n[:, 1], "--", label="NonlinearMPC on the plant")
    c = track.sample(np.linspace(0, track.final_time, 400))
    ax[0].plot(c.x, c.y, ":", label="circle tracking (OCP)")
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].legend(fontsize="small")
    ax[0].grid(True, alpha=0.3)
    ax[1].step(s.t, s.thrust / THRUST, where="post", label="thrust / T_max")
    ax[1].step(s.t, s.yaw_rate / YAW_RATE, where="post", label="yaw rate / r_max")
    ax[1].set_xlabel("time [s]")
    ax[1].set_title("minimum-time inputs")
    ax[1].legend(fontsize="small")
    ax[1].grid(True, alpha=0.3)
    fig.savefig(OUT / "09_own_vehicle_min_time.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    ax.plot(t_l, x_l[:, 1], label="lateral offset y [m]")
    ax.plot(t_l, x_l[:, 2], label="heading psi [rad]")
    ax.plot(t_l, x_l[:, 3], label="speed v [m/s]")
    ax.set_xlabel("time [s]")
    ax.set_title("LinearMPC (linearised cruise model) on the nonlinear AUV")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    fig.savefig(OUT / "09_own_vehicle_linear_mpc.png", dpi=120)
    plt.close(fig)
    print(f"figures written to {OUT}")


if __name__ == "__main__":
    main()
