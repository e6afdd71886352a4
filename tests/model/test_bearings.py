"""Bearing defect frequencies (eq. 22-28) and waviness forcing (eq. 29-30)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import SpindleConfig, WavinessConfig
from hdd_spindle_sim.model.bearings import defect_frequencies, waviness_force
from hdd_spindle_sim.model.spindle import TX, TY, X, Y, Z, assemble_spindle
from hdd_spindle_sim.units import rpm_to_rad_s


def test_paper_defect_lines_at_6400_rpm():
    """Reference: Yang & Chen Sec. 6.2 -- at 6400 rpm: 340, 553, 521, 645 Hz (within 1 Hz)."""
    d = defect_frequencies(SpindleConfig().bearings, rpm_to_rad_s(6400.0))
    assert_allclose([d.outer_backward_hz, d.outer_forward_hz, d.ball_backward_hz, d.ball_forward_hz],
                    [340.0, 553.0, 521.0, 645.0], atol=1.0)


def test_cage_frequency_of_rotating_outer_race():
    """References: (1) the paper's own lines at 6400 rpm (Sec. 6.2): the outer-race lines are
    Z f_oc -/+ f_r, so f_oc = (340 + 553) / (2 Z) and the cage turns at f_r - f_oc (the published
    lines are rounded to 1 Hz: f_oc to 0.05 Hz); (2) rolling kinematics without slip, from the contact
    speeds: the ball centre moves at half the outer contact's speed omega_r (D + d cos alpha) / 2, on
    the pitch circle D / 2; (3) cage + outer-race-to-cage = f_r."""
    b = SpindleConfig().bearings
    d = defect_frequencies(b, rpm_to_rad_s(6400.0))
    f_r = 6400.0 / 60.0
    assert d.cage_hz == pytest.approx(f_r - (340.0 + 553.0) / (2 * b.n_balls), abs=0.05)
    outer_contact_speed_m_s = 2 * np.pi * f_r * (b.pitch_diameter_m + b.ball_diameter_m * np.cos(b.contact_angle_rad)) / 2
    cage_rad_s = (outer_contact_speed_m_s / 2) / (b.pitch_diameter_m / 2)
    assert_allclose(d.cage_hz, cage_rad_s / (2 * np.pi), rtol=1e-12)
    assert_allclose(d.cage_hz + d.outer_race_vs_cage_hz, d.rotation_hz, rtol=1e-12)


def test_lines_are_linear_in_speed():
    """Eq. 22-28 are linear in the spindle speed."""
    b = SpindleConfig().bearings
    lo, hi = defect_frequencies(b, 500.0), defect_frequencies(b, 1000.0)
    for name in ("outer_backward_hz", "outer_forward_hz", "ball_backward_hz", "ball_forward_hz", "inner_hz"):
        assert_allclose(getattr(hi, name), 2 * getattr(lo, name), rtol=1e-12)


@pytest.mark.parametrize("line,sense", [("outer_forward", 1.0), ("outer_backward", -1.0)])
def test_waviness_force_rotates_with_the_line_direction(line, sense):
    """Forward-going lines turn with the spin (+z), backward-going against it; |F| = m Q (2 pi f)^2 cos(alpha)."""
    cfg = SpindleConfig(waviness=WavinessConfig(enabled=True, lines=(line,), bearing="upper"))
    model = assemble_spindle(cfg)
    speed = rpm_to_rad_s(7000.0)
    f_line = defect_frequencies(cfg.bearings, speed).lines((line,))[0].frequency_hz
    t = np.linspace(0.0, 0.25 / f_line, 50)
    f = waviness_force(model, speed, t)
    angle = np.unwrap(np.arctan2(f[:, Y], f[:, X]))
    assert np.sign(angle[-1] - angle[0]) == sense
    # eq. 29-30 evaluated numerically, not by the closed form: F_b = m r_o'' with r_o = Q sin(2 pi f t);
    # the peak of r_o'' from central differences on a fine grid over one period
    tt = np.linspace(0.0, 1.0 / f_line, 20001)
    r_o = cfg.waviness.amplitude_m * np.sin(2 * np.pi * f_line * tt)
    amp = model.rotor_mass_kg * np.max(np.abs(np.diff(r_o, 2))) / (tt[1] - tt[0]) ** 2
    assert_allclose(np.hypot(f[:, X], f[:, Y]), amp * np.cos(cfg.bearings.contact_angle_rad), rtol=1e-6)
    zb = model.bearing_z_m[1]
    assert_allclose(f[:, TY], zb * f[:, X], rtol=1e-12)      # moment of a lateral force at the bearing height
    assert_allclose(f[:, TX], -zb * f[:, Y], rtol=1e-12, atol=1e-30)
    assert np.max(np.abs(f[:, Z])) == pytest.approx(amp * np.sin(cfg.bearings.contact_angle_rad), rel=1e-3)


def test_waviness_off_gives_no_force():
    model = assemble_spindle(SpindleConfig())
    assert not np.any(waviness_force(model, 700.0, np.linspace(0, 0.01, 10)))
