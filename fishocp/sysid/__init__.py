"""System identification: MOESP and the seed's steering-model identification (Sec. 3.4)."""
from .identification import (
    IdentificationResiduals,
    MoespOptions,
    SteeringIdentification,
    SteeringIdentificationSolution,
    simulate_mse,
)
from .moesp import MoespFit, moesp, moesp_fit

__all__ = ["moesp", "moesp_fit", "MoespFit", "SteeringIdentification", "SteeringIdentificationSolution",
           "IdentificationResiduals", "MoespOptions", "simulate_mse"]
