"""Minimum-time depth change of the nonlinear BCD (Sec. 5.2.3-5.2.4, Eq. 5.16, 5.24-5.27, 5.36).

Safety factors
--------------
The seed applies ``K_s`` both to the jerk (Eq. 5.27) and to the velocity
(Eq. 5.36).  Its figures fit only one reading: with Table 5.2, ``J = K_s |c1|
u_max / (P_atm + rho g z0) = 3.955e-3 m/s^3`` at 5 m, and the 5 -> 5.05 m move of
Fig. 5.11 peaks at ``J (T/4)^2 = 0.0135 m/s``.  That is below ``x2max = 0.0208
m/s`` but above ``K_s x2max = 0.0063 m/s``: Fig. 5.11 is bang-bang only if the
velocity bound is *not* scaled by ``K_s``.  Hence the defaults
``input_safety = K_s = 0.3`` (jerk and input) and ``velocity_safety = 1``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Problem
from fishocp.core.serialize import jsonable
from fishocp.core.validation import require_finite, require_in
from fishocp.methods.min_time_ocp import MinTimeOCP
from fishocp.models.bcd import BCD, BCDParams
from fishocp.problems.min_time_jerk import MinTimeJerk
from fishocp.problems.ocp import OCP

__all__ = ["BCDMinTimeDepthChange", "FeasibilityReport"]


@dataclass(frozen=True)
class BCDMinTimeDepthChange(Problem):
    """Fastest move of the nonlinear BCD from neutral rest at ``start`` to neutral rest at ``target``.

    ``min T`` subject to Eq. 5.16, ``|u| <= input_safety * u_max``, ``|zdot| <=
    velocity_safety * x2max`` (Eq. 5.24), ``z >= 0`` and a non-negative gas
    volume.  The device is neutral at ``start`` with ``V3 = 0`` (``V_in`` by
    Eq. 5.17) and must end neutral at ``target``.

    Parameters
    ----------
    start, target
        Depths, m (positive down, >= 0).
    params
        Device parameters; default :meth:`BCDParams.seed` (its ``z_eq`` is replaced by ``start``).
    input_safety
        Fraction of ``u_max`` the input may use (the ``K_s`` of Eq. 5.27), in (0, 1].
    velocity_safety
        Fraction of ``x2max`` the speed may reach (Eq. 5.36), in (0, 1].
    """

    kind: ClassVar[str] = "bcd_min_time_depth_change"
    derived_problems: ClassVar[tuple[str, ...]] = ("virtual", "safe_virtual")

    start: float
    target: float
    params: BCDParams = field(default_factory=BCDParams.seed)
    input_safety: float = 0.3
    velocity_safety: float = 1.0

    def __post_init__(self) -> None:
        for name in ("start", "target"):
            depth = require_finite(name, getattr(self, name))
            if depth < 0:
                raise ProblemError(f"`{name}` must be a depth >= 0 m (z is positive down; got {depth!r}, above the surface)")
        if self.start == self.target:
            raise ProblemError(f"`target` must differ from `start` (both {self.start!r} m)")
        if not isinstance(self.params, BCDParams):
            raise ProblemError(f"`params` must be a BCDParams (got {type(self.params).__name__})")
        require_in("input_safety", self.input_safety, 0.0, 1.0)
        require_in("velocity_safety", self.velocity_safety, 0.0, 1.0)

    @property
    def model(self) -> BCD:
        """The BCD, neutral at ``start`` with zero gas increment."""
        return BCD(self.params.replace(z_eq=self.start))

    @property
    def input_bound(self) -> float:
        """``input_safety * u_max``, m^3/s."""
        return self.input_safety * self.params.u_max

    @property
    def velocity_bound(self) -> float:
        """``velocity_safety * x2max``, m/s (Eq. 5.24 with the full ``u_max``)."""
        return self.velocity_safety * self.model.max_descent_velocity()

    def virtual(self) -> MinTimeJerk:
        """The virtual triple-integrator problem of Eq. 5.25-5.27 for the same move.

        The jerk bound is Eq. 5.27 at the start depth, ``input_safety |c1| u_max /
        (P_atm + rho g z0)``; the velocity bound is :attr:`velocity_bound`.
        """
        jerk = self.model.jerk_bound(self.start, safety=self.input_safety)
        return MinTimeJerk(self.start, self.target, jerk_max=jerk, velocity_max=self.velocity_bound)

    def safe_virtual(self, samples: int = 2001) -> MinTimeJerk:
        """The fastest virtual plan whose inverse dynamics respect this problem's bounds.

        The jerk bound of :meth:`virtual` comes from a linearisation that drops
        the gas-compression term of Eq. 5.26, so the plan may ask the plant for
        more than ``input_safety * u_max``.  Here the velocity bound is capped
        at ``0.9`` of the speed the allowed input can hold (Eq. 5.24 with
        ``input_safety * u_max``) and the jerk bound is bisected until
        :meth:`check_feasibility` passes with 0.5 % to spare (the check samples
        the plan; the margin covers peaks between samples), to 1e-6 of the bound
        (a plan at most that much slower than the tightest safe one).  Used as the
        initial guess of the nonlinear OCP; useful on its own as a conservative analytic plan.
        """
        base = self.virtual()
        v_hold = self.model.max_descent_velocity(self.input_bound)
        velocity = min(base.velocity_max, 0.9 * v_hold)

        def fits(jerk: float) -> bool:
            plan = MinTimeJerk(self.start, self.target, jerk_max=jerk, velocity_max=velocity).solve("analytic")
            report = self.check_feasibility(plan, samples)
            return (report.peak_input_ratio <= 0.995 * report.input_limit_ratio
                    and report.peak_velocity_ratio <= report.velocity_limit_ratio)

        hi, lo = base.jerk_max, 0.0
        if fits(hi):
            return MinTimeJerk(self.start, self.target, jerk_max=hi, velocity_max=velocity)
        while hi - lo > 1e-6 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fits(mid) else (lo, mid)
        if lo == 0.0:
            raise ProblemError("no jerk-limited plan respects the input bound; the move may be infeasible")
        return MinTimeJerk(self.start, self.target, jerk_max=lo, velocity_max=velocity)

    def ocp(self) -> MinTimeOCP:
        """The problem as a generic minimum-time OCP (scaled; guess from :meth:`safe_virtual`).

        Computed once per problem object (the bisection of :meth:`safe_virtual`
        dominates the cost of a warm-started re-solve otherwise).
        """
        return self._ocp

    @cached_property
    def _ocp(self) -> MinTimeOCP:
        model = self.model
        x0, _ = model.equilibrium(self.start)
        xf, _ = model.equilibrium(self.target)
        plan = self.safe_virtual().solve("analytic")
        t_plan = plan.final_time

        def guess(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            k = plan.sample(t)
            gas, rate = model.inverse_dynamics_many(k.position, k.velocity, k.acceleration, k.jerk)
            return np.column_stack([k.position, k.velocity, gas]), rate.reshape(-1, 1)

        u_b, v_b = self.input_bound, self.velocity_bound
        gas_scale = max(abs(xf[2]), u_b * t_plan / 4)
        return MinTimeOCP(
            model=model,
            x0=x0,
            xf=xf,
            u_lb=np.array([-u_b]),
            u_ub=np.array([u_b]),
            x_lb=np.array([0.0, -v_b, -model.params.surface_volume]),
            x_ub=np.array([np.inf, v_b, np.inf]),
            x_scale=np.array([max(abs(self.target - self.start), 0.01 * max(self.start, self.target), 1e-3), v_b, gas_scale]),
            u_scale=np.array([u_b]),
            time_guess=t_plan,
            guess=guess,
            time_max=1.05 * t_plan,  # the safe plan is feasible: the optimum is no longer
        )

    def to_ocp(self, intervals: int = 100) -> OCP:
        """The same move as a general :class:`fishocp.OCP` (what the numerical backends solve)."""
        return OCP.from_min_time(self.ocp(), intervals=intervals)

    def kinematics(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Depth, velocity and acceleration (from ``f``), (n, 3)."""
        x = np.asarray(x)
        accel = self.model.rhs_many(x, u)[:, 1]
        return np.column_stack([x[:, 0], x[:, 1], accel])

    def derived_quantities(self, x: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """``acceleration`` (m/s^2) from the model's own ``f``."""
        return {"acceleration": self.model.rhs_many(x, u)[:, 1]}

    def report(self, solution: Any) -> dict[str, Any]:
        """The feasibility of ``solution`` on this nonlinear BCD (see :meth:`check_feasibility`)."""
        if getattr(solution, "flow", None) is None:
            return {}
        return {"feasibility": self.check_feasibility(solution).to_dict()}

    def check_feasibility(self, solution: Any, samples: int = 2001) -> FeasibilityReport:
        """What the nonlinear BCD needs to follow a planned depth trajectory.

        For a :class:`MinTimeJerk` plan (position, velocity, acceleration, jerk)
        the gas volume and rate follow from the inverse dynamics of Eq. 5.16
        (:attr:`BCD.inverse_dynamics`); for a BCD solution they are read off it.

        Parameters
        ----------
        solution
            A solved trajectory of this problem or of :meth:`virtual`.
        samples
            Number of evenly spaced sample times.
        """
        if solution.flow is None:
            raise ProblemError(f"`solution` has no trajectory (status {solution.status.value})")
        model = self.model
        t = np.linspace(0.0, solution.final_time, samples)
        s = solution.sample(t)
        if isinstance(solution.problem, MinTimeJerk):
            gas, rate = model.inverse_dynamics_many(s.position, s.velocity, s.acceleration, s.jerk)
            velocity = s.velocity
        else:
            gas, rate, velocity = s.gas_volume, s.gas_rate, s.velocity
        x2max = model.max_descent_velocity()
        u_ratio = np.abs(rate) / self.params.u_max
        v_ratio = np.abs(velocity) / x2max
        return FeasibilityReport(
            t=t, gas_volume=gas, gas_rate=rate,
            peak_input_ratio=float(u_ratio.max()), peak_input_time=float(t[u_ratio.argmax()]),
            peak_velocity_ratio=float(v_ratio.max()), peak_velocity_time=float(t[v_ratio.argmax()]),
            input_limit_ratio=self.input_safety, velocity_limit_ratio=self.velocity_safety)


@dataclass(frozen=True)
class FeasibilityReport:
    """Input and speed a depth trajectory demands of the nonlinear BCD.

    Attributes
    ----------
    t
        Sample times, s.
    gas_volume, gas_rate
        The ``V3`` (m^3) and ``u`` (m^3/s) the plant needs along the trajectory.
    peak_input_ratio, peak_input_time
        ``max |u| / u_max`` and when it occurs (s).
    peak_velocity_ratio, peak_velocity_time
        ``max |zdot| / x2max`` and when it occurs (s).
    input_limit_ratio, velocity_limit_ratio
        The problem's allowed ratios (``input_safety``, ``velocity_safety``).
    """

    t: np.ndarray
    gas_volume: np.ndarray
    gas_rate: np.ndarray
    peak_input_ratio: float
    peak_input_time: float
    peak_velocity_ratio: float
    peak_velocity_time: float
    input_limit_ratio: float
    velocity_limit_ratio: float

    @property
    def input_ok(self) -> bool:
        """Whether the needed input stays within ``input_safety * u_max`` (1e-9 relative slack)."""
        return self.peak_input_ratio <= self.input_limit_ratio * (1 + 1e-9)

    @property
    def velocity_ok(self) -> bool:
        """Whether the speed stays within ``velocity_safety * x2max`` (1e-9 relative slack)."""
        return self.peak_velocity_ratio <= self.velocity_limit_ratio * (1 + 1e-9)

    @property
    def safe(self) -> bool:
        """Both limits respected."""
        return self.input_ok and self.velocity_ok

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (no arrays)."""
        return jsonable({
            "peak_input_ratio": self.peak_input_ratio, "peak_input_time": self.peak_input_time,
            "peak_velocity_ratio": self.peak_velocity_ratio, "peak_velocity_time": self.peak_velocity_time,
            "input_limit_ratio": self.input_limit_ratio, "velocity_limit_ratio": self.velocity_limit_ratio,
            "input_ok": self.input_ok, "velocity_ok": self.velocity_ok, "safe": self.safe})
