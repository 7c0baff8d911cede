"""The numerical backends of :class:`fishocp.OCP` (``ipopt``, ``fatrop``, ``sqpmethod``), and of every
problem that describes itself as a minimum-time OCP (``ocp() -> MinTimeOCP``).

Both go through one engine, :func:`fishocp.methods.ocp_solve.solve_spec`: a
minimum-time problem such as :class:`~fishocp.MinTimeJerk` or the BCD depth change is
first turned into a :class:`fishocp.OCP` (:meth:`OCP.from_min_time`), and the solution
answers the original problem (its samples carry the problem's derived quantities).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca

from fishocp.core.errors import ConfigError
from fishocp.core.registry import kinds, register_backend
from fishocp.methods.min_time import CasadiOptions
from fishocp.methods.min_time_ocp import describes_min_time_ocp
from fishocp.methods.ocp_solve import SolveSettings, solve_spec
from fishocp.results.trajectory import TrajectorySolution

from .ocp import OCP

__all__ = ["OCPOptions", "solve_ocp"]


@dataclass(frozen=True)
class OCPOptions(CasadiOptions):
    """Options of the :class:`fishocp.OCP` backends: those of the minimum-time backends
    (:class:`~fishocp.methods.min_time.CasadiOptions`) with two defaults of their own.

    Attributes
    ----------
    intervals, steps
        Override the problem's ``intervals`` and RK4 ``steps`` (``None``: the problem's).
    refine
        Refine the switching times of a minimum-time problem with box or path constraints
        (see :mod:`fishocp.methods.ocp_solve`); other problems ignore it.
    tol
        NLP tolerance (finite, > 0).
    warm_start
        A previous solution to start from (resampled on the grid; its multipliers are
        reused when the grid is the same).

    The other fields (``arc_tolerance``, ``smoothing``, ``min_arc_intervals``,
    ``max_intervals``, ``max_iter``, ``time_limit``, ``solver_options``) are as in
    :class:`~fishocp.methods.min_time.CasadiOptions`.
    """

    intervals: int | None = None
    tol: float = 1e-8


def _settings(problem: OCP, opts: CasadiOptions) -> SolveSettings:
    return SolveSettings(
        intervals=opts.intervals if opts.intervals is not None else problem.intervals,
        method=problem.method, integrator=problem.integrator,
        steps=opts.steps if opts.steps is not None else problem.steps, degree=problem.degree, scheme=problem.scheme,
        refine=opts.refine, arc_tolerance=opts.arc_tolerance, smoothing=opts.smoothing,
        min_arc_intervals=opts.min_arc_intervals, max_intervals=opts.max_intervals, tol=opts.tol,
        max_iter=opts.max_iter, time_limit=opts.time_limit, warm_start=opts.warm_start,
        solver_options=dict(opts.solver_options))


def solve_ocp(problem: OCP, opts: CasadiOptions, plugin: str, answer: Any = None) -> TrajectorySolution:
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
    return solve_ocp(ocp, options, plugin, answer=problem)


@register_backend("ipopt", supports=describes_min_time_ocp, options=CasadiOptions, requires=("casadi",), priority=10)
def _min_time_ipopt(problem: Any, options: CasadiOptions) -> TrajectorySolution:
    return solve_min_time_problem(problem, options, "ipopt")


@register_backend("fatrop", supports=describes_min_time_ocp, options=CasadiOptions, requires=("casadi",), priority=5,
                  plugin_check=_fatrop_usable)
def _min_time_fatrop(problem: Any, options: CasadiOptions) -> TrajectorySolution:
    return solve_min_time_problem(problem, options, "fatrop")
