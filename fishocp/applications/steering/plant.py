"""Which planar-fish plant a steering study runs: a preset plus a few overrides (``plant = {...}`` tables).

=====================  =========================================================  ==========================
preset                 what it is                                                 reproduces
=====================  =========================================================  ==========================
``seed_eq_3_29``       the seed's simulator Eq. 3.29: Table 3.1, damping          Eq. 3.30 poles, Fig. 2.10b /
                       linearised at the median of each range (Eq. 3.7), joint    3.6b (turn rate ~ bias),
                       amplitude fitted to 0.35 m/s at 3 Hz, ``r_bar`` to the     Fig. 4.1, 4.4-4.6, Table 4.1
                       0.37-m turn radius (:meth:`Fish2DParams.seed_eq_3_29`)     (Ch. 3-4)
``seed_calibrated``    Table 3.1 with quadratic damping, ``k_F``, amplitudes and  the Sec. 2.5 measurements
                       drag fitted to the Sec. 2.5 measurements                   (top speed, 2.4-Hz turn)
``seed``               Table 3.1 verbatim, quadratic damping, amplitudes 0.5 rad  (nothing stated)
=====================  =========================================================  ==========================

The identified model Eq. 4.1 that every controller of Ch. 4 is designed on describes the
linear-damping plant (hold-out MSE 0.018 rad^2 against 0.13 on the quadratic one, whose turn rate
grows like the square root of the bias), so ``seed_eq_3_29`` is the default of the steering
studies; ``seed_calibrated`` stays for the Sec. 2.5 measurements.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_bool, require_positive
from fishocp.models.fish2d import Damping, Fish2DParams

__all__ = ["PlantParams", "SteeringPlant"]


class PlantParams(enum.StrEnum):
    """Parameter preset of the Fish2D plant (see the module table)."""

    SEED = "seed"
    """Table 3.1."""
    SEED_CALIBRATED = "seed_calibrated"
    """Table 3.1 fitted to Sec. 2.5, quadratic damping."""
    SEED_EQ_3_29 = "seed_eq_3_29"
    """The seed's simulator, Eq. 3.29 with Eq. 3.7's linearised damping."""


@dataclass(frozen=True)
class SteeringPlant:
    """A plant preset and overrides: ``plant = { preset = "seed_eq_3_29", damping = "linear" }``.

    Attributes
    ----------
    preset
        :class:`PlantParams`.
    damping
        ``"linear"`` or ``"quadratic"``; ``None`` keeps the preset's.  Linear damping needs a
        linearisation point: the preset's, the overrides below, or (for presets without one) the
        median of each range over the tested envelope (:meth:`Fish2D.operating_point`).
    printed_signs
        Eq. 3.29's printed sway signs (``Fish2DParams.eq_3_29_printed_signs``; a reproduction
        switch); ``None`` keeps the preset's.  For ``seed_eq_3_29`` it selects the printed-signs
        preset (``v_bar = 0.068 m/s``).
    u_bar, v_bar, r_bar
        Linearisation point of Eq. 3.7 (m/s, m/s, rad/s), > 0; ``None`` keeps the preset's.
    """

    preset: PlantParams = PlantParams.SEED_EQ_3_29
    damping: Damping | None = None
    printed_signs: bool | None = None
    u_bar: float | None = None
    v_bar: float | None = None
    r_bar: float | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "preset", PlantParams(self.preset))
        except ValueError as exc:
            raise ProblemError(f"`plant.preset` must be one of {[p.value for p in PlantParams]} "
                               f"(got {self.preset!r})") from exc
        if self.damping is not None:
            try:
                object.__setattr__(self, "damping", Damping(self.damping))
            except ValueError as exc:
                raise ProblemError(f"`plant.damping` must be one of {[d.value for d in Damping]} "
                                   f"(got {self.damping!r})") from exc
        if self.printed_signs is not None:
            require_bool("plant.printed_signs", self.printed_signs)
        for name in ("u_bar", "v_bar", "r_bar"):
            if getattr(self, name) is not None:
                require_positive(f"plant.{name}", getattr(self, name))
        self.params()

    def params(self) -> Fish2DParams:
        """The :class:`Fish2DParams` of this plant."""
        if self.preset is PlantParams.SEED_EQ_3_29:
            base = Fish2DParams.seed_eq_3_29(printed_signs=bool(self.printed_signs))
        else:
            base = getattr(Fish2DParams, self.preset.value)()
            if self.printed_signs is not None:
                base = base.replace(eq_3_29_printed_signs=self.printed_signs)
        changes = {name: getattr(self, name) for name in ("damping", "u_bar", "v_bar", "r_bar")
                   if getattr(self, name) is not None}
        return base.replace(**changes) if changes else base

    def describe(self) -> str:
        """The preset and its overrides in words (for reports)."""
        p = self.params()
        text = f"{self.preset.value}, {p.damping.value} damping"
        if p.damping is Damping.LINEAR and p.u_bar is not None:
            text += f" at (u, v, r) = ({p.u_bar:g} m/s, {p.v_bar:g} m/s, {p.r_bar:g} rad/s)"
        if p.eq_3_29_printed_signs:
            text += ", Eq. 3.29's printed signs"
        return text
