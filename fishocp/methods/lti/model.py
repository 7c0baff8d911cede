"""LTI models as immutable values, gain conventions, and matrix validation helpers.

An :class:`LTIModel` is what a gain problem stores: the matrices of
``x' = A x + B u`` (continuous time, ``dt = 0``) or ``x(k+1) = A x(k) + B u(k)`` (sample
time ``dt > 0``), ``y = C x + D u``, as tuples (hashable, comparable, JSON-safe), the time
base and the signal names.  :class:`DiscreteLTI` is the discrete-time kind.  Models are built
from a ``control.StateSpace`` / ``control.TransferFunction``, a preset name, or a table of
matrices.
"""
from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fishocp.core.errors import FishocpWarning, ProblemError

from .matrices import Convention, Matrix, as_matrix, matrix_tuple, weight_matrix

if TYPE_CHECKING:
    import control

__all__ = [
    "Convention",
    "LTIModel",
    "DiscreteLTI",
    "Matrix",
    "as_matrix",
    "matrix_tuple",
    "weight_matrix",
    "as_model",
    "as_lti_model",
    "model_to_dict",
    "MODEL_PRESETS",
    "warn_user",
]

def _labels(field: str, value: Any, size: int) -> tuple[str, ...]:
    """Signal names: empty (python-control's defaults) or ``size`` distinct non-empty strings."""
    if isinstance(value, str) or not hasattr(value, "__iter__"):
        raise ProblemError(f"`{field}` must be a list of signal names (got {value!r})")
    names = tuple(value)
    if not names:
        return ()
    if len(names) != size or not all(isinstance(x, str) and x for x in names):
        raise ProblemError(f"`{field}` must list {size} non-empty signal names (got {list(names)!r})")
    if len(set(names)) != size:
        raise ProblemError(f"`{field}` must not repeat a name (got {list(names)!r})")
    return names


def _default_labels(prefix: str, size: int) -> tuple[str, ...]:
    return tuple(f"{prefix}[{i}]" for i in range(size))


