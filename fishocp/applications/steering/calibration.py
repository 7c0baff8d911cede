"""Calibration of the planar fish against the seed's measurements (Sec. 2.5, 3.4).

Targets (Sec. 2.5): top speed 0.35 m/s at 3 Hz; turn rate 0.48 rad/s with radius
0.37 m at 0.5 rad bias (1.8-2.4 Hz; read at 2.4 Hz, where the rate is largest);
optionally "about 2 m in 6 s" at 3 Hz from rest (Fig. 2.9).

What the data can and cannot identify
-------------------------------------
The mean thrust is almost exactly proportional to ``omega^2`` for any amplitudes,
so steady measurements see only the product ``k_F F_xd_bar(A1, A2)``: one
direction of ``(k_F, A1, A2)``.  With quadratic damping the steady-turn radius does
not depend on the thrust at all, and the ratio (turn rate at 2.4 Hz) / (top speed at
3 Hz) depends only on the drag coefficients and masses: Table 3.1 gives 0.289 m and
1.04 rad/m, the measurements 0.37 m and 1.37 rad/m.  So the drag coefficients must be free to fit, and the
fit is made unique by a small prior (``prior_weight``) toward the starting values:
among the parameter sets that reproduce the measurements it returns the one with the
smallest relative (log) departure from Table 3.1.  The singular values of the data
Jacobian are reported.  The fit is ``optimal`` only with its certificate (:func:`certify`):
a stationary point (the gradient projected on the bounds) and a full-rank Jacobian.

Result (stored as ``Fish2DParams.seed_calibrated()``)
-----------------------------------------------------
``k_F = 0.2255``, ``A1 = A2 = 0.5 rad`` (at the bound), ``c_x = 0.876`` (Table 3.1:
0.39), ``c_y = 3.866`` (2.2), ``c_r = 0.00714`` (0.0055).  Relative residuals: top
speed +3.6e-6, turn rate -3.8e-6, radius -2.6e-6 (the prior costs these few ppm).
Not fitted: 1.48 m in 6 s from rest at 3 Hz against "about 2 m" (-26 %): reaching
2 m needs an average 0.33 m/s from standstill, i.e. almost no acceleration phase,
which no drag that also gives 0.35 m/s top speed allows (``c_x`` would have to be ~14x
Table 3.1's).  Mean thrust ``F_xd_bar`` = -0.26 N at 2 Hz against the seed's -0.035 N
(frequency unstated).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import NoSolution, ProblemError
from fishocp.core.problem import Problem
from fishocp.core.registry import kinds, register_backend
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution, SolveStats
from fishocp.core.status import Status
from fishocp.core.validation import require_in, require_positive, require_size
from fishocp.models.fish2d import Fish2D, Fish2DParams
from fishocp.sim import Method, simulate

__all__ = ["FishCalibration", "FishCalibrationSolution", "CalibrationResiduals", "LeastSquaresOptions", "FREE_PARAMETERS",
           "certify", "GRADIENT_TOL", "GRADIENT_TOL_INACCURATE", "RANK_RCOND"]

DISTANCE_STEP = 0.05
"""RK4 step of the run from rest that predicts ``distance``, s."""
MAX_DISTANCE_STEPS = 200_000
"""Most RK4 steps of that run (``distance_time`` up to 10,000 s)."""
MAX_WEIGHT = 1e8
"""Largest ``distance_weight`` and ``prior_weight`` relative to the unit weights of the other
measurements: beyond it the others no longer count, and the weighted residuals may overflow."""

FREE_PARAMETERS = ("k_f", "amplitude1", "amplitude2", "c_x", "c_y", "c_r")
"""Fields of :class:`Fish2DParams` the calibration may fit."""
_UPPER = {"amplitude1": 0.5, "amplitude2": 0.5}


@dataclass(frozen=True)
class FishCalibration(Problem):
    """Least-squares fit of :class:`Fish2DParams` to the stated measurements.

    Parameters
    ----------
    params
        Starting (and prior) parameters; default Table 3.1 (:meth:`Fish2DParams.seed`).
    free
        Names of the fitted fields (a subset of :data:`FREE_PARAMETERS`).
    top_speed, top_speed_frequency
        Measured steady speed (m/s) and its flapping frequency (Hz).
    turn_rate, turn_radius, turn_bias, turn_frequency
        Measured steady turn: |rate| (rad/s), radius (m), at bias (rad) and frequency (Hz).
    distance, distance_time, distance_weight
        Distance (m) swum from rest in ``distance_time`` s at ``top_speed_frequency``;
        weight 0 reports it without fitting it.
    prior_weight
        Weight of the relative departure from ``params`` (makes the fit unique).
    """

    kind: ClassVar[str] = "fish_calibration"

    params: Fish2DParams = field(default_factory=Fish2DParams.seed)
    free: tuple[str, ...] = FREE_PARAMETERS
    top_speed: float = 0.35
    top_speed_frequency: float = 3.0
    turn_rate: float = 0.48
    turn_radius: float = 0.37
    turn_bias: float = 0.5
    turn_frequency: float = 2.4
    distance: float = 2.0
    distance_time: float = 6.0
    distance_weight: float = 0.0
    prior_weight: float = 1e-3

    def __post_init__(self) -> None:
        if not isinstance(self.params, Fish2DParams):
            raise ProblemError(f"`params` must be a Fish2DParams (got {type(self.params).__name__})")
        free = tuple(self.free)
        if not free or len(set(free)) != len(free) or not set(free) <= set(FREE_PARAMETERS):
            raise ProblemError(f"`free` must be distinct names from {list(FREE_PARAMETERS)} (got {list(free)})")
        object.__setattr__(self, "free", free)
        for name in ("top_speed", "top_speed_frequency", "turn_rate", "turn_radius", "turn_frequency",
                     "distance", "distance_time"):
            require_positive(name, getattr(self, name))
        require_in("turn_bias", self.turn_bias, 0.0, 0.5)
        require_size("`distance_time` / 0.05 s", self.distance_time / DISTANCE_STEP, MAX_DISTANCE_STEPS,
                     "RK4 steps of the distance run")
        for name in ("distance_weight", "prior_weight"):
            require_in(name, getattr(self, name), 0.0, MAX_WEIGHT, closed=(True, True))

    def predictions(self, params: Fish2DParams) -> dict[str, float]:
        """The model's values of the measured quantities for ``params``."""
        fish = Fish2D(params)
        rate, radius = fish.steady_turn(self.turn_frequency, self.turn_bias)
        return {"top_speed": fish.steady_speed(self.top_speed_frequency), "turn_rate": abs(rate),
                "turn_radius": radius, "distance": distance_from_rest(fish, self.top_speed_frequency, self.distance_time)}

    def weights(self) -> dict[str, float]:
        """Weight of each relative residual."""
        return {"top_speed": 1.0, "turn_rate": 1.0, "turn_radius": 1.0, "distance": self.distance_weight}

    def targets(self) -> dict[str, float]:
        """The measured values."""
        return {"top_speed": self.top_speed, "turn_rate": self.turn_rate, "turn_radius": self.turn_radius,
                "distance": self.distance}

    def report(self, solution: Any) -> dict[str, Any]:
        """Fitted values and relative errors as flat scalars, for the CLI table."""
        if not solution.status.has_solution:
            return {}
        out = {f"fitted_{k}": v for k, v in solution.values.items()}
        out.update({f"error_{k}": v for k, v in solution.relative_errors.items()})
        return jsonable(out)


