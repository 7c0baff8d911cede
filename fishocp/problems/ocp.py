"""``fishocp.OCP``: a declarative optimal-control problem for any CasADi model.

.. math::

    \\min_{x, u, p, T} \\; w_T T + M(x(T), p, T) + \\int_0^T L(x, u, p, t)\\, dt
    + w_{\\Delta u} \\sum_k \\|u_{k+1} - u_k\\|^2

subject to ``x' = f(x, u, p)`` (or ``x_{k+1} = F(x_k, u_k, p)``), ``x(0)`` fixed or in a
box, ``x(T)`` fixed, in a box or free, box bounds on ``x``, ``u``, ``p`` and ``T``, path
constraints ``g(x, u, p, t) <= 0`` and terminal constraints ``h(x(T), p, T) <= 0``.

Reference tracking is ``Q``, ``R`` and ``reference``: the Lagrange term gains
``||x - r(t)||^2_Q + ||u - u_r(t)||^2_R``.  Minimum-time problems with box constraints
(and, for a single input, time-invariant path constraints) are refined after the grid
solve: the arc structure (bang, boundary arc of a state bound or of a path constraint,
free) is read off the grid solution and re-solved with the arc durations as variables,
so the switching times are not grid-bound (:mod:`fishocp.methods.refinement`).

Example (CasADi's race-car example)::

    import casadi as ca, fishocp
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], u - x[1])])
    ocp = fishocp.OCP(dynamics=f, x0=[0, 0], xf=[1, None], u_bounds=([0], [1]), objective="min_time",
                      intervals=100, path=lambda x, u: x[1] - (1 - ca.sin(2 * ca.pi * x[0]) / 2))
    sol = ocp.solve("ipopt")
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar, Self

import casadi as ca
import numpy as np

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.problem import FILE_META_KEYS, Problem
from fishocp.core.validation import (
    as_real_array,
    require_bool,
    require_choice,
    require_int,
    require_names,
    require_nonnegative,
    require_positive,
)
from fishocp.methods.lti.matrices import weight_matrix
from fishocp.methods.min_time_ocp import MinTimeOCP
from fishocp.methods.ocp_spec import OCPSpec
from fishocp.methods.ocp_transcription import INTEGRATORS, METHODS, SCHEMES

from .ocp_inputs import Dynamics, bounds_pair, expression_function, read_dynamics, vector

__all__ = ["OCP", "OBJECTIVES"]

OBJECTIVES = ("min_time", "none")
"""Named objectives; any other cost is given by ``lagrange``, ``mayer``, ``Q``/``R`` or ``input_rate_weight``."""


@dataclass(frozen=True, eq=False)
class OCP(Problem):
    """An optimal-control problem on any model (see the module docstring for the formulation).

    Parameters
    ----------
    dynamics
        A :class:`~fishocp.models.base.Model`, a ``casadi.Function`` ``f(x, u[, p]) -> xdot``
        (continuous) or ``-> x_next`` (with ``discrete=True``), a Python callable building
        CasADi expressions from symbols ``(x, u[, p])``, or an import path
        ``"package.module:attribute"`` naming one of them (or a factory returning one).
    x0, xf
        Initial and terminal states (nx,); ``None`` entries (or ``"free"`` / ``nan`` in files)
        are free within ``x0_bounds`` / ``xf_bounds`` and ``x_bounds``.  ``xf=None``: all free.
    x0_bounds, xf_bounds
        Boxes ``(lb, ub)`` for the free entries of the initial and terminal states.
    x_bounds, u_bounds, p_bounds
        Path boxes ``(lb, ub)`` of states and inputs, and the box of the parameters.
    parameters
        Parameter values (np,): fixed when ``p_bounds`` is not given, else the initial guess.
    objective
        ``"min_time"`` (``T`` in the objective, weight ``time_weight``) or ``"none"``.
    lagrange
        Integral cost ``L(x, u[, p[, t]])``: a Function or a callable on symbols.
    mayer
        Terminal cost ``M(x_T[, p[, T]])``.
    Q, R, reference, input_reference
        Tracking terms of the Lagrange cost: ``||x - r(t)||^2_Q + ||u - u_r(t)||^2_R``; ``Q``
        (nx x nx or diagonal), ``R`` (nu x nu or diagonal); ``reference`` a constant (nx,) or a
        callable ``r(t)`` of the symbolic time returning CasADi expressions.
    input_rate_weight
        Weight of ``sum_k ||u_{k+1} - u_k||^2`` (input-rate penalty).
    path, path_bounds
        Path constraints ``g(x, u[, p[, t]])``: ``g <= 0`` by default, or ``lb <= g <= ub`` with
        ``path_bounds``.  A callable, a Function, or a list of callables.
    terminal, terminal_bounds
        Terminal constraints ``h(x_T[, p[, T]]) <= 0`` (or within ``terminal_bounds``).
    final_time
        Fixed horizon ``T``, s; ``None`` makes it free within ``time_bounds``.
    time_bounds
        ``(T_min, T_max)`` of a free final time, s.
    time_guess
        Initial guess of a free final time, s (default 1, or the fixed ``final_time``).
    intervals
        Number of control intervals ``N``.
    method
        ``"multiple_shooting"`` or ``"collocation"``.
    integrator, steps
        Shooting integrator (``"rk4"`` with ``steps`` sub-steps -- ``None`` picks enough
        for ``h |lambda|_max <= 0.25`` -- or ``"cvodes"``).
    degree, scheme
        Collocation degree and points (``"legendre"``, ``"radau"``).
    discrete, dt
        ``dynamics`` is a discrete step of ``dt`` seconds (``T = intervals dt``).
    x_scale, u_scale, x_offset
        Scaling ``(v - offset) / scale`` of the NLP variables; ``None``: from the bounds
        and boundary states.
    guess
        Initial guess: ``"linear"`` (default), ``"constant"``, a callable ``t -> (x, u)`` or
        a previous :class:`~fishocp.results.trajectory.TrajectorySolution`.
    state_names, input_names, parameter_names
        Names (default from the model, else ``x0``, ``u0``, ``p0``).
    """

    kind: ClassVar[str] = "ocp"

    dynamics: Any
    x0: Any = None
    xf: Any = None
    x0_bounds: Any = None
    xf_bounds: Any = None
    x_bounds: Any = None
    u_bounds: Any = None
    p_bounds: Any = None
    parameters: Any = None
    objective: str = "none"
    time_weight: float = 1.0
    lagrange: Any = None
    mayer: Any = None
    Q: Any = None
    R: Any = None
    reference: Any = None
    input_reference: Any = None
    input_rate_weight: float = 0.0
    path: Any = None
    path_bounds: Any = None
    terminal: Any = None
    terminal_bounds: Any = None
    final_time: float | None = None
    time_bounds: Any = None
    time_guess: float | None = None
    intervals: int = 50
    method: str = "multiple_shooting"
    integrator: str = "rk4"
    steps: int | None = None
    degree: int = 3
    scheme: str = "legendre"
    discrete: bool = False
    dt: float | None = None
    x_scale: Any = None
    u_scale: Any = None
    x_offset: Any = None
    guess: Any = field(default=None, repr=False)
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    parameter_names: tuple[str, ...] = ()
    search_path: tuple[str, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        require_int("intervals", self.intervals, minimum=1, maximum=100_000)
        require_choice("method", self.method, METHODS)
        require_choice("integrator", self.integrator, INTEGRATORS)
        require_choice("scheme", self.scheme, SCHEMES)
        require_int("degree", self.degree, minimum=1, maximum=9)
        if self.steps is not None:
            require_int("steps", self.steps, minimum=1, maximum=10_000)
        require_bool("discrete", self.discrete)
        if not isinstance(self.objective, str) or self.objective not in OBJECTIVES:
            raise ProblemError(f"`objective` must be one of {list(OBJECTIVES)} (got {self.objective!r}); "
                               "other costs go in `lagrange`, `mayer`, `Q`/`R` or `input_rate_weight`")
        require_positive("time_weight", self.time_weight)
        require_nonnegative("input_rate_weight", self.input_rate_weight)
        if self.final_time is not None:
            require_positive("final_time", self.final_time)
        if self.time_guess is not None:
            require_positive("time_guess", self.time_guess)
        if self.discrete:
            if self.dt is None:
                raise ProblemError("`dt` must be given (s, > 0) for a discrete model (`discrete=True`)")
            require_positive("dt", self.dt)
            if self.final_time is not None:
                raise ProblemError("`final_time` is `intervals * dt` for a discrete model; do not give both")
            if self.objective == "min_time":
                raise ProblemError("`objective` = 'min_time' needs continuous dynamics (a discrete step has a fixed dt)")
        elif self.dt is not None:
            raise ProblemError("`dt` is only for discrete models (`discrete=True`)")
        if self.method == "collocation" and self.discrete:
            raise ProblemError("`method` = 'collocation' needs continuous dynamics")
        self.spec  # build and validate everything now: errors surface at construction

    # ------------------------------------------------------------------ normalised form
    @cached_property
    def model(self) -> Dynamics:
        """The dynamics, normalised (``F(x, u, p)``, sizes, names)."""
        nx = _size_hint(self.x0, self.xf, self.x_bounds)
        nu = _size_hint(None, None, self.u_bounds)
        npar = _size_hint(self.parameters, None, self.p_bounds) or 0
        return read_dynamics(self.dynamics, nx=nx, nu=nu, npar=npar, search=self.search_path)

    @cached_property
    def spec(self) -> OCPSpec:
        """The normalised problem the transcriptions work on."""
        d = self.model
        nx, nu, npar = d.nx, d.nu, d.np
        x_lb, x_ub = bounds_pair("x_bounds", self.x_bounds, nx)
        u_lb, u_ub = bounds_pair("u_bounds", self.u_bounds, nu, need_finite=self.objective == "min_time")
        x0 = vector("x0", self.x0, nx) if self.x0 is not None else np.full(nx, np.nan)
        xf = vector("xf", self.xf, nx) if self.xf is not None else np.full(nx, np.nan)
        x0_lb, x0_ub = _boundary_box("x0", x0, self.x0_bounds, x_lb, x_ub)
        xf_lb, xf_ub = _boundary_box("xf", xf, self.xf_bounds, x_lb, x_ub)
        p_lb, p_ub, p_guess = self._parameters(npar)
        T_lb, T_ub = 0.0, math.inf
        if self.time_bounds is not None:
            lo, hi = bounds_pair("time_bounds", self.time_bounds, 1)
            T_lb, T_ub = float(lo[0]), float(hi[0])
        if self.time_bounds is not None and T_lb < 0:
            raise ProblemError(f"`time_bounds` must be >= 0 s (got lower {T_lb!r})")
        free_time = self.final_time is None and not self.discrete
        if free_time and self.objective != "min_time" and not math.isfinite(T_ub) and self.time_bounds is None:
            raise ProblemError("`final_time` must be given, or `time_bounds` for a free final time "
                               "(without `objective = 'min_time'` nothing fixes T)")
        time_guess = float(self.time_guess or (self.final_time if self.final_time is not None else
                                                 (self.intervals * self.dt if self.discrete else
                                                  (min(max(1.0, T_lb), T_ub) if math.isfinite(T_ub) else max(1.0, T_lb)))))
        if free_time and not (T_lb <= time_guess <= T_ub):
            raise ProblemError(f"`time_guess` {time_guess!r} must lie in `time_bounds` [{T_lb}, {T_ub}]")
        sx, su, sp, st = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", npar), ca.SX.sym("t")
        sT = ca.SX.sym("T")
        search = self.search_path
        lagrange = self._lagrange(sx, su, sp, st, search)
        mayer = expression_function(self.mayer, "mayer", (sx, sp, sT), ["x", "p", "T"], scalar=True, search=search)
        path = expression_function(self.path, "path", (sx, su, sp, st), ["x", "u", "p", "t"], search=search)
        for bounds, owner in (("path_bounds", "path"), ("terminal_bounds", "terminal")):
            if getattr(self, bounds) is not None and getattr(self, owner) is None:
                raise ProblemError(f"`{bounds}` given without `{owner}`: there is no constraint for them to bound")
        lbg = ubg = np.zeros(0)
        if path is not None:
            ng = path.size1_out(0)
            lbg, ubg = (np.full(ng, -np.inf), np.zeros(ng)) if self.path_bounds is None else \
                bounds_pair("path_bounds", self.path_bounds, ng)
        terminal = expression_function(self.terminal, "terminal", (sx, sp, sT), ["x", "p", "T"], search=search)
        lbh = ubh = np.zeros(0)
        if terminal is not None:
            nh = terminal.size1_out(0)
            lbh, ubh = (np.full(nh, -np.inf), np.zeros(nh)) if self.terminal_bounds is None else \
                bounds_pair("terminal_bounds", self.terminal_bounds, nh)
        x_scale, x_offset = self._state_scale(nx, x_lb, x_ub, x0_lb, x0_ub, xf_lb, xf_ub)
        u_scale = _positive_scale("u_scale", self.u_scale, nu) if self.u_scale is not None else _scale_from(u_lb, u_ub, nu)
        p_scale = _scale_from(p_lb, p_ub, npar, fallback=p_guess)
        names = (_or_default(self.state_names, d.state_names), _or_default(self.input_names, d.input_names),
                 _or_default(self.parameter_names, tuple(f"p{i}" for i in range(npar))))
        names = tuple(require_names(label, given, n) for label, given, n in
                      (("state_names", names[0], nx), ("input_names", names[1], nu), ("parameter_names", names[2], npar)))
        if self.objective == "none" and lagrange is None and mayer is None and self.input_rate_weight == 0:
            raise ProblemError("the problem has no objective: give `objective = 'min_time'`, `lagrange`, `mayer`, "
                               "`Q`/`R` or `input_rate_weight`")
        return OCPSpec(
            f=d.F, discrete=self.discrete, nx=nx, nu=nu, np=npar,
            x0_lb=x0_lb, x0_ub=x0_ub, xf_lb=xf_lb, xf_ub=xf_ub, x_lb=x_lb, x_ub=x_ub, u_lb=u_lb, u_ub=u_ub,
            p_lb=p_lb, p_ub=p_ub, min_time=self.objective == "min_time", time_weight=float(self.time_weight),
            T_fixed=None if free_time else (float(self.final_time) if self.final_time is not None else None),
            T_lb=max(T_lb, 1e-6 * time_guess) if free_time else T_lb, T_ub=T_ub,
            lagrange=lagrange, mayer=mayer, path=path, lbg=lbg, ubg=ubg, terminal=terminal, lbh=lbh, ubh=ubh,
            input_rate_weight=float(self.input_rate_weight), x_scale=x_scale, u_scale=u_scale, p_scale=p_scale,
            x_offset=x_offset, time_guess=time_guess, guess=self._guess_function(), p_guess=p_guess,
            state_names=tuple(names[0]), input_names=tuple(names[1]), parameter_names=tuple(names[2]),
            dt=float(self.dt) if self.discrete else None)

    def _parameters(self, npar: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if npar == 0:
            if self.parameters is not None and (not _sized(self.parameters) or len(self.parameters)):
                raise ProblemError("`parameters` given but the dynamics take no parameter p")
            if self.p_bounds is not None:
                raise ProblemError(f"`p_bounds` given ({self.p_bounds!r}) but the dynamics take no parameter p")
            return np.zeros(0), np.zeros(0), np.zeros(0)
        values = vector("parameters", self.parameters, npar, allow_none=False, finite=True) \
            if self.parameters is not None else None
        if self.p_bounds is None:
            if values is None:
                raise ProblemError(f"`parameters` (values of the {npar} parameters) or `p_bounds` must be given")
            return values, values.copy(), values
        lb, ub = bounds_pair("p_bounds", self.p_bounds, npar)
        guess = values if values is not None else np.clip(np.zeros(npar), lb, ub)
        if np.any(guess < lb) or np.any(guess > ub):
            raise ProblemError(f"`parameters` {guess.tolist()} must lie within `p_bounds`")
        return lb, ub, guess

    def _lagrange(self, sx, su, sp, st, search) -> ca.Function | None:
        terms = []
        user = expression_function(self.lagrange, "lagrange", (sx, su, sp, st), ["x", "u", "p", "t"], scalar=True,
                                   search=search)
        if user is not None:
            terms.append(user(sx, su, sp, st))
        if self.Q is not None:
            Q = _weight("Q", self.Q, sx.shape[0])
            r = _reference("reference", self.reference, st, sx.shape[0])
            e = sx - r
            terms.append(ca.mtimes([e.T, ca.DM(Q), e]))
        elif self.reference is not None:
            raise ProblemError("`reference` needs a state weight `Q`")
        if self.R is not None:
            R = _weight("R", self.R, su.shape[0])
            ur = _reference("input_reference", self.input_reference, st, su.shape[0])
            e = su - ur
            terms.append(ca.mtimes([e.T, ca.DM(R), e]))
        elif self.input_reference is not None:
            raise ProblemError("`input_reference` needs an input weight `R`")
        if not terms:
            return None
        return ca.Function("lagrange", [sx, su, sp, st], [sum(terms[1:], terms[0])], ["x", "u", "p", "t"], ["out"])

    def _state_scale(self, nx, x_lb, x_ub, x0_lb, x0_ub, xf_lb, xf_ub) -> tuple[np.ndarray, np.ndarray]:
        offset = np.zeros(nx) if self.x_offset is None else vector("x_offset", self.x_offset, nx, allow_none=False,
                                                                    finite=True)
        if self.x_scale is not None:
            return _positive_scale("x_scale", self.x_scale, nx), offset
        scale = np.ones(nx)
        for i in range(nx):
            ends = [v for v in (x0_lb[i], x0_ub[i], xf_lb[i], xf_ub[i]) if np.isfinite(v)]
            span = max(ends) - min(ends) if len(ends) > 1 else 0.0
            box = [abs(v) for v in (x_lb[i], x_ub[i]) if np.isfinite(v)]
            mags = [abs(v) for v in ends]
            if self.x_offset is None and ends and span > 0 and max(mags) > 1e6 * span:
                offset[i] = ends[0]  # a small move far from the origin: transcribe relative to the start
                scale[i] = span
                continue
            scale[i] = max([span, *box, *mags, 0.0]) or 1.0
            if box and max(box) > 0 and max(box) < scale[i]:
                scale[i] = max(max(box), span) or 1.0
        return scale, offset

    def _guess_function(self):
        g = self.guess
        if g is None or (isinstance(g, str) and g == "linear"):
            return None
        if isinstance(g, str) and g == "constant":
            def constant(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                s = self.spec
                x = np.where(np.isfinite(s.x0_lb), s.x0_lb, 0.0)
                return np.tile(x, (len(t), 1)), np.tile(np.clip(np.zeros(s.nu), s.u_lb, s.u_ub), (len(t), 1))
            return constant
        if hasattr(g, "sample") and hasattr(g, "flow"):
            if g.flow is None:
                raise ProblemError(f"`guess` is a failed solution (status {g.status.value}): it has no trajectory")

            def from_solution(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                T_prev = g.final_time
                x, u = g.flow(np.clip(t * (T_prev / max(t[-1], 1e-300)) if len(t) else t, 0.0, T_prev))
                return x, u
            return from_solution
        if callable(g):
            return _checked_guess(g)
        raise ProblemError(f"`guess` must be 'linear', 'constant', a callable t -> (x, u) or a solution (got {g!r})")

    # ------------------------------------------------------------------ Problem protocol
    def derived_quantities(self, x: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Nothing beyond the states and inputs."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe description (callables by name)."""
        s = self.spec
        from fishocp.core.serialize import jsonable

        return jsonable({"kind": self.kind, "dynamics": self.model.label, "nx": s.nx, "nu": s.nu, "np": s.np,
                         "objective": self.objective, "intervals": self.intervals, "method": self.method,
                         "integrator": self.integrator, "final_time": self.final_time})

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> Self:
        """Build from a problem file: ``model = "package.module:attribute"`` names the dynamics.

        ``path``, ``terminal``, ``lagrange``, ``mayer`` and ``reference`` may be import paths
        too; modules are looked up next to the file first.

        Raises
        ------
        ConfigError
            Unknown keys, a missing ``model``, an import path that does not resolve.
        """
        body = {k: v for k, v in data.items() if k not in FILE_META_KEYS}
        if "model" in body:
            if "dynamics" in body:
                raise ConfigError(f"{where}: give `model` or `dynamics`, not both")
            body["dynamics"] = body.pop("model")
        if "dynamics" not in body:
            raise ConfigError(f"{where}: an `ocp` file needs `model = \"package.module:attribute\"`")
        allowed = {f.name for f in dataclasses.fields(cls) if f.init} - {"search_path", "guess"}
        unknown = sorted(set(body) - allowed)
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed | {'model'})}")
        if not isinstance(body["dynamics"], str):
            raise ConfigError(f"{where}: `model` must be an import path string 'package.module:attribute'")
        folder = str(Path(where).resolve().parent) if where else "."
        body = {k: _from_toml(v) for k, v in body.items()}
        for key in ("x_bounds", "u_bounds", "p_bounds", "x0_bounds", "xf_bounds", "time_bounds", "path_bounds",
                    "terminal_bounds"):
            if key in body and isinstance(body[key], list):
                body[key] = tuple(body[key])
        try:
            return cls(**body, search_path=(folder,))
        except ProblemError as exc:
            raise ProblemError(f"{where}: {exc}") from exc
        except TypeError as exc:
            raise ConfigError(f"{where}: {exc}") from exc

    def replace(self, **changes: Any) -> Self:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_min_time(cls, ocp: MinTimeOCP, *, intervals: int = 100, steps: int | None = None) -> OCP:
        """The minimum-time OCP described by ``ocp`` (what ``MinTimeJerk`` and the BCD depth change give).

        ``min T`` on the model, from ``x0`` to ``xf`` (NaN entries free within ``xf_lb``,
        ``xf_ub``), with the boxes, scales, guess and ``time_min <= T <= time_max`` of ``ocp``.
        """
        tg = float(ocp.time_guess)
        xf = [None if np.isnan(v) else float(v) for v in np.asarray(ocp.xf, float)]
        xf_box = None if not any(v is None for v in xf) else (ocp.xf_lb, ocp.xf_ub)
        return cls(dynamics=ocp.model, x0=np.asarray(ocp.x0, float), xf=xf, xf_bounds=xf_box,
                   x_bounds=(ocp.x_lb, ocp.x_ub), u_bounds=(ocp.u_lb, ocp.u_ub), objective="min_time",
                   time_bounds=(max(1e-6 * tg, float(ocp.time_min)), float(ocp.time_max)), time_guess=tg, intervals=intervals, steps=steps,
                   x_scale=ocp.x_scale, u_scale=ocp.u_scale, x_offset=ocp.x_offset, guess=ocp.guess)


