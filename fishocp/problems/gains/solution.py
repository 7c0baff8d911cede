"""Solutions of gain problems: the gains, their certificates, self-checks and the closed loop.

Besides the gain matrices, a :class:`GainSolution` gives the designed loop as python-control
I/O systems with the model's signal names (:meth:`GainSolution.plant`,
:meth:`GainSolution.estimator`, :meth:`GainSolution.controller`, :meth:`GainSolution.closed_loop`,
built by :mod:`fishocp.methods.lti.iosys`), so ``control.input_output_response`` runs them.
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fishocp.core.errors import ConfigError, NoSolution
from fishocp.core.exporters import CExport
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution
from fishocp.methods.lti.certificates import Certificates
from fishocp.methods.lti.design import riccati_residual
from fishocp.methods.lti.discretise import DiscretisedLoop
from fishocp.methods.lti.iosys import LoopSystems, closed_loop_system, kalman_estimator
from fishocp.methods.lti.kalman import KalmanSchedule
from fishocp.methods.lti.loop import closed_loop_matrices
from fishocp.methods.lti.model import Convention, LTIModel

if TYPE_CHECKING:
    import control

__all__ = ["RiccatiRecord", "GainResiduals", "GainSolution", "GainAnalysisSolution", "AnalysisResiduals"]


@dataclass(frozen=True, kw_only=True, eq=False)
class RiccatiRecord:
    """An algebraic Riccati equation and its solution X, kept for the residual check.

    ``A'XA - X - (A'XB + N)(R + B'XB)^-1 (B'XA + N') + Q = 0`` (discrete) or
    ``A'X + XA - (XB + N) R^-1 (B'X + N') + Q = 0`` (continuous); for a Kalman design the
    dual data ``(A', C', G W G', V)`` with X the (prediction-)error covariance.
    """

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    X: np.ndarray
    N: np.ndarray | None = None
    continuous: bool = False

    def residual(self) -> float:
        """Relative DARE / CARE residual (:func:`~fishocp.methods.lti.design.riccati_residual`)."""
        return riccati_residual(self.A, self.B, self.Q, self.R, self.X, self.N, self.continuous)


@dataclass(frozen=True, kw_only=True)
class GainResiduals:
    """Checks of a gain solution that do not trust the design.

    Attributes
    ----------
    pole_error
        Largest distance (in z, or s for a continuous model) between achieved closed-loop poles
        and the requested ones (optimal matching), or None when no poles were requested.
    observer_pole_error
        The same for the observer poles.
    riccati_residual
        Relative residual of the LQR Riccati equation, or None.
    kalman_residual
        Relative residual of the Kalman filter Riccati equation, or None.
    lyapunov_residual
        ``‖Λ'PΛ - P + Q‖ / ‖P‖`` of the Lyapunov certificate, or None (unstable loop).
    reference_error
        ``‖G_cl(1) K_d - I‖`` (``G_cl(0)`` in continuous time): steady-state gain error from
        reference to output (Eq. 4.3), or None.
    sampled_lyapunov_residual
        Residual of the discrete Lyapunov certificate of a discretised design, or None.
    """

    pole_error: float | None = None
    observer_pole_error: float | None = None
    riccati_residual: float | None = None
    kalman_residual: float | None = None
    lyapunov_residual: float | None = None
    reference_error: float | None = None
    sampled_lyapunov_residual: float | None = None

    def worst(self) -> float:
        """The largest residual present (0 when none applies)."""
        values = [v for v in self.__dict__.values() if v is not None]
        return max(values) if values else 0.0

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dictionary of the residuals that apply."""
        return jsonable({k: v for k, v in self.__dict__.items() if v is not None})


def _matched_distance(achieved: np.ndarray, requested: np.ndarray) -> float:
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(achieved[:, None] - requested[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


@dataclass(frozen=True, kw_only=True, eq=False)
class GainSolution(Solution, CExport):
    """Gains and their certificates (Sec. 4.1-4.2.1).

    Attributes
    ----------
    name
        Identifier of the gain set (export prefix).
    model
        The model the gains act on.
    convention
        Sign convention of :attr:`K` (``u = -K x`` or ``u = K x``; H and K_d enter with +).
    K
        State-feedback gain (m, n) in :attr:`convention`, or None if the design failed.
    L
        Observer gain (n, p) of Eq. 4.2 / 4.14, or None.
    H
        Integral gain (m, p) of Eq. 4.7, or None.
    Kd
        Reference gain (m, p) of Eq. 4.3, or None.
    certificates
        Ranks, poles, spectral radius, Lyapunov P and ε; None if the design failed.
    requested_poles, requested_observer_poles
        Poles in z the specification asked for, or None.
    feedback_method, observer_method
        What computed the gains (``place``, ``acker``, ``dlqr``, ``dlqe``, ``given``).
    riccati, kalman
        Riccati data of LQR / Kalman designs, for :meth:`residuals`.
    kalman_schedule
        Gain schedule of a time-varying Kalman design, or None.
    discretised
        The continuous design sampled and certified in discrete time, or None.
    warnings
        Conditioning and stability warnings, as shown in the CLI table.
    """

    name: str = ""
    model: LTIModel
    convention: Convention = Convention.NEGATIVE
    K: np.ndarray | None = None
    L: np.ndarray | None = None
    H: np.ndarray | None = None
    Kd: np.ndarray | None = None
    certificates: Certificates | None = None
    requested_poles: np.ndarray | None = None
    requested_observer_poles: np.ndarray | None = None
    feedback_method: str = ""
    observer_method: str | None = None
    riccati: RiccatiRecord | None = None
    kalman: RiccatiRecord | None = None
    kalman_schedule: KalmanSchedule | None = None
    discretised: DiscretisedLoop | None = None
    warnings: tuple[str, ...] = field(default_factory=tuple)

    @property
    def gain(self) -> np.ndarray | None:
        """K in the ``u = -K x`` convention, whatever :attr:`convention` is."""
        return None if self.K is None else self.convention.sign * self.K

    @property
    def continuous(self) -> bool:
        """Whether the gains act on a continuous-time model."""
        return self.model.continuous

    @property
    def closed_loop_poles(self) -> np.ndarray | None:
        """Poles of Λ (state feedback with integrators if any), in z (s for a continuous model)."""
        return None if self.certificates is None else self.certificates.closed_loop_poles

    @property
    def observer_poles(self) -> np.ndarray | None:
        """Poles of ``A - L C``, in z (s)."""
        return None if self.certificates is None else self.certificates.observer_poles

    @property
    def spectral_radius(self) -> float | None:
        """Largest pole modulus of the output-feedback loop (closed loop ∪ observer); None when continuous."""
        return None if self.certificates is None else self.certificates.spectral_radius

    @property
    def spectral_abscissa(self) -> float | None:
        """Largest real part of the loop's poles, 1/s (continuous models only)."""
        return None if self.certificates is None else self.certificates.spectral_abscissa

    @property
    def stable(self) -> bool:
        """Whether every pole of the loop lies strictly inside the unit circle (in the open left
        half-plane for a continuous model) and, for a discretised design, the sampled loop is
        stable too (False on failure)."""
        return (self.certificates is not None and self.certificates.stable
                and (self.discretised is None or self.discretised.stable))

    @property
    def P(self) -> np.ndarray | None:
        """Lyapunov matrix of Λ (Eq. 4.8), or None when Λ is unstable."""
        lyap = None if self.certificates is None else self.certificates.lyapunov
        return None if lyap is None else lyap.P

    @property
    def sigma_bound(self) -> float | None:
        """ε of Eq. 4.13 for :attr:`P`, or None when Λ is unstable."""
        lyap = None if self.certificates is None else self.certificates.lyapunov
        return None if lyap is None else lyap.sigma_bound

    def residuals(self) -> GainResiduals:
        """Recompute the checks from the gains (independent of how they were designed).

        Raises
        ------
        NoSolution
            The design failed: there are no gains to check.
        """
        self._require_gains()
        cert = self.certificates
        if cert is None:
            return GainResiduals()
        pole = None if self.requested_poles is None else _matched_distance(cert.closed_loop_poles, self.requested_poles)
        obs = None
        if self.requested_observer_poles is not None and cert.observer_poles is not None:
            obs = _matched_distance(cert.observer_poles, self.requested_observer_poles)
        ref = None
        if self.Kd is not None:
            A, B, C, D = self.model.matrices()
            K = self.gain
            if self.continuous:
                dc = -(C - D @ K) @ np.linalg.solve(A - B @ K, B) + D
            else:
                dc = (C - D @ K) @ np.linalg.solve(np.eye(A.shape[0]) - A + B @ K, B) + D
            ref = float(np.linalg.norm(dc @ self.Kd - np.eye(dc.shape[0]), 2))
        return GainResiduals(
            pole_error=pole, observer_pole_error=obs,
            riccati_residual=None if self.riccati is None else self.riccati.residual(),
            kalman_residual=None if self.kalman is None else self.kalman.residual(),
            lyapunov_residual=None if cert.lyapunov is None else cert.lyapunov.residual,
            reference_error=ref,
            sampled_lyapunov_residual=None if self.discretised is None else self.discretised.lyapunov_residual)

    def _require_gains(self) -> np.ndarray:
        if self.K is None:
            raise NoSolution(f"{self.name or 'solution'}: no gains ({self.status.value}: {self.message})")
        return self.gain

    def systems(self, steady_state: bool = False) -> LoopSystems:
        """Plant, estimator, controller and closed loop as named python-control systems.

        Parameters
        ----------
        steady_state
            For a time-varying Kalman design, use the steady-state observer (a ``StateSpace``)
            instead of python-control's time-varying filter.

        Raises
        ------
        NoSolution
            The solution has no gains (the design failed).
        """
        K = self._require_gains()
        estimator = None
        if self.kalman_schedule is not None and not steady_state:
            ks = self.kalman_schedule
            estimator = kalman_estimator(self.model, ks.G, ks.W, ks.V, ks.P0, name=f"{self.name or 'plant'}_estimator")
        return closed_loop_system(self.model, K, self.L, self.H, self.Kd, estimator=estimator, name=self.name)

    def plant(self) -> control.StateSpace:
        """The model as a named python-control ``StateSpace`` (its state as extra outputs without an observer)."""
        return self.systems(steady_state=True).plant

    def estimator(self, steady_state: bool = False) -> Any:
        """The observer (``StateSpace``; inputs ``y``, ``u``; outputs the estimates), python-control's
        time-varying Kalman filter for a :class:`~fishocp.problems.gains.TimeVaryingKalman` design
        (unless ``steady_state``), or None without an observer."""
        return self.systems(steady_state).estimator

    def controller(self) -> Any:
        """The control law ``u = -K x̃ + H q + K_d r`` as a named python-control system."""
        return self.systems(steady_state=True).controller

    def closed_loop(self, steady_state: bool = False) -> Any:
        """The nominal closed loop, ``control.interconnect`` of plant, estimator and controller.

        States ``[x, x̂ (with an observer), q (with integrators)]``; the control law is
        ``u = -K x̃ + H q + K_d r`` with ``x̃ = x̂`` when there is an observer; the observer is
        Eq. 4.2 and the integrators ``q(k+1) = q(k) + y(k) - r(k)`` (Eq. 4.5 in error form;
        ``dq/dt = y - r`` in continuous time).  Inputs: the references ``r`` (p) when there is
        K_d or H, otherwise an additive input ``v`` on u (m).  Outputs: ``y`` (p) then ``u`` (m),
        with the model's signal names.  A ``StateSpace`` (python-control's ``LinearICSystem``),
        except with the time-varying Kalman filter, where it is a nonlinear interconnection.

        Raises
        ------
        NoSolution
            The solution has no gains (the design failed).
        """
        return self.systems(steady_state).closed_loop

    def closed_loop_matrices(self) -> Any:
        """The same closed loop as plain matrices (:class:`~fishocp.methods.lti.loop.LoopMatrices`)."""
        return closed_loop_matrices(self.model, self._require_gains(), self.L, self.H, self.Kd)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe report: gains, poles (``[re, im]``), spectral radius, stability, P, ε, ranks."""
        cert = self.certificates
        lyap = None if cert is None else cert.lyapunov
        out = super().to_dict()
        out.update({
            "name": self.name, "convention": self.convention.value, "dt": self.model.dt,
            "K": self.K, "L": self.L, "H": self.H, "Kd": self.Kd,
            "closed_loop_poles": None if cert is None else list(cert.closed_loop_poles.astype(complex)),
            "observer_poles": None if cert is None or cert.observer_poles is None else list(cert.observer_poles.astype(complex)),
            "requested_poles": None if self.requested_poles is None else list(self.requested_poles.astype(complex)),
            "requested_observer_poles": (None if self.requested_observer_poles is None
                                         else list(self.requested_observer_poles.astype(complex))),
            "time_domain": "continuous" if self.continuous else "discrete",
            "spectral_radius": None if cert is None else cert.spectral_radius,
            "spectral_abscissa": None if cert is None else cert.spectral_abscissa,
            "stability_margin": None if cert is None else cert.stability_margin,
            "stable": self.stable,
            "h2_norm": None if cert is None else cert.h2_norm,
            "margins": None if cert is None or cert.margins is None else cert.margins.to_dict(),
            "P": None if lyap is None else lyap.P,
            "sigma_bound": None if lyap is None else lyap.sigma_bound,
            "lyapunov": None if lyap is None else lyap.to_dict(),
            "controllability": None if cert is None else cert.controllability.to_dict(),
            "observability": None if cert is None else cert.observability.to_dict(),
            "augmented_controllability": (None if cert is None or cert.augmented_controllability is None
                                          else cert.augmented_controllability.to_dict()),
            "feedback_method": self.feedback_method, "observer_method": self.observer_method,
            "signals": {"states": list(self.model.state_labels), "inputs": list(self.model.input_labels),
                        "outputs": list(self.model.output_labels)},
            "kalman_schedule": None if self.kalman_schedule is None else self.kalman_schedule.to_dict(),
            "discretised": None if self.discretised is None else self.discretised.to_dict(),
            "warnings": list(self.warnings),
        })
        return jsonable(out)

    def plot(self, ax: Any = None) -> Any:
        """Pole map and step responses of the designed loop (:mod:`fishocp.problems.gains.figures`).

        With ``ax`` (one axes) only the pole map is drawn there; otherwise a new figure holds the
        pole map (and, for a discretised design, the sampled loop's poles in z) beside the unit-step
        responses of every closed-loop output.

        Returns
        -------
        matplotlib.axes.Axes or numpy.ndarray of Axes

        Raises
        ------
        NoSolution
            The design failed: there are no gains to draw.
        """
        from .figures import plot_solution

        return plot_solution(self, ax)


@dataclass(frozen=True)
class AnalysisResiduals:
    """Residuals of each analysed gain set, by name."""

    items: tuple[tuple[str, GainResiduals], ...]

    def to_dict(self) -> dict[str, Any]:
        """``{name: residuals}``."""
        return {name: r.to_dict() for name, r in self.items}


@dataclass(frozen=True, kw_only=True, eq=False)
class GainAnalysisSolution(Solution, CExport):
    """The analysis of several gain sets on one model.

    Attributes
    ----------
    results
        One :class:`GainSolution` per gain set, in the problem's order.
    """

    results: tuple[GainSolution, ...] = ()

    @property
    def stable(self) -> bool:
        """Whether every gain set is stable."""
        return all(r.stable for r in self.results)

    def __getitem__(self, name: str) -> GainSolution:
        for r in self.results:
            if r.name == name:
                return r
        raise ConfigError(f"no gain set {name!r}; sets: {[r.name for r in self.results]}")

    def __iter__(self) -> Iterator[GainSolution]:
        return iter(self.results)

    def residuals(self) -> AnalysisResiduals:
        """Residuals of every set."""
        return AnalysisResiduals(tuple((r.name, r.residuals()) for r in self.results))

    def plot(self, ax: Any = None) -> Any:
        """Pole maps of every gain set and their step responses overlaid (``ax``: ignored unless one set)."""
        from .figures import plot_analysis

        return plot_analysis(self, ax)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe report with one entry per gain set under ``gain_sets`` (each with its own status)."""
        out = super().to_dict()
        skip = {"kind", "solver", "wall_time", "stats"}
        out["stable"] = self.stable
        out["gain_sets"] = [{k: v for k, v in r.to_dict().items() if k not in skip} for r in self.results]
        return jsonable(out)
