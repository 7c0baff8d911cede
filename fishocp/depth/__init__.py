"""Depth control of the BCD: tracking the minimum-time plan (NMPC and a PDA baseline)."""
from .nmpc import DepthNMPC, NMPCStep
from .pda import PDAGains, PDATracker
from .scenario import BCDTracking, PlanKind, TrackingController

__all__ = ["DepthNMPC", "NMPCStep", "PDAGains", "PDATracker", "BCDTracking", "PlanKind", "TrackingController"]
