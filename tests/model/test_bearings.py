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
    """Reference: rolling kinematics (Harris, Rolling Bearing Analysis): with the outer race turning at
    f_r and the inner fixed, the cage turns at f_r (1 + gamma)/2 and cage + outer-race-to-cage = f_r."""
    b = SpindleConfig().bearings
    d = defect_frequencies(b, rpm_to_rad_s(6000.0))
    gamma = b.ball_diameter_m / b.pitch_diameter_m * np.cos(b.contact_angle_rad)
    assert_allclose(d.cage_hz, 100.0 * (1 + gamma) / 2, rtol=1e-12)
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
    amp = model.rotor_mass_kg * cfg.waviness.amplitude_m * (2 * np.pi * f_line) ** 2
    assert_allclose(np.hypot(f[:, X], f[:, Y]), amp * np.cos(cfg.bearings.contact_angle_rad), rtol=1e-12)
    zb = model.bearing_z_m[1]
    assert_allclose(f[:, TY], zb * f[:, X], rtol=1e-12)      # moment of a lateral force at the bearing height
    assert_allclose(f[:, TX], -zb * f[:, Y], rtol=1e-12, atol=1e-30)
    assert np.max(np.abs(f[:, Z])) == pytest.approx(amp * np.sin(cfg.bearings.contact_angle_rad), rel=1e-3)


def test_waviness_off_gives_no_force():
    model = assemble_spindle(SpindleConfig())
    assert not np.any(waviness_force(model, 700.0, np.linspace(0, 0.01, 10)))