@dataclass(frozen=True, kw_only=True)
class LTIModel:
    """A linear time-invariant model, continuous (``dt = 0``) or discrete (``dt > 0``).

    ``x' = A x + B u`` (continuous) or ``x(k+1) = A x(k) + B u(k)`` (discrete, Eq. 4.1),
    ``y = C x + D u``.

    Attributes
    ----------
    A, B, C
        System matrices, rows as tuples: (n, n), (n, m), (p, n).
    D
        Feedthrough (p, m); empty means zero.
    dt
        Time base: 0 for continuous time, else the sample time, s.
    name
        Preset name or label (provenance only).
    states, inputs, outputs
        Signal names (empty: python-control's ``x[i]``, ``u[i]``, ``y[i]``); kept in every
        python-control system built from the model.
    """

    A: Matrix
    B: Matrix
    C: Matrix
    D: Matrix = ()
    dt: float
    name: str = ""
    states: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        a = as_matrix("model.A", self.A)
        n = a.shape[0]
        if a.shape != (n, n) or n == 0:
            raise ProblemError(f"`model.A` must be square and non-empty (got shape {a.shape})")
        b = as_matrix("model.B", self.B, row_if_1d=False)
        if b.shape[0] != n:
            raise ProblemError(f"`model.B` must have {n} rows like A (got shape {b.shape})")
        c = as_matrix("model.C", self.C)
        if c.shape[1] != n:
            raise ProblemError(f"`model.C` must have {n} columns like A (got shape {c.shape})")
        d = np.zeros((c.shape[0], b.shape[1])) if len(self.D) == 0 else as_matrix("model.D", self.D, (c.shape[0], b.shape[1]))
        self._check_dt()
        for name, arr in (("A", a), ("B", b), ("C", c), ("D", d)):
            object.__setattr__(self, name, matrix_tuple(arr))
        object.__setattr__(self, "dt", float(self.dt))
        for field, size in (("states", n), ("inputs", b.shape[1]), ("outputs", c.shape[0])):
            object.__setattr__(self, field, _labels(f"model.{field}", getattr(self, field), size))

    def _check_dt(self) -> None:
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not (math.isfinite(self.dt) and self.dt >= 0):
            raise ProblemError(f"`model.dt` must be 0 (continuous time) or a finite sample time > 0 s (got {self.dt!r})")

    @property
    def continuous(self) -> bool:
        """Whether the model is continuous-time (``dt = 0``)."""
        return self.dt == 0

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.A)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.B[0])

    @property
    def p(self) -> int:
        """Number of outputs."""
        return len(self.C)

    @property
    def state_labels(self) -> tuple[str, ...]:
        """State names (``x[i]`` unless given)."""
        return self.states or _default_labels("x", self.n)

    @property
    def input_labels(self) -> tuple[str, ...]:
        """Input names (``u[i]`` unless given)."""
        return self.inputs or _default_labels("u", self.m)

    @property
    def output_labels(self) -> tuple[str, ...]:
        """Output names (``y[i]`` unless given)."""
        return self.outputs or _default_labels("y", self.p)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` as float arrays."""
        return tuple(np.array(getattr(self, k), dtype=float) for k in "ABCD")  # type: ignore[return-value]

    def ss(self) -> control.StateSpace:
        """The model as a ``control.StateSpace`` with its time base and signal names."""
        import control  # lazily: python-control is heavy to import

        return control.ss(*self.matrices(), self.dt, name=self.name or None, states=list(self.state_labels),
                          inputs=list(self.input_labels), outputs=list(self.output_labels))

    def with_matrices(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, dt: float,
                      name: str = "") -> LTIModel:
        """A model with the same signal names and new matrices / time base (e.g. after ``c2d``)."""
        return make_model(A=matrix_tuple(A), B=matrix_tuple(B), C=matrix_tuple(C), D=matrix_tuple(D), dt=dt,
                          name=name or self.name, states=self.states, inputs=self.inputs, outputs=self.outputs)

    @classmethod
    def from_lti(cls, system: control.StateSpace | control.TransferFunction, name: str = "",
                 dt: float | None = None) -> LTIModel:
        """Convert a python-control model (transfer functions via ``control.ss``: its own realisation).

        Parameters
        ----------
        system
            Continuous (``dt = 0``) or discrete (``dt > 0``) model; ``dt = True`` (discrete,
            sample time unspecified) and ``dt = None`` (time base unspecified) need ``dt``.
        dt
            Sample time, s, for a model with ``dt = True`` (or the time base, 0 or > 0, for
            ``dt = None``); must be None for a model whose time base is numeric.

        Raises
        ------
        ProblemError
            An unspecified sample time without ``dt``, or ``dt`` given for a model that has one.
        """
        import control

        sys_dt = system.dt
        if sys_dt is True or sys_dt is None:
            what = ("discrete-time with an unspecified sample time (dt=True)" if sys_dt is True
                    else "of unspecified time base (dt=None)")
            if dt is None:
                raise ProblemError(f"`model` is {what}; give the sample time as the problem's `dt` "
                                   "(e.g. GainSynthesis(model=sys, dt=0.5, ...)) or build the model with it, "
                                   "e.g. control.ss(A, B, C, D, 0.5)" + ("" if sys_dt is True else "; dt=0 for continuous time"))
            dt = require_dt("dt", dt, allow_zero=sys_dt is None)
        elif dt is not None:
            raise ProblemError(f"`dt` = {dt!r} overrides only an unspecified sample time (dt=True), but `model` has "
                               f"dt = {sys_dt!r}; leave `dt` out (to discretise a continuous design use `discretise`)")
        else:
            dt = float(sys_dt)
        s = control.ss(system)
        labels = {}
        for field, attr, prefix in (("states", "state_labels", "x"), ("inputs", "input_labels", "u"),
                                    ("outputs", "output_labels", "y")):
            names = tuple(getattr(s, attr))
            labels[field] = () if names == _default_labels(prefix, len(names)) else names
        return make_model(A=matrix_tuple(s.A), B=matrix_tuple(s.B), C=matrix_tuple(s.C), D=matrix_tuple(s.D),
                          dt=dt, name=name or _system_name(system), **labels)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe table (signal names only when given); :func:`as_lti_model` reads it back."""
        return model_to_dict(self)


@dataclass(frozen=True, kw_only=True)
class DiscreteLTI(LTIModel):
    """A discrete-time LTI model ``x(k+1) = A x + B u``, ``y = C x + D u`` (``dt > 0``).

    Attributes
    ----------
    dt
        Sample time, s (> 0).
    """

    dt: float

    def _check_dt(self) -> None:
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not (math.isfinite(self.dt) and self.dt > 0):
            raise ProblemError(f"`model.dt` must be a finite sample time > 0 s (got {self.dt!r}); "
                               "discretise continuous models explicitly, e.g. control.c2d(sys, dt)")

    @classmethod
    def from_lti(cls, system: control.StateSpace | control.TransferFunction, name: str = "",
                 dt: float | None = None) -> DiscreteLTI:
        """Convert a discrete python-control model (see :meth:`LTIModel.from_lti`).

        Raises
        ------
        ProblemError
            The model is continuous-time or has no numeric sample time.
        """
        sys_dt = system.dt
        if dt is None and (sys_dt is None or sys_dt is True or sys_dt == 0):
            raise ProblemError(f"`model` must be a discrete-time model with a numeric sample time (got dt={sys_dt!r}); "
                               "discretise explicitly, e.g. control.c2d(sys, 0.5)")
        model = LTIModel.from_lti(system, name, dt)
        if not isinstance(model, DiscreteLTI):
            raise ProblemError("`model` must be a discrete-time model (got a continuous-time one); "
                               "discretise explicitly, e.g. control.c2d(sys, 0.5)")
        return model


def _system_name(system: Any) -> str:
    name = str(getattr(system, "name", "") or "")
    return "" if name.startswith("sys[") else name


def require_dt(name: str, value: Any, *, allow_zero: bool) -> float:
    """A time base: a finite sample time > 0 s (or 0 for continuous time when ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0 or (value == 0 and not allow_zero):
        rule = "0 (continuous time) or a finite sample time > 0 s" if allow_zero else "a finite sample time > 0 s"
        raise ProblemError(f"`{name}` must be {rule} (got {value!r})")
    return float(value)


def make_model(**fields: Any) -> LTIModel:
    """:class:`DiscreteLTI` for ``dt > 0``, :class:`LTIModel` (continuous) for ``dt = 0``."""
    dt = fields.get("dt")
    discrete = isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0
    return (DiscreteLTI if discrete else LTIModel)(**fields)


def model_to_dict(model: LTIModel) -> dict[str, Any]:
    """A model as a table: matrices, time base, name, and the signal names that were given."""
    from fishocp.core.serialize import jsonable

    out: dict[str, Any] = {"A": model.A, "B": model.B, "C": model.C, "D": model.D, "dt": model.dt, "name": model.name}
    for field in ("states", "inputs", "outputs"):
        if getattr(model, field):
            out[field] = list(getattr(model, field))
    return jsonable(out)


def seed_steering_model() -> DiscreteLTI:
    """The seed's identified steering model Eq. 4.1 (``dt = 0.5`` s), built without python-control.

    See :func:`fishocp.models.steering.steering_model` for the python-control form and provenance.
    """
    from fishocp.models.steering import STEERING_A, STEERING_B, STEERING_C, STEERING_SAMPLE_TIME

    return DiscreteLTI(A=STEERING_A, B=STEERING_B, C=STEERING_C, D=((0.0,),), dt=STEERING_SAMPLE_TIME,
                       name="steering_seed")


def bcd_depth_model(depth: float = 5.0) -> LTIModel:
    """The BCD of Eq. 5.16 (Table 5.2) linearised at neutral rest at ``depth`` m, depth measured.

    Continuous time; states ``depth`` (m, down), ``velocity`` (m/s) and ``gas_volume_ml``
    (the gas volume relative to the surface volume, in mL = 1e-6 m^3), input ``gas_rate_ml_s``
    (mL/s; Table 5.2's ``u_max = 1e-6 m^3/s`` is 1 mL/s), output ``depth``.  Gas in mL keeps the
    matrices within a few decades of one (in m^3 the coupling is -1.3e4 m/s^2 per m^3, which
    makes Riccati and Lyapunov solvers lose ten digits).  The linearisation has the unstable pole
    ``+sqrt(c2 / P)`` of Eq. 5.18 (0.795 rad/s at 5 m) and a pole at 0 (the gas volume).
    """
    from fishocp.models.bcd import BCD

    bcd = BCD()
    x_eq, u_eq = bcd.equilibrium(depth)
    lin = bcd.linearize(x_eq, u_eq)
    scale = np.diag([1.0, 1.0, 1e-6])  # x_SI = scale @ x, u_SI = 1e-6 u
    A = np.linalg.solve(scale, np.asarray(lin.A) @ scale)
    B = np.linalg.solve(scale, np.asarray(lin.B)) * 1e-6
    return LTIModel(A=matrix_tuple(A), B=matrix_tuple(B), C=((1.0, 0.0, 0.0),), D=((0.0,),), dt=0.0,
                    name=f"bcd_depth_{depth:g}m", states=("depth", "velocity", "gas_volume_ml"),
                    inputs=("gas_rate_ml_s",), outputs=("depth",))


MODEL_PRESETS = {"steering_seed": seed_steering_model, "bcd_depth_5m": bcd_depth_model}
"""Named models usable as ``model = "NAME"`` in problem files: the steering model of Eq. 4.1
(discrete, T = 0.5 s) and the BCD linearised at 5 m (continuous, Eq. 5.16-5.18)."""


def as_lti_model(value: Any, name: str = "model", dt: float | None = None) -> LTIModel:
    """Normalise a model (continuous or discrete) given as LTIModel, python-control LTI, preset or table.

    Parameters
    ----------
    dt
        Sample time for a python-control model with ``dt = True`` (see :meth:`LTIModel.from_lti`).

    Raises
    ------
    ProblemError
        Unknown preset, unspecified sample time, bad matrices or names, ``dt`` given where the
        model has a time base.
    ConfigError
        A table with unknown keys.
    """
    control = sys.modules.get("control")  # a python-control model means python-control is imported
    if control is not None and isinstance(value, (control.StateSpace, control.TransferFunction)):
        return LTIModel.from_lti(value, dt=dt)
    if dt is not None:
        raise ProblemError(f"`dt` = {dt!r} overrides only the unspecified sample time of a python-control model "
                           f"with dt=True; `{name}` already states its time base: leave `dt` out")
    if isinstance(value, LTIModel):
        return value
    if isinstance(value, str):
        if value not in MODEL_PRESETS:
            raise ProblemError(f"`{name}` preset {value!r} is unknown; known presets: {sorted(MODEL_PRESETS)}")
        return MODEL_PRESETS[value]()
    if isinstance(value, Mapping):
        from fishocp.core.schema import from_mapping

        model = from_mapping(LTIModel, value, where=f"`{name}`")
        return make_model(**{f: getattr(model, f) for f in ("A", "B", "C", "D", "dt", "name", "states", "inputs",
                                                            "outputs")})
    raise ProblemError(f"`{name}` must be a control.StateSpace/TransferFunction, a preset name "
                       f"{sorted(MODEL_PRESETS)} or a table of A, B, C, D?, dt (got {type(value).__name__})")


def as_model(value: Any, name: str = "model") -> DiscreteLTI:
    """Normalise a discrete-time model given as DiscreteLTI, python-control LTI, preset name or table.

    Raises
    ------
    ProblemError
        Unknown preset, continuous-time model, bad matrices.
    ConfigError
        A table with unknown keys.
    """
    if isinstance(value, DiscreteLTI):
        return value
    control = sys.modules.get("control")
    if control is not None and isinstance(value, (control.StateSpace, control.TransferFunction)):
        return DiscreteLTI.from_lti(value)
    if isinstance(value, Mapping):
        from fishocp.core.schema import from_mapping

        return from_mapping(DiscreteLTI, value, where=f"`{name}`")
    model = as_lti_model(value, name)
    if not isinstance(model, DiscreteLTI):
        raise ProblemError(f"`{name}` must be a discrete-time model (got the continuous-time {model.name or 'model'}); "
                           "discretise explicitly, e.g. control.c2d(sys, 0.5)")
    return model


def warn_user(message: str) -> None:
    """Issue a :class:`~fishocp.core.errors.FishocpWarning` attributed to the first frame outside fishocp."""
    package_dir = str(Path(__file__).resolve().parents[2])
    level, frame = 2, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package_dir + os.sep):
        frame = frame.f_back
        level += 1
    warnings.warn(message, FishocpWarning, stacklevel=level)

