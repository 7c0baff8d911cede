"""Travelling wave and double-slider-crank (DSC) kinematics, Sec. 2.1-2.2 (Eq. 2.1-2.7).

Readings of the seed
--------------------
* Eq. 2.6 prints ``r3 = sqrt(r1 - (r2 sin theta2)^2) + ...``; dimensions need ``r1^2``.
* Eq. 2.6 measures the angles the other way round from Eq. 2.7: for small
  ``r2/r1`` it gives ``theta1 = -arcsin(r2/r1 sin theta2)``.  The joint angles are
  therefore ``beta1 = -theta1``, ``beta2 = -theta4`` (a mirror), after which
  Eq. 2.6 and Eq. 2.7 agree to first order, as Fig. 2.4 shows.
* Eq. 2.7 is the sinusoidal approximation ``beta1 = arcsin(r2/r1) sin(w t)``,
  ``beta2 = arcsin(r2/r5) sin(w t + phi)``: amplitudes ``arcsin(r2/r1)``, ``arcsin(r2/r5)``.
* The "joint phase shift" of Sec. 2.2 is that of the absolute angles of Eq. 2.3:
  ``alpha1 = beta1`` and ``alpha2 = beta1 + beta2``; with Eq. 2.7 it is 0.5 pi for
  ``cos(phi) = -B1/B2`` (Eq. 2.4-2.5 inverted), which needs ``B1 <= B2`` (``r5 < r1``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_finite, require_in, require_positive

__all__ = ["TravellingWave", "relative_angle", "DSC", "DSCDesign", "design_dsc", "distortion_table"]

SAMPLES = 720
"""Crank positions per revolution used for phases and distortions."""


@dataclass(frozen=True)
class TravellingWave:
    """``y(x, t) = (c1 x + c2 x^2) sin(k x + w t)`` (Eq. 2.1), body-fixed, m.

    Attributes
    ----------
    c1, c2
        Amplitude envelope coefficients (1 and 1/m).
    wavenumber
        Body wave number ``k``, rad/m.
    omega
        Angular frequency, rad/s (> 0).
    """

    c1: float
    c2: float
    wavenumber: float
    omega: float

    def __post_init__(self) -> None:
        for name in ("c1", "c2", "wavenumber"):
            require_finite(name, getattr(self, name))
        require_positive("omega", self.omega)

    def lateral(self, x: ArrayLike, t: float) -> np.ndarray:
        """Lateral displacement ``y(x, t)``, m (Eq. 2.1)."""
        x = as_real_array("x", x)
        return (self.c1 * x + self.c2 * x**2) * np.sin(self.wavenumber * x + self.omega * t)

    def joints(self, lengths: ArrayLike, t: float) -> np.ndarray:
        """Joint positions ``(x_i, y_i)`` on the wave with segment lengths ``l_i`` (Eq. 2.2), shape ``(n+1, 2)``.

        ``x_0 = 0``; each ``x_{i+1} > x_i`` solves ``|p_{i+1} - p_i| = l_i`` on the wave.
        """
        from scipy.optimize import brentq

        lengths = as_real_array("lengths", lengths)
        if lengths.ndim != 1 or np.any(lengths <= 0):
            raise ProblemError(f"`lengths` must be a 1-D array of positive lengths (got {lengths!r})")
        pts = [(0.0, float(self.lateral(0.0, t)))]
        for seg in lengths:
            x0, y0 = pts[-1]
            gap = lambda x: math.hypot(x - x0, float(self.lateral(x, t)) - y0) - seg  # noqa: E731
            hi = x0 + seg
            x1 = hi if gap(hi) == 0 else brentq(gap, x0, hi, xtol=1e-15) if gap(hi) > 0 else hi
            pts.append((x1, float(self.lateral(x1, t))))
        return np.array(pts)

    def joint_angles(self, lengths: ArrayLike, t: float) -> np.ndarray:
        """Absolute segment angles ``alpha_i`` to the x axis (Eq. 2.3's angles), rad."""
        d = np.diff(self.joints(lengths, t), axis=0)
        return np.arctan2(d[:, 1], d[:, 0])


def relative_angle(a1: float, a2: float, phi2: float) -> tuple[float, float]:
    """Amplitude ``B2`` and phase ``Psi2`` of ``beta2 = alpha2 - alpha1`` (Eq. 2.4-2.5).

    ``alpha1 = A1 sin(w t)``, ``alpha2 = A2 sin(w t + phi2)``; Eq. 2.5's arctan is
    taken in the correct quadrant (``atan2``).
    """
    a1, a2, phi2 = (require_finite(n, v) for n, v in (("a1", a1), ("a2", a2), ("phi2", phi2)))
    b2 = math.sqrt(a1**2 + a2**2 - 2 * a1 * a2 * math.cos(phi2))
    return b2, math.atan2(a2 * math.sin(phi2), a2 * math.cos(phi2) - a1)


@dataclass(frozen=True)
class DSC:
    """Double slider crank of Fig. 2.3b: plate radius ``r2``, joint distances ``r1``, ``r5``, crank offset ``phi``.

    Attributes
    ----------
    r1, r2, r5
        Lengths, m, with ``r2 < r5 < r1`` (Sec. 2.2: ``r5`` shorter than ``r1``).
    phi
        Angle between the two cranks, rad (Eq. 2.6).
    """

    r1: float
    r2: float
    r5: float
    phi: float

    def __post_init__(self) -> None:
        for name in ("r1", "r2", "r5"):
            require_positive(name, getattr(self, name))
        require_finite("phi", self.phi)
        if not self.r2 < self.r5 < self.r1:
            raise ProblemError(f"DSC lengths must satisfy r2 < r5 < r1 (got r1={self.r1!r}, r2={self.r2!r}, r5={self.r5!r})")

    @classmethod
    def from_amplitudes(cls, amplitude1: float, amplitude2: float, phi: float, r2: float = 0.01) -> DSC:
        """The DSC whose Eq. 2.7 amplitudes are ``amplitude1 = arcsin(r2/r1)``, ``amplitude2 = arcsin(r2/r5)``.

        Amplitudes in (0, 0.5] rad (Sec. 2.2); only the ratios matter for the angles.
        """
        b1 = require_in("amplitude1", amplitude1, 0.0, 0.5)
        b2 = require_in("amplitude2", amplitude2, 0.0, 0.5)
        if b1 >= b2:
            raise ProblemError(f"`amplitude1` ({b1!r}) must be < `amplitude2` ({b2!r}): r5 is shorter than r1 (Sec. 2.2)")
        return cls(r1=r2 / math.sin(b1), r2=require_positive("r2", r2), r5=r2 / math.sin(b2), phi=phi)

    @property
    def amplitudes(self) -> tuple[float, float]:
        """Eq. 2.7 amplitudes ``(arcsin(r2/r1), arcsin(r2/r5))``, rad."""
        return math.asin(self.r2 / self.r1), math.asin(self.r2 / self.r5)

    def angles(self, theta2: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Exact joint angles ``(beta1, beta2)`` at plate angle ``theta2`` (Eq. 2.6, mirrored), rad."""
        th2 = as_real_array("theta2", theta2)
        r1, r2, r5 = self.r1, self.r2, self.r5
        r3 = np.sqrt(r1**2 - (r2 * np.sin(th2)) ** 2) + r2 * np.cos(th2)
        th1 = np.arctan(-r2 * np.sin(th2) / (r3 - r2 * np.cos(th2)))
        th3 = th2 + self.phi
        th4 = np.arctan((r2 * np.sin(th3) - r5 * np.sin(th1)) / (r2 * np.cos(th3) - r5 * np.cos(th1))) - th1
        return -th1, -th4

    def approximate_angles(self, theta2: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Sinusoidal approximation of Eq. 2.7 with ``w t = theta2``, rad."""
        th2 = as_real_array("theta2", theta2)
        b1, b2 = self.amplitudes
        return b1 * np.sin(th2), b2 * np.sin(th2 + self.phi)

    def distortion(self) -> tuple[float, float]:
        """Largest ``|Eq. 2.6 - Eq. 2.7|`` over a revolution for ``beta1`` and ``beta2``, rad."""
        th = np.linspace(0, 2 * math.pi, SAMPLES, endpoint=False)
        exact, approx = self.angles(th), self.approximate_angles(th)
        return float(np.max(np.abs(exact[0] - approx[0]))), float(np.max(np.abs(exact[1] - approx[1])))

    def harmonic_distortion(self) -> tuple[float, float]:
        """Total harmonic distortion of ``beta1`` and ``beta2`` of Eq. 2.6 (RMS of harmonics >= 2 / fundamental)."""
        th = np.linspace(0, 2 * math.pi, SAMPLES, endpoint=False)
        out = []
        for beta in self.angles(th):
            spec = np.abs(np.fft.rfft(beta))[1:SAMPLES // 2]
            out.append(float(np.sqrt(np.sum(spec[1:] ** 2)) / spec[0]))
        return out[0], out[1]

    def joint_phase_shift(self) -> float:
        """Phase of the fundamental of ``alpha2 = beta1 + beta2`` minus that of ``alpha1 = beta1`` (Eq. 2.3), rad."""
        th = np.linspace(0, 2 * math.pi, SAMPLES, endpoint=False)
        b1, b2 = self.angles(th)
        basis = np.exp(-1j * th)
        shift = np.angle(np.mean((b1 + b2) * basis)) - np.angle(np.mean(b1 * basis))
        return float((shift + math.pi) % (2 * math.pi) - math.pi)


@dataclass(frozen=True)
class DSCDesign:
    """Result of :func:`design_dsc`.

    Attributes
    ----------
    dsc
        The mechanism with the chosen crank offset ``phi``.
    phase_shift
        Joint phase shift it achieves (Eq. 2.6), rad.
    analytic_phi
        ``arccos(-B1/B2)``: the offset Eq. 2.7 alone would give, rad.
    distortion
        ``(beta1, beta2)`` distortion of Eq. 2.6 against Eq. 2.7, rad.
    """

    dsc: DSC
    phase_shift: float
    analytic_phi: float
    distortion: tuple[float, float]


def design_dsc(amplitude1: float, amplitude2: float, target: float = 0.5 * math.pi, r2: float = 0.01) -> DSCDesign:
    """Pick the crank offset ``phi`` whose joint phase shift (Eq. 2.6) is closest to ``target`` (Sec. 2.2).

    A grid over ``(0, 2 pi)`` finds the best offset; Brent's method refines it where the
    shift crosses the target.

    Parameters
    ----------
    amplitude1, amplitude2
        Eq. 2.7 amplitudes of ``beta1`` and ``beta2``, rad, in (0, 0.5], ``amplitude1 < amplitude2``.
    target
        Wanted phase shift of ``alpha2`` against ``alpha1``, rad (0.5 pi, [83, 84]).
    r2
        Plate radius, m (scales the mechanism, not its angles).
    """
    from scipy.optimize import brentq

    target = require_finite("target", target)
    base = DSC.from_amplitudes(amplitude1, amplitude2, 0.0, r2)
    wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    miss = lambda phi: wrap(DSC(base.r1, base.r2, base.r5, phi).joint_phase_shift() - target)  # noqa: E731
    grid = np.linspace(0.0, 2 * math.pi, 361)[1:-1]
    values = np.array([miss(p) for p in grid])
    k = int(np.argmin(np.abs(values)))
    phi = float(grid[k])
    for j in (k - 1, k):
        if 0 <= j < grid.size - 1 and values[j] * values[j + 1] < 0 and abs(values[j] - values[j + 1]) < math.pi:
            phi = brentq(miss, grid[j], grid[j + 1], xtol=1e-13)
            break
    dsc = DSC(base.r1, base.r2, base.r5, phi)
    b1, b2 = dsc.amplitudes
    return DSCDesign(dsc=dsc, phase_shift=dsc.joint_phase_shift(), analytic_phi=math.acos(-b1 / b2),
                     distortion=dsc.distortion())


def distortion_table(amplitudes: ArrayLike = (0.1, 0.2, 0.3, 0.4, 0.5), ratio: float = 0.5) -> list[dict[str, float]]:
    """Distortion between Eq. 2.6 and Eq. 2.7 for ``beta2`` amplitudes up to 0.5 rad (Sec. 2.2).

    Each row designs a DSC with ``amplitude2 = a``, ``amplitude1 = ratio * a`` for a 0.5 pi
    joint phase shift and reports ``phi``, the achieved shift, both distortions (largest
    difference, rad; it includes the coupling of ``beta2`` to the first joint that Eq. 2.7
    leaves out) and the harmonic distortion of each exact angle (the non-sinusoidal shape).
    """
    ratio = require_in("ratio", ratio, 0.0, 1.0, closed=(False, False))
    rows = []
    for a in as_real_array("amplitudes", amplitudes).ravel():
        design = design_dsc(ratio * a, a)
        rows.append({"amplitude2": float(a), "amplitude1": float(ratio * a), "phi": design.dsc.phi,
                     "phase_shift": design.phase_shift, "distortion_beta1": design.distortion[0],
                     "distortion_beta2": design.distortion[1],
                     "thd_beta1": design.dsc.harmonic_distortion()[0], "thd_beta2": design.dsc.harmonic_distortion()[1]})
    return rows
