"""Manoeuvres of the 3-D fish: vertical moves and the spiral (Sec. 5.1)."""
from .maneuver import Fish3DManeuver, ManeuverPhase

__all__ = ["Fish3DManeuver", "ManeuverPhase"]
