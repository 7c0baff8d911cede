"""Result types shared by methods and problems: trajectories, simulation studies, comparisons."""
from .compare import Comparison, compare
from .simulation import SimulationSolution
from .trajectory import Arc, ArcKind, Samples, TrajectoryResiduals, TrajectorySolution, structure_name

__all__ = ["Arc", "ArcKind", "Samples", "TrajectoryResiduals", "TrajectorySolution", "structure_name",
           "SimulationSolution", "Comparison", "compare"]
