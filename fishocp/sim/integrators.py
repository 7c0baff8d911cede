"""Fixed-step and adaptive integrators built from a model's one CasADi Function ``f(x, u)``.

Every integrator here is a :class:`casadi.Function` ``step(x, u) -> x_next`` over one
sample ``dt`` with the input held (zero-order hold), so single runs, batched runs
(:mod:`fishocp.sim.batch`) and OCP transcriptions share the same arithmetic.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_int, require_positive
from fishocp.models.base import Model, rk4_step

__all__ = ["Method", "step_function", "simulate", "Simulation"]


class Method(enum.StrEnum):
    """Integration method of :func:`step_function`."""

    RK2 = "rk2"
    """Heun's second-order Runge-Kutta (explicit trapezoid), the seed's simulator (Sec. 3.4)."""
    RK4 = "rk4"
    """Classical fourth-order Runge-Kutta."""
    CVODES = "cvodes"
    """SUNDIALS CVODES through ``casadi.integrator`` (adaptive BDF, tolerances 1e-10)."""


def step_function(model: Model, dt: float, method: Method | str = Method.RK2, substeps: int = 1) -> ca.Function:
    """``step(x, u) -> x_next``: ``substeps`` steps of ``method`` over ``dt`` seconds at constant ``u``.

    Parameters
    ----------
    model
        Any :class:`~fishocp.models.base.Model`; its :attr:`~fishocp.models.base.Model.f` is integrated.
    dt
        Sample time, s (> 0).
    method
        :class:`Method` or its value.
    substeps
        Fixed steps per sample (ignored by CVODES, which adapts).

    Notes
    -----
    RK2 (Heun): ``k1 = f(x, u)``, ``k2 = f(x + h k1, u)``, ``x+ = x + h (k1 + k2) / 2``.
    """
    require_model("model", model)
    dt = require_positive("dt", dt)
    require_int('substeps', substeps, minimum=1)
    try:
        method = Method(method)
    except ValueError as exc:
        raise ProblemError(f"`method` must be one of {[m.value for m in Method]} (got {method!r})") from exc
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    f = model.f
    if method is Method.CVODES:
        dae = {"x": x, "p": u, "ode": f(x, u)}
        integ = ca.integrator("cvodes_step", "cvodes", dae, 0.0, dt, {"abstol": 1e-10, "reltol": 1e-10})
        xm, um = ca.MX.sym("x", model.nx), ca.MX.sym("u", model.nu)
        return ca.Function("step", [xm, um], [integ(x0=xm, p=um)["xf"]], ["x", "u"], ["x_next"])
    if method is Method.RK4:
        xn = rk4_step(f, x, u, dt, substeps)
    else:
        h = dt / substeps
        xn = x
        for _ in range(substeps):
            k1 = f(xn, u)
            k2 = f(xn + h * k1, u)
            xn = xn + h / 2 * (k1 + k2)
    return ca.Function("step", [x, u], [xn], ["x", "u"], ["x_next"])


@dataclass(frozen=True)
class Simulation:
    """Sampled trajectories.

    Attributes
    ----------
    t
        Sample times, s, shape ``(n_t,)``.
    x
        States, shape ``(n_t, nx)`` (one run) or ``(n_runs, n_t, nx)`` (a batch).
    u
        Inputs held over ``[t_k, t_k+1)``, shape ``(n_t - 1, nu)`` or ``(n_runs, n_t - 1, nu)``.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray


def require_model(name: str, model: object) -> Model:
    """``model`` is a :class:`~fishocp.models.base.Model` (what the integrators read ``f``, ``nx``, ``nu`` of)."""
    if not isinstance(model, Model):
        raise ProblemError(f"`{name}` must be a fishocp Model (fishocp.models.*, or a subclass of "
                           f"fishocp.models.base.Model) (got {type(model).__name__}: {model!r})")
    return model


def check_inputs(model: Model, x0: ArrayLike, inputs: ArrayLike, batched: bool) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``x0`` and ``inputs`` shapes: ``(nx,)``/``(n_steps, nu)`` or batched with a leading run axis."""
    require_model("model", model)
    x0 = as_real_array("x0", x0)
    inputs = as_real_array("inputs", inputs)
    want_x, want_u = (2, 3) if batched else (1, 2)
    if x0.ndim != want_x or x0.shape[-1] != model.nx:
        raise ProblemError(f"`x0` must have shape {'(n_runs, ' if batched else '('}{model.nx}) (got {x0.shape})")
    if inputs.ndim != want_u or inputs.shape[-1] != model.nu or inputs.shape[-2] < 1:
        raise ProblemError(f"`inputs` must have shape {'(n_runs, ' if batched else '('}n_steps >= 1, {model.nu}) (got {inputs.shape})")
    if batched and inputs.shape[0] != x0.shape[0]:
        raise ProblemError(f"`inputs` has {inputs.shape[0]} runs but `x0` has {x0.shape[0]}")
    return x0, inputs


def simulate(model: Model, x0: ArrayLike, inputs: ArrayLike, dt: float,
             method: Method | str = Method.RK2, substeps: int = 1) -> Simulation:
    """Simulate one run with the input ``inputs[k]`` held over ``[k dt, (k+1) dt)``.

    Parameters
    ----------
    model
        The model (its CasADi ``f``).
    x0
        Initial state, shape ``(nx,)``.
    inputs
        Inputs, shape ``(n_steps, nu)``.
    dt, method, substeps
        As in :func:`step_function`.

    Returns
    -------
    Simulation
        ``t`` of length ``n_steps + 1`` and ``x`` of shape ``(n_steps + 1, nx)``.
    """
    x0, inputs = check_inputs(model, x0, inputs, batched=False)
    step = step_function(model, dt, method, substeps)
    n = inputs.shape[0]
    traj = np.asarray(step.mapaccum(n)(x0, inputs.T)).T
    return Simulation(t=dt * np.arange(n + 1), x=np.vstack([x0, traj]), u=inputs)
