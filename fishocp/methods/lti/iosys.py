"""The designed loop as python-control I/O systems with named signals.

A gain set becomes three systems that ``control.interconnect`` joins by signal name:

* the **plant** (the model, its own state, input and output names; without an observer it
  also puts out its state for the state feedback);
* the **estimator**: the observer of Eq. 4.2 / 4.14 as a ``StateSpace`` (inputs ``y`` and ``u``,
  outputs and states the estimates ``x̂``), or the time-varying Kalman filter of
  ``control.create_estimator_iosystem`` (states ``x̂`` and the covariance ``P``);
* the **controller**: ``u = -K x̃ + H q + K_d r`` with the output integrators of Eq. 4.5 in error
  form, ``q(k+1) = q(k) + y(k) - r(k)`` (``dq/dt = y - r``).  Without integral action and with
  an estimator it is ``control.create_statefbk_iosystem``'s reference-gain controller.

Derived signal names follow the model's: default names ``x[i]``, ``y[i]``, ``u[i]`` give
``xhat[i]``, ``q[i]``, ``r[i]``, ``v[i]``; a named state ``depth`` gives ``depth_hat``, a named
output ``depth`` gives ``depth_int`` and ``depth_ref``, a named input ``gas_rate`` (without a
reference) gives the additive input ``gas_rate_ff``.  The closed loop's inputs are the
references (or the additive inputs), its outputs ``y`` then ``u``; its states are
``[x, x̂, q]`` (plant, estimator, controller), so ``control.input_output_response`` runs it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .model import LTIModel

if TYPE_CHECKING:
    import control

__all__ = ["Signals", "signals", "plant_system", "observer_system", "kalman_estimator", "controller_system",
           "closed_loop_system", "LoopSystems", "DISCRETISATION_METHODS"]

DISCRETISATION_METHODS = ("zoh", "foh", "impulse", "tustin", "bilinear", "euler", "backward_diff", "gbt")
"""Methods of ``control.c2d`` for state-space systems (``scipy.signal.cont2discrete``); ``gbt``
needs ``alpha``.  (``matched`` exists for single-input single-output transfer functions only.)"""


def _derived(names: tuple[str, ...], prefix: str, new_prefix: str, suffix: str) -> list[str]:
    if names == tuple(f"{prefix}[{i}]" for i in range(len(names))):
        return [f"{new_prefix}[{i}]" for i in range(len(names))]
    return [f"{name}{suffix}" for name in names]


@dataclass(frozen=True)
class Signals:
    """Names of every signal of the loop.

    Attributes
    ----------
    states, inputs, outputs
        The model's (``x``, ``u``, ``y``).
    estimates
        The estimates ``x̂`` (outputs and states of the estimator).
    integrators
        The integrator states ``q`` of the controller.
    commands
        The closed loop's inputs: references ``r`` (one per output) when there is a reference
        gain or integral action, else additive inputs ``v`` on ``u`` (one per input).
    state_outputs
        What the plant puts out as its state when there is no estimator.
    """

    states: list[str]
    inputs: list[str]
    outputs: list[str]
    estimates: list[str]
    integrators: list[str]
    commands: list[str]
    state_outputs: list[str]


def _full_state_output(model: LTIModel) -> bool:
    """Whether ``y = x`` already (C = I, D = 0): the outputs are the state."""
    A, B, C, D = model.matrices()
    return C.shape == A.shape and np.array_equal(C, np.eye(model.n)) and not np.any(D)


def signals(model: LTIModel, uses_reference: bool) -> Signals:
    """The names of :class:`Signals` for ``model``."""
    states, inputs, outputs = model.state_labels, model.input_labels, model.output_labels
    commands = (_derived(outputs, "y", "r", "_ref") if uses_reference else _derived(inputs, "u", "v", "_ff"))
    if _full_state_output(model):
        state_outputs = list(outputs)
    elif set(states) & set(outputs):
        state_outputs = [f"{s}_state" for s in states]
    else:
        state_outputs = list(states)
    return Signals(states=list(states), inputs=list(inputs), outputs=list(outputs),
                   estimates=_derived(states, "x", "xhat", "_hat"), integrators=_derived(outputs, "y", "q", "_int"),
                   commands=commands, state_outputs=state_outputs)


def _name(model: LTIModel) -> str:
    return model.name or "plant"


def plant_system(model: LTIModel, state_output: bool = False) -> control.StateSpace:
    """The model as a named ``StateSpace``; ``state_output`` appends the state to the outputs.

    The state is appended only when the outputs are not already the state (``C = I``, ``D = 0``).
    """
    import control

    if not state_output or _full_state_output(model):
        return model.ss()
    A, B, C, D = model.matrices()
    sig = signals(model, False)
    return control.ss(A, B, np.vstack([C, np.eye(model.n)]), np.vstack([D, np.zeros((model.n, model.m))]), model.dt,
                      name=_name(model), states=sig.states, inputs=sig.inputs, outputs=sig.outputs + sig.state_outputs)


def observer_system(model: LTIModel, L: np.ndarray, name: str = "estimator") -> control.StateSpace:
    """The observer ``x̂⁺ = A x̂ + B u + L (y - C x̂ - D u)`` (Eq. 4.2 / 4.14) as a named ``StateSpace``.

    Inputs ``y`` then ``u``; outputs and states the estimates.
    """
    import control

    A, B, C, D = model.matrices()
    sig = signals(model, False)
    return control.ss(A - L @ C, np.hstack([L, B - L @ D]), np.eye(model.n), np.zeros((model.n, model.p + model.m)),
                      model.dt, name=name, states=sig.estimates, inputs=sig.outputs + sig.inputs,
                      outputs=sig.estimates)


def kalman_estimator(model: LTIModel, G: np.ndarray, W: np.ndarray, V: np.ndarray, P0: np.ndarray,
                     name: str = "estimator") -> control.NonlinearIOSystem:
    """The time-varying Kalman filter of ``control.create_estimator_iosystem`` (states ``x̂`` and ``P``).

    Discrete: the one-step predictor ``L(k) = A P(k) C' (C P(k) C' + V)^-1`` with the Riccati
    recursion of P; continuous: ``L(t) = P(t) C' V^-1`` with the Riccati differential equation.
    The covariance state starts at ``P0``.  Needs ``D = 0`` (python-control's filter has no
    feedthrough term).
    """
    import control

    sig = signals(model, False)
    return control.create_estimator_iosystem(model.ss(), W, V, P0, G=G, estimate_labels=sig.estimates,
                                             measurement_labels=sig.outputs, control_labels=sig.inputs, name=name)


def controller_system(model: LTIModel, K: np.ndarray, H: np.ndarray | None, Kd: np.ndarray | None,
                      state_signals: list[str], name: str = "controller") -> control.StateSpace:
    """The control law ``u = -K x̃ + H q + G_u c`` with the integrators of Eq. 4.5, as a named ``StateSpace``.

    Inputs: the commands ``c`` (references r, or additive inputs v), the state signals
    ``x̃`` (estimates or measured state), and with integral action the outputs ``y``.
    ``G_u`` is K_d (references), 0 (references with integral action only) or I (additive inputs).
    """
    import control

    n, m, p = model.n, model.m, model.p
    uses_r = H is not None or Kd is not None
    sig = signals(model, uses_r)
    nc = p if uses_r else m
    Gu = (Kd if Kd is not None else np.zeros((m, p))) if uses_r else np.eye(m)
    if H is None:
        return control.ss(np.zeros((0, 0)), np.zeros((0, nc + n)), np.zeros((m, 0)), np.hstack([Gu, -K]), model.dt,
                          name=name, inputs=sig.commands + state_signals, outputs=sig.inputs)
    Aq = np.zeros((p, p)) if model.continuous else np.eye(p)
    Bq = np.hstack([-np.eye(p), np.zeros((p, n)), np.eye(p)])
    return control.ss(Aq, Bq, H, np.hstack([Gu, -K, np.zeros((m, p))]), model.dt, name=name,
                      states=sig.integrators, inputs=sig.commands + state_signals + sig.outputs, outputs=sig.inputs)


@dataclass(frozen=True, eq=False)
class LoopSystems:
    """The named python-control systems of a gain set.

    Attributes
    ----------
    plant
        The model (with its state as extra outputs when there is no estimator).
    estimator
        Observer ``StateSpace`` or time-varying Kalman ``NonlinearIOSystem``; None without one.
    controller
        The control law (:func:`controller_system` or ``control.create_statefbk_iosystem``'s).
    closed_loop
        ``control.interconnect`` of the three: inputs the commands, outputs ``y`` then ``u``.
    signals
        The names used.
    """

    plant: Any
    estimator: Any
    controller: Any
    closed_loop: Any
    signals: Signals


def closed_loop_system(model: LTIModel, K: np.ndarray, L: np.ndarray | None, H: np.ndarray | None,
                       Kd: np.ndarray | None, estimator: Any = None, name: str = "") -> LoopSystems:
    """Plant, estimator, controller and their interconnection for gains in the ``u = -K x`` convention.

    Parameters
    ----------
    estimator
        An estimator system to use instead of the observer of ``L`` (the time-varying Kalman filter).
    name
        Prefix of the systems' names (default: the model's name or ``plant``).
    """
    import control

    uses_r = H is not None or Kd is not None
    sig = signals(model, uses_r)
    prefix = name or _name(model)
    if estimator is None and L is not None:
        estimator = observer_system(model, L, name=f"{prefix}_estimator")
    plant = plant_system(model, state_output=estimator is None)
    state_signals = sig.estimates if estimator is not None else sig.state_outputs
    if estimator is not None and H is None:
        gain_u = Kd if Kd is not None else np.eye(model.m)
        controller, closed = control.create_statefbk_iosystem(
            plant, K, feedfwd_gain=gain_u, feedfwd_pattern="refgain", estimator=estimator, ref_labels=sig.commands,
            name=f"{prefix}_controller")
        return LoopSystems(plant=plant, estimator=estimator, controller=controller, closed_loop=closed, signals=sig)
    controller = controller_system(model, K, H, Kd, state_signals, name=f"{prefix}_controller")
    parts = [plant] + ([estimator] if estimator is not None else []) + [controller]
    closed = control.interconnect(parts, inplist=sig.commands, inputs=sig.commands, outlist=sig.outputs + sig.inputs,
                                  outputs=sig.outputs + sig.inputs, name=f"{prefix}_closed_loop")
    return LoopSystems(plant=plant, estimator=estimator, controller=controller, closed_loop=closed, signals=sig)
