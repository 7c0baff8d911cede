"""Declarative problem classes, one module per problem family."""
from .base import Problem
from .bcd_depth import BCDMinTimeDepthChange, FeasibilityReport
from .gain_specs import LQR, ContinuousPoles, ContinuousSpec, Kalman, NoiseEntry, Poles
from .gains import GainAnalysis, GainSet, GainSynthesis, analyse_gains
from .min_time import MinTimeBatch, MinTimeJerk
from .ocp import MinTimeOCP
from .steering_scenario import SteeringScenario
from .fish3d_maneuver import Fish3DManeuver, ManeuverPhase

__all__ = ["Problem", "MinTimeJerk", "MinTimeBatch", "BCDMinTimeDepthChange", "FeasibilityReport", "MinTimeOCP",
           "GainSynthesis", "GainAnalysis", "GainSet", "analyse_gains",
           "Poles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "NoiseEntry", "SteeringScenario",
           "Fish3DManeuver", "ManeuverPhase"]
