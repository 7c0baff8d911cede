"""How a continuous-time gain design is sampled: the ``discretise`` table of a gain problem."""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from fishocp.core.errors import ProblemError
from fishocp.core.serialize import jsonable
from fishocp.core.validation import require_in, require_positive
from fishocp.methods.lti.iosys import DISCRETISATION_METHODS

__all__ = ["Discretisation"]


@dataclass(frozen=True, kw_only=True)
class Discretisation:
    """How a continuous-time design becomes a discrete one: ``control.c2d`` of plant and controller.

    The plant is sampled with ``plant_method`` (``zoh``: the sample-and-hold of a digital
    controller), the controller (integrators, observer) with ``method``; their interconnection
    is then certified in discrete time.

    Attributes
    ----------
    dt
        Sample time, s (> 0).
    method
        ``c2d`` method for the controller and estimator: one of ``zoh``, ``foh``, ``impulse``,
        ``tustin`` / ``bilinear``, ``matched``, ``euler``, ``backward_diff``, ``gbt``.
    plant_method
        ``c2d`` method for the plant (``zoh`` by default).
    prewarp_frequency
        Frequency (rad/s) matched exactly by ``tustin``, or None.
    alpha
        Parameter of the generalised bilinear transform ``gbt`` (0 euler, 0.5 tustin, 1 backward).
    """

    dt: float
    method: str = "zoh"
    plant_method: str = "zoh"
    prewarp_frequency: float | None = None
    alpha: float | None = None

    def __post_init__(self) -> None:
        require_positive("discretise.dt", self.dt)
        for name in ("method", "plant_method"):
            if getattr(self, name) not in DISCRETISATION_METHODS:
                raise ProblemError(f"`discretise.{name}` must be one of {list(DISCRETISATION_METHODS)} "
                                   f"(got {getattr(self, name)!r})")
        if self.prewarp_frequency is not None:
            require_positive("discretise.prewarp_frequency", self.prewarp_frequency)
            if "tustin" not in (self.method, self.plant_method) and "bilinear" not in (self.method, self.plant_method):
                raise ProblemError("`discretise.prewarp_frequency` applies to the tustin (bilinear) method only")
        uses_gbt = "gbt" in (self.method, self.plant_method)
        if uses_gbt and self.alpha is None:
            raise ProblemError("`discretise.alpha` is required by the gbt method (0 <= alpha <= 1)")
        if self.alpha is not None:
            if not uses_gbt:
                raise ProblemError("`discretise.alpha` applies to the gbt method only")
            require_in("discretise.alpha", self.alpha, 0.0, 1.0, closed=(True, True))

    def to_dict(self) -> dict[str, Any]:
        """TOML-safe table (None fields left out)."""
        return jsonable({f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None})
