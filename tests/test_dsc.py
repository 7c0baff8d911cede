"""DSC kinematics (Eq. 2.1-2.7) and the phase design of Sec. 2.2."""
from __future__ import annotations

import math

import numpy as np
import pytest

import fishocp
from fishocp.models.dsc import DSC, TravellingWave, design_dsc, distortion_table, relative_angle


def test_relative_angle_eq_2_4_2_5_against_direct_fit():
    a1, a2, phi2 = 0.2, 0.45, 0.5 * math.pi
    b2, psi2 = relative_angle(a1, a2, phi2)
    t = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    beta = a2 * np.sin(t + phi2) - a1 * np.sin(t)
    np.testing.assert_allclose(beta, b2 * np.sin(t + psi2), atol=1e-14)


def test_travelling_wave_joints_have_the_segment_lengths_eq_2_2():
    wave = TravellingWave(c1=0.05, c2=0.3, wavenumber=8.0, omega=4 * math.pi)
    lengths = [0.05, 0.04, 0.03]
    pts = wave.joints(lengths, t=0.13)
    np.testing.assert_allclose(np.hypot(*np.diff(pts, axis=0).T), lengths, rtol=1e-12)
    np.testing.assert_allclose(pts[:, 1], wave.lateral(pts[:, 0], 0.13), atol=1e-15)


def test_small_amplitude_dsc_matches_eq_2_7():
    """For r2 << r1, r5 the exact Eq. 2.6 angles approach the sinusoids of Eq. 2.7 (distortion ~ amplitude^2)."""
    small = DSC.from_amplitudes(0.01, 0.02, 2.0).distortion()
    large = DSC.from_amplitudes(0.1, 0.2, 2.0).distortion()
    assert small[0] < 1e-6 and small[1] < 2e-3
    assert large[1] / small[1] == pytest.approx(100, rel=0.3)


def test_first_joint_is_arcsin_of_the_crank():
    """beta1 = arcsin(r2/r1 sin theta2) exactly (Eq. 2.6 with r1^2, mirrored)."""
    dsc = DSC.from_amplitudes(0.3, 0.45, 1.9)
    th = np.linspace(0, 2 * math.pi, 50)
    np.testing.assert_allclose(dsc.angles(th)[0], np.arcsin(dsc.r2 / dsc.r1 * np.sin(th)), atol=1e-14)


def test_design_hits_half_pi_and_approaches_the_eq_2_7_offset():
    design = design_dsc(0.25, 0.5)
    assert design.phase_shift == pytest.approx(0.5 * math.pi, abs=1e-9)
    assert design.analytic_phi == pytest.approx(math.acos(-0.5))
    tiny = design_dsc(0.01, 0.02)
    assert tiny.dsc.phi == pytest.approx(tiny.analytic_phi, abs=1e-3)


def test_distortion_grows_with_amplitude_up_to_half_radian():
    rows = distortion_table([0.1, 0.3, 0.5])
    d2 = [r["distortion_beta2"] for r in rows]
    assert d2[0] < d2[1] < d2[2]
    assert all(abs(r["phase_shift"] - 0.5 * math.pi) < 1e-9 for r in rows)
    assert rows[-1]["thd_beta1"] < 0.02


@pytest.mark.parametrize("args, field", [((0.6, 0.7, 1.0), "amplitude1"), ((0.2, 0.0, 1.0), "amplitude2"),
                                         ((0.3, 0.2, 1.0), "amplitude1"), ((0.2, float("nan"), 1.0), "amplitude2")])
def test_bad_amplitudes(args, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        DSC.from_amplitudes(*args)


def test_bad_lengths():
    with pytest.raises(fishocp.ProblemError, match="r2 < r5 < r1"):
        DSC(r1=0.02, r2=0.01, r5=0.03, phi=1.0)
    with pytest.raises(fishocp.ProblemError, match="r1"):
        DSC(r1=-0.02, r2=0.01, r5=0.03, phi=1.0)
