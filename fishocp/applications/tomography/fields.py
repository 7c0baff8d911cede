"""Steady planar flow fields ``f(r)`` for motion tomography (Sec. 6.1, Eq. 6.14).

Every field is written once, symbolically in CasADi (:meth:`FlowField.symbolic`),
so the same formula drives the CasADi fish model (:mod:`fishocp.models.flow_fish`)
and the numeric evaluation (:meth:`FlowField.velocity`): one formula, never a numpy
twin.  Inertial frame X-Y, velocities in m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_finite, require_positive

from .grid import TomographyGrid

__all__ = ["FlowField", "UniformField", "RadialField", "VortexField", "GriddedField", "FlowSpec"]

_EPS = 1e-9
"""Core regularisation of the singular directions at a field's centre, m (radius 1 nm)."""


class FlowField:
    """Base of the steady flow fields: subclasses define :meth:`symbolic`."""

    def symbolic(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:  # pragma: no cover - abstract
        """The flow at position ``p = (X, Y)`` (m), a 2-vector in m/s."""
        raise NotImplementedError

    @cached_property
    def function(self) -> ca.Function:
        """CasADi Function ``flow(p) -> f`` (p: 2x1 position, m; f: 2x1, m/s)."""
        p = ca.SX.sym("p", 2)
        return ca.Function("flow", [p], [self.symbolic(p)], ["p"], ["f"])

    def velocity(self, points: ArrayLike) -> np.ndarray:
        """Flow at each point, m/s, shape (n, 2) for ``points`` of shape (n, 2) (or (2,) -> (2,))."""
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p2 = np.atleast_2d(p)
        out = np.asarray(self.function(p2.T)).reshape(2, -1).T
        return out[0] if single else out

    def cell_means(self, grid: TomographyGrid, order: int = 4) -> np.ndarray:
        """Mean flow over each cell of ``grid``, m/s, shape (n_cells, 2).

        Tensor Gauss-Legendre quadrature of ``order`` x ``order`` points per cell;
        this is the per-cell truth the estimates are scored against (the seed draws
        one vector per cell, Fig. 6.3b).
        """
        nodes, weights = np.polynomial.legendre.leggauss(order)
        u = 0.5 * (nodes + 1.0)
        w = 0.5 * weights
        ox, oy = np.meshgrid(u * grid.dx, u * grid.dy)
        ww = np.outer(w, w).ravel()
        lower_left = grid.centers - 0.5 * np.array([grid.dx, grid.dy])
        pts = (lower_left[:, None, :] + np.stack([ox.ravel(), oy.ravel()], axis=1)[None, :, :]).reshape(-1, 2)
        vel = self.velocity(pts).reshape(grid.n_cells, -1, 2)
        return np.einsum("cqk,q->ck", vel, ww)


@dataclass(frozen=True)
class UniformField(FlowField):
    """A uniform current ``f = (fx, fy)``, m/s."""

    fx: float = 0.0
    fy: float = 0.0

    def __post_init__(self) -> None:
        require_finite("fx", self.fx)
        require_finite("fy", self.fy)

    def symbolic(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """``(fx, fy)`` everywhere."""
        return ca.vertcat(self.fx + 0 * p[0], self.fy + 0 * p[1])


@dataclass(frozen=True)
class RadialField(FlowField):
    """The radial "positive charge" field of Eq. 6.14.

    Parameters
    ----------
    h1
        Peak magnitude ``h_1``, m/s (may be negative: a sink).
    h2
        Density ``h_2`` > 0, 1/m^2: the magnitude falls by ``1/e`` at ``1/sqrt(h2)``.
    center
        Centre ``(X0, Y0)``, m.

    Notes
    -----
    Eq. 6.14 prints only a scalar, ``h1 exp(-h2 (X-X0)^2 - h2 (Y-Y0)^2)``, while the
    text says the vector "radiates out from the center with decreasing magnitude".
    We read it as that magnitude along the outward unit vector::

        f(r) = h1 exp(-h2 |r - r0|^2) (r - r0) / |r - r0|.

    The direction is undefined at the centre itself; ``|r - r0|`` is regularised
    as ``sqrt(|r - r0|^2 + eps^2)`` with ``eps = 1 nm``, which sets ``f(r0) = 0``
    and changes nothing measurable elsewhere.
    """

    h1: float
    h2: float
    center: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        require_finite("h1", self.h1)
        require_positive("h2", self.h2)
        _check_point("center", self.center)

    def symbolic(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """Eq. 6.14 along the outward radial unit vector."""
        dx, dy = p[0] - self.center[0], p[1] - self.center[1]
        rho2 = dx**2 + dy**2
        scale = self.h1 * ca.exp(-self.h2 * rho2) / ca.sqrt(rho2 + _EPS**2)
        return ca.vertcat(scale * dx, scale * dy)


@dataclass(frozen=True)
class VortexField(FlowField):
    """A Lamb-Oseen vortex: azimuthal speed ``Gamma / (2 pi rho) (1 - exp(-rho^2 / rc^2))``.

    Parameters
    ----------
    circulation
        Circulation ``Gamma``, m^2/s; positive is counter-clockwise (from X toward Y).
    core_radius
        Core radius ``rc`` > 0, m; the peak speed ``0.638 Gamma / (2 pi rc)`` is at ``1.12 rc``.
    center
        Centre, m.

    Notes
    -----
    Not in the seed; a smooth rotational test field for the tomography solvers.
    """

    circulation: float
    core_radius: float
    center: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        require_finite("circulation", self.circulation)
        require_positive("core_radius", self.core_radius)
        _check_point("center", self.center)

    def symbolic(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """The Lamb-Oseen velocity."""
        dx, dy = p[0] - self.center[0], p[1] - self.center[1]
        rho2 = dx**2 + dy**2 + _EPS**2
        scale = self.circulation / (2 * math.pi * rho2) * (1 - ca.exp(-rho2 / self.core_radius**2))
        return ca.vertcat(-scale * dy, scale * dx)


@dataclass(frozen=True)
class GriddedField(FlowField):
    """A piecewise-constant field: value ``(fx[j], fy[j])`` in cell ``j`` of ``grid``.

    Outside the grid the nearest cell's value holds.  This is the form of a
    tomography estimate (Sec. 6.1: the flow "in each cell" is constant), and a
    field for which the discrete model Eq. 6.9 is exact.

    Parameters
    ----------
    grid
        The cells.
    fx, fy
        Per-cell components, m/s, length ``grid.n_cells`` each, cell order of
        :class:`~fishocp.applications.tomography.grid.TomographyGrid`.
    """

    grid: TomographyGrid
    fx: tuple[float, ...]
    fy: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            arr = as_real_array(name, getattr(self, name)).ravel()
            if arr.size != self.grid.n_cells:
                raise ProblemError(f"`{name}` must have one value per cell ({self.grid.n_cells}) (got {arr.size})")
            object.__setattr__(self, name, tuple(float(v) for v in arr))

    @classmethod
    def from_array(cls, grid: TomographyGrid, values: ArrayLike) -> GriddedField:
        """From per-cell values of shape (n_cells, 2), m/s."""
        v = np.asarray(values, dtype=float).reshape(grid.n_cells, 2)
        return cls(grid, tuple(v[:, 0]), tuple(v[:, 1]))

    @property
    def values(self) -> np.ndarray:
        """Per-cell values, m/s, shape (n_cells, 2)."""
        return np.column_stack([self.fx, self.fy])

    def symbolic(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """Nested piecewise constants (``casadi.pw_const``), same edge tie-break as the grid."""
        g = self.grid
        xb = ca.DM(g.x_edges[1:-1].tolist()) if g.nx > 1 else ca.DM.zeros(0, 1)
        yb = ca.DM(g.y_edges[1:-1].tolist()) if g.ny > 1 else ca.DM.zeros(0, 1)
        out = []
        for comp in (np.asarray(self.fx), np.asarray(self.fy)):
            table = comp.reshape(g.ny, g.nx)
            rows = [ca.pw_const(p[0], xb, ca.DM(row.tolist())) if g.nx > 1 else ca.DM(row[0]) + 0 * p[0]
                    for row in table]
            out.append(ca.pw_const(p[1], yb, ca.vertcat(*rows)) if g.ny > 1 else rows[0])
        return ca.vertcat(*out)

    def velocity(self, points: ArrayLike) -> np.ndarray:
        """Per-cell lookup (numerically identical to :meth:`symbolic`, without CasADi overhead)."""
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p2 = np.atleast_2d(p)
        g = self.grid
        ix = np.clip(np.searchsorted(g.x_edges, p2[:, 0], side="right") - 1, 0, g.nx - 1)
        iy = np.clip(np.searchsorted(g.y_edges, p2[:, 1], side="right") - 1, 0, g.ny - 1)
        out = self.values[iy * g.nx + ix]
        return out[0] if single else out


@dataclass(frozen=True)
class FlowSpec:
    """One flow field in a problem file: exactly one of its tables is given.

    Example (TOML)::

        [scenario.flow.radial]        # Eq. 6.14
        h1 = 0.6
        h2 = 0.08
        center = [5.0, 5.0]

    Attributes
    ----------
    radial, uniform, vortex, gridded
        The field; the others stay unset.
    """

    radial: RadialField | None = None
    uniform: UniformField | None = None
    vortex: VortexField | None = None
    gridded: GriddedField | None = None

    def __post_init__(self) -> None:
        given = [name for name in ("radial", "uniform", "vortex", "gridded") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ProblemError(
                f"`flow` must give exactly one of radial, uniform, vortex, gridded (got {given or 'none'})")

    @property
    def field(self) -> FlowField:
        """The field given."""
        return next(f for f in (self.radial, self.uniform, self.vortex, self.gridded) if f is not None)

    @classmethod
    def of(cls, field: FlowField) -> FlowSpec:
        """Wrap a field object."""
        key = {RadialField: "radial", UniformField: "uniform", VortexField: "vortex", GriddedField: "gridded"}.get(type(field))
        if key is None:
            raise ProblemError(f"`flow` must be a RadialField, UniformField, VortexField or GriddedField (got {field!r})")
        return cls(**{key: field})


def _check_point(name: str, value: Any) -> None:
    if len(value) != 2:
        raise ProblemError(f"`{name}` must be a point (X, Y) in m (got {value!r})")
    require_finite(f"{name}[0]", value[0])
    require_finite(f"{name}[1]", value[1])
