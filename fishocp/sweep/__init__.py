"""Sweeps and Monte Carlo studies that scale: parameter grids, batched runs, Dask, Parquet that survives a crash.

``fishocp.sweep(problem, over={...}, runs=N)`` -- the module itself is callable -- runs a
problem over a grid of parameter values (:mod:`.spec`), cuts the work into batches
(:mod:`.tasks`: chunks of the batched closed loop, groups of warm-started solves), runs them on
Dask (:mod:`.execute`: an embedded LocalCluster or an existing cluster) and writes one Parquet
part file per batch (:mod:`.store`), so an interrupted sweep resumes where it stopped.
``fishocp sweep FILE --out DIR`` is the command line.

dask, pyarrow and pandas (the ``sweep`` extra) are imported when a sweep runs, never by
``import fishocp``.
"""
from __future__ import annotations

import sys
import types
from typing import Any

from . import runner as _runner
from .runner import DEFAULT_CHUNK, DEFAULT_GROUP, SweepPlan, SweepRun, execute, plan
from .spec import Mode, SeedMode, SweepPoint, SweepSpec, apply_overrides, derived_seed, parse_set
from .store import read_rows

__all__ = ["sweep", "plan", "execute", "read_rows", "SweepSpec", "SweepPoint", "SweepPlan", "SweepRun", "Mode",
           "SeedMode", "apply_overrides", "parse_set", "derived_seed", "DEFAULT_CHUNK", "DEFAULT_GROUP"]


class _CallableModule(types.ModuleType):
    """``fishocp.sweep(...)`` calls :func:`fishocp.sweep.runner.sweep` (the package and the function share the name)."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return _runner.sweep(*args, **kwargs)

    __call__.__doc__ = _runner.sweep.__doc__


sys.modules[__name__].__class__ = _CallableModule
sweep = sys.modules[__name__]
"""This package, callable as :func:`fishocp.sweep.runner.sweep` (so ``fishocp.sweep`` is one object however it is reached)."""
