"""Tests of analysis.safe_window.

References: (1) a hand calculation -- rigid disks (E x 1e5) on soft axial bearings make the axial
mode a damped 1-DOF oscillator ``f_d = sqrt(2 k_z / m - (2 c_z / 2 m)^2) / 2 pi`` that no spin
changes, and the forward outer-race line is ``(Z/2 (1 - gamma) + 1) f_r`` (eq. 26), so the line
meets it at ``rpm = f_d / (line Hz per rpm)`` and the band ``+-margin`` maps to
``(f_d -+ margin) / (line Hz per rpm)``; (2) the selectivity invariant (docs/design.md) (bearing forces excite
only the unbalanced (0,0)/(0,1) and rigid-body modes).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis.safe_window import bearing_excitability, safe_operating_window
from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.units import rpm_to_rad_s

KZ_N_M = 6.0e5
MARGIN_HZ = 20.0


@pytest.fixture(scope="module")
def rigid_axial():
    cfg = load_config("config/paper_example2.yaml",
                      ["disk.youngs_modulus_pa=6.7e15", f"bearings.axial_stiffness_n_m={KZ_N_M}"])
    return cfg, assemble_spindle(cfg)


def hand_crossing_rpm(cfg):
    d, b = cfg.disk, cfg.bearings
    mass = cfg.hub.mass_kg + cfg.stack.n_disks * d.density_kg_m3 * math.pi * (
        d.outer_radius_m**2 - d.inner_radius_m**2) * d.thickness_m
    k, c = 2 * b.axial_stiffness_n_m, 2 * b.axial_damping_n_s_m
    f_d = math.sqrt(k / mass - (c / (2 * mass)) ** 2) / (2 * math.pi)
    gamma = b.ball_diameter_m / b.pitch_diameter_m * math.cos(b.contact_angle_rad)
    hz_per_rpm = (b.n_balls / 2 * (1 - gamma) + 1) / 60.0
    return f_d, hz_per_rpm


def test_one_line_one_mode_window_by_hand(rigid_axial):
    cfg, model = rigid_axial
    f_d, hz_per_rpm = hand_crossing_rpm(cfg)            # 698.380 Hz, 0.08642 Hz/rpm -> 8081.77 rpm
    win = safe_operating_window(model, rpm_to_rad_s(np.arange(0.0, 15001.0, 100.0)), lines=("outer_forward",),
                                margin_hz=MARGIN_HZ)
    assert [(c.line_name, c.mode_label) for c in win.crossings] == [("outer_forward", "axial")]
    # measured: 8081.755 vs 8081.770 rpm (2e-6: the rigid disks' residual flexibility)
    assert_allclose(win.crossings[0].speed_rpm, f_d / hz_per_rpm, rtol=1e-5)
    assert_allclose(win.crossings[0].frequency_hz, f_d, rtol=1e-5)
    assert len(win.safe_ranges_rpm) == 2
    (a0, b0), (a1, b1) = win.safe_ranges_rpm
    assert (a0, b1) == (0.0, 15000.0)
    assert_allclose([b0, a1], [(f_d - MARGIN_HZ) / hz_per_rpm, (f_d + MARGIN_HZ) / hz_per_rpm], rtol=1e-5)
    assert win.widest_range_rpm() == (a0, b0)


def test_zero_margin_splits_at_the_crossing(rigid_axial):
    cfg, model = rigid_axial
    f_d, hz_per_rpm = hand_crossing_rpm(cfg)
    win = safe_operating_window(model, rpm_to_rad_s(np.arange(0.0, 15001.0, 500.0)), lines=("outer_forward",),
                                margin_hz=0.0)
    assert_allclose([win.safe_ranges_rpm[0][1], win.safe_ranges_rpm[1][0]], f_d / hz_per_rpm, rtol=1e-4)


@pytest.fixture(scope="module")
def example2():
    return assemble_spindle(load_config("config/paper_example2.yaml"))


def test_excitability_is_physical(example2):
    exc = bearing_excitability(example2, rpm_to_rad_s(7200.0))
    for lab, e in zip(exc.labels, exc.excitability):
        if "balanced" in lab and "unbalanced" not in lab or lab.startswith(("(0,2)", "(0,3)")):
            assert e < 1e-12, lab               # measured ~1e-15: no force or moment on the hub
        elif "unbalanced" in lab:
            assert 1e-3 < e < 0.1, lab          # measured 0.012-0.028
        else:
            assert e > 0.5, lab                 # rigid-body modes: measured 0.70-1.0


def test_example2_crossings_only_with_excitable_modes(example2):
    win = safe_operating_window(example2, rpm_to_rad_s(np.arange(6400.0, 7801.0, 20.0)), margin_hz=10.0)
    assert set(win.excitable_labels) == {"(0,0) unbalanced", "(0,1) unbalanced backward",
                                         "(0,1) unbalanced forward"}
    # measured (this model; the paper reads 6800-7600 rpm off its Fig. 9/10): crossings at
    # 6592 (outer fwd x (0,1) unb bwd), 6940 (ball bwd x (0,1) unb bwd), 6975 (ball fwd x (0,0) unb)
    assert_allclose([c.speed_rpm for c in win.crossings], [6592.0, 6940.1, 6974.8], atol=1.0)
    assert all(lo >= 6400.0 and hi <= 7800.0 for lo, hi in win.safe_ranges_rpm)


def test_errors(example2):
    sp = rpm_to_rad_s(np.array([6400.0, 7000.0]))
    with pytest.raises(ConfigError, match="give exactly one"):
        safe_operating_window(example2, sp)
    with pytest.raises(ConfigError, match="give exactly one"):
        safe_operating_window(example2, sp, margin_hz=1.0, margin_fraction=0.1)
    with pytest.raises(ConfigError, match="margin_hz=-1.0: must be a finite number >= 0"):
        safe_operating_window(example2, sp, margin_hz=-1.0)
    with pytest.raises(ConfigError, match="strictly ascending"):
        safe_operating_window(example2, sp[::-1], margin_hz=1.0)
    with pytest.raises(ConfigError, match="n_harmonics=0"):
        safe_operating_window(example2, sp, margin_hz=1.0, n_harmonics=0)


def test_mode_nodes_match_the_dense_grid():
    """Modes solved at 6 nodes and splined: the same window and crossings as solving at every grid speed.

    Reference: the dense path (eigen-solution at each of the 61 grid speeds, linear interpolation
    between them), whose own edge error at a 20-rpm step is below 1e-3 rpm here (the branches are
    smooth). The node path must agree to that, and decide every grid speed the same way.
    """
    cfg = load_config("config/paper_example2.yaml", ["disk.n_elements=8"])
    model = assemble_spindle(cfg)
    speeds = rpm_to_rad_s(np.arange(6800.0, 8001.0, 20.0))
    dense = safe_operating_window(model, speeds, margin_fraction=0.02)
    nodes = safe_operating_window(model, speeds, margin_fraction=0.02, mode_nodes=6)
    assert len(nodes.node_speed_rad_s) == 6 and len(dense.node_speed_rad_s) == len(speeds)
    np.testing.assert_array_equal(nodes.clearance_hz >= 0, dense.clearance_hz >= 0)
    assert len(nodes.safe_ranges_rpm) == len(dense.safe_ranges_rpm) >= 2
    assert_allclose(np.ravel(nodes.safe_ranges_rpm), np.ravel(dense.safe_ranges_rpm), atol=1e-2)
    assert [(c.line_name, c.mode_label) for c in nodes.crossings] == [(c.line_name, c.mode_label)
                                                                      for c in dense.crossings]
    assert_allclose([c.speed_rpm for c in nodes.crossings], [c.speed_rpm for c in dense.crossings], atol=1e-2)
    assert set(nodes.branch_frequency_hz) == {"(0,0) unbalanced", "(0,1) unbalanced backward",
                                              "(0,1) unbalanced forward"}
    with pytest.raises(ConfigError, match="mode_nodes=3: must be a whole number >= 4"):
        safe_operating_window(model, speeds, margin_fraction=0.02, mode_nodes=3)
