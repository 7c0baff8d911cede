"""Options of the numerical minimum-time solves (``ipopt``, ``fatrop``) of problems that describe themselves by ``ocp()``.

The solve itself is the general OCP engine (:func:`fishocp.methods.ocp_solve.solve_spec`):
such a problem is turned into a :class:`fishocp.OCP` and solved through it (see
:mod:`fishocp.problems.ocp_backend`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_bool, require_in, require_int, require_positive
from fishocp.results.trajectory import TrajectorySolution

from .nlp import DEFAULT_TIME_LIMIT

__all__ = ["CasadiOptions", "check_common_options"]


def check_common_options(opts: Any) -> None:
    """Validate the options shared by the minimum-time and general OCP backends.

    Raises
    ------
    ProblemError
        An option breaks its rule (``tol`` must be finite and > 0, ``time_limit`` > 0 s, ...).
    """
    for name in ("max_iter", "min_arc_intervals", "max_intervals"):
        require_int(name, getattr(opts, name), minimum=1)
    if getattr(opts, "intervals", None) is not None:
        require_int("intervals", opts.intervals, minimum=1, maximum=100_000)
    if getattr(opts, "steps", None) is not None:
        require_int("steps", opts.steps, minimum=1, maximum=10_000)
    require_positive("tol", opts.tol)
    require_positive("time_limit", opts.time_limit, allow_inf=True)
    require_in("arc_tolerance", opts.arc_tolerance, 0.0, 0.5, closed=(False, False))
    require_in("smoothing", opts.smoothing, 0.0, 1.0, closed=(True, False))
    require_bool("refine", opts.refine)
    if not isinstance(opts.solver_options, Mapping):
        raise ProblemError(f"option `solver_options` must be a table of plugin options (got {opts.solver_options!r})")
    for key, value in opts.solver_options.items():
        if isinstance(value, float) and not math.isfinite(value) and key != "max_wall_time":
            raise ProblemError(f"option `solver_options.{key}` must be finite (got {value!r})")
    if opts.warm_start is not None and not isinstance(opts.warm_start, TrajectorySolution):
        raise ProblemError(f"option `warm_start` must be a TrajectorySolution (got {type(opts.warm_start).__name__})")


@dataclass(frozen=True)
class CasadiOptions:
    """Options of the CasADi minimum-time backends.

    Attributes
    ----------
    intervals
        Shooting intervals of the grid solve.
    steps
        RK4 sub-steps per interval; ``None`` picks enough for ``h |lambda|max <= 0.25``
        from the Jacobian's eigenvalues at the start and end states.
    refine
        Re-solve with arc durations as variables after the grid solve.
    arc_tolerance
        Scaled distance to a bound under which a node counts as on it (arc detection).
    smoothing
        Weight of the input-variation penalty of the grid solve when it feeds the
        refinement (see :func:`~fishocp.methods.ocp_transcription.transcribe`); the
        refined problem is pure minimum time.  Ignored with ``refine=False`` and by
        ``fatrop`` (the term couples consecutive stages).
    min_arc_intervals, max_intervals
        Before refinement the grid is doubled (warm-started) until every bang or
        boundary arc spans at least ``min_arc_intervals`` intervals (and, up to 2x
        ``intervals``, while free arcs remain), up to ``max_intervals``: short arcs
        are where structure detection goes wrong.
    tol
        NLP convergence tolerance (scaled problem), finite and > 0.
    max_iter
        NLP iteration limit (per stage).
    time_limit
        Wall-time limit of each NLP solve, s (``inf`` for none); IPOPT stops with status
        ``time_limit``.  fatrop has no wall-time option: it is bounded by ``max_iter``.
    warm_start
        A previous solution of a similar problem to start the grid solve from
        (its trajectory is resampled on the new grid).
    solver_options
        Raw options passed to the NLP plugin (e.g. ``{"linear_solver": "ma27"}``);
        invalid ones make the solve fail with the plugin's message.
    """

    intervals: int = 100
    steps: int | None = None
    refine: bool = True
    arc_tolerance: float = 1e-3
    smoothing: float = 1e-3
    min_arc_intervals: int = 3
    max_intervals: int = 1600
    tol: float = 1e-10
    max_iter: int = 3000
    time_limit: float = DEFAULT_TIME_LIMIT
    warm_start: TrajectorySolution | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_common_options(self)
