"""The transcription-independent description of a minimum-time rest-to-rest OCP.

Problems that are minimum-time moves of a CasADi model (MinTimeJerk on the
triple integrator, BCDMinTimeDepthChange on the nonlinear BCD) describe
themselves by a :class:`MinTimeOCP`; the numerical backends and the
solver-independent residual checks work on it alone.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fishocp.models.base import Model

__all__ = ["MinTimeOCP", "describes_min_time_ocp"]


@dataclass(frozen=True, eq=False)
class MinTimeOCP:
    """A minimum-time OCP, ``min T  subject to  x' = f(x, u),  x(0) = x0,  x(T) = xf,  u_lb <= u <= u_ub,  x_lb <= x <= x_ub``.

    Attributes
    ----------
    model
        The model whose ``f`` is transcribed.
    x0, xf
        Initial and final states, shape (nx,).
    u_lb, u_ub
        Input bounds, shape (nu,) (finite).
    x_lb, x_ub
        State bounds, shape (nx,) (``-inf``/``inf`` where free).
    x_scale, u_scale
        Typical magnitudes for scaling the NLP (decision variables are divided by them).
    time_guess
        Initial guess of the final time, s.
    guess
        Optional ``guess(t) -> (x (n, nx), u (n, nu))`` for ``t`` in ``[0, time_guess]``.
    time_max
        Upper bound on the final time, s, when a feasible plan of that duration is
        known (it keeps the free final time from wandering on unstable plants).
    x_offset
        Origin of the scaled states, ``x_s = (x - x_offset) / x_scale`` (default 0).
    xf_lb, xf_ub
        Box of the final state when some entries are free (default: ``xf`` itself);
        ``xf`` holds NaN at free entries.
    path, path_lb, path_ub
        Optional path constraints ``path_lb <= path(x, u) <= path_ub`` (a CasADi
        ``Function`` of state and input, time-invariant), enforced at every node;
        the refinement treats an active one as a boundary arc.
    time_min
        Lower bound on the final time, s (a prescribed minimum duration; default 0).
    """

    model: Model
    x0: np.ndarray
    xf: np.ndarray
    u_lb: np.ndarray
    u_ub: np.ndarray
    x_lb: np.ndarray
    x_ub: np.ndarray
    x_scale: np.ndarray
    u_scale: np.ndarray
    time_guess: float
    guess: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = field(default=None, repr=False)
    time_max: float = np.inf
    x_offset: np.ndarray | None = None
    xf_lb: np.ndarray | None = None
    xf_ub: np.ndarray | None = None
    path: Any = field(default=None, repr=False)
    path_lb: np.ndarray | None = None
    path_ub: np.ndarray | None = None
    time_min: float = 0.0

    def __post_init__(self) -> None:
        if self.x_offset is None:
            object.__setattr__(self, "x_offset", np.zeros(len(self.x0)))
        if self.xf_lb is None:
            object.__setattr__(self, "xf_lb", np.asarray(self.xf, float))
        if self.xf_ub is None:
            object.__setattr__(self, "xf_ub", np.asarray(self.xf, float))


def describes_min_time_ocp(problem: object) -> bool:
    """Whether ``problem`` describes itself by ``ocp() -> MinTimeOCP``.

    The support test of the numerical minimum-time backends: any problem with
    ``ocp()`` can be solved by them, whatever its class.  ``kinematics(x, u)`` (for
    :func:`fishocp.compare`) and ``derived_quantities(x, u)`` (extra sampled
    quantities) are optional.
    """
    return callable(getattr(problem, "ocp", None))
