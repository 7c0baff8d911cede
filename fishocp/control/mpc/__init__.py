"""Event-triggered MPC: the problem (what), the compiled controller (OSQP, updated per step) and the robot/remote loop."""
from .controller import MPCController, MPCPlan, StepResult
from .loop import EventTriggeredMPCLoop
from .problem import EventTriggeredMPC, MPCCost, augmented_model, petc_gain

__all__ = ["EventTriggeredMPC", "MPCCost", "MPCController", "MPCPlan", "StepResult", "EventTriggeredMPCLoop",
           "augmented_model", "petc_gain"]
