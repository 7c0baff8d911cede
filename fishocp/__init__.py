"""fishocp: optimal control, MPC and estimation for bio-inspired underwater robots.

The objects a user meets are models (:mod:`fishocp.models`), declarative
problems with ``.solve()`` and the frozen solutions they return.  Equation and
table numbers in the docs refer to the dissertation the toolbox implements
("From 2D to 3D Maneuverable Robotic Fish: A Systems Perspective").
"""
from .errors import (
    BackendUnavailable,
    ConfigError,
    FishocpError,
    FishocpWarning,
    ProblemError,
    SolveFailed,
    SolverNotFound,
)
from .status import Status
from .solution import Solution, SolveStats
from .trajectory import Arc, ArcKind, Samples, TrajectoryResiduals, TrajectorySolution
from .problems import BCDMinTimeDepthChange, FeasibilityReport, MinTimeBatch, MinTimeJerk
from . import solvers  # noqa: F401  (registers the backends)
from . import depth, sim, sysid, tomography  # noqa: F401  (register their problem kinds and backends)
from .depth import BCDTracking
from .problems.steering_scenario import SteeringScenario
from .control import EventTriggeredMPC
from .problems.fish_calibration import FishCalibration
from .sysid import SteeringIdentification, moesp
from .tomography import Grid, Tomography, TomographyGrid, TomographySolution
from .problems.gains import (LQR, ContinuousPoles, ContinuousSpec, GainAnalysis, GainSet, GainSynthesis, Kalman,
                             Poles, analyse_gains)
from .synthesis.lti import Convention
from .synthesis.solution import GainAnalysisSolution, GainSolution
from .compare import Comparison, compare
from .io import load

__version__ = "0.1.0"

__all__ = [
    "FishocpError", "ProblemError", "ConfigError", "SolverNotFound", "BackendUnavailable", "SolveFailed",
    "FishocpWarning", "Status", "Solution", "SolveStats", "Arc", "ArcKind", "Samples", "TrajectoryResiduals",
    "TrajectorySolution", "MinTimeJerk", "MinTimeBatch", "BCDMinTimeDepthChange", "FeasibilityReport",
    "compare", "Comparison", "load", "__version__",
    "FishCalibration", "SteeringIdentification", "moesp",
    "Grid", "TomographyGrid", "Tomography", "TomographySolution",
    "GainSynthesis", "GainAnalysis", "GainSet", "analyse_gains", "Poles", "ContinuousPoles", "ContinuousSpec",
    "LQR", "Kalman", "Convention", "GainSolution", "GainAnalysisSolution", "BCDTracking",
    "SteeringScenario", "EventTriggeredMPC",
]
