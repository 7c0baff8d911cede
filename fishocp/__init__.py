"""fishocp: optimal control, MPC and estimation for bio-inspired underwater robots.

The objects a user meets are models (:mod:`fishocp.models`), declarative
problems with ``.solve()`` and the frozen solutions they return.  Equation and
table numbers in the docs refer to the dissertation the toolbox implements
("From 2D to 3D Maneuverable Robotic Fish: A Systems Perspective").

The package is layered (each layer imports only the ones below it)::

    cli           the command line
    sweep         parameter sweeps and Monte Carlo studies on Dask, Parquet output
    io            problem files, exports
    applications  the seed's robots: bcd, steering, fish3d, tomography
    control       controllers: LinearMPC, NonlinearMPC, PETC, OSFC, PID, triggers, event-triggered MPC
    problems      generic problems: OCP, MinTimeJerk, GainSynthesis, LeastSquares, ...
    methods, sim  numerical methods; simulation, sensors, channels
    results       trajectories, simulation studies, comparisons
    models        CasADi models
    plot          figures
    core          errors, statuses, validation, registries, problem/solution bases

Names below are imported on first use, so ``import fishocp`` stays light.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import _legacy
from .core.exporters import register_exporter as _register_exporter

__version__ = "0.1.0"

_EXPORTS: dict[str, str] = {
    # core
    "FishocpError": "fishocp.core.errors", "ProblemError": "fishocp.core.errors", "ConfigError": "fishocp.core.errors",
    "SolverNotFound": "fishocp.core.errors", "BackendUnavailable": "fishocp.core.errors",
    "SolveFailed": "fishocp.core.errors", "NoSolution": "fishocp.core.errors", "FishocpWarning": "fishocp.core.errors",
    "Status": "fishocp.core.status", "Solution": "fishocp.core.solution", "SolveStats": "fishocp.core.solution",
    "load_solution": "fishocp.core.solution",
    # results
    "Arc": "fishocp.results.trajectory", "ArcKind": "fishocp.results.trajectory", "Samples": "fishocp.results.trajectory",
    "TrajectoryResiduals": "fishocp.results.trajectory", "TrajectorySolution": "fishocp.results.trajectory",
    "SimulationSolution": "fishocp.results.simulation",
    "compare": "fishocp.results.compare", "Comparison": "fishocp.results.compare",
    # generic problems
    "OCP": "fishocp.problems.ocp",
    "MinTimeJerk": "fishocp.problems.min_time_jerk", "MinTimeBatch": "fishocp.problems.min_time_jerk",
    "SynchronizedPlan": "fishocp.problems.min_time_jerk",
    "LeastSquares": "fishocp.problems.least_squares", "LeastSquaresSolution": "fishocp.results.least_squares",
    "GainSynthesis": "fishocp.problems.gains", "GainAnalysis": "fishocp.problems.gains",
    "GainSet": "fishocp.problems.gains", "analyse_gains": "fishocp.problems.gains", "Poles": "fishocp.problems.gains",
    "ContinuousPoles": "fishocp.problems.gains", "ContinuousSpec": "fishocp.problems.gains",
    "LQR": "fishocp.problems.gains", "Kalman": "fishocp.problems.gains", "GainSolution": "fishocp.problems.gains",
    "GainAnalysisSolution": "fishocp.problems.gains", "Convention": "fishocp.methods.lti.model",
    "PartialPoles": "fishocp.problems.gains", "TimeVaryingKalman": "fishocp.problems.gains",
    "Discretisation": "fishocp.problems.gains", "LTIModel": "fishocp.methods.lti.model",
    "moesp": "fishocp.methods.subspace",
    # controllers
    "LinearMPC": "fishocp.control.linear_mpc", "NonlinearMPC": "fishocp.control.nonlinear_mpc",
    "MPCStep": "fishocp.control.linear_mpc",
    "EventTriggeredMPC": "fishocp.control", "PETC": "fishocp.control", "PETCGains": "fishocp.control",
    "OSFC": "fishocp.control", "PID": "fishocp.control", "PIDGains": "fishocp.control", "AHC": "fishocp.control",
    # applications
    "BCDMinTimeDepthChange": "fishocp.applications.bcd", "FeasibilityReport": "fishocp.applications.bcd",
    "BCDTracking": "fishocp.applications.bcd",
    "SteeringScenario": "fishocp.applications.steering", "FishCalibration": "fishocp.applications.steering",
    "SteeringIdentification": "fishocp.applications.steering",
    "Fish3DManeuver": "fishocp.applications.fish3d",
    "Grid": "fishocp.applications.tomography", "TomographyGrid": "fishocp.applications.tomography",
    "Tomography": "fishocp.applications.tomography", "TomographySolution": "fishocp.applications.tomography",
    # files
    "load": "fishocp.io.problem_files",
    # C code generation
    "export_c": "fishocp.io.codegen", "GeneratedLibrary": "fishocp.io.codegen",
    # sweeps: the package fishocp.sweep is callable, fishocp.sweep(problem, over=...)
    "sweep": "fishocp.sweep", "read_sweep": "fishocp.sweep.store",
}
# exporters reached from solutions and controllers (``solution.export_c``) through the core registry,
# imported on first use: the layers below io never import it
_register_exporter("c", "fishocp.io.codegen:export_c")

_SUBPACKAGES = ("core", "plot", "models", "results", "sim", "methods", "problems", "control", "applications", "io",
                "cli")

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    if name in _SUBPACKAGES:
        return importlib.import_module(f"fishocp.{name}")
    raise AttributeError(f"module 'fishocp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, *_SUBPACKAGES})


_legacy.install()

if TYPE_CHECKING:  # what static checkers and IDEs see
    from fishocp.applications.bcd import BCDMinTimeDepthChange, BCDTracking, FeasibilityReport
    from fishocp.applications.fish3d import Fish3DManeuver
    from fishocp.applications.steering import FishCalibration, SteeringIdentification, SteeringScenario
    from fishocp.applications.tomography import Grid, Tomography, TomographyGrid, TomographySolution
    from fishocp.control import AHC, OSFC, PETC, PID, EventTriggeredMPC, PETCGains, PIDGains
    from fishocp.control.linear_mpc import LinearMPC, MPCStep
    from fishocp.control.nonlinear_mpc import NonlinearMPC
    from fishocp.core.errors import (
        BackendUnavailable,
        ConfigError,
        FishocpError,
        FishocpWarning,
        NoSolution,
        ProblemError,
        SolveFailed,
        SolverNotFound,
    )
    from fishocp.core.solution import Solution, SolveStats, load_solution
    from fishocp.core.status import Status
    from fishocp.io.codegen import GeneratedLibrary, export_c
    from fishocp.io.problem_files import load
    from fishocp.methods.lti.model import Convention, LTIModel
    from fishocp.methods.subspace import moesp
    from fishocp.problems.gains import (
        LQR,
        ContinuousPoles,
        ContinuousSpec,
        Discretisation,
        GainAnalysis,
        GainAnalysisSolution,
        GainSet,
        GainSolution,
        GainSynthesis,
        Kalman,
        PartialPoles,
        Poles,
        TimeVaryingKalman,
        analyse_gains,
    )
    from fishocp.problems.least_squares import LeastSquares
    from fishocp.problems.min_time_jerk import MinTimeBatch, MinTimeJerk, SynchronizedPlan
    from fishocp.problems.ocp import OCP
    from fishocp.results.compare import Comparison, compare
    from fishocp.results.least_squares import LeastSquaresSolution
    from fishocp.results.simulation import SimulationSolution
    from fishocp.results.trajectory import Arc, ArcKind, Samples, TrajectoryResiduals, TrajectorySolution
    from fishocp.sweep import sweep
    from fishocp.sweep.store import read_rows as read_sweep
