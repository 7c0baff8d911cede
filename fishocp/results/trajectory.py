"""Trajectory solutions of optimal-control problems: arcs, sampling, residuals, export.

A :class:`TrajectorySolution` stores nodes ``t, x, u`` and a flow map that
reproduces the trajectory between nodes exactly as the method that produced it
(closed-form polynomials for the analytic backend, the transcription's own
integrator for numerical backends).
"""
from __future__ import annotations

import enum
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import NoSolution
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution

__all__ = ["ArcKind", "Arc", "Samples", "TrajectoryResiduals", "TrajectorySolution", "structure_name", "ColumnFlow"]


class ColumnFlow:
    """``flow(t) -> (x, u)`` from ``evaluate(t)`` returning the columns ``[x..., u...]``.

    A class rather than a closure so that solutions using it can be pickled and saved.

    Parameters
    ----------
    evaluate
        ``evaluate(t) -> (n, nx + nu)`` array (e.g. a closed-form profile's ``evaluate``).
    nx
        Number of state columns.
    """

    def __init__(self, evaluate: Callable[[np.ndarray], np.ndarray], nx: int) -> None:
        self.evaluate, self.nx = evaluate, nx

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        values = np.asarray(self.evaluate(t))
        return values[:, :self.nx], values[:, self.nx:]


class ArcKind(enum.StrEnum):
    """What holds the input on an arc."""

    UPPER = "upper"
    """Input at its upper bound (``+J`` bang)."""
    LOWER = "lower"
    """Input at its lower bound (``-J`` bang)."""
    BOUNDARY = "boundary"
    """A state constraint is active; the input keeps the state on it ("off" arc of Eq. 5.37)."""
    FREE = "free"
    """Input strictly inside its bounds (interior or singular arc)."""

    @property
    def symbol(self) -> str:
        """Short symbol of the arc kind: ``+``, ``-``, ``0``, ``~``."""
        return {"upper": "+", "lower": "-", "boundary": "0", "free": "~"}[self.value]

    @property
    def word(self) -> str:
        """The arc kind in a structure name: ``max`` (upper bound), ``min`` (lower bound), ``off``, ``free``."""
        return {"upper": "max", "lower": "min", "boundary": "off", "free": "free"}[self.value]


@dataclass(frozen=True)
class Arc:
    """One arc of a trajectory.

    Attributes
    ----------
    kind
        What holds the input.
    start, duration
        Start time and duration, s.
    """

    kind: ArcKind
    start: float
    duration: float

    @property
    def end(self) -> float:
        """End time, s."""
        return self.start + self.duration

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary."""
        return {"kind": self.kind.value, "start": self.start, "duration": self.duration}


_NAMED = {
    "+-+": "bang-bang",
    "+-0-+": "bang-off-bang",
    "+0-0+": "bang-bang-acc",
    "+0-0-0+": "bang-off-bang-acc",
}


def structure_name(arcs: Sequence[Arc], direction: float = 1.0) -> str:
    """Name an arc sequence in words: ``bang-bang`` (+,-,+), ``bang-off-bang`` (+,-,0,-,+, Eq. 5.37), ...

    The four sequences of the jerk-limited plans have their names (``bang-bang``,
    ``bang-off-bang``, ``bang-bang-acc``, ``bang-off-bang-acc``); any other sequence is
    spelled arc by arc with :attr:`ArcKind.word`: ``max`` (input at its upper bound),
    ``min`` (at its lower bound), ``off`` (a state constraint active), ``free`` (interior),
    e.g. ``"free-min-free"``.  ``direction < 0`` (a rise) mirrors the signs first.
    An empty sequence is ``""``.
    """
    flip = {ArcKind.UPPER: ArcKind.LOWER, ArcKind.LOWER: ArcKind.UPPER}
    kinds = [a.kind for a in arcs]
    if direction < 0:
        kinds = [flip.get(k, k) for k in kinds]
    symbols = "".join(k.symbol for k in kinds)
    return _NAMED.get(symbols, "-".join(k.word for k in kinds))


@dataclass(frozen=True)
class Samples:
    """Named arrays of a sampled trajectory: ``samples.t``, ``samples.<state or input name>``.

    ``states`` (n, nx) and ``inputs`` (n, nu) hold the same numbers as arrays, in model order.
    """

    t: np.ndarray
    values: Mapping[str, np.ndarray]
    states: np.ndarray | None = None
    inputs: np.ndarray | None = None

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(f"no sampled quantity {name!r}; have {sorted(self.__dict__['values'])}") from None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the sampled quantities."""
        return tuple(self.values)


