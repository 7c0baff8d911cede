"""Motion tomography: flow-field estimation from vehicle trajectories (Chapter 6, Eq. 6.1-6.18).

Importing this package registers the problem kind ``tomography`` and the
backends ``kaczmarz`` (Eq. 6.13) and ``osqp`` (bounded, regularised least squares).
"""
from . import solvers  # noqa: F401  (registers the backends)
from .fields import FlowField, FlowSpec, GriddedField, RadialField, UniformField, VortexField
from .grid import TomographyGrid, Traversal
from .problem import Tomography, TomographyResiduals, TomographySolution
from .scenario import Fan, Scenario, VehicleKind
from .solvers import KaczmarzOptions, OsqpOptions
from .vehicle import FishVehicle, ParticleVehicle, Trajectory, integration_error

Grid = TomographyGrid
"""Alias: ``fishocp.Grid`` is the tomography cell grid."""

__all__ = [
    "TomographyGrid", "Grid", "Traversal", "FlowField", "FlowSpec", "UniformField", "RadialField", "VortexField",
    "GriddedField", "Trajectory", "integration_error", "ParticleVehicle", "FishVehicle", "Fan", "Scenario",
    "VehicleKind", "Tomography", "TomographySolution", "TomographyResiduals", "KaczmarzOptions", "OsqpOptions",
]
