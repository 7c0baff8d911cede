"""Result types shared by methods and problems: trajectories, simulation studies, comparisons, least squares."""
from .compare import Comparison, compare
from .least_squares import KKTResiduals, LeastSquaresSolution
from .simulation import SimulationSolution
from .trajectory import Arc, ArcKind, Samples, TrajectoryResiduals, TrajectorySolution, structure_name

__all__ = ["Arc", "ArcKind", "Samples", "TrajectoryResiduals", "TrajectorySolution", "structure_name",
           "SimulationSolution", "Comparison", "compare",
           "LeastSquaresSolution", "KKTResiduals"]
