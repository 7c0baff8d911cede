"""Generic declarative problems: what is wanted, for any model.

The seed's own problems (the BCD depth change, the steering scenarios, the
tomography of the pool, ...) are in :mod:`fishocp.applications`.
"""
from fishocp.core.problem import Problem
from fishocp.methods.min_time_ocp import MinTimeOCP

from .gains.problem import GainAnalysis, GainSet, GainSynthesis, analyse_gains
from .gains.specs import LQR, ContinuousPoles, ContinuousSpec, Kalman, NoiseEntry, Poles
from .least_squares import LeastSquares
from .min_time_jerk import MinTimeBatch, MinTimeJerk, SynchronizedPlan
from .ocp import OCP

__all__ = ["Problem", "OCP", "MinTimeJerk", "MinTimeBatch", "SynchronizedPlan", "MinTimeOCP", "LeastSquares",
           "GainSynthesis", "GainAnalysis", "GainSet", "analyse_gains",
           "Poles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "NoiseEntry"]
