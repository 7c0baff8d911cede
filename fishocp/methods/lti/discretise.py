"""Discretisation of a continuous-time design: ``control.c2d`` of plant and controller, re-certified.

A digital controller holds its output between samples, so the plant is sampled with a zero-order
hold by default; the observer and the control law (with its integrators) are discretised with the
method asked for (emulation design).  The observer is sampled on its own, so that it sees the
input the plant really gets (held over the sample), as long as its sampled form has no
feedthrough (``zoh``, ``euler``); with methods that give it one (``tustin``, ``foh``,
``backward_diff``, ``gbt``) observer and law are joined into one controller from the commands
and the measurements to ``u`` before sampling, which keeps the loop free of algebraic loops.
The discrete loop is the interconnection of the sampled systems; its
certificates are computed again from scratch: the poles of the whole loop and their spectral
radius, a Lyapunov matrix from ``dlyap`` (Eq. 4.8), and, when the discretised controller has the
seed's form ``u = -K x + H q``, ``q(k+1) = q(k) + y(k) - r(k)`` (zoh, impulse, euler of the
integrators), every discrete certificate of :func:`~fishocp.methods.lti.certificates.certify`
including the event-trigger bound ε of Eq. 4.13.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.serialize import jsonable

from .certificates import Certificates, certify
from .iosys import LoopSystems, closed_loop_system, controller_system, plant_system
from .model import DiscreteLTI, LTIModel

__all__ = ["DiscretisedLoop", "discretise_loop"]


@dataclass(frozen=True, kw_only=True, eq=False)
class DiscretisedLoop:
    """A continuous design sampled at ``dt`` and certified in discrete time.

    Attributes
    ----------
    dt, method, plant_method
        Sample time (s) and the ``c2d`` methods of controller and plant.
    model
        The sampled plant (signal names kept).
    continuous_model, K, L, H_continuous, Kd, prewarp_frequency, alpha, name
        What was sampled (gains in the ``u = -K x`` convention), kept so that :attr:`systems`
        can be rebuilt: the record itself holds only arrays, so solutions save and load.
    joint
        Whether observer and law were sampled as one controller (methods with feedthrough).
    loop_poles
        Poles of the whole sampled loop, in z.
    mapped_poles
        ``exp(s T)`` of the continuous loop's poles: what an exact sampling would give.
    spectral_radius, stable
        Largest pole modulus of the sampled loop and whether it is below 1.
    lyapunov_P, lyapunov_residual
        P with ``A_cl' P A_cl - P = -I`` for the whole loop and its relative residual (None if unstable).
    observer_poles
        Poles of the sampled estimator, in z (None without an observer).
    H
        Integral gain in the seed's form (Eq. 4.7, ``q(k+1) = q(k) + y(k) - r(k)``), or None.
    state_feedback
        The discrete certificates of ``(K, H)`` on the sampled plant (with ε of Eq. 4.13) when
        the sampled controller has the seed's form, else None.
    """

    dt: float
    method: str
    plant_method: str
    model: DiscreteLTI
    continuous_model: LTIModel
    K: np.ndarray
    L: np.ndarray | None
    H_continuous: np.ndarray | None
    Kd: np.ndarray | None
    prewarp_frequency: float | None
    alpha: float | None
    name: str
    loop_poles: np.ndarray
    mapped_poles: np.ndarray
    spectral_radius: float
    stable: bool
    lyapunov_P: np.ndarray | None
    lyapunov_residual: float | None
    observer_poles: np.ndarray | None
    H: np.ndarray | None
    state_feedback: Certificates | None
    joint: bool = False

    @property
    def systems(self) -> LoopSystems:
        """Sampled plant, estimator (sampled on its own), controller and their ``interconnect``."""
        return _sample(self.continuous_model, self.K, self.L, self.H_continuous, self.Kd, self.dt, self.method,
                       self.plant_method, self.prewarp_frequency, self.alpha, self.name)[1]

    @property
    def pole_map_error(self) -> float:
        """Largest distance between the sampled loop's poles and ``exp(s T)`` (optimal matching)."""
        from scipy.optimize import linear_sum_assignment

        cost = np.abs(self.loop_poles[:, None] - self.mapped_poles[None, :])
        rows, cols = linear_sum_assignment(cost)
        return float(cost[rows, cols].max())

    @property
    def sigma_bound(self) -> float | None:
        """ε of Eq. 4.13 of the sampled state feedback, or None."""
        lyap = None if self.state_feedback is None else self.state_feedback.lyapunov
        return None if lyap is None else lyap.sigma_bound

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe report of the discrete certificates."""
        sf = self.state_feedback
        return jsonable({
            "dt": self.dt, "method": self.method, "plant_method": self.plant_method, "joint": self.joint,
            "model": self.model.to_dict(), "loop_poles": list(self.loop_poles.astype(complex)),
            "mapped_poles": list(self.mapped_poles.astype(complex)), "pole_map_error": self.pole_map_error,
            "spectral_radius": self.spectral_radius, "stable": self.stable, "P": self.lyapunov_P,
            "lyapunov_residual": self.lyapunov_residual,
            "observer_poles": None if self.observer_poles is None else list(self.observer_poles.astype(complex)),
            "H": self.H, "sigma_bound": self.sigma_bound,
            "state_feedback_poles": None if sf is None else list(sf.closed_loop_poles.astype(complex)),
            "estimator": None if self.systems.estimator is None else {
                "A": np.asarray(self.systems.estimator.A), "B": np.asarray(self.systems.estimator.B)},
        })


def _c2d(system: Any, dt: float, method: str, alpha: float | None, prewarp: float | None, name: str) -> Any:
    import control

    if system.nstates == 0:  # a static gain samples to itself
        return control.ss(np.zeros((0, 0)), np.zeros((0, system.ninputs)), np.zeros((system.noutputs, 0)),
                          np.asarray(system.D), dt, name=name, inputs=list(system.input_labels),
                          outputs=list(system.output_labels))
    return control.c2d(system, dt, method=method, alpha=alpha, prewarp_frequency=prewarp, name=name)


def _seed_integral(controller: Any, n: int, p: int, nc: int, K: np.ndarray, dt: float) -> np.ndarray | None:
    """H of the seed's form if the sampled integrator is ``q(k+1) = q(k) + c (y - r)``, ``u = C q - K x + ...``."""
    A, B, C, D = (np.asarray(getattr(controller, k)) for k in "ABCD")
    if not np.allclose(A, np.eye(p), rtol=0, atol=1e-12):
        return None
    c = B[0, nc + n] if B.size else 0.0
    expected_B = np.hstack([-c * np.eye(p), np.zeros((p, n)), c * np.eye(p)])
    if c == 0 or not np.allclose(B, expected_B, rtol=1e-12, atol=1e-15) or np.any(D[:, nc + n:]) \
            or not np.allclose(D[:, nc:nc + n], -K, rtol=1e-12, atol=1e-15):
        return None
    return c * C


