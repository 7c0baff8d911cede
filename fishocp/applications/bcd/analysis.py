"""Stability and velocity-boundary analysis of the BCD (Sec. 5.2.1-5.2.2, Eq. 5.17-5.24, Fig. 5.9-5.10).

Everything is evaluated from the model's own CasADi Function ``f``; nothing here
re-implements Eq. 5.16.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_finite, require_positive
from fishocp.models.bcd import BCD

__all__ = ["InstabilityCertificate", "instability_certificate", "phase_portrait", "BoundaryRun",
           "velocity_boundary_runs", "plot_phase_portrait", "plot_boundary_runs"]


@dataclass(frozen=True)
class InstabilityCertificate:
    """Numerical check of the instability argument of Eq. 5.18-5.19 at one depth.

    Attributes
    ----------
    depth
        Equilibrium depth ``x1eq``, m.
    eigenvalues
        Eigenvalues of the linearisation of Eq. 5.18 (gas held constant), 1/s.
    radius
        Radius of the sampled ball in ``(x1' [m], x2 [m/s])``.
    min_vdot_ratio
        ``min Vdot / |x|^2`` over the sampled ball without the origin, ``V = x1' x2``:
        positive means ``Vdot`` is locally positive definite (Eq. 5.19).
    radius_bound
        ``min(P(x1eq) / (rho g), m / C'_D)``, the largest ball Eq. 5.19 allows.
    """

    depth: float
    eigenvalues: np.ndarray
    radius: float
    min_vdot_ratio: float
    radius_bound: float

    @property
    def unstable(self) -> bool:
        """A positive real eigenvalue and a locally positive definite ``Vdot``: the equilibrium is unstable."""
        return bool(np.max(self.eigenvalues.real) > 0 and self.min_vdot_ratio > 0)


def _neutral(bcd: BCD, depth: float) -> tuple[BCD, np.ndarray]:
    depth = require_finite("depth", depth)
    if depth < 0:
        raise ProblemError(f"`depth` must be >= 0 m (got {depth!r}, above the surface)")
    model = BCD(bcd.params.replace(z_eq=depth))
    return model, model.equilibrium(depth)[0]


def _unforced_field(model: BCD, x_eq: np.ndarray, dz: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x1', x2) -> (x1'dot, x2dot)`` of Eq. 5.18: gas held at its equilibrium value, no input."""
    shape = np.shape(dz)
    x = np.column_stack([x_eq[0] + np.ravel(dz), np.ravel(v), np.full(np.size(dz), x_eq[2])])
    xdot = model.rhs_many(x, np.zeros((x.shape[0], 1)))
    return xdot[:, 0].reshape(shape), xdot[:, 1].reshape(shape)


def instability_certificate(bcd: BCD, depth: float, radius: float = 0.5, samples: int = 201) -> InstabilityCertificate:
    """Eigenvalues and the sign of ``Vdot`` for ``V = x1' x2`` on a ball around the equilibrium (Eq. 5.18-5.19).

    Parameters
    ----------
    bcd
        The device (its ``z_eq`` is replaced by ``depth``).
    depth
        Equilibrium depth, m.
    radius
        Ball radius in ``(x1' [m], x2 [m/s])``; must be below the bound of Eq. 5.19.
    samples
        Grid points per axis.
    """
    radius = require_positive("radius", radius)
    model, x_eq = _neutral(bcd, depth)
    p = model.params
    bound = min((p.p_atm + p.rho * p.g * depth) / (p.rho * p.g), p.mass / p.drag)
    if radius >= bound:
        raise ProblemError(f"`radius` must be < {bound:.4g} (the ball of Eq. 5.19; got {radius!r})")
    eig = np.linalg.eigvals(np.asarray(model.linearize(x_eq, [0.0]).A)[:2, :2])
    grid = np.linspace(-radius, radius, samples)
    dz, v = np.meshgrid(grid, grid)
    inside = (dz**2 + v**2 <= radius**2) & ((dz != 0) | (v != 0))
    dz_dot, v_dot = _unforced_field(model, x_eq, dz[inside], v[inside])
    vdot = dz_dot * v[inside] + dz[inside] * v_dot  # d/dt (x1' x2)
    ratio = float(np.min(vdot / (dz[inside] ** 2 + v[inside] ** 2)))
    return InstabilityCertificate(float(depth), eig, radius, ratio, bound)


def phase_portrait(bcd: BCD, depth: float = 5.0, depth_span: float = 0.5, velocity_span: float = 0.5,
                   samples: int = 25) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vector field of Eq. 5.18 on a grid around the equilibrium (Fig. 5.9c).

    Returns
    -------
    dz, v, dz_dot, v_dot
        Meshgrids of ``x1'`` (m), ``x2`` (m/s) and their time derivatives.
    """
    model, x_eq = _neutral(bcd, depth)
    dz, v = np.meshgrid(np.linspace(-depth_span, depth_span, samples), np.linspace(-velocity_span, velocity_span, samples))
    return (dz, v, *_unforced_field(model, x_eq, dz, v))


@dataclass(frozen=True)
class BoundaryRun:
    """One dive of the velocity-boundary experiment (Fig. 5.10).

    Attributes
    ----------
    initial_velocity
        ``x2(0)``, m/s.
    t, depth, velocity
        Trajectory under full gas generation ``u = u_max`` (s, m, m/s).
    recovers
        True when the dive was arrested (the velocity reached zero); False when the
        device sank ``sink_depth`` metres or held its speed to the end of the run.
    """

    initial_velocity: float
    t: np.ndarray
    depth: np.ndarray
    velocity: np.ndarray
    recovers: bool


def velocity_boundary_runs(bcd: BCD, depth: float = 5.0, offsets: tuple[float, ...] = (-0.005, 0.0, 0.005),
                           duration: float = 120.0, sink_depth: float = 2.0) -> list[BoundaryRun]:
    """Dives started at ``x2max + offset`` with zero acceleration, under ``u = u_max`` (Sec. 5.2.2).

    The initial gas volume is the one of Eq. 5.22 (drag balances the net weight,
    ``x2dot(0) = 0``), so the run started at ``x2max`` holds its speed; below it the
    electrolyser arrests the dive, above it the device sinks.  A run stops when the
    velocity reaches zero or the device has sunk ``sink_depth`` metres.
    """
    from scipy.integrate import solve_ivp

    model, _ = _neutral(bcd, depth)
    x2max = model.max_descent_velocity()
    runs = []
    for offset in offsets:
        v0 = x2max + require_finite("offsets", offset)
        if v0 <= 0:
            raise ProblemError(f"`offsets` must keep x2max + offset > 0 (got {offset!r})")
        accel = lambda gas: model.rhs([depth, v0, gas], [0.0])[1]  # noqa: E731  (affine in the gas volume)
        gas0 = -accel(0.0) * 1e-6 / (accel(1e-6) - accel(0.0))

        def stopped(t: float, x: np.ndarray) -> float:
            return x[1]

        def sunk(t: float, x: np.ndarray) -> float:
            return x[0] - depth - sink_depth

        stopped.terminal = sunk.terminal = True  # type: ignore[attr-defined]
        stopped.direction = -1  # type: ignore[attr-defined]
        sol = solve_ivp(lambda t, x: model.rhs(x, [model.params.u_max]), (0.0, duration), [depth, v0, gas0],
                        method="LSODA", rtol=1e-10, atol=[1e-10, 1e-12, 1e-16], max_step=0.5, events=(stopped, sunk))
        runs.append(BoundaryRun(v0, sol.t, sol.y[0], sol.y[1], bool(len(sol.t_events[0]))))
    return runs


def plot_phase_portrait(bcd: BCD, depth: float = 5.0, ax: Any = None) -> Any:
    """Stream plot of Eq. 5.18 around ``depth`` (Fig. 5.9c); returns the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4.5), layout="constrained")
    dz, v, dz_dot, v_dot = phase_portrait(bcd, depth)
    ax.streamplot(dz, v, dz_dot, v_dot, density=1.2, linewidth=0.8)
    ax.plot(0, 0, "ko")
    ax.set(xlabel="x1' = depth - x1eq [m]", ylabel="x2 = velocity [m/s]", title=f"Eq. 5.18 at {depth:g} m")
    return ax


def plot_boundary_runs(runs: list[BoundaryRun], ax: Any = None) -> Any:
    """Depth-velocity trajectories of :func:`velocity_boundary_runs` (Fig. 5.10); returns the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4), layout="constrained")
    for run in runs:
        label = f"x2(0) = {run.initial_velocity:.4f} m/s ({'recovers' if run.recovers else 'sinks'})"
        ax.plot(run.depth, run.velocity, label=label)
    ax.set(xlabel="depth [m]", ylabel="velocity [m/s]", title="velocity boundary under u = u_max")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax
