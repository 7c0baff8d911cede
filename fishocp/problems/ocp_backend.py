"""The numerical backends of :class:`fishocp.OCP` (``ipopt``, ``fatrop``, ``sqpmethod``), and of every
problem that describes itself as a minimum-time OCP (``ocp() -> MinTimeOCP``).

Both go through one engine, :func:`fishocp.methods.ocp_solve.solve_spec`: a
minimum-time problem such as :class:`~fishocp.MinTimeJerk` or the BCD depth change is
first turned into a :class:`fishocp.OCP` (:meth:`OCP.from_min_time`), and the solution
answers the original problem (its samples carry the problem's derived quantities).
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca

from fishocp.core.errors import ConfigError
from fishocp.core.registry import kinds, register_backend
from fishocp.methods.min_time import CasadiOptions, check_common_options
from fishocp.methods.min_time_ocp import describes_min_time_ocp
from fishocp.methods.nlp import DEFAULT_TIME_LIMIT
from fishocp.methods.ocp_solve import SolveSettings, solve_spec
from fishocp.results.trajectory import TrajectorySolution

from .ocp import OCP

__all__ = ["OCPOptions", "solve_ocp"]


@dataclass(frozen=True)
class OCPOptions:
    """Options of the :class:`fishocp.OCP` backends.

    Attributes
    ----------
    intervals, steps
        Override the problem's ``intervals`` and RK4 ``steps`` (``None``: the problem's).
    refine
        Refine the switching times of a minimum-time problem with box constraints
        (see :mod:`fishocp.methods.ocp_solve`); other problems ignore it.
    arc_tolerance, smoothing, min_arc_intervals, max_intervals
        Structure detection and mesh doubling before refinement (see :class:`~fishocp.methods.min_time.CasadiOptions`).
    tol
        NLP tolerance (finite, > 0).
    max_iter
        NLP iteration limit per solve.
    time_limit
        Wall-time limit per NLP solve, s (IPOPT: status ``time_limit``; fatrop and
        sqpmethod have no such option).
    warm_start
        A previous solution to start from (resampled on the grid; its multipliers are
        reused when the grid is the same).
    solver_options
        Raw options of the NLP plugin, by name.
    """

    intervals: int | None = None
    steps: int | None = None
    refine: bool = True
    arc_tolerance: float = 1e-3
    smoothing: float = 1e-3
    min_arc_intervals: int = 3
    max_intervals: int = 1600
    tol: float = 1e-8
    max_iter: int = 3000
    time_limit: float = DEFAULT_TIME_LIMIT
    warm_start: TrajectorySolution | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_common_options(self)


def _settings(problem: OCP, opts: Any) -> SolveSettings:
    return SolveSettings(
        intervals=opts.intervals if opts.intervals is not None else problem.intervals,
        method=problem.method, integrator=problem.integrator,
        steps=opts.steps if opts.steps is not None else problem.steps, degree=problem.degree, scheme=problem.scheme,
        refine=opts.refine, arc_tolerance=opts.arc_tolerance, smoothing=opts.smoothing,
        min_arc_intervals=opts.min_arc_intervals, max_intervals=opts.max_intervals, tol=opts.tol,
        max_iter=opts.max_iter, time_limit=opts.time_limit, warm_start=opts.warm_start,
        solver_options=dict(opts.solver_options))


def solve_ocp(problem: OCP, opts: Any, plugin: str, answer: Any = None) -> TrajectorySolution:
    """Solve ``problem`` with ``plugin``; the solution answers ``answer`` (default the problem itself)."""
    start = time.perf_counter()
    spec = problem.spec
    if plugin == "fatrop" and spec.input_rate_weight > 0:
        raise ConfigError("fatrop needs a stage-wise objective: `input_rate_weight` couples consecutive stages; "
                          "use ipopt, or penalise the input itself")
    result = solve_spec(spec, _settings(problem, opts), plugin)
    return result.solution(problem if answer is None else answer, plugin, time.perf_counter() - start,
                           spec.state_names, spec.input_names)


def _fatrop_usable() -> bool:
    return ca.has_nlpsol("fatrop")


@register_backend("ipopt", supports=kinds("ocp"), options=OCPOptions, requires=("casadi",), priority=10)
def _ocp_ipopt(problem: OCP, options: OCPOptions) -> TrajectorySolution:
    return solve_ocp(problem, options, "ipopt")


@register_backend("fatrop", supports=kinds("ocp"), options=OCPOptions, requires=("casadi",), priority=5,
                  plugin_check=_fatrop_usable)
def _ocp_fatrop(problem: OCP, options: OCPOptions) -> TrajectorySolution:
    return solve_ocp(problem, options, "fatrop")


@register_backend("sqpmethod", supports=kinds("ocp"), options=OCPOptions, requires=("casadi",), priority=1)
def _ocp_sqp(problem: OCP, options: OCPOptions) -> TrajectorySolution:
    return solve_ocp(problem, options, "sqpmethod")


# --------------------------------------------------------------- problems with ocp() -> MinTimeOCP
def solve_min_time_problem(problem: Any, options: CasadiOptions, plugin: str) -> TrajectorySolution:
    """Solve a problem that describes itself by ``ocp()`` through :class:`fishocp.OCP`."""
    ocp = OCP.from_min_time(problem.ocp(), intervals=options.intervals, steps=options.steps)
    return solve_ocp(ocp, _as_ocp_options(options), plugin, answer=problem)


def _as_ocp_options(o: CasadiOptions) -> OCPOptions:
    return OCPOptions(intervals=o.intervals, steps=o.steps, refine=o.refine, arc_tolerance=o.arc_tolerance,
                      smoothing=o.smoothing, min_arc_intervals=o.min_arc_intervals, max_intervals=o.max_intervals,
                      tol=o.tol, max_iter=o.max_iter, time_limit=o.time_limit, warm_start=o.warm_start,
                      solver_options=o.solver_options)


@register_backend("ipopt", supports=describes_min_time_ocp, options=CasadiOptions, requires=("casadi",), priority=10)
def _min_time_ipopt(problem: Any, options: CasadiOptions) -> TrajectorySolution:
    return solve_min_time_problem(problem, options, "ipopt")


@register_backend("fatrop", supports=describes_min_time_ocp, options=CasadiOptions, requires=("casadi",), priority=5,
                  plugin_check=_fatrop_usable)
def _min_time_fatrop(problem: Any, options: CasadiOptions) -> TrajectorySolution:
    return solve_min_time_problem(problem, options, "fatrop")
