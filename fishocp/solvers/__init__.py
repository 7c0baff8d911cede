"""Solver backends and their registry.

Importing this package registers the built-in backends: ``analytic`` (closed
forms), ``ipopt`` and ``fatrop`` (CasADi NLPs), ``control`` and ``sdp`` (gain synthesis).  Whether a backend's library is
installed is checked only when it is asked to solve.
"""
from . import analytic, casadi_backend, gains_backend  # noqa: F401  (registration)
from .registry import Backend, Profile, backends_for, register_backend, resolve

__all__ = ["Backend", "Profile", "backends_for", "register_backend", "resolve"]
