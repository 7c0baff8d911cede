"""Heading controllers under unreliable communication (Sec. 4.1-4.2, Eq. 6.18) and their metrics."""
from .mpc import EventTriggeredMPC, EventTriggeredMPCLoop, MPCController, MPCPlan, StepResult
from .osfc import OSFC
from .petc import PETC, PETCGains
from .pid import AHC, PID, PIDGains
from .triggers import CostRiseTrigger, PeriodicTrigger, StateErrorTrigger, TriggerKind

__all__ = ["EventTriggeredMPC", "EventTriggeredMPCLoop", "MPCController", "MPCPlan", "StepResult", "OSFC", "PETC",
           "PETCGains", "AHC", "PID", "PIDGains", "CostRiseTrigger", "PeriodicTrigger", "StateErrorTrigger",
           "TriggerKind"]
