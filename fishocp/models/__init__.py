"""CasADi symbolic models, one module per physical system."""
from . import steering
from .base import Model, rk4_step
from .bcd import BCD, BCDParams
from .dsc import DSC, DSCDesign, TravellingWave, design_dsc, distortion_table, relative_angle
from .fish2d import Damping, Fish2D, Fish2DParams
from .fish3d import Fish3D, Fish3DParams
from .flow_fish import AHCGains, FlowFish, FlowFishParams
from .nomoto import NomotoModel, compare_with_eq_3_31
from .steering import steering_model
from .triple_integrator import TripleIntegrator

__all__ = [
    "Model", "rk4_step", "BCD", "BCDParams", "TripleIntegrator",
    "DSC", "DSCDesign", "TravellingWave", "design_dsc", "distortion_table", "relative_angle",
    "Damping", "Fish2D", "Fish2DParams", "NomotoModel", "compare_with_eq_3_31",
    "FlowFish", "FlowFishParams", "AHCGains", "Fish3D", "Fish3DParams", "steering", "steering_model",
]
