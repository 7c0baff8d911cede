"""Simulation: integrators from a model's CasADi Function, batched runs, sensors and channels."""
from . import channels
from .batch import simulate_batch
from .integrators import Method, Simulation, simulate, step_function
from .sensors import PositionSensor, as_generator, heading_from_positions

__all__ = ["Method", "Simulation", "simulate", "simulate_batch", "step_function", "PositionSensor",
           "heading_from_positions", "as_generator", "channels"]
