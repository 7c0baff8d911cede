"""Gain synthesis and analysis for discrete LTI models (Sec. 4.1-4.2.1): problems, backends, solutions."""
from . import backends  # noqa: F401  (registers the ``control`` and ``sdp`` backends)
from .problem import GainAnalysis, GainSet, GainSynthesis, analyse_gains
from .solution import GainAnalysisSolution, GainSolution
from .specs import LQR, ContinuousPoles, ContinuousSpec, Kalman, NoiseEntry, Poles

__all__ = ["GainSynthesis", "GainAnalysis", "GainSet", "analyse_gains", "GainSolution", "GainAnalysisSolution",
           "Poles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "NoiseEntry"]
