"""Declarative problem classes, one module per problem family."""
from .base import Problem
from .bcd_depth import BCDMinTimeDepthChange, FeasibilityReport
from .min_time import MinTimeBatch, MinTimeJerk
from .ocp import MinTimeOCP

__all__ = ["Problem", "MinTimeJerk", "MinTimeBatch", "BCDMinTimeDepthChange", "FeasibilityReport", "MinTimeOCP"]
