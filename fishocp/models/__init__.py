"""CasADi symbolic models, one module per physical system."""
from .base import Model, rk4_step
from .bcd import BCD, BCDParams
from .triple_integrator import TripleIntegrator

__all__ = ["Model", "rk4_step", "BCD", "BCDParams", "TripleIntegrator"]
