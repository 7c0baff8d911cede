"""Controllers: generic linear and nonlinear MPC, and, for discrete LTI plants over unreliable links, PETC with
predictors, OSFC, PID, triggers and the event-triggered MPC.

:class:`~fishocp.control.nonlinear_mpc.NonlinearMPC` (CasADi) is imported from its own module,
so that ``import fishocp.control`` stays free of CasADi.

They run against any plant through the robot/remote interface of
:func:`fishocp.applications.steering.loop.run_loop`; their defaults are the seed's
steering model (Eq. 4.1) and gains (Eq. 4.20).
"""
from .linear_mpc import LinearMPC, LinearPlan, MPCStep
from .mpc import EventTriggeredMPC, EventTriggeredMPCLoop, MPCController, MPCCost, MPCPlan, StepResult
from .osfc import OSFC
from .petc import PETC, PETCGains
from .pid import AHC, PID, PIDGains
from .triggers import CostRiseTrigger, PeriodicTrigger, StateErrorTrigger, TriggerKind

__all__ = ["LinearMPC", "LinearPlan", "MPCStep", "EventTriggeredMPC", "EventTriggeredMPCLoop", "MPCController", "MPCCost", "MPCPlan", "StepResult", "OSFC",
           "PETC", "PETCGains", "AHC", "PID", "PIDGains", "CostRiseTrigger", "PeriodicTrigger", "StateErrorTrigger",
           "TriggerKind"]
