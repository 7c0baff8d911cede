"""Identification of the discrete steering model from the simulator, Sec. 3.4 (Eq. 3.29-3.30, 4.1).

The seed's procedure: 100-s runs of the planar fish with a random bias in
+-0.3 rad held 0.5 s, positions at 10 Hz with 1 cm Gaussian noise, heading from
successive positions; MOESP on (bias, heading) at 0.5 s; a bank of 20 models from
20 runs, each validated on 50 fresh 20-s runs; the lowest mean MSE wins.  It is ``optimal``
only when its data excite it and it predicts the validation heading better than the zero
model (:mod:`~fishocp.applications.steering.identification_certificate`), else
``not_certified``.

The plant is the seed's simulator Eq. 3.29 (:class:`~fishocp.applications.steering.plant.SteeringPlant`
``seed_eq_3_29``, linearised damping) and the noise "+-1 cm" read as a 3-sigma bound
(sigma = 0.00333 m, :data:`SEED_ID_NOISE`), as in :mod:`fishocp.sim.sensors`: on that plant
the identified model has the integrator and the yaw pole of Eq. 3.30 (about 1.00 and 0.89;
Eq. 3.30: 1.012 and |0.910|) and Eq. 4.1 predicts fresh runs to 0.018 rad^2.  With
sigma = 0.01 m the 0.5-s chord's heading noise (0.18 rad at the fish's 0.156 m/s) turns the
yaw pole into a spurious complex pair.  The third pole of Eq. 3.30 (its pair at 0.91) is not
identifiable on this plant: sampled at 0.5 s its course dynamics are second order.

Readings: the heading at ``t_k`` is the chord over the previous hold
(``hold * rate`` position samples), so the model is strictly proper (``D = 0``);
every run starts swimming straight at the steady speed with one hold of zero bias.
The seed's "every 0.2 s (10 Hz)" is read as 10 Hz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from fishocp.core.errors import NoSolution, ProblemError
from fishocp.core.problem import Problem
from fishocp.core.registry import kinds, register_backend
from fishocp.core.schema import from_mapping
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution, SolveStats
from fishocp.core.status import Status
from fishocp.core.validation import MAX_STEPS, require_in, require_int, require_multiple, require_positive, require_size
from fishocp.methods.subspace import default_horizon, moesp_fit
from fishocp.models.fish2d import Fish2D, Fish2DParams
from fishocp.models.nomoto import heading_rate_after_step
from fishocp.sim import Method, PositionSensor, heading_from_positions, simulate_batch
from fishocp.sim.sensors import PositionNoise, as_noise

from .identification_certificate import IdentificationCertificate, certify_identification
from .plant import SteeringPlant

if TYPE_CHECKING:
    import control

__all__ = ["SteeringIdentification", "SteeringIdentificationSolution", "IdentificationResiduals", "MoespOptions",
           "simulate_mse", "SEED_ID_NOISE"]

SEED_ID_NOISE = PositionNoise(bound=0.01, sigmas=3.0)
"""Sec. 3.4's "+-1 cm" Gaussian position noise, the bound read as 3 sigma (sigma = 0.00333 m)."""


