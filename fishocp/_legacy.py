"""Module paths of the earlier flat layout, kept importable as aliases of their new homes.

``import fishocp.depth`` or ``from fishocp.solvers.nlp import solve_nlp`` still
work; they give the module of the new layout and a :class:`DeprecationWarning`
naming it.  Nothing here is imported by the package itself.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from types import ModuleType

__all__ = ["ALIASES", "install"]

ALIASES: dict[str, str | tuple[str, ...]] = {
    "fishocp.errors": "fishocp.core.errors",
    "fishocp.status": "fishocp.core.status",
    "fishocp.validation": "fishocp.core.validation",
    "fishocp.solution": "fishocp.core.solution",
    "fishocp.trajectory": "fishocp.results.trajectory",
    "fishocp.simulation": "fishocp.results.simulation",
    "fishocp.solvers": "fishocp.core.registry",
    "fishocp.solvers.registry": "fishocp.core.registry",
    "fishocp.solvers.nlp": "fishocp.methods.nlp",
    "fishocp.solvers.transcription": "fishocp.methods.ocp_transcription",
    "fishocp.solvers.refinement": "fishocp.methods.refinement",
    "fishocp.solvers.flow": "fishocp.methods.flow",
    "fishocp.solvers.jerk_profiles": "fishocp.methods.jerk_profiles",
    "fishocp.solvers.casadi_backend": "fishocp.methods.min_time",
    "fishocp.solvers.analytic": "fishocp.problems.min_time_jerk",
    "fishocp.solvers.gains_backend": "fishocp.problems.gains.backends",
    "fishocp.problems.base": "fishocp.core.problem",
    "fishocp.problems.min_time": "fishocp.problems.min_time_jerk",
    "fishocp.problems.gain_specs": "fishocp.problems.gains.specs",
    "fishocp.problems.bcd_depth": "fishocp.applications.bcd.depth_change",
    "fishocp.problems.steering_scenario": "fishocp.applications.steering.scenario",
    "fishocp.problems.fish_calibration": "fishocp.applications.steering.calibration",
    "fishocp.problems.fish3d_maneuver": "fishocp.applications.fish3d.maneuver",
    "fishocp.models.bcd_analysis": "fishocp.applications.bcd.analysis",
    "fishocp.synthesis": "fishocp.methods.lti",
    "fishocp.synthesis.lti": "fishocp.methods.lti.model",
    "fishocp.synthesis.design": "fishocp.methods.lti.design",
    "fishocp.synthesis.certificates": "fishocp.methods.lti.certificates",
    "fishocp.synthesis.trigger_bound": "fishocp.methods.lti.trigger_bound",
    "fishocp.synthesis.solution": "fishocp.problems.gains.solution",
    "fishocp.synthesis.export": "fishocp.io.gains_export",
    "fishocp.sysid": ("fishocp.applications.steering", "fishocp.methods.subspace"),
    "fishocp.sysid.moesp": "fishocp.methods.subspace",
    "fishocp.sysid.identification": "fishocp.applications.steering.identification",
    "fishocp.depth": "fishocp.applications.bcd",
    "fishocp.depth.scenario": "fishocp.applications.bcd.tracking",
    "fishocp.depth.nmpc": "fishocp.applications.bcd.nmpc",
    "fishocp.depth.pda": "fishocp.applications.bcd.pda",
    "fishocp.control.loop": "fishocp.applications.steering.loop",
    "fishocp.control.metrics": "fishocp.applications.steering.metrics",
    "fishocp.control.plot": "fishocp.applications.steering.plot",
    "fishocp.tomography": "fishocp.applications.tomography",
    **{f"fishocp.tomography.{m}": f"fishocp.applications.tomography.{m}"
       for m in ("grid", "fields", "vehicle", "scenario", "problem", "solvers", "plot")},
    "fishocp.cli_gains": "fishocp.cli.gains",
    "fishocp.cli_simulate": "fishocp.cli.simulate",
}
"""Old module path -> module of the current layout (or the modules whose names an old package gathered)."""


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str | tuple[str, ...]) -> None:
        self.target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        where = self.target if isinstance(self.target, str) else " and ".join(self.target)
        warnings.warn(f"{spec.name} is now {where}; import it from there", DeprecationWarning, stacklevel=4)
        if isinstance(self.target, tuple):
            return _gathered(spec.name, self.target)
        module = importlib.import_module(self.target)
        self._own_spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        """The target module is already executed; give it back its own spec (the import system replaced it)."""
        if isinstance(self.target, str):
            module.__spec__ = self._own_spec


def _gathered(name: str, sources: tuple[str, ...]) -> ModuleType:
    """A module whose public names are those of ``sources`` (an old package split between layers)."""
    module = ModuleType(name, f"Names of {name}, now in {', '.join(sources)}.")
    names: list[str] = []
    for source in sources:
        target = importlib.import_module(source)
        for attr in getattr(target, "__all__", ()):
            setattr(module, attr, getattr(target, attr))
            names.append(attr)
    module.__all__ = names
    return module


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: object = None, target: object = None) -> importlib.machinery.ModuleSpec | None:
        new = ALIASES.get(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(new), is_package=True)


def install() -> None:
    """Put the alias finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _AliasFinder())
