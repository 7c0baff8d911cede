"""Solutions of gain problems: the gains, their certificates, self-checks and the closed loop."""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fishocp.core.errors import ConfigError, NoSolution
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution
from fishocp.methods.lti.certificates import Certificates
from fishocp.methods.lti.design import riccati_residual
from fishocp.methods.lti.model import Convention, DiscreteLTI

if TYPE_CHECKING:
    import control

__all__ = ["RiccatiRecord", "GainResiduals", "GainSolution", "GainAnalysisSolution", "AnalysisResiduals"]


@dataclass(frozen=True, kw_only=True, eq=False)
class RiccatiRecord:
    """A discrete algebraic Riccati equation and its solution X, kept for the residual check.

    ``A'XA - X - (A'XB + N)(R + B'XB)^-1 (B'XA + N') + Q = 0``; for a Kalman design the
    dual data ``(A', C', G W G', V)`` with X the prediction-error covariance.
    """

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    X: np.ndarray
    N: np.ndarray | None = None

    def residual(self) -> float:
        """Relative DARE residual (:func:`~fishocp.methods.lti.design.riccati_residual`)."""
        return riccati_residual(self.A, self.B, self.Q, self.R, self.X, self.N)


@dataclass(frozen=True, kw_only=True)
class GainResiduals:
    """Checks of a gain solution that do not trust the design.

    Attributes
    ----------
    pole_error
        Largest distance in z between achieved closed-loop poles and the requested ones
        (optimal matching), or None when no poles were requested (LQR, analysis).
    observer_pole_error
        The same for the observer poles.
    riccati_residual
        Relative residual of the LQR Riccati equation, or None.
    kalman_residual
        Relative residual of the Kalman filter Riccati equation, or None.
    lyapunov_residual
        ``‖Λ'PΛ - P + Q‖ / ‖P‖`` of the Lyapunov certificate, or None (unstable loop).
    reference_error
        ``‖G_cl(1) K_d - I‖``: steady-state gain error from reference to output (Eq. 4.3), or None.
    """

    pole_error: float | None = None
    observer_pole_error: float | None = None
    riccati_residual: float | None = None
    kalman_residual: float | None = None
    lyapunov_residual: float | None = None
    reference_error: float | None = None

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
class GainSolution(Solution):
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
    warnings
        Conditioning and stability warnings, as shown in the CLI table.
    """

    name: str = ""
    model: DiscreteLTI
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
    warnings: tuple[str, ...] = field(default_factory=tuple)

    @property
    def gain(self) -> np.ndarray | None:
        """K in the ``u = -K x`` convention, whatever :attr:`convention` is."""
        return None if self.K is None else self.convention.sign * self.K

    @property
    def closed_loop_poles(self) -> np.ndarray | None:
        """Poles of Λ (state feedback with integrators if any), in z."""
        return None if self.certificates is None else self.certificates.closed_loop_poles

    @property
    def observer_poles(self) -> np.ndarray | None:
        """Poles of ``A - L C``, in z."""
        return None if self.certificates is None else self.certificates.observer_poles

    @property
    def spectral_radius(self) -> float | None:
        """Largest pole modulus of the output-feedback loop (closed loop ∪ observer)."""
        return None if self.certificates is None else self.certificates.spectral_radius

    @property
    def stable(self) -> bool:
        """Whether every pole of the loop lies strictly inside the unit circle (False on failure)."""
        return self.certificates is not None and self.certificates.stable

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
        """Recompute the checks from the gains (independent of how they were designed)."""
        cert = self.certificates
        if cert is None or self.K is None:
            return GainResiduals()
        pole = None if self.requested_poles is None else _matched_distance(cert.closed_loop_poles, self.requested_poles)
        obs = None
        if self.requested_observer_poles is not None and cert.observer_poles is not None:
            obs = _matched_distance(cert.observer_poles, self.requested_observer_poles)
        ref = None
        if self.Kd is not None:
            A, B, C, D = self.model.matrices()
            K = self.gain
            dc = (C - D @ K) @ np.linalg.solve(np.eye(A.shape[0]) - A + B @ K, B) + D
            ref = float(np.linalg.norm(dc @ self.Kd - np.eye(dc.shape[0]), 2))
        return GainResiduals(
            pole_error=pole, observer_pole_error=obs,
            riccati_residual=None if self.riccati is None else self.riccati.residual(),
            kalman_residual=None if self.kalman is None else self.kalman.residual(),
            lyapunov_residual=None if cert.lyapunov is None else cert.lyapunov.residual,
            reference_error=ref)

    def closed_loop(self) -> control.StateSpace:
        """The nominal closed loop as a discrete ``control.StateSpace``.

        States ``[x, x̂ (with an observer), q (with integrators)]``; the control law is
        ``u = -K x̃ + H q + K_d r`` with ``x̃ = x̂`` when there is an observer; the observer is
        Eq. 4.2 and the integrators ``q(k+1) = q(k) + y(k) - r(k)`` (Eq. 4.5 in error form).
        Inputs: the reference ``r`` (p) when there is K_d or H, otherwise an additive input
        ``v`` on u (m).  Outputs: ``y`` (p) then ``u`` (m).

        Raises
        ------
        NoSolution
            The solution has no gains (the design failed).
        """
        import control  # lazily: python-control is heavy to import

        if self.K is None:
            raise NoSolution(f"{self.name or 'solution'}: no gains ({self.status.value}: {self.message})")
        A, B, C, D = self.model.matrices()
        n, m, p = self.model.n, self.model.m, self.model.p
        K = self.gain
        has_obs, has_int = self.L is not None, self.H is not None
        size = n + (n if has_obs else 0) + (p if has_int else 0)
        uses_r = has_int or self.Kd is not None
        nr = p if uses_r else m
        Fu = np.zeros((m, size))            # u = Fu s + Gu r
        Fu[:, (n if has_obs else 0):(2 * n if has_obs else n)] = -K
        if has_int:
            Fu[:, size - p:] = self.H
        Gu = (self.Kd if self.Kd is not None else np.zeros((m, p))) if uses_r else np.eye(m)
        Cx = np.zeros((p, size))
        Cx[:, :n] = C
        Cy, Dy = Cx + D @ Fu, D @ Gu         # y = Cy s + Dy r
        Acl = np.zeros((size, size))
        Bcl = np.zeros((size, nr))
        Acl[:n, :n] = A
        Acl[:n] += B @ Fu
        Bcl[:n] = B @ Gu
        if has_obs:
            obs = slice(n, 2 * n)
            Acl[obs, obs] = A - self.L @ C
            Acl[obs] += B @ Fu - self.L @ D @ Fu + self.L @ Cy
            Bcl[obs] = B @ Gu + self.L @ (Dy - D @ Gu)
        if has_int:
            q = slice(size - p, size)
            Acl[q, q] = np.eye(p)
            Acl[q] += Cy
            Bcl[q] = Dy - np.eye(p)
        inputs = [f"r[{i}]" for i in range(p)] if uses_r else [f"v[{i}]" for i in range(m)]
        outputs = [f"y[{i}]" for i in range(p)] + [f"u[{i}]" for i in range(m)]
        return control.ss(Acl, Bcl, np.vstack([Cy, Fu]), np.vstack([Dy, Gu]), self.model.dt,
                          inputs=inputs, outputs=outputs, name=self.name or None)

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
            "spectral_radius": None if cert is None else cert.spectral_radius,
            "stability_margin": None if cert is None else cert.stability_margin,
            "stable": self.stable,
            "P": None if lyap is None else lyap.P,
            "sigma_bound": None if lyap is None else lyap.sigma_bound,
            "lyapunov": None if lyap is None else lyap.to_dict(),
            "controllability": None if cert is None else cert.controllability.to_dict(),
            "observability": None if cert is None else cert.observability.to_dict(),
            "augmented_controllability": (None if cert is None or cert.augmented_controllability is None
                                          else cert.augmented_controllability.to_dict()),
            "feedback_method": self.feedback_method, "observer_method": self.observer_method,
            "warnings": list(self.warnings),
        })
        return jsonable(out)

    def plot(self, ax: Any = None) -> Any:
        """Pole map in the z-plane: unit circle, closed-loop (x), observer (o), requested (+).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(4.5, 4.5))
        t = np.linspace(0, 2 * np.pi, 400)
        ax.plot(np.cos(t), np.sin(t), color="0.6", lw=1)
        if self.requested_poles is not None:
            ax.plot(self.requested_poles.real, self.requested_poles.imag, "+", ms=12, color="k", label="requested")
        if self.closed_loop_poles is not None:
            cl = self.closed_loop_poles
            ax.plot(cl.real, cl.imag, "x", ms=9, color="C0", label="closed loop")
        if self.observer_poles is not None:
            ob = self.observer_poles
            ax.plot(ob.real, ob.imag, "o", mfc="none", ms=8, color="C1", label="observer")
        ax.set_aspect("equal")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.set_title(f"{self.name or 'gains'}: ρ = {self.spectral_radius:.4f}" if self.spectral_radius is not None else self.name)
        ax.legend(loc="lower left", fontsize=8)
        return ax


@dataclass(frozen=True)
class AnalysisResiduals:
    """Residuals of each analysed gain set, by name."""

    items: tuple[tuple[str, GainResiduals], ...]

    def to_dict(self) -> dict[str, Any]:
        """``{name: residuals}``."""
        return {name: r.to_dict() for name, r in self.items}


@dataclass(frozen=True, kw_only=True, eq=False)
class GainAnalysisSolution(Solution):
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

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe report with one entry per gain set under ``gain_sets``."""
        out = super().to_dict()
        skip = {"kind", "status", "ok", "solver", "wall_time", "stats"}
        out["stable"] = self.stable
        out["gain_sets"] = [{k: v for k, v in r.to_dict().items() if k not in skip} for r in self.results]
        return jsonable(out)