def _sample(model: LTIModel, K: np.ndarray, L: np.ndarray | None, H: np.ndarray | None, Kd: np.ndarray | None,
            dt: float, method: str, plant_method: str, prewarp_frequency: float | None, alpha: float | None,
            name: str) -> tuple[DiscreteLTI, LoopSystems, Any, LoopSystems, bool]:
    """``(sampled model, sampled systems, sampled state-feedback law, continuous systems, joint)``."""
    import control

    systems = closed_loop_system(model, K, L, H, Kd, name=name)
    plant_c = model.ss()
    plant_d_ss = _c2d(plant_c, dt, plant_method, alpha if plant_method == "gbt" else None,
                      prewarp_frequency if plant_method in ("tustin", "bilinear") else None, plant_c.name)
    model_d = model.with_matrices(*(np.asarray(getattr(plant_d_ss, k)) for k in "ABCD"), dt=dt)
    assert isinstance(model_d, DiscreteLTI)
    sig = systems.signals
    extra = dict(alpha=alpha if method == "gbt" else None,
                 prewarp=prewarp_frequency if method in ("tustin", "bilinear") else None)
    ctrl_name = systems.controller.name
    law_sf = controller_system(model, K, H, Kd, sig.state_outputs, name=ctrl_name)
    law_sf_d = _c2d(law_sf, dt, method, name=ctrl_name, **extra)
    estimator = None
    joint = False
    parts = [law_sf_d]
    if systems.estimator is not None:
        estimator = _c2d(systems.estimator, dt, method, name=systems.estimator.name, **extra)
        law = controller_system(model, K, H, Kd, sig.estimates, name=ctrl_name)
        joint = bool(np.any(np.asarray(estimator.D)))
        if joint:
            joined = control.interconnect([systems.estimator, law], inplist=sig.commands + sig.outputs,
                                          inputs=sig.commands + sig.outputs, outlist=sig.inputs, outputs=sig.inputs,
                                          name=ctrl_name)
            parts = [_c2d(joined, dt, method, name=ctrl_name, **extra)]
        else:
            parts = [estimator, _c2d(law, dt, method, name=ctrl_name, **extra)]
    plant = plant_system(model_d, state_output=systems.estimator is None)
    closed = control.interconnect([plant, *parts], inplist=sig.commands, inputs=sig.commands,
                                  outlist=sig.outputs + sig.inputs, outputs=sig.outputs + sig.inputs,
                                  name=f"{systems.closed_loop.name}_sampled")
    sampled = LoopSystems(plant=plant, estimator=estimator, controller=parts[-1], closed_loop=closed, signals=sig)
    return model_d, sampled, law_sf_d, systems, joint