@dataclass(frozen=True)
class TrajectoryResiduals:
    """Solver-independent checks of a trajectory.

    The trajectory is re-integrated interval by interval by CVODES (variable-order BDF,
    tolerances 1e-12 on scaled states), independent of the transcription.

    Attributes
    ----------
    dynamics_defect
        Largest scaled mismatch between a node and the re-integration from the previous node;
        NaN when CVODES could not integrate an interval (too many steps for its length, a
        non-finite right-hand side), so :meth:`ok` is False: the dynamics are not verified.
    boundary_defect
        Largest scaled mismatch of the initial and final states.
    input_violation
        Largest amount by which the input leaves its bounds (same unit as the input; 0 when inside).
    state_violation
        Largest amount by which a state leaves its bounds (0 when inside).
    """

    dynamics_defect: float
    boundary_defect: float
    input_violation: float
    state_violation: float
    path_violation: float = 0.0

    def ok(self, tol: float = 1e-6) -> bool:
        """All defects below ``tol`` (scaled) and no bound violated."""
        return (self.dynamics_defect <= tol and self.boundary_defect <= tol and self.input_violation <= 0
                and self.state_violation <= 0 and self.path_violation <= tol)

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dictionary."""
        return jsonable(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class TrajectorySolution(Solution):
    """A solved trajectory.  On failure the arrays are ``None``.

    Attributes
    ----------
    t, x, u
        Nodes: times (n_t,), states (n_t, nx) and inputs (n_t, nu); ``u[k]`` acts
        on ``[t[k], t[k+1])`` (the last row repeats the last input).
    state_names, input_names
        Names from the model.
    structure
        Name of the arc sequence (:func:`structure_name`).
    switch_times
        Interior switching instants, s.
    arcs
        The detected or analytic arcs.
    last_iterate
        On failure, the solver's last iterate ``(t, x, u)`` for diagnosis, else ``None``.
    parameters
        Optimal (or fixed) parameters of a general OCP, else ``None``.
    objective
        Optimal objective value (physical units), when the backend reports one.
    check
        What :meth:`residuals` checks against: an object with ``model``, ``x0``, ``xf`` (NaN
        where free), input/state boxes and ``x_scale`` (optionally ``x_offset`` and a path
        constraint Function ``path(x, u, t)`` with ``lbg``, ``ubg``, ``path_at_end``);
        ``None`` means ``problem.ocp()``.
    """

    t: np.ndarray | None = None
    x: np.ndarray | None = None
    u: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    structure: str | None = None
    switch_times: np.ndarray | None = None
    arcs: tuple[Arc, ...] = ()
    last_iterate: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    flow: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = field(default=None, repr=False, compare=False)
    parameters: np.ndarray | None = None
    objective: float | None = None
    check: Any = field(default=None, repr=False, compare=False)

    @property
    def final_time(self) -> float | None:
        """Duration of the move, s (``None`` on failure)."""
        return None if self.t is None else float(self.t[-1] - self.t[0])

    def sample(self, t: ArrayLike) -> Samples:
        """States and inputs at times ``t`` (s), with the method's own interpolation.

        Raises
        ------
        NoSolution
            When the solve failed (there is no trajectory).
        """
        tt = self._times(t)
        x, u = self.flow(tt)
        values = {n: x[:, i] for i, n in enumerate(self.state_names)}
        values.update({n: u[:, i] for i, n in enumerate(self.input_names)})
        derived = getattr(self.problem, "derived_quantities", None)
        if derived is not None:
            values.update(derived(x, u))
        return Samples(tt, values, states=x, inputs=u)

    @property
    def kinematics(self) -> Callable[[ArrayLike], np.ndarray]:
        """``kinematics(t)``: position, velocity and acceleration at ``t``, (n, 3), for :func:`fishocp.results.compare`.

        Only solutions of problems that define ``kinematics(x, u)`` (the seed's moves) have
        it; ``hasattr(solution, "kinematics")`` is false for a general OCP.
        """
        if not callable(getattr(self.problem, "kinematics", None)):
            raise AttributeError(f"{type(self.problem).__name__} solutions have no kinematics (position, velocity, "
                                 "acceleration): the problem does not define them")

        def kinematics(t: ArrayLike) -> np.ndarray:
            tt = self._times(t)
            x, u = self.flow(tt)
            return self.problem.kinematics(x, u)
        return kinematics

    def _times(self, t: ArrayLike) -> np.ndarray:
        """``t`` as a 1-D float array of finite times; NoSolution on a failed solve."""
        if self.flow is None:
            raise NoSolution(f"no trajectory: the solve ended with status {self.status.value}")
        from fishocp.core.validation import as_real_array

        tt = np.atleast_1d(as_real_array("t", t))
        if tt.ndim != 1:
            from fishocp.core.errors import ProblemError

            raise ProblemError(f"`t` must be a time or a 1-D array of times, s (got shape {tt.shape})")
        return tt

    def residuals(self) -> TrajectoryResiduals:
        """Re-integrate and check dynamics, boundary conditions and bounds (solver-independent).

        Every interval is integrated from its start node by CVODES (variable-order
        BDF, relative and absolute tolerance 1e-12 on scaled states) under the
        interval's input -- constant, or the boundary feedback law on boundary arcs.
        """
        if self.x is None:
            raise NoSolution(f"no trajectory: the solve ended with status {self.status.value}")
        ocp = self.check if self.check is not None else self.problem.ocp()
        xs = ocp.x_scale
        off = np.asarray(getattr(ocp, "x_offset", np.zeros_like(xs)), float)
        h = np.diff(self.t)
        ends = np.empty((len(h), ocp.model.nx))
        if getattr(ocp.model, "discrete", False):  # a discrete step: the defect is the step itself
            if len(h):
                ends[:] = np.asarray(ocp.model.f.map(len(h))(self.x[:-1].T, self.u[:-1].T)).T
        else:
            laws = getattr(self.flow, "laws", {}) or {}
            groups: dict[int | None, list[int]] = {}
            for k in range(len(h)):
                law = laws.get(k)
                groups.setdefault(None if law is None else id(law), []).append(k)
            law_by_id = {id(law): law for law in laws.values()}
            for key, idx in groups.items():
                step = _reintegrator(ocp.model, xs, off, law_by_id.get(key)).map(len(idx))
                p = np.vstack([self.u[idx].T, h[idx][None, :]])
                try:
                    ends[idx] = (np.asarray(step(x0=((self.x[idx] - off) / xs).T, p=p)["xf"]).T) * xs + off
                except RuntimeError:  # CVODES stopped (too many steps, a non-finite right-hand side): unknown
                    ends[idx] = np.nan
        defect = float(np.max(np.abs(ends - self.x[1:]) / xs)) if len(h) else 0.0
        with np.errstate(invalid="ignore"):
            e0 = np.abs(self.x[0] - np.asarray(ocp.x0, float)) / xs
            ef = np.abs(self.x[-1] - np.asarray(ocp.xf, float)) / xs
            bc = float(max(np.nanmax(np.append(e0, 0.0)), np.nanmax(np.append(ef, 0.0))))
            u_viol = float(max(0.0, np.max(self.u - ocp.u_ub), np.max(ocp.u_lb - self.u)))
            x_viol = float(max(0.0, np.nanmax(self.x - ocp.x_ub), np.nanmax(ocp.x_lb - self.x)))
        path_viol = 0.0
        path = getattr(ocp, "path", None)
        if path is not None and len(self.t):
            g = np.atleast_2d(np.asarray(path.map(len(self.t))(self.x.T, self.u.T, self.t[None, :]), float))
            lbg = np.asarray(ocp.lbg, float)[:, None]
            ubg = np.asarray(ocp.ubg, float)[:, None]
            cols = slice(None) if getattr(ocp, "path_at_end", True) else slice(0, len(self.t) - 1)
            with np.errstate(invalid="ignore"):
                path_viol = float(max(0.0, np.nanmax((g - ubg)[:, cols]), np.nanmax((lbg - g)[:, cols])))
        return TrajectoryResiduals(defect, bc, u_viol, x_viol, path_viol)

    def unit_table(self) -> dict[str, str]:
        """Units of the report's keys: times in s; states and inputs in the model's units."""
        units = {**super().unit_table(), "final_time": "s", "switch_times": "s", "arcs.start": "s", "arcs.duration": "s"}
        model_units = getattr(getattr(self.problem, "model", None), "units", None)
        if isinstance(model_units, dict):
            units.update({f"trajectory.{k}": v for k, v in model_units.items()})
        return units

    def to_dict(self, *, samples: bool = False) -> dict[str, Any]:
        """JSON-safe dictionary; ``samples=True`` adds the node arrays."""
        out = super().to_dict()
        out.update(
            final_time=self.final_time,
            structure=self.structure,
            switch_times=self.switch_times,
            arcs=[a.to_dict() for a in self.arcs],
        )
        if samples and self.t is not None:
            out["trajectory"] = {"t": self.t, **{n: self.x[:, i] for i, n in enumerate(self.state_names)},
                                 **{n: self.u[:, i] for i, n in enumerate(self.input_names)}}
        return jsonable(out)

    def plot(self, ax: Any = None) -> Any:
        """Draw the trajectory (see :func:`fishocp.plot.plot_trajectory`); returns the axes."""
        if self.flow is None or self.t is None:
            raise NoSolution(f"no figure: the solve ended with status {self.status.value} and has no trajectory")
        from fishocp.plot.trajectory import plot_trajectory

        return plot_trajectory(self, ax=ax)


def _reintegrator(model: Any, x_scale: np.ndarray, x_offset: np.ndarray, law: Any = None) -> Any:
    """CVODES over one interval of length ``h`` (a parameter), in scaled states, ``p = [u, h]``."""
    import casadi as ca

    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    h = ca.SX.sym("h")
    x_phys = x_offset + x * x_scale
    u_used = law(x_phys) if law is not None else u
    ode = h * model.f(x_phys, u_used) / x_scale
    dae = {"x": x, "p": ca.vertcat(u, h), "ode": ode}
    return ca.integrator("residual_flow", "cvodes", dae, 0.0, 1.0, {"reltol": 1e-12, "abstol": 1e-12})
