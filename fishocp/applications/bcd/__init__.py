"""The buoyancy control device: minimum-time depth change, tracking, stability analysis (Sec. 5.2)."""
from .depth_change import BCDMinTimeDepthChange, FeasibilityReport
from .nmpc import DepthNMPC, NMPCStep
from .pda import PDAGains, PDATracker
from .tracking import BCDTracking, PlanKind, TrackingController

__all__ = ["BCDMinTimeDepthChange", "FeasibilityReport", "DepthNMPC", "NMPCStep", "PDAGains", "PDATracker",
           "BCDTracking", "PlanKind", "TrackingController"]
