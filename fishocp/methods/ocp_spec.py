"""The normalised, transcription-ready description of a general optimal-control problem.

:class:`fishocp.OCP` (in :mod:`fishocp.problems.ocp`) validates what a user writes
-- a model or a CasADi Function, bounds with ``None`` for free entries, objectives as
strings, expressions or callables -- and turns it into an :class:`OCPSpec`: plain
arrays and CasADi Functions of fixed signatures that the transcriptions
(:mod:`fishocp.methods.ocp_transcription`) and the refinement work on.

Signatures (all CasADi Functions, SX inside)::

    f(x, u, p)            -> xdot            continuous dynamics, or x_next for a discrete step
    lagrange(x, u, p, t)  -> scalar          integrated over [0, T]
    mayer(x_T, p, T)      -> scalar
    path(x, u, p, t)      -> g               lbg <= g <= ubg at every node
    terminal(x_T, p, T)   -> h               lbh <= h <= ubh at the end
    initial(x_0, p)       -> e               lbe <= e <= ube at the start

Bounds are arrays with ``-inf``/``inf`` where open; an equality has ``lb == ub``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from fishocp.models.base import Model

__all__ = ["OCPSpec", "BoundModel", "Guess"]

Guess = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``guess(t) -> (x (n, nx), u (n, nu))`` for times ``t`` in ``[0, time_guess]``."""


@dataclass(frozen=True, eq=False)
class OCPSpec:
    """A general OCP in normalised form (physical units; scaling is applied by the transcription).

    Attributes
    ----------
    f
        Dynamics ``f(x, u, p)``: ``xdot`` (continuous) or ``x_next`` (``discrete``).
    discrete
        Whether ``f`` is a discrete step over one interval.
    nx, nu, np
        Numbers of states, inputs, parameters.
    x0_lb, x0_ub, xf_lb, xf_ub
        Initial and terminal state boxes (equal entries: fixed).
    x_lb, x_ub, u_lb, u_ub, p_lb, p_ub
        Path boxes of states and inputs; parameter box (equal entries: fixed value).
    min_time
        The objective includes the final time ``T`` (weight ``time_weight``).
    time_weight
        Weight of ``T`` in the objective (1 for minimum time).
    T_fixed
        Fixed horizon, s, or ``None`` when ``T`` is free in ``[T_lb, T_ub]``.
    T_lb, T_ub
        Bounds of a free final time, s.
    lagrange, mayer
        Integral and terminal cost Functions, or ``None``.
    path, lbg, ubg
        Path constraint Function and its bounds, or ``None``.
    terminal, lbh, ubh
        Terminal constraint Function and bounds, or ``None``.
    input_rate_weight
        Weight ``w`` of ``w * sum_k ||(u_{k+1} - u_k) / u_scale||^2``, per node pair.
    x_scale, u_scale, p_scale, x_offset
        Typical magnitudes; variables are transcribed as ``(v - offset) / scale``.
    time_guess
        Initial guess (or value) of the final time, s.
    guess
        Optional initial trajectory guess.
    p_guess
        Initial guess of the parameters.
    state_names, input_names, parameter_names
        Names, for solutions and messages.
    dt
        Step length of a discrete model, s (``T = intervals * dt``), or ``None``.
    """

    f: ca.Function
    discrete: bool
    nx: int
    nu: int
    np: int
    x0_lb: np.ndarray
    x0_ub: np.ndarray
    xf_lb: np.ndarray
    xf_ub: np.ndarray
    x_lb: np.ndarray
    x_ub: np.ndarray
    u_lb: np.ndarray
    u_ub: np.ndarray
    p_lb: np.ndarray
    p_ub: np.ndarray
    min_time: bool
    time_weight: float
    T_fixed: float | None
    T_lb: float
    T_ub: float
    lagrange: ca.Function | None
    mayer: ca.Function | None
    path: ca.Function | None
    lbg: np.ndarray
    ubg: np.ndarray
    terminal: ca.Function | None
    lbh: np.ndarray
    ubh: np.ndarray
    input_rate_weight: float
    x_scale: np.ndarray
    u_scale: np.ndarray
    p_scale: np.ndarray
    x_offset: np.ndarray
    time_guess: float
    guess: Guess | None = field(default=None, repr=False)
    p_guess: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    parameter_names: tuple[str, ...] = ()
    dt: float | None = None
    cache: dict = field(default_factory=dict, repr=False, compare=False)
    """Transcriptions and built solvers of this problem (repeated and warm-started solves reuse them)."""

    @property
    def free_time(self) -> bool:
        """Whether ``T`` is a decision variable (never for a discrete model: ``T = N dt``)."""
        return self.T_fixed is None and not self.discrete

    @property
    def x0_fixed(self) -> bool:
        """Whether every initial state is fixed."""
        return bool(np.all(self.x0_lb == self.x0_ub))

    @property
    def xf_fixed(self) -> np.ndarray:
        """Mask of fixed terminal states."""
        return self.xf_lb == self.xf_ub

    @property
    def p_fixed(self) -> bool:
        """Whether every parameter is fixed."""
        return bool(np.all(self.p_lb == self.p_ub))

    def with_parameters(self, p: np.ndarray) -> BoundModel:
        """The dynamics with parameters bound to ``p``, as a :class:`~fishocp.models.base.Model` ``f(x, u)``."""
        return BoundModel(self.f, np.asarray(p, float), self.state_names, self.input_names, self.discrete)


class BoundModel(Model):
    """A model ``f(x, u) = F(x, u, p*)`` from a three-argument Function with the parameters fixed.

    The flows and residual checks of trajectory solutions need a two-argument ``f``.
    """

    def __init__(self, F: ca.Function, p: np.ndarray, state_names: tuple[str, ...], input_names: tuple[str, ...],
                 discrete: bool = False) -> None:
        self.state_names = tuple(state_names)
        self.input_names = tuple(input_names)
        self.discrete = discrete
        self._F, self._p = F, np.asarray(p, float)

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return self._F(x, u, ca.DM(self._p))

    def __repr__(self) -> str:
        return f"BoundModel({self._F.name()}, p={self._p.tolist()})"