def discretise_loop(model: LTIModel, K: np.ndarray, L: np.ndarray | None, H: np.ndarray | None,
                    Kd: np.ndarray | None, dt: float, method: str = "zoh", plant_method: str = "zoh",
                    prewarp_frequency: float | None = None, alpha: float | None = None,
                    name: str = "") -> DiscretisedLoop:
    """Sample the continuous loop of the gains (``u = -K x`` convention, observer L) at ``dt`` and certify it.

    Raises
    ------
    ValueError, ArithmeticError
        ``c2d`` or the certificates fail numerically.
    """
    import control

    model_d, sampled, law_sf_d, systems, joint = _sample(model, K, L, H, Kd, dt, method, plant_method,
                                                         prewarp_frequency, alpha, name)
    A_cl = np.asarray(sampled.closed_loop.A)
    poles = np.linalg.eigvals(A_cl)
    rho = float(np.max(np.abs(poles))) if poles.size else 0.0
    c_poles = np.linalg.eigvals(np.asarray(systems.closed_loop.A))
    P = residual = None
    if rho < 1.0:
        P = np.asarray(control.dlyap(A_cl.T, np.eye(A_cl.shape[0]), method="scipy"))
        P = (P + P.T) / 2
        residual = float(np.linalg.norm(A_cl.T @ P @ A_cl - P + np.eye(A_cl.shape[0])) / max(1.0, np.linalg.norm(P)))
    nc = len(sampled.signals.commands)
    H_seed = None if H is None else _seed_integral(law_sf_d, model.n, model.p, nc, K, dt)
    seed_form = H is None or H_seed is not None
    state_feedback = certify(model_d, K, None, H_seed, None) if seed_form else None
    estimator = sampled.estimator
    return DiscretisedLoop(
        dt=dt, method=method, plant_method=plant_method, model=model_d, continuous_model=model, K=K, L=L,
        H_continuous=H, Kd=Kd, prewarp_frequency=prewarp_frequency, alpha=alpha, name=name,
        loop_poles=poles, mapped_poles=np.exp(c_poles * dt), spectral_radius=rho, stable=bool(rho < 1.0),
        lyapunov_P=P, lyapunov_residual=residual,
        observer_poles=None if estimator is None else np.linalg.eigvals(np.asarray(estimator.A)),
        H=H_seed, state_feedback=state_feedback, joint=joint)
