"""Heading control of the planar fish over unreliable links (Ch. 4), its calibration (Sec. 2.5) and identification (Sec. 3.4)."""
from .calibration import CalibrationResiduals, FishCalibration, FishCalibrationSolution, LeastSquaresOptions
from .identification import (
    IdentificationResiduals,
    MoespOptions,
    SteeringIdentification,
    SteeringIdentificationSolution,
    simulate_mse,
)
from .loop import LoopSettings, RunTrace, SubTaskWindow, run_loop
from .metrics import RunMetrics, run_metrics
from .plant import SteeringPlant
from .scenario import ControllerKind, ControllerSpec, PlantParams, SteeringScenario, SubTask

__all__ = ["SteeringScenario", "SubTask", "ControllerSpec", "ControllerKind", "PlantParams", "SteeringPlant", "run_loop",
           "LoopSettings", "SubTaskWindow", "RunTrace", "RunMetrics", "run_metrics", "FishCalibration",
           "FishCalibrationSolution", "CalibrationResiduals", "LeastSquaresOptions", "SteeringIdentification",
           "SteeringIdentificationSolution", "IdentificationResiduals", "MoespOptions", "simulate_mse"]
