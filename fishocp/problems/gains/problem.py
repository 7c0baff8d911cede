"""Controller-gain synthesis and analysis as declarative problems (Sec. 4.1-4.2.1, Eq. 4.1-4.13).

:class:`GainSynthesis` designs a state-feedback gain (poles, partial placement, continuous-time
poles or specifications, or LQR with cross term), optionally with output integrators
(Eq. 4.5-4.7), an observer (poles, steady-state or time-varying Kalman) and the reference gain of
Eq. 4.3, for a discrete model (``dt > 0``) or a continuous one (``dt = 0``); a continuous design
can be discretised (``discretise``) and is then certified again in discrete time.
:class:`GainAnalysis` reports the same certificates for given gain sets.  Method choices are
small frozen dataclasses; in problem files they are tables tagged with ``method``::

    [feedback]
    method = "continuous_poles"      # poles | partial_poles | continuous_poles | continuous_spec | lqr
    poles = [-0.15, -0.5, -5.0]      # complex poles as [re, im]
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Problem
from fishocp.core.schema import from_mapping
from fishocp.core.serialize import jsonable
from fishocp.core.validation import require_multiple
from fishocp.methods.lti.design import augment_integral, uncontrollable_modes, unstable
from fishocp.methods.lti.model import Convention, LTIModel, as_lti_model, model_to_dict, weight_matrix

from .checks import (
    FEEDBACK_METHODS,
    OBSERVER_METHODS,
    check_name,
    check_partial,
    check_stable,
    parse_spec,
    requested,
    require_modes,
)
from .specs import (
    LQR,
    ContinuousPoles,
    ContinuousSpec,
    Discretisation,
    Kalman,
    MatrixLike,
    NoiseEntry,
    PartialPoles,
    Poles,
    TimeVaryingKalman,
    spec_to_dict,
)

__all__ = ["Poles", "PartialPoles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "TimeVaryingKalman",
           "NoiseEntry", "Discretisation", "GainSet", "GainSynthesis", "GainAnalysis", "analyse_gains"]


@dataclass(frozen=True, kw_only=True)
class GainSynthesis(Problem):
    """Design controller gains for an LTI model, discrete or continuous (Sec. 4.1-4.2.1).

    Parameters
    ----------
    model
        ``control.StateSpace`` / ``TransferFunction`` (continuous ``dt = 0`` or with a sample
        time), a preset name (``"steering_seed"``: Eq. 4.1; ``"bcd_depth_5m"``: the BCD of
        Eq. 5.16 linearised at 5 m) or a table ``{A, B, C, D?, dt, states?, inputs?, outputs?}``
        (``dt = 0`` for continuous time); stored as
        :class:`~fishocp.methods.lti.model.LTIModel` with its signal names.
    feedback
        :class:`Poles` (in the model's time base), :class:`PartialPoles`, :class:`ContinuousPoles`,
        :class:`ContinuousSpec` or :class:`LQR`; with ``integral`` it applies to the augmented
        pair (A', B') of Eq. 4.6 (n + p poles).
    observer
        :class:`Poles`, :class:`PartialPoles`, :class:`ContinuousPoles`, :class:`ContinuousSpec`,
        :class:`Kalman`, :class:`TimeVaryingKalman` or None: the gain L of Eq. 4.2 / 4.14
        (n poles of ``A - L C``).
    integral
        Add output integrators ``q(k+1) = q(k) + y(k)`` (``dq/dt = y`` in continuous time) and
        design ``K' = [-K, H]`` (Eq. 4.5-4.7).
    reference_gain
        Compute K_d for zero steady-state error of ``y`` to a constant reference (Eq. 4.3);
        needs as many inputs as outputs and no integral action (which already gives it).
    convention
        Sign convention of the reported K (``"u=-Kx"`` or ``"u=Kx"``, the latter is Eq. 4.3's).
    allow_unstable
        Accept requested poles on or outside the stability boundary (unit circle, imaginary axis)
        and unstable modes kept by partial placement: the gains are computed and returned, but a
        loop that is not stable is ``not_certified``, never ``optimal``
        (:mod:`~fishocp.problems.gains.verdict`).
    lyapunov_Q
        Q of ``Λ'PΛ - P = -Q`` (Eq. 4.8, 4.11) or ``Λ'P + PΛ = -Q``: scalar (× I), diagonal or
        matrix; identity if None.
    name
        Identifier used as the prefix in firmware exports.
    dt
        Sample time, s, for a python-control ``model`` with ``dt = True`` (discrete, sample time
        unspecified); consumed into the model (the field is None afterwards).
    discretise
        :class:`Discretisation` of a continuous design (``c2d`` of plant and controller, the
        discrete loop certified again), or None.

    Raises
    ------
    ProblemError
        Bad dimensions or values, unstable or unpaired poles, uncontrollable/unobservable modes,
        an unspecified sample time.
    ConfigError
        Unknown ``method`` or keys in a method table.

    Examples
    --------
    >>> from fishocp.models.steering import steering_model
    >>> p = GainSynthesis(model=steering_model(), feedback=ContinuousPoles([-0.15, -0.5, -5.0]),
    ...                   reference_gain=True, convention="u=Kx")
    >>> p.model.n, p.requested_poles().round(4).real.tolist()
    (3, [0.9277, 0.7788, 0.0821])
    """

    kind: ClassVar[str] = "gain_synthesis"

    model: LTIModel | str
    feedback: Poles | PartialPoles | ContinuousPoles | ContinuousSpec | LQR
    observer: Poles | PartialPoles | ContinuousPoles | ContinuousSpec | Kalman | TimeVaryingKalman | None = None
    integral: bool = False
    reference_gain: bool = False
    convention: Convention = Convention.NEGATIVE
    allow_unstable: bool = False
    lyapunov_Q: MatrixLike | None = None
    name: str = ""
    dt: float | None = None
    discretise: Discretisation | None = None

    def __post_init__(self) -> None:
        model = as_lti_model(self.model, dt=self.dt)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "dt", None)
        object.__setattr__(self, "feedback", parse_spec("feedback", self.feedback, FEEDBACK_METHODS))
        if self.observer is not None:
            object.__setattr__(self, "observer", parse_spec("observer", self.observer, OBSERVER_METHODS))
        object.__setattr__(self, "convention", Convention.parse(self.convention))
        for flag in ("integral", "reference_gain", "allow_unstable"):
            if not isinstance(getattr(self, flag), bool):
                raise ProblemError(f"`{flag}` must be true or false (got {getattr(self, flag)!r})")
        check_name("name", self.name)
        n, m, p = model.n, model.m, model.p
        cont = model.continuous
        A, B, C, D = model.matrices()
        A_fb, B_fb = augment_integral(A, B, C, D, cont) if self.integral else (A, B)
        pair = "(A', B') of Eq. 4.6" if self.integral else "(A, B)"
        zero = "s = 0" if cont else "z = 1"
        hint = f" (integral action also needs m >= p and no plant zero at {zero})" if self.integral else ""
        fb = self.feedback
        if isinstance(fb, LQR):
            fb.matrices(A_fb.shape[0], m, "feedback")
            modes = uncontrollable_modes(A_fb, B_fb)
            bad = [z for z, u in zip(modes, unstable(modes, cont)) if u]
            require_modes("feedback", bad, "unstable uncontrollable", pair, "LQR needs a stabilisable pair" + hint)
        else:
            poles = fb.model_poles(model.dt, A_fb.shape[0], "feedback")
            check_stable("feedback", poles, self.allow_unstable, cont)
            if isinstance(fb, PartialPoles):
                check_partial("feedback", fb, A_fb, B_fb, pair, cont, self.allow_unstable)
            else:
                require_modes("feedback", uncontrollable_modes(A_fb, B_fb), "uncontrollable", pair,
                               "pole placement needs a controllable pair" + hint)
        obs = self.observer
        if isinstance(obs, Kalman):
            obs.matrices(model, "observer")
            modes = uncontrollable_modes(A.T, C.T)
            bad = [z for z, u in zip(modes, unstable(modes, cont)) if u]
            require_modes("observer", bad, "unstable unobservable", "(A, C)", "a Kalman gain needs a detectable pair")
            if isinstance(obs, TimeVaryingKalman):
                obs.initial_covariance(n, "observer")
                if not cont:
                    require_multiple("observer.horizon", obs.horizon, model.dt, "the sample time dt")
                if np.any(D):
                    raise ProblemError("`model.D` must be zero for a time-varying Kalman filter "
                                       "(python-control's filter has no feedthrough term)")
        elif obs is not None:
            poles = obs.model_poles(model.dt, n, "observer")
            check_stable("observer", poles, self.allow_unstable, cont)
            if isinstance(obs, PartialPoles):
                check_partial("observer", obs, A.T, C.T, "(A', C')", cont, self.allow_unstable)
            else:
                require_modes("observer", uncontrollable_modes(A.T, C.T), "unobservable", "(A, C)",
                               "observer pole placement needs an observable pair")
        if self.discretise is not None:
            if not isinstance(self.discretise, Discretisation):
                object.__setattr__(self, "discretise", from_mapping(Discretisation, self.discretise, where="`discretise`"))
            if not cont:
                raise ProblemError(f"`discretise` applies to a continuous-time model; `model` is discrete "
                                   f"(dt = {model.dt:g} s): design on it directly")
            if isinstance(obs, TimeVaryingKalman):
                raise ProblemError("`discretise` needs a steady-state observer; a time-varying Kalman filter is "
                                   "designed on the discrete model itself (control.c2d the model first)")
        if self.reference_gain and self.integral:
            raise ProblemError("`reference_gain` must be false when `integral` is true: "
                               "the integrators already remove the steady-state error (Eq. 4.5-4.7)")
        if self.reference_gain and m != p:
            raise ProblemError(f"`reference_gain` needs as many inputs as outputs (model has m = {m}, p = {p})")
        if self.lyapunov_Q is not None:
            weight_matrix("lyapunov_Q", self.lyapunov_Q, A_fb.shape[0], definite=True)

    def feedback_pair(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)``, or ``(A', B')`` of Eq. 4.6 with integral action."""
        A, B, C, D = self.model.matrices()
        return augment_integral(A, B, C, D, self.model.continuous) if self.integral else (A, B)

    def requested_poles(self) -> np.ndarray | None:
        """The closed-loop poles the feedback spec asks for, in z (s for a continuous model); None for LQR."""
        if isinstance(self.feedback, LQR):
            return None
        A_fb, _ = self.feedback_pair()
        return requested(self.feedback, A_fb, self.model.dt, A_fb.shape[0], "feedback")

    def requested_observer_poles(self) -> np.ndarray | None:
        """The observer poles the observer spec asks for (None for Kalman or no observer)."""
        if self.observer is None or isinstance(self.observer, Kalman):
            return None
        A = np.array(self.model.A, dtype=float)
        return requested(self.observer, A.T, self.model.dt, self.model.n, "observer")

    def lyapunov_weight(self) -> np.ndarray:
        """Q of Eq. 4.8 / 4.11 as a matrix of the loop's size."""
        size = self.model.n + (self.model.p if self.integral else 0)
        return np.eye(size) if self.lyapunov_Q is None else weight_matrix("lyapunov_Q", self.lyapunov_Q, size, definite=True)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description with tagged method tables; ``from_dict`` reads it back."""
        out: dict[str, Any] = {"kind": self.kind, "model": model_to_dict(self.model),
                               "feedback": spec_to_dict(self.feedback)}
        if self.observer is not None:
            out["observer"] = spec_to_dict(self.observer)
        out.update(integral=self.integral, reference_gain=self.reference_gain, convention=self.convention.value,
                   allow_unstable=self.allow_unstable, name=self.name)
        if self.lyapunov_Q is not None:
            out["lyapunov_Q"] = self.lyapunov_Q
        if self.discretise is not None:
            out["discretise"] = self.discretise.to_dict()
        return jsonable(out)


from .analysis import GainAnalysis, GainSet, analyse_gains  # noqa: E402, F401  (re-exported; analysis does not import this module)