def _from_toml(value: Any) -> Any:
    """TOML has no null: ``"free"`` and ``nan`` entries mean free; ``"inf"`` strings mean infinity."""
    if isinstance(value, list):
        return [_from_toml(v) for v in value]
    if isinstance(value, str) and value in ("inf", "-inf"):
        return float(value)
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def _checked_guess(guess: Any) -> Any:
    """The user's ``guess(t) -> (x, u)``, called through a check: what it raises or returns in the wrong
    form is a ProblemError naming `guess` (the transcriptions read arrays (len(t), nx), (len(t), nu))."""

    def checked(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        try:
            out = guess(t)
            x, u = out
        except Exception as exc:
            raise ProblemError(f"`guess` t -> (x, u) failed on {len(t)} times: {type(exc).__name__}: {exc}") from exc
        return as_real_array("guess (x)", x, finite=False), as_real_array("guess (u)", u, finite=False)
    return checked


def _or_default(given: Any, default: tuple[str, ...]) -> Any:
    """``default`` for names not given (``None``, ``()`` or ``[]``), else what was given (checked later)."""
    return default if given is None or (isinstance(given, (tuple, list)) and len(given) == 0) else given


def _size_hint(a: Any, b: Any, bounds: Any) -> int | None:
    for v in (a, b):
        if _sized(v):
            return len(v)
    if _sized(bounds) and len(bounds) == 2:
        for side in bounds:
            if _sized(side):
                return len(side)
    return None


def _sized(value: Any) -> bool:
    """A sequence or an array of at least one dimension (not a string, not a 0-d array)."""
    if value is None or np.isscalar(value) or isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        return False
    return not (isinstance(value, np.ndarray) and value.ndim == 0)


def _boundary_box(name: str, fixed: np.ndarray, box: Any, x_lb: np.ndarray, x_ub: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The box of an end state: fixed entries are equalities, free ones lie in ``box`` and the path box."""
    n = fixed.size
    b_lb, b_ub = bounds_pair(f"{name}_bounds", box, n)
    lb = np.where(np.isnan(fixed), np.maximum(b_lb, x_lb), fixed)
    ub = np.where(np.isnan(fixed), np.minimum(b_ub, x_ub), fixed)
    if np.any(~np.isfinite(fixed[~np.isnan(fixed)])):
        raise ProblemError(f"`{name}` entries must be finite numbers or None (got {fixed.tolist()})")
    out = (~np.isnan(fixed)) & ((fixed < x_lb) | (fixed > x_ub))
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise ProblemError(f"`{name}[{i}]` = {fixed[i]!r} lies outside `x_bounds` [{x_lb[i]!r}, {x_ub[i]!r}]")
    if np.any(lb > ub):
        i = int(np.flatnonzero(lb > ub)[0])
        raise ProblemError(f"`{name}_bounds` and `x_bounds` leave no room for `{name}[{i}]` ([{lb[i]}, {ub[i]}])")
    return lb, ub


def _scale_from(lb: np.ndarray, ub: np.ndarray, n: int, fallback: np.ndarray | None = None) -> np.ndarray:
    scale = np.ones(n)
    for i in range(n):
        mags = [abs(v) for v in (lb[i], ub[i]) if np.isfinite(v) and v != 0]
        if fallback is not None and i < len(fallback) and fallback[i] != 0:
            mags.append(abs(float(fallback[i])))
        scale[i] = max(mags) if mags else 1.0
    return scale


def _positive_scale(name: str, value: Any, n: int) -> np.ndarray:
    arr = vector(name, value, n, allow_none=False, finite=True)
    if np.any(arr <= 0):
        raise ProblemError(f"`{name}` entries must be > 0 (got {arr.tolist()})")
    return arr


def _weight(name: str, value: Any, n: int) -> np.ndarray:
    """A positive semidefinite tracking weight: scalar (x I), diagonal or n x n matrix."""
    return weight_matrix(name, value, n, definite=False)


def _reference(name: str, value: Any, t: ca.SX, n: int) -> ca.SX:
    if value is None:
        return ca.SX.zeros(n)
    if callable(value) and not isinstance(value, ca.Function):
        try:
            out = value(t)
            out = ca.vertcat(*out) if isinstance(out, (list, tuple)) else out
        except Exception as exc:
            raise ProblemError(f"`{name}` r(t) must build {n} CasADi expressions of the symbol t; calling it failed: "
                               f"{type(exc).__name__}: {exc}") from exc
        if isinstance(out, np.ndarray):
            out = ca.SX(out)
        if not isinstance(out, (ca.SX, ca.DM, ca.MX)) or out.numel() != n:
            raise ProblemError(f"`{name}` r(t) must return {n} CasADi expressions of t")
        return ca.vec(out)
    if isinstance(value, ca.Function):
        if value.n_in() != 1 or value.numel_in(0) != 1 or value.n_out() < 1 or value.numel_out(0) != n:
            raise ProblemError(f"`{name}` Function {value.name()!r} must map the time t (1 input, scalar) to {n} "
                               f"values (got {value.n_in()} input(s), first output of {value.numel_out(0) if value.n_out() else 0})")
        return ca.vec(value(t))
    return ca.DM(vector(name, value, n, allow_none=False, finite=True))


from . import ocp_backend  # noqa: E402,F401  (registers the backends once OCP exists)
