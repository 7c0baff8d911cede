"""Gain synthesis and analysis for LTI models, discrete or continuous (Sec. 4.1-4.2.1): problems, backends, solutions."""
from . import backends  # noqa: F401  (registers the ``control`` and ``sdp`` backends)
from .analysis import GainAnalysis, GainSet, analyse_gains
from .problem import GainSynthesis
from .solution import GainAnalysisSolution, GainSolution
from .specs import (
    LQR,
    ContinuousPoles,
    ContinuousSpec,
    Discretisation,
    Kalman,
    NoiseEntry,
    PartialPoles,
    Poles,
    TimeVaryingKalman,
)

__all__ = ["GainSynthesis", "GainAnalysis", "GainSet", "analyse_gains", "GainSolution", "GainAnalysisSolution",
           "Poles", "PartialPoles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "TimeVaryingKalman",
           "NoiseEntry", "Discretisation"]