@dataclass(frozen=True)
class SteeringIdentification(Problem):
    """Identify ``psi/delta`` of the planar fish by MOESP on simulated runs (Sec. 3.4).

    Parameters
    ----------
    params
        Fish parameters; default the seed's simulator :meth:`Fish2DParams.seed_eq_3_29` (a
        ``[params]`` table in a problem file overrides it).
    plant
        A plant preset with overrides instead (``plant = { preset = "seed_calibrated" }``), as the
        steering scenarios take it; give ``params`` or ``plant``, not both.
    frequency
        Flapping frequency, Hz (2 Hz, as the seed's simulations of Sec. 4.2.3).
    duration, validation_duration
        Length of each identification / validation run, s (100 s, 20 s).
    bias_range
        Bias drawn uniformly in ``[-bias_range, bias_range]``, rad (0.3).
    hold
        Bias hold time = model sample time, s (0.5).
    sensor_rate, noise
        Position rate (Hz) and noise: a :class:`~fishocp.sim.sensors.PositionNoise` (a table in a
        file) or a Gaussian standard deviation (m); 10 Hz and "+-1 cm" as a 3-sigma bound.
    bank, validations
        Models in the bank (20) and validation runs per model (50).
    order
        Model order (3, as Eq. 3.30).
    random_seed
        Seed of the one :class:`numpy.random.Generator` all runs draw from.
    step, method
        Integration step (s) and method of the simulator (RK2, as the seed).
    """

    kind: ClassVar[str] = "steering_identification"

    params: Fish2DParams = field(default_factory=Fish2DParams.seed_eq_3_29)
    plant: SteeringPlant | None = None
    frequency: float = 2.0
    duration: float = 100.0
    validation_duration: float = 20.0
    bias_range: float = 0.3
    hold: float = 0.5
    sensor_rate: float = 10.0
    noise: float | PositionNoise = SEED_ID_NOISE
    bank: int = 20
    validations: int = 50
    order: int = 3
    random_seed: int = 0
    step: float = 0.05
    method: Method = Method.RK2

    def __post_init__(self) -> None:
        if not isinstance(self.params, Fish2DParams):
            raise ProblemError(f"`params` must be a Fish2DParams (got {type(self.params).__name__})")
        if self.plant is not None:
            if not isinstance(self.plant, SteeringPlant):
                raise ProblemError(f"`plant` must be a table with `preset` and overrides (got {self.plant!r})")
            if self.params != Fish2DParams.seed_eq_3_29():
                raise ProblemError("give the fish either as `params` or as `plant`, not both")
        noise = self.noise
        if isinstance(noise, dict):
            noise = from_mapping(PositionNoise, noise, "`noise`")
        if isinstance(noise, (int, float)) and not isinstance(noise, bool) and not (noise >= 0 and math.isfinite(noise)):
            raise ProblemError(f"`noise` must be a finite standard deviation >= 0 m (got {self.noise!r})")
        object.__setattr__(self, "noise", noise if isinstance(noise, PositionNoise) else as_noise(noise, "noise"))
        for name in ("frequency", "duration", "validation_duration", "hold", "sensor_rate", "step"):
            require_positive(name, getattr(self, name))
        require_in("bias_range", self.bias_range, 0.0, 0.5)
        for name in ("bank", "validations", "order", "random_seed"):
            value = getattr(self, name)
            low = 0 if name == "random_seed" else 1
            require_int(name, value, minimum=low)
        require_multiple("hold", self.hold, self.step, "`step`")
        require_multiple("hold", self.hold, 1.0 / self.sensor_rate, "1/`sensor_rate`")
        PositionSensor(self.sensor_rate, self.noise).stride(self.step)
        samples = require_multiple("duration", self.duration, self.hold, "`hold`")
        require_multiple("validation_duration", self.validation_duration, self.hold, "`hold`")
        i = default_horizon(self.order)
        need = 2 * i * 2 + 2 * i - 1
        if samples < need:
            raise ProblemError(f"`duration` = {self.duration!r} s gives {samples} samples at `hold` = {self.hold} s; "
                               f"`order` = {self.order} needs at least {need} ({need * self.hold:g} s)")
        steps = (self.bank * self.duration + self.validations * self.validation_duration) / self.step
        require_size("`bank` x `duration` + `validations` x `validation_duration` at `step`", steps, MAX_STEPS,
                     "simulation steps")
        require_size("`bank` x `validations`", self.bank * self.validations, 1_000_000, "validation runs")
        if not isinstance(self.method, Method) or self.method is Method.CVODES:
            raise ProblemError(f"`method` must be 'rk2' or 'rk4' (got {self.method!r})")

    @property
    def fish_params(self) -> Fish2DParams:
        """The simulator's parameters (``plant``'s when given, else ``params``)."""
        return self.plant.params() if self.plant is not None else self.params

    @property
    def model(self) -> Fish2D:
        """The simulator's model."""
        return Fish2D(self.fish_params)

    def report(self, solution: Any) -> dict[str, Any]:
        """The seed's identified model (Eq. 4.1 / 3.30) next to the chosen one, on the same fresh runs."""
        import control

        if not solution.status.has_solution:
            return {}
        from fishocp.models.steering import steering_model

        seed = steering_model()
        u, y = self.runs(10, self.validation_duration, np.random.default_rng([self.random_seed, 2]))
        return jsonable({
            "heading_rate_per_bias": heading_rate_after_step(solution.transfer_function),
            "eq_4_1_heading_rate_per_bias": heading_rate_after_step(control.ss2tf(seed)),
            "holdout_mse_chosen": simulate_mse(solution.system, u, y).mean(),
            "holdout_mse_eq_4_1": simulate_mse(seed, u, y).mean(),
            "eq_4_1_poles_z": [[p.real, p.imag] for p in np.linalg.eigvals(np.asarray(seed.A))],
        })

    def runs(self, count: int, duration: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Simulate ``count`` runs of ``duration`` s: bias ``(count, N)`` and measured heading ``(count, N)``.

        ``heading[:, k]`` is the chord heading at ``t_k = k hold`` (after the straight
        lead-in); ``bias[:, k]`` is held over ``[t_k, t_k + hold)``.
        """
        fish = self.model
        n = require_multiple("duration", duration, self.hold, "`hold`")
        per_hold = require_multiple("hold", self.hold, self.step, "`step`")
        lag = require_multiple("hold", self.hold, 1.0 / self.sensor_rate, "1/`sensor_rate`")
        bias = rng.uniform(-self.bias_range, self.bias_range, (count, n))
        held = np.repeat(np.concatenate([np.zeros((count, 1)), bias], axis=1), per_hold, axis=1)
        inputs = np.stack([np.full_like(held, self.frequency), held], axis=-1)
        x0 = np.zeros((count, 6))
        x0[:, 1] = fish.steady_speed(self.frequency)
        sim = simulate_batch(fish, x0, inputs, self.step, self.method)
        sensor = PositionSensor(self.sensor_rate, self.noise)
        _, xy = sensor.measure(sim.t, sim.x, self.step, rng)
        heading = heading_from_positions(xy, lag)[:, ::lag][:, :n]
        return bias, heading


def simulate_mse(system: control.StateSpace, u: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mean squared error per run of ``system`` (from rest) against ``y``: ``u, y`` of shape ``(runs, N)``."""

    a, b, c, d = (np.asarray(m, float) for m in (system.A, system.B, system.C, system.D))
    x = np.zeros((a.shape[0], u.shape[0]))
    err = np.empty_like(y)
    for k in range(u.shape[1]):
        err[:, k] = (c @ x + d @ u[None, :, k])[0] - y[:, k]
        x = a @ x + b @ u[None, :, k]
    return np.mean(err**2, axis=1)


@dataclass(frozen=True, kw_only=True)
class IdentificationResiduals:
    """Checks of the chosen model on data the bank never saw.

    Attributes
    ----------
    holdout_mse
        Mean MSE on fresh validation runs from an independent random stream, rad^2.
    bank_mse
        The chosen model's mean validation MSE in the bank, rad^2.
    spectral_radius
        Largest pole modulus (an integrator sits at 1).
    """

    holdout_mse: float
    bank_mse: float
    spectral_radius: float

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dictionary."""
        return jsonable(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class SteeringIdentificationSolution(Solution):
    """The chosen steering model and the bank's statistics.

    Attributes
    ----------
    system
        The chosen ``psi/delta`` model (StateSpace, sample time ``hold``), or None on failure.
    bank_mse
        Mean validation MSE of every bank model, rad^2, shape ``(bank,)``.
    bank_mse_std
        Standard deviation over the validation runs of each model's MSE, rad^2.
    chosen
        Index of the chosen model in the bank.
    certificate
        Why the chosen model is (or is not) ``optimal``: the input's excitation and the
        validation MSE against the zero model's
        (:mod:`~fishocp.applications.steering.identification_certificate`).
    """

    system: control.StateSpace | None = None
    bank_mse: np.ndarray | None = None
    bank_mse_std: np.ndarray | None = None
    chosen: int | None = None
    certificate: IdentificationCertificate | None = None

    @property
    def transfer_function(self) -> control.TransferFunction:
        """``psi(z)/delta(z)`` of the chosen model (the form of Eq. 3.30)."""
        import control

        return control.ss2tf(self.system)

    def residuals(self) -> IdentificationResiduals:
        """Re-validate the chosen model on 10 runs from a separate random stream."""
        problem = self.problem
        rng = np.random.default_rng([problem.random_seed, 1])
        u, y = problem.runs(10, problem.validation_duration, rng)
        poles = np.linalg.eigvals(np.asarray(self.system.A))
        return IdentificationResiduals(holdout_mse=float(simulate_mse(self.system, u, y).mean()),
                                       bank_mse=float(self.bank_mse[self.chosen]),
                                       spectral_radius=float(np.max(np.abs(poles))))

    def plot(self, ax: Any = None) -> Any:
        """Validation MSE of every bank model (the chosen one marked) and the chosen model's step response.

        Returns
        -------
        numpy.ndarray
            The two axes.

        Raises
        ------
        NoSolution
            The identification failed (nothing to draw).
        """
        import control
        import matplotlib.pyplot as plt

        if self.system is None or self.bank_mse is None:
            raise NoSolution(f"no figure: the identification ended with status {self.status.value}")
        if ax is None:
            _, ax = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
        mse = np.asarray(self.bank_mse, float)
        colors = ["C3" if k == self.chosen else "C0" for k in range(mse.size)]
        ax[0].bar(range(mse.size), np.where(np.isfinite(mse), mse, np.nan), color=colors)
        ax[0].set(xlabel="bank model", ylabel="validation MSE [rad^2]", title="bank (chosen in red)")
        steps = int(max(10, round(30.0 / self.system.dt)))
        response = control.step_response(self.system, T=np.arange(steps) * self.system.dt)
        ax[1].plot(response.time, np.ravel(response.outputs))
        ax[1].set(xlabel="t [s]", ylabel="heading [rad] per rad of bias", title="step response of the chosen model")
        return ax

    def to_dict(self) -> dict[str, Any]:
        """Status, the chosen model (matrices, transfer function, poles) and the bank statistics."""
        out = super().to_dict()
        if self.system is None:
            return out
        tf = self.transfer_function
        poles = np.linalg.eigvals(np.asarray(self.system.A))
        mse = np.asarray(self.bank_mse)
        out.update(jsonable({
            "dt": self.system.dt, "A": self.system.A, "B": self.system.B, "C": self.system.C, "D": self.system.D,
            "numerator": np.ravel(tf.num_array[0, 0]), "denominator": np.ravel(tf.den_array[0, 0]),
            "poles_z": [[p.real, p.imag] for p in poles],
            "heading_rate_per_bias": heading_rate_after_step(tf),
            "chosen": self.chosen, "chosen_mse": mse[self.chosen],
            "bank_size": mse.size, "bank_mse_mean": mse.mean(), "bank_mse_std": mse.std(),
            "bank_mse_min": mse.min(), "bank_mse_median": float(np.median(mse)), "bank_mse_max": mse.max(),
            "bank_mse": mse,
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
        }))
        return out


@dataclass(frozen=True)
class MoespOptions:
    """Options of the ``moesp`` backend.

    Attributes
    ----------
    horizon
        MOESP block rows (default ``2 order + 2``).
    """

    horizon: int | None = None


@register_backend("moesp", supports=kinds("steering_identification"), options=MoespOptions, priority=10)
def solve_moesp(problem: SteeringIdentification, options: MoespOptions) -> SteeringIdentificationSolution:
    """Run the bank: identify on ``bank`` runs, validate each model on ``validations`` runs, pick the best."""
    rng = np.random.default_rng(problem.random_seed)
    u_id, y_id = problem.runs(problem.bank, problem.duration, rng)
    u_val, y_val = problem.runs(problem.validations, problem.validation_duration, rng)
    models, fits, scores, spreads = [], [], [], []
    for u, y in zip(u_id, y_id):
        fit = moesp_fit(u, y, problem.order, problem.hold, warn=False,
                        horizon=default_horizon(problem.order) if options.horizon is None else options.horizon)
        mse = simulate_mse(fit.system, u_val, y_val)
        models.append(fit.system)
        fits.append(fit)
        scores.append(mse.mean() if np.all(np.isfinite(mse)) else np.inf)
        spreads.append(mse.std() if np.all(np.isfinite(mse)) else np.inf)
    scores_a = np.asarray(scores)
    if not np.isfinite(scores_a).any():
        return SteeringIdentificationSolution(problem=problem, status=Status.SOLVER_ERROR, solver="moesp",
                                              message="every model of the bank diverged on the validation runs")
    best = int(np.argmin(scores_a))
    certificate = certify_identification(u_id[best], fits[best].horizon, fits[best].singular_values, problem.order,
                                         scores_a[best], y_val)
    status, why = certificate.status()
    return SteeringIdentificationSolution(
        problem=problem, status=status, solver="moesp",
        message=f"model {best} of {problem.bank}: mean validation MSE {scores_a[best]:.3g} rad^2; {why}",
        stats=SolveStats(wall_time=0.0, iterations=problem.bank),
        system=models[best], bank_mse=scores_a, bank_mse_std=np.asarray(spreads), chosen=best,
        certificate=certificate)
