"""Minimum-time motion of the jerk-limited triple integrator (Eq. 5.25, 5.28-5.37), between any states.

Solved by the ``analytic`` backend (the closed form of :mod:`fishocp.methods.jerk_profiles`,
for this exact problem class only) or numerically (``ipopt``, ``fatrop``: any problem that
describes itself by ``ocp()``, solved through :class:`fishocp.OCP`).  Several axes that
finish together: :meth:`MinTimeJerk.synchronized`; a lower bound of the duration: the field
``minimum_duration``; an exact duration: :meth:`MinTimeJerk.solve_duration`; many problems at
once: :meth:`MinTimeJerk.batch`.  Position limits are checked against the profile (as Ruckig
does), not planned around by the closed form; the numerical backends impose them as bounds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Problem
from fishocp.core.validation import require_finite, require_nonnegative, require_positive, require_real
from fishocp.methods.jerk_general import float_range_reason, solve_general, target_reachable
from fishocp.methods.jerk_profiles import solve_profile
from fishocp.methods.min_time_ocp import MinTimeOCP
from fishocp.models.triple_integrator import TripleIntegrator

from . import ocp_backend  # noqa: F401  (registers the numerical backends)
from .min_time_jerk_batch import FIELD_NAMES, MinTimeBatch, RestGuess, batch, quintic_guess
from .ocp import OCP

__all__ = ["MinTimeJerk", "MinTimeBatch", "SynchronizedPlan", "AnalyticOptions", "solve_analytic"]


@dataclass(frozen=True)
class MinTimeJerk(Problem):
    """Minimum-time move of ``p''' = j`` with ``|j| <= J`` and velocity and acceleration bounds.

    The virtual model of the BCD (Eq. 5.25); the seed's bang-bang (Eq. 5.34) and
    bang-off-bang (Eq. 5.37) profiles are its rest-to-rest solutions when the
    acceleration bound is inactive.  Start and target may move (velocity and acceleration),
    and the bounds may be asymmetric.

    Parameters
    ----------
    start, target
        Initial and final positions, m (depth for the BCD).  Either order.
    jerk_max
        Jerk bound ``J``, m/s^3 (the ``û_max K_s`` of Eq. 5.27).
    velocity_max
        Upper velocity bound, m/s (the ``x2max K_s`` of Eq. 5.36); ``inf`` for none.  Alone it
        is the symmetric bound ``|v| <= velocity_max``.
    acceleration_max
        Upper acceleration bound, m/s^2; ``inf`` for none (symmetric when alone).
    start_velocity, start_acceleration
        The state at ``t = 0``, m/s and m/s^2 (default rest).  A start outside the bounds (or one
        that cannot avoid leaving them) is first braked back; see :meth:`solve`'s status.
    target_velocity, target_acceleration
        The state to arrive in, m/s and m/s^2 (default rest); within the bounds.
    velocity_min, acceleration_min
        Lower bounds, m/s and m/s^2 (< 0; ``-inf`` for none); ``None``: ``-velocity_max``,
        ``-acceleration_max``.
    position_min, position_max
        Position limits, m (default none).  Start and target must lie within them; the analytic
        backend checks its profile against them (a profile leaving them is an error naming the
        limit, like Ruckig's ``ErrorPositionalLimits``), the numerical backends impose them.
    minimum_duration
        Lower bound of the duration, s (default 0; Ruckig's ``minimum_duration``): the move is the
        shortest one of at least this duration that reaches the target within the bounds.

    Examples
    --------
    >>> sol = MinTimeJerk(5.0, 5.05, jerk_max=3.955e-3, velocity_max=0.0208).solve()
    >>> sol.structure, round(sol.final_time, 3)
    ('bang-bang', 7.396)
    >>> moving = MinTimeJerk(5.2, 6.0, jerk_max=3.955e-3, velocity_max=0.0208, start_velocity=0.01)
    >>> sol = moving.solve()
    >>> sol.structure, round(sol.final_time, 2)
    ('bang-off-bang', 41.61)
    """

    kind: ClassVar[str] = "min_time_jerk"

    start: float
    target: float
    jerk_max: float
    velocity_max: float = math.inf
    acceleration_max: float = math.inf
    start_velocity: float = 0.0
    start_acceleration: float = 0.0
    target_velocity: float = 0.0
    target_acceleration: float = 0.0
    velocity_min: float | None = None
    acceleration_min: float | None = None
    position_min: float = -math.inf
    position_max: float = math.inf
    minimum_duration: float = 0.0

    def __post_init__(self) -> None:
        for name in ("start", "target", "start_velocity", "start_acceleration", "target_velocity",
                     "target_acceleration"):
            require_finite(name, getattr(self, name))
        require_positive("jerk_max", self.jerk_max)
        require_positive("velocity_max", self.velocity_max, allow_inf=True)
        require_positive("acceleration_max", self.acceleration_max, allow_inf=True)
        for name in ("velocity_min", "acceleration_min"):
            value = getattr(self, name)
            if value is not None and not require_real(name, value) < 0:
                raise ProblemError(f"`{name}` must be < 0 (-inf allowed), or omitted for the symmetric bound "
                                   f"(got {value!r})")
        for name in ("position_min", "position_max"):
            if math.isnan(require_real(name, getattr(self, name))):
                raise ProblemError(f"`{name}` must be a number (+-inf for none), got nan")
        if not self.position_min < self.position_max:
            raise ProblemError(f"`position_min` must be < `position_max` (got {self.position_min!r} and "
                               f"{self.position_max!r})")
        for name in ("start", "target"):
            value = getattr(self, name)
            if not self.position_min <= value <= self.position_max:
                raise ProblemError(f"`{name}` = {value!r} m lies outside the position limits "
                                   f"[{self.position_min!r}, {self.position_max!r}]")
        require_nonnegative("minimum_duration", self.minimum_duration)
        require_finite("minimum_duration", self.minimum_duration)
        vmin, vmax = self.velocity_bounds
        amin, amax = self.acceleration_bounds
        for name, value, lo, hi, unit in (("target_velocity", self.target_velocity, vmin, vmax, "m/s"),
                                          ("target_acceleration", self.target_acceleration, amin, amax, "m/s^2")):
            if not lo <= value <= hi:
                raise ProblemError(f"`{name}` = {value!r} {unit} lies outside the bounds [{lo!r}, {hi!r}]: "
                                   "the target must be a state the move may end in")
        if (self.start, self.start_velocity, self.start_acceleration) == (
                self.target, self.target_velocity, self.target_acceleration):
            raise ProblemError(f"`target` must differ from `start` (both {self.start!r} with the same velocity and "
                               "acceleration): there is no move to plan")
        out_of_range = float_range_reason(self.start, self.target, self.jerk_max, vmax, vmin, FIELD_NAMES)
        if out_of_range:
            raise ProblemError(out_of_range)
        if not target_reachable(float(self.target_velocity), float(self.target_acceleration), float(self.jerk_max),
                                vmax, vmin) or self.needs_brake:
            self.profile()  # a ProblemError naming the field when no profile exists

    def to_dict(self) -> dict:
        """JSON/TOML-safe description; fields left at "none" (symmetric lower bounds, no position
        limits, no minimum duration) are omitted."""
        unset = {"position_min": -math.inf, "position_max": math.inf, "minimum_duration": 0.0}
        return {k: v for k, v in super().to_dict().items() if v is not None and not (k in unset and v in (unset[k], str(unset[k])))}

    # ------------------------------------------------------------------ derived data
    @property
    def velocity_bounds(self) -> tuple[float, float]:
        """``(v_min, v_max)``, m/s."""
        return (-float(self.velocity_max) if self.velocity_min is None else float(self.velocity_min)), float(self.velocity_max)

    @property
    def acceleration_bounds(self) -> tuple[float, float]:
        """``(a_min, a_max)``, m/s^2."""
        lo = -float(self.acceleration_max) if self.acceleration_min is None else float(self.acceleration_min)
        return lo, float(self.acceleration_max)

    @property
    def start_state(self) -> np.ndarray:
        """``[position, velocity, acceleration]`` at ``t = 0``."""
        return np.array([self.start, self.start_velocity, self.start_acceleration], dtype=float)

    @property
    def target_state(self) -> np.ndarray:
        """``[position, velocity, acceleration]`` to arrive in."""
        return np.array([self.target, self.target_velocity, self.target_acceleration], dtype=float)

    @property
    def position_bounds(self) -> tuple[float, float]:
        """``(p_min, p_max)``, m."""
        return float(self.position_min), float(self.position_max)

    @property
    def rest_to_rest(self) -> bool:
        """Start and target at rest with symmetric bounds: the seed's problem (Eq. 5.33-5.37)."""
        return (self.start_velocity == self.start_acceleration == self.target_velocity == self.target_acceleration
                == 0.0 and self.velocity_bounds[0] == -self.velocity_max
                and self.acceleration_bounds[0] == -self.acceleration_max)

    @property
    def needs_brake(self) -> bool:
        """Whether the start violates a bound, or cannot avoid violating one (the velocity overshoots)."""
        (vmin, vmax), (amin, amax) = self.velocity_bounds, self.acceleration_bounds
        v, a, J = self.start_velocity, self.start_acceleration, self.jerk_max
        return not (vmin <= v <= vmax and amin <= a <= amax and (a <= 0 or v + a * a / (2 * J) <= vmax)
                    and (a >= 0 or v - a * a / (2 * J) >= vmin))

    def _brake_reason(self) -> str:
        """Which bound the start violates, or cannot avoid violating, with the fields named."""
        (vmin, vmax), (amin, amax) = self.velocity_bounds, self.acceleration_bounds
        v, a, J = self.start_velocity, self.start_acceleration, self.jerk_max
        if not vmin <= v <= vmax:
            return f"`start_velocity` = {v!r} m/s lies outside [`velocity_min`, `velocity_max`] = [{vmin!r}, {vmax!r}]"
        if not amin <= a <= amax:
            return (f"`start_acceleration` = {a!r} m/s^2 lies outside [`acceleration_min`, `acceleration_max`] = "
                    f"[{amin!r}, {amax!r}]")
        peak, bound, name = (v + a * a / (2 * J), vmax, "velocity_max") if a > 0 else (v - a * a / (2 * J), vmin,
                                                                                         "velocity_min")
        return (f"`start_velocity` = {v!r} m/s with `start_acceleration` = {a!r} m/s^2 reaches {peak!r} m/s even "
                f"at full jerk `jerk_max` = {J!r} m/s^3, beyond `{name}` = {bound!r}")

    @property
    def limits(self) -> tuple[float, float, float, float, float]:
        """``(jerk_max, v_max, v_min, a_max, a_min)`` as the profile functions take them."""
        (vmin, vmax), (amin, amax) = self.velocity_bounds, self.acceleration_bounds
        return self.jerk_max, vmax, vmin, amax, amin

    @property
    def model(self) -> TripleIntegrator:
        """The triple integrator of Eq. 5.25."""
        return TripleIntegrator()

    @property
    def distance(self) -> float:
        """``|target - start|``, m."""
        return abs(self.target - self.start)

    def profile(self):
        """The closed-form profile: :class:`~fishocp.methods.jerk_profiles.JerkProfile` rest to rest,
        else :class:`~fishocp.methods.jerk_general.Profile`.

        Raises
        ------
        ProblemError
            No profile reaches the target within the bounds (names the field).
        """
        if self.rest_to_rest:
            profile = solve_profile(self.start, self.target, self.jerk_max, self.acceleration_max, self.velocity_max)
            if not 0.0 < profile.final_time < math.inf:  # magnitudes whose closed form leaves float64
                raise ProblemError(f"the closed form leaves the float64 range for the move from `start` = {self.start!r} m to "
                                   f"`target` = {self.target!r} m with `jerk_max` = {self.jerk_max!r} m/s^3, "
                                   f"`velocity_max` = {self.velocity_max!r} m/s and `acceleration_max` = "
                                   f"{self.acceleration_max!r} m/s^2; rescale the units")
            return profile
        return solve_general(self.start, self.start_velocity, self.start_acceleration, self.target,  # as given:
                             self.target_velocity, self.target_acceleration, *self.limits,  # floats go straight
                             names=FIELD_NAMES)  # to the kernel

    # ------------------------------------------------------------------ numerical description
    def ocp(self) -> MinTimeOCP:
        """The problem as a generic minimum-time OCP, for numerical backends.

        Raises :class:`~fishocp.ProblemError` when the start violates a bound (a transcription
        cannot start outside its box; the analytic backend brakes such a start back).

        The initial guess does not use the closed form: rest to rest it is a quintic blend
        over 1.5 times a lower bound of the final time; otherwise the quintic that matches
        position, velocity and acceleration at both ends over 1.5 times a lower bound.
        """
        if self.needs_brake:
            raise ProblemError(f"{self._brake_reason()}: the numerical backends need a start inside the bounds "
                               "(the analytic backend brakes it back first)")
        if not self.rest_to_rest:
            return self._moving_ocp()
        d = self.target - self.start
        v_peak = min(self.velocity_max, (self.distance * math.sqrt(self.jerk_max) / 2) ** (2 / 3))
        a_peak = min(self.acceleration_max, math.sqrt(v_peak * self.jerk_max))
        t_lower = 4 * (self.distance / (2 * self.jerk_max)) ** (1 / 3)
        t_guess = 1.5 * max(t_lower, self.distance / v_peak, self.minimum_duration)
        return MinTimeOCP(
            model=self.model,
            x0=np.array([self.start, 0.0, 0.0]),
            xf=np.array([self.target, 0.0, 0.0]),
            u_lb=np.array([-self.jerk_max]),
            u_ub=np.array([self.jerk_max]),
            x_lb=np.array([self.position_min, -self.velocity_max, -self.acceleration_max]),
            x_ub=np.array([self.position_max, self.velocity_max, self.acceleration_max]),
            x_scale=np.array([self.distance, v_peak, a_peak]),
            x_offset=np.array([self.start, 0.0, 0.0]),  # positions relative to the start: a small move far out stays exact
            u_scale=np.array([self.jerk_max]),
            time_guess=t_guess,
            guess=RestGuess(self.start, d, t_guess, self.jerk_max), time_min=float(self.minimum_duration),
        )

    def _moving_ocp(self) -> MinTimeOCP:
        (vmin, vmax), (amin, amax) = self.velocity_bounds, self.acceleration_bounds
        J = self.jerk_max
        x0, xf = self.start_state, self.target_state
        d = self.target - self.start
        v_bound = max(vmax, -vmin)
        v_free = (abs(d) * math.sqrt(J) / 2) ** (2 / 3)  # peak of the unconstrained rest-to-rest move
        v_peak = max(min(v_free, v_bound), abs(x0[1]), abs(xf[1]), 1e-300)
        a_peak = max(min(max(amax, -amin), math.sqrt(v_peak * J)), abs(x0[2]), abs(xf[2]), 1e-300)
        # lower bounds of T: the distance at the largest speed, the velocity and acceleration changes
        t_lower = max(abs(d) / v_bound if math.isfinite(v_bound) else 0.0, abs(xf[2] - x0[2]) / J,
                      2 * math.sqrt(abs(xf[1] - x0[1]) / J), 4 * (abs(d) / (2 * J)) ** (1 / 3) / 4)
        t_guess = 1.5 * max(t_lower, self.minimum_duration, 1e-300)
        scale = max(abs(d), v_peak * t_guess, 1e-300)
        return MinTimeOCP(
            model=self.model, x0=x0, xf=xf,
            u_lb=np.array([-J]), u_ub=np.array([J]),
            x_lb=np.array([self.position_min, vmin, amin]), x_ub=np.array([self.position_max, vmax, amax]),
            x_scale=np.array([scale, v_peak, a_peak]),
            x_offset=np.array([self.start, 0.0, 0.0]),
            u_scale=np.array([J]), time_guess=t_guess, guess=quintic_guess(x0, xf, t_guess, J),
            time_min=float(self.minimum_duration))

    def to_ocp(self, intervals: int = 100) -> OCP:
        """The same move as a general :class:`fishocp.OCP` (what the numerical backends solve).

        Raises
        ------
        ProblemError
            The start violates a bound: a transcription cannot start outside its box (the
            analytic backend brakes such a start back).
        """
        return OCP.from_min_time(self.ocp(), intervals=intervals)

    def kinematics(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Position, velocity, acceleration: the states themselves, (n, 3)."""
        return np.asarray(x)[:, :3]

    def derived_quantities(self, x: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Nothing beyond states and jerk."""
        return {}

    # ------------------------------------------------------------------ several problems
    batch = classmethod(batch)

    def solve_duration(self, duration: float):
        """The move taking exactly ``duration`` s (at least the minimum time): see
        :func:`~fishocp.problems.min_time_jerk_analytic.solve_duration`."""
        from .min_time_jerk_analytic import solve_duration

        return solve_duration(self, duration)

    @classmethod
    def synchronized(cls, axes, mode: str = "time"):
        """Several axes that finish together (``mode`` ``"time"`` or ``"phase"``): see
        :func:`~fishocp.problems.min_time_jerk_analytic.synchronize_axes`."""
        from .min_time_jerk_analytic import synchronize_axes

        return synchronize_axes(axes, mode)


from .min_time_jerk_analytic import AnalyticOptions, SynchronizedPlan, solve_analytic  # noqa: E402  (registers the backend)
