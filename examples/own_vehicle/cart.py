"""A user's own vehicle for fishocp's problem files: a cart with rolling drag on a track with a speed limit.

``model = "cart:cart"`` in a problem file next to this module names :func:`cart`;
``path = "cart:speed_limit"`` names the path constraint.  Nothing here is from the
dissertation: it is the kind of module a user writes for her own vehicle.
"""
from __future__ import annotations

import casadi as ca

MASS = 2.0       # kg
DRAG = 0.4       # N s/m, linear rolling drag
FORCE_MAX = 1.0  # N


def cart() -> ca.Function:
    """``x = (position m, speed m/s)``, ``u = force N``: ``p' = v``, ``m v' = F - c v``."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    return ca.Function("cart", [x, u], [ca.vertcat(x[1], (u[0] - DRAG * x[1]) / MASS)], ["x", "u"], ["xdot"])


def speed_limit(x, u):
    """``v <= 0.6 + 0.2 cos(2 pi p)`` m/s (a track that is slow where ``p`` is half-integer): ``g <= 0``."""
    return x[1] - (0.6 + 0.2 * ca.cos(2 * ca.pi * x[0]))
