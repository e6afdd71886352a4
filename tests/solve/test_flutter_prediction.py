"""The disk flutter's predicted NRRO rms against the closed form of a rigid rotor's axial motion.

Reference (independent of the model's matrices and of the prediction's frequency grid): rigid disks
(Young's modulus x 1e6) under a uniform pressure over the whole face feel no moment and do not bend,
so the rotor moves axially as one mass m (hub + disks, masses from the config's geometry) on the two
bearings' axial springs and dampers, z = F / (2 k_z - m w^2 + i 2 c_z w), and the LDV reads z. With
D independent disks of force PSD S, sigma^2 = D S int_band |1 / (2 k_z - m w^2 + i 2 c_z w)|^2 df,
integrated by scipy.integrate.quad (adaptive, the resonance given as a break point).
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import scipy.integrate

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.runout_prediction import flutter_nrro_rms_m, predict_runout
from hdd_spindle_sim.units import rpm_to_rad_s

EXAMPLE2 = str(Path(__file__).resolve().parents[2] / "config" / "paper_example2.yaml")
RIGID = ["disk.youngs_modulus_pa=6.7e16"]   # x 1e6: the disks' lowest mode ~600 kHz


def _axial_variance(cfg, s, f_low, f_high):
    d, b = cfg.disk, cfg.bearings
    m_disk = d.density_kg_m3 * d.thickness_m * math.pi * (d.outer_radius_m**2 - d.inner_radius_m**2)
    mass = cfg.hub.mass_kg + cfg.stack.n_disks * m_disk
    k, c = 2 * b.axial_stiffness_n_m, 2 * b.axial_damping_n_s_m
    def power(f):
        w = 2 * math.pi * f
        return 1.0 / ((k - mass * w**2) ** 2 + (c * w) ** 2)
    f_res = math.sqrt(k / mass) / (2 * math.pi)
    value, _ = scipy.integrate.quad(power, f_low, f_high, points=[f_res], limit=500, epsabs=0, epsrel=1e-10)
    return cfg.stack.n_disks * s * value, f_res


@pytest.mark.parametrize("rpm", [0.0, 7200.0])
def test_whole_face_on_rigid_disks_is_the_axial_one_mass_rotor(rpm):
    """The band 1-8 kHz holds the axial resonance (~4.5 kHz, half-power half-width ~50 Hz): within 3e-4
    (the disks' residual elasticity at E x 1e6, (4.5 kHz / 600 kHz)^2 ~ 6e-5, and the grid's Simpson
    error, < 1e-5, are below it; E x 1e4 is 0.8 % off, the disks' inertia on their lowest mode). The
    spin does not enter (axial motion has no gyroscopic coupling); the probes see nothing."""
    cfg = load_config(EXAMPLE2, [*RIGID, "waviness.enabled=false", "disk_flutter.psd_n2_per_hz=1e-8",
                                 "disk_flutter.f_low_hz=1000", "disk_flutter.f_high_hz=8000", "probe.height_m=0.006"])
    want, f_res = _axial_variance(cfg, 1e-8, 1000.0, 8000.0)
    assert 1000.0 < f_res < 8000.0
    got = flutter_nrro_rms_m(assemble_spindle(cfg), rpm_to_rad_s(rpm))
    assert got["ldv_axial"] == pytest.approx(math.sqrt(want), rel=3e-4)
    assert got["probe_x"] < 1e-9 * got["ldv_axial"] and got["probe_y"] < 1e-9 * got["ldv_axial"]


def test_linear_in_the_psd_and_off_by_default():
    """sigma scales as sqrt(S); without flutter the prediction has no flutter entry."""
    model = lambda s: assemble_spindle(load_config(EXAMPLE2, [f"disk_flutter.psd_n2_per_hz={s}"]))  # noqa: E731
    one, two = flutter_nrro_rms_m(model(1e-9), 700.0), flutter_nrro_rms_m(model(2e-9), 700.0)
    for sensor in one:
        assert two[sensor] == pytest.approx(math.sqrt(2.0) * one[sensor], rel=1e-12)
    assert predict_runout(assemble_spindle(load_config(EXAMPLE2)), 700.0).flutter_rms_m == {}


def test_cli_json_gives_the_flutter_rms_and_3_sigma_per_sensor():
    args = [sys.executable, "-m", "hdd_spindle_sim", "runout", EXAMPLE2, "--rpm", "7200", "--json"]
    on = json.loads(subprocess.run([*args, "--set", "disk_flutter.psd_n2_per_hz=1e-10", "--set", "probe.height_m=0.006",
                                    "--set", "disk_flutter.sector_deg=60"],
                                   capture_output=True, text=True, check=True).stdout)
    off = json.loads(subprocess.run(args, capture_output=True, text=True, check=True).stdout)
    for row in on["runout"]:
        assert row["flutter_nrro_rms_m"] > 0.0
        assert row["flutter_nrro_3sigma_m"] == pytest.approx(3.0 * row["flutter_nrro_rms_m"], rel=1e-12)
    assert all("flutter_nrro_rms_m" not in row for row in off["runout"])
