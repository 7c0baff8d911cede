"""What every fishocp model offers: named states/inputs and one CasADi Function.

The dynamics ``f(x, u) -> xdot`` are written once, symbolically; numeric
evaluation, simulation, linearisation and OCP transcription all call that same
Function.
"""
from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import control

__all__ = ["Model", "rk4_step"]


class Model:
    """Base class: subclasses define ``state_names``, ``input_names`` and ``_rhs``.

    Attributes
    ----------
    state_names, input_names
        Names of the state and input components, in order.
    state_units, input_units
        Their SI units, for tables and plots.
    """

    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    input_units: tuple[str, ...] = ()

    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:  # pragma: no cover - abstract
        raise NotImplementedError

    @cached_property
    def f(self) -> ca.Function:
        """The dynamics as a CasADi Function ``f(x, u) -> xdot``."""
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        return ca.Function("f", [x, u], [self._rhs(x, u)], ["x", "u"], ["xdot"])

    def rhs(self, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        """Evaluate ``f`` numerically for one state/input pair, shape (nx,)."""
        return np.asarray(self.f(np.asarray(x, float), np.asarray(u, float))).ravel()

    def rhs_many(self, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        """Evaluate ``f`` on many points: ``x`` (n, nx), ``u`` (n, nu) -> (n, nx)."""
        x = np.atleast_2d(np.asarray(x, float))
        u = np.atleast_2d(np.asarray(u, float))
        fm = self.f.map(x.shape[0])
        return np.asarray(fm(x.T, u.T)).T

    def linearize(self, x0: ArrayLike, u0: ArrayLike) -> control.StateSpace:
        """Jacobian linearisation about ``(x0, u0)`` as a continuous-time StateSpace.

        The Jacobians are CasADi's exact derivatives of :attr:`f`; the output is
        the full state.
        """
        import control  # python-control is heavy to import; only linearisation needs it

        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        rhs = self.f(x, u)
        jac = ca.Function("linearization", [x, u], [ca.jacobian(rhs, x), ca.jacobian(rhs, u)])
        a, b = (np.asarray(m, float) for m in jac(np.asarray(x0, float), np.asarray(u0, float)))
        return control.ss(a, b, np.eye(self.nx), np.zeros((self.nx, self.nu)),
                          states=list(self.state_names), inputs=list(self.input_names),
                          outputs=list(self.state_names))


def rk4_step(f: ca.Function, x: ca.SX | ca.MX, u: ca.SX | ca.MX, h: ca.SX | ca.MX | float, steps: int = 1):
    """``steps`` classical Runge-Kutta-4 steps of total length ``h`` at constant ``u``.

    For the triple integrator with constant jerk RK4 is exact (the flow is a
    cubic polynomial in time), which the refinement relies on.
    """
    dt = h / steps
    for _ in range(steps):
        k1 = f(x, u)
        k2 = f(x + dt / 2 * k1, u)
        k3 = f(x + dt / 2 * k2, u)
        k4 = f(x + dt * k3, u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
