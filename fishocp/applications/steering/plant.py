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

Why linear damping: Eq. 3.29 is Eq. 3.8 with the tangent damping of Eq. 3.7 at the median of
each range (``u_bar = 0.175 m/s`` of [0, 0.35]).  With it the steady turn rate is
``k_F d0 |F_xd| sin(delta) / N_|r|`` -- "almost linear" in the bias (Fig. 2.10b / 3.6b;
exponent 0.984) where the quadratic plant grows like its square root -- and the yaw pole
``exp(-0.5 N_|r| / m3) = 0.90992`` is the modulus of Eq. 3.30's identified pair (0.90995).

The noise reading: "a Gaussian noise with +-0.02 m magnitude" (Sec. 4.2.3) is read as a
3-sigma bound, ``sigma = 0.00667 m`` (:data:`~fishocp.applications.steering.scenario.SEED_POSITION_NOISE`;
Sec. 3.4's "+-1 cm": 0.00333 m).  It is the reading under which Sec. 3.4's identification
returns Eq. 3.30's clean yaw pole (sigma = 0.01 m gives a noise-driven complex pair), the
heading of the slow fish at the start hardly slips by 2 pi (3 of 100 runs, against 9 at
sigma = 0.02 m), and the trigger counts come closest to the seed's.

Chapters 3-4 on ``seed_eq_3_29`` (problem files of ``problems/``; 5 runs unless stated):

======================  ===========================  ==========================================  =========
item                    seed                         fishocp                                     verdict
======================  ===========================  ==========================================  =========
Eq. 3.31                num -0.0046 -0.0004 0.004,   every coefficient to its printed digits     reproduced
                        den 1 -2.768 2.55 -0.781     (``NomotoModel.eq_3_31()``: F_xd -0.035 N,
                                                     fitted v_bar 0.0099, r_bar 0.1515)
Eq. 3.30 poles          1.012, 0.910 +- 0.009j       1.0019, 0.8898, -0.785                      integrator
                                                     (steering_identification.toml); Eq. 4.1     and yaw pole
                                                     predicts the hold-out runs to 0.018 rad^2   reproduced,
                                                     (0.12 on ``seed_calibrated``)               3rd noise
turn rate vs bias       "almost linear"              exponent 0.984, R^2 > 0.999 (2.4 Hz)        reproduced
Fig. 4.4 triggers       13                           26.8 +- 2.1 (0.5-s chord; 8 noise-free);    differs,
                                                     13.0 with ``heading_lag = 20`` (2-s chord)  noise-set
Fig. 4.4 overshoot      negligible                   0.049 rad, settling 9.9 s                   reproduced
Fig. 4.5 sigma .1-.5    fewer triggers with sigma    32.4 / 25.8 / 19.2 / 11.4                   reproduced
Fig. 4.6 (0.5 Hz)       OSFC 11, PETC 3              OSFC 11, PETC 10.4; MSE 0.013 vs 0.005;     OSFC and
                                                     PETC on the plant's own 2nd-order model     ranking
                                                     5.0 (gains_petc_plant_model.toml)           reproduced
Table 4.1 triggers      PETC 3/5, OSFC, PID 30/5     PETC 14.2/4.8 (100 runs 16.0/4.8; 2-s       OSFC, PID
                                                     chord 4.4/3.4), OSFC and PID 30/5           reproduced
Table 4.1 MSE           PETC .115/.121, OSFC         PETC .038/.030, OSFC .037/.073, PID         ranking at
                        .051/.476, PID .083/.336     .077/.188 (100 runs: .037/.024,             0.3 Hz and
                                                     .036/.066, .072/.158)                       PID 2 Hz
                                                                                                 reproduced
Fig. 4.1 (Eq. 4.3)      full left, then back; ~1 rad -0.5 rad for 2 s, back by 6 s; 0.60 rad     differs,
                                                     at 12 s (steering_osfc_eq_4_3.toml)         explained
======================  ===========================  ==========================================  =========

The PETC's count is set by the predictor-observer gap, against a relative threshold
``sigma ||x_bar||`` that shrinks to zero at the target.  Two things open that gap: heading noise
through the 0.5-s chord (the seed derives the heading "from a series of positions", and a 2-s
chord brings Fig. 4.4 and Table 4.1 to the seed's counts) and the misfit of Eq. 4.1 to this plant
(noise-free, PETC still sends 7 times at 0.5 Hz; with the model identified on this plant, 2).  The
seed's MSEs are pool experiments, the simulator's are 3-5 times lower for PETC.  Eq. 4.3 has no
integral action and the printed observer gain leaves slow poles (0.926 +- 0.015j), so the heading
is still rising at 12 s.  The Sec. 4.2.4 experimental gains are unstable on Eq. 4.1 (spectral
radius 1.016) and diverge on this plant too (``steering_table_4_1_experimental.toml``: PETC MSE
0.84 / 2.6 rad^2).  The 2-s chord is not the default: it makes PID lag (Table 4.1 PID 0.154 / 0.193
against 0.077 / 0.188 with the 0.5-s chord and the seed's 0.083 / 0.336).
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
