"""Figures of results, drawn with matplotlib (imported when a figure is drawn, never at import)."""
from .trajectory import plot_kinematics, plot_trajectory

__all__ = ["plot_trajectory", "plot_kinematics"]