def distance_from_rest(fish: Fish2D, frequency: float, duration: float, dt: float = DISTANCE_STEP) -> float:
    """Distance swum from rest at ``frequency`` Hz and zero bias in ``duration`` s (RK4), m."""
    steps = max(1, round(duration / dt))
    sim = simulate(fish, np.zeros(6), np.tile([frequency, 0.0], (steps, 1)), duration / steps, Method.RK4)
    return float(math.hypot(sim.x[-1, 0], sim.x[-1, 2]))


@dataclass(frozen=True, kw_only=True)
class CalibrationResiduals:
    """Model versus measurement, recomputed from the fitted parameters.

    Attributes
    ----------
    worst_fitted_error
        Largest |relative error| among the fitted (weight > 0) measurements.
    unfitted_errors
        Relative errors of the reported-only measurements.
    """

    worst_fitted_error: float
    unfitted_errors: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary."""
        return jsonable({"worst_fitted_error": self.worst_fitted_error, **{f"unfitted_{k}": v for k, v in self.unfitted_errors.items()}})


@dataclass(frozen=True, kw_only=True)
class FishCalibrationSolution(Solution):
    """The fitted parameters and how well they reproduce the measurements.

    Attributes
    ----------
    params
        The fitted :class:`Fish2DParams` (None on failure).
    values
        Fitted values of the ``free`` fields.
    predictions, relative_errors
        Model values of the measured quantities and ``(model - measured) / measured``.
    singular_values
        Singular values of the (log-parameter) Jacobian of the weighted data residuals.
    """

    params: Fish2DParams | None = None
    values: dict[str, float] = field(default_factory=dict)
    predictions: dict[str, float] = field(default_factory=dict)
    relative_errors: dict[str, float] = field(default_factory=dict)
    singular_values: tuple[float, ...] = ()

    def residuals(self) -> CalibrationResiduals:
        """Re-evaluate the model at :attr:`params` (independent of the optimiser's last iterate)."""
        problem = self.problem
        pred, target, weight = problem.predictions(self.params), problem.targets(), problem.weights()
        err = {k: (pred[k] - target[k]) / target[k] for k in target}
        fitted = [abs(e) for k, e in err.items() if weight[k] > 0]
        return CalibrationResiduals(worst_fitted_error=max(fitted),
                                    unfitted_errors={k: e for k, e in err.items() if weight[k] == 0})

    def plot(self, ax: Any = None) -> Any:
        """Measured against fitted values of every calibration target, as relative errors (%); returns the axes.

        Raises
        ------
        NoSolution
            The fit failed (nothing to draw).
        """
        import matplotlib.pyplot as plt

        if self.params is None or not self.relative_errors:
            raise NoSolution(f"no figure: the calibration ended with status {self.status.value}")
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
        names = list(self.relative_errors)
        ax.bar(range(len(names)), [100 * float(self.relative_errors[n]) for n in names], color="C0")
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("model - measured [%]")
        ax.set_title("calibration: relative error per target")
        return ax

    def to_dict(self) -> dict[str, Any]:
        """Status, fitted values, predictions, errors and the thrust they imply."""
        out = super().to_dict()
        if self.params is None:
            return out
        fish = Fish2D(self.params)
        out.update(jsonable({
            "values": self.values, "predictions": self.predictions, "relative_errors": self.relative_errors,
            "singular_values": list(self.singular_values),
            "mean_force_fxd": {f"{f:g} Hz": float(fish.thrust(f)) for f in (1.8, 2.0, 2.4, 3.0)},
        }))
        return out


GRADIENT_TOL = 1e-6
"""First-order certificate of :func:`certify`: projected gradient / (``||J||_2 max(||r||, 1)``) at most this."""
GRADIENT_TOL_INACCURATE = 1e-3
"""Above :data:`GRADIENT_TOL` but at most this: ``optimal_inaccurate``; above it ``not_certified``."""
RANK_RCOND = 1e-8
"""Singular values of the Jacobian below ``RANK_RCOND * s_max`` count as zero (not identifiable)."""


def certify(jac: np.ndarray, residual: np.ndarray, z: np.ndarray, upper: np.ndarray, *, prior_weight: float,
            data_rows: int) -> tuple[Status, str]:
    """Whether a least-squares stop is a certified, unique fit; the status and the values that decide it.

    Two certificates, at the returned point ``z`` (log parameters) with the residual ``r`` (the
    weighted relative data residuals, then the prior rows) and its Jacobian ``J``:

    * first order: the gradient ``g = J^T r`` of ``1/2 ||r||^2``, projected on the bounds (at an
      upper bound only ``g_i > 0`` counts: ``g_i <= 0`` is the bound's multiplier), satisfies
      ``||g||_inf <= GRADIENT_TOL ||J||_2 max(||r||, 1)`` (the residuals are relative errors, so
      ``||r|| = 1`` is a 100 % misfit); up to :data:`GRADIENT_TOL_INACCURATE` it is
      ``optimal_inaccurate`` (an ``ftol`` / ``xtol`` stall short of a stationary point), beyond
      ``not_certified``;
    * identifiability: ``J`` (data and prior rows) has full column rank, no singular value below
      ``RANK_RCOND * s_max``; else the fit is not unique (``not_certified``, whatever the gradient).

    Returns
    -------
    status, message
        ``optimal``, ``optimal_inaccurate`` or ``not_certified``, and the gradient ratio, the
        rank and the condition number in words.
    """
    g = jac.T @ residual
    bounded = np.isfinite(upper)
    at_upper = bounded & (z >= np.where(bounded, upper, 0.0) - 1e-6)
    g = np.where(at_upper, np.maximum(g, 0.0), g)   # g_i < 0 at an upper bound: the bound's multiplier
    s = np.linalg.svd(jac, compute_uv=False)
    s_max = float(s[0]) if s.size else 0.0
    scale = s_max * max(float(np.linalg.norm(residual)), 1.0)
    ratio = float(np.max(np.abs(g)) / scale) if scale > 0 else math.inf
    n = jac.shape[1]
    rank = int(np.sum(s > RANK_RCOND * s_max)) if s_max > 0 else 0
    data_rank = int(np.linalg.matrix_rank(jac[:data_rows], tol=RANK_RCOND * s_max)) if s_max > 0 else 0
    cond = s_max / float(s[-1]) if s.size == n and s[-1] > 0 else math.inf
    gradient = f"projected gradient {ratio:.2g} of ||J|| max(||r||, 1) (certified <= {GRADIENT_TOL:g})"
    ident = (f"Jacobian rank {rank} of {n}, condition {cond:.3g} (the data alone: rank {data_rank}; "
             f"prior weight {prior_weight:g})")
    if rank < n:
        return Status.NOT_CERTIFIED, f"not identifiable: {ident}; {gradient}"
    if not ratio <= GRADIENT_TOL_INACCURATE:
        return Status.NOT_CERTIFIED, f"not a stationary point: {gradient}; {ident}"
    if ratio > GRADIENT_TOL:
        return Status.OPTIMAL_INACCURATE, f"first order only to {GRADIENT_TOL_INACCURATE:g}: {gradient}; {ident}"
    return Status.OPTIMAL, f"certified: {gradient}; {ident}"


@dataclass(frozen=True)
class LeastSquaresOptions:
    """Options of the ``least_squares`` backend (scipy trust-region reflective).

    Attributes
    ----------
    max_nfev
        Largest number of residual evaluations.
    tol
        ``xtol = ftol = gtol``.
    """

    max_nfev: int = 200
    tol: float = 1e-12


@register_backend("least_squares", supports=kinds("fish_calibration"), options=LeastSquaresOptions, priority=10)
def solve_least_squares(problem: FishCalibration, options: LeastSquaresOptions) -> FishCalibrationSolution:
    """Fit ``log`` of the free parameters by ``scipy.optimize.least_squares`` with bounds."""
    from scipy.optimize import least_squares

    start = np.log([getattr(problem.params, n) for n in problem.free])
    upper = np.array([math.log(_UPPER.get(n, math.inf)) if n in _UPPER else np.inf for n in problem.free])
    x0 = np.minimum(start, upper - 1e-9)
    target, weight = problem.targets(), problem.weights()
    keys = [k for k in target if weight[k] > 0]

    def fitted(z: np.ndarray) -> Fish2DParams:
        return problem.params.replace(**dict(zip(problem.free, np.exp(z).tolist())))

    def data_residuals(z: np.ndarray) -> np.ndarray:
        pred = problem.predictions(fitted(z))
        return np.array([weight[k] * (pred[k] - target[k]) / target[k] for k in keys])

    def fun(z: np.ndarray) -> np.ndarray:
        try:
            data = data_residuals(z)
        except ProblemError:  # no steady motion for this trial point
            data = np.full(len(keys), 1e3)
        return np.concatenate([data, problem.prior_weight * (z - start)])

    result = least_squares(fun, x0, bounds=(-np.inf, upper), xtol=options.tol, ftol=options.tol,
                           gtol=options.tol, max_nfev=options.max_nfev)
    params = fitted(result.x)
    status = Status.OPTIMAL if result.status > 0 else (Status.ITERATION_LIMIT if result.status == 0 else Status.SOLVER_ERROR)
    try:
        pred = problem.predictions(params)
    except ProblemError as exc:
        return FishCalibrationSolution(problem=problem, status=Status.SOLVER_ERROR, solver="least_squares",
                                       message=f"{result.message}; fitted model has no steady motion: {exc}")
    sv = np.linalg.svd(result.jac[:len(keys)], compute_uv=False)
    message = str(result.message)
    if status is Status.OPTIMAL:     # scipy's stop (gtol, ftol or xtol) is no certificate: check the point
        status, why = certify(np.asarray(result.jac, float), np.asarray(result.fun, float), result.x, upper,
                              prior_weight=problem.prior_weight, data_rows=len(keys))
        message = f"{message}; {why}"
    return FishCalibrationSolution(
        problem=problem, status=status, solver="least_squares", message=message,
        stats=SolveStats(wall_time=0.0, iterations=int(result.nfev), backend_status=str(result.status)),
        params=params, values={n: getattr(params, n) for n in problem.free}, predictions=pred,
        relative_errors={k: (pred[k] - target[k]) / target[k] for k in target},
        singular_values=tuple(float(s) for s in sv))
