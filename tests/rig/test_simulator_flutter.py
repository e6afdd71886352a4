"""Disk flutter on the rig simulator: the LDV's and the probes' response to the random pressure.

References, independent of the simulator's time stepping: the model's receptances
(solve/frf.receptance: frequency domain, no stepping) times the configured PSD, ``sum_d |H_d|^2 S``,
and the first-order hold's closed-form gain ``sinc(f / fs)^2`` (the triangle kernel's transform) by
which the rig holds every input between samples; Parseval (the variance of a record of one whole
period of the multisine is the sum over its lines, exactly); Welch's PSD estimate (scipy.signal);
superposition (the flutter is linear in its force, and leaves the other sources' response alone).
The force itself and its load shape are held to their references in tests/model/test_disk_flutter.py.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from hdd_spindle_sim.analysis.runout import analyze_runout, resample_on_angle
from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.disk_flutter import flutter_directions, period_samples
from hdd_spindle_sim.rig.simulator import SpindleSimulator
from hdd_spindle_sim.solve.frf import receptance
from hdd_spindle_sim.solve.runout_prediction import sensor_rows

EXAMPLE2 = Path(__file__).resolve().parents[2] / "config" / "paper_example2.yaml"
SPEED_RPM = 7200.0
S = 1.0e-8
FLUTTER = [f"disk_flutter.psd_n2_per_hz={S}", "disk_flutter.f_low_hz=200", "disk_flutter.f_high_hz=4000",
           "disk_flutter.sector_deg=60", "disk_flutter.angle_deg=30", "disk_flutter.inner_radius_m=0.03"]
QUIET = ["waviness.enabled=false", "vibrometer.noise_floor_m=0", "probe.noise_floor_m=0", "probe.height_m=0.006",
         f"sweep.start_speed_rpm={SPEED_RPM}", "sweep.start_at_speed=true"]
SETTLE_S = 1.0     # the slowest mode (zeta 0.005 near 600 Hz) decays by e^-19
SENSORS = ("ldv_axial", "probe_x", "probe_y")


EXTRA = 256        # samples recorded beyond a period: the angle-locked record starts at the first index


def _simulate(overrides, n_samples=None, block=8192):
    """Settle, then record ``n_samples`` (default one whole period of the flutter force and ``EXTRA``)."""
    cfg = load_config(EXAMPLE2, overrides)
    sim = SpindleSimulator(cfg)
    settle = int(SETTLE_S * sim.sample_rate_hz)
    n = period_samples(sim.sample_rate_hz) + EXTRA if n_samples is None else n_samples
    parts = [sim.advance(min(block, settle + n - k)) for k in range(0, settle + n, block)]
    keep = slice(settle, None)
    signals = np.column_stack([np.concatenate([p.displacement_m for p in parts]),
                               np.concatenate([p.probe_m for p in parts])])[keep]
    phi = np.unwrap(np.concatenate([p.rotor_angle_rad for p in parts]))[keep]
    return sim, signals, phi


@pytest.fixture(scope="module")
def one_period():
    return _simulate([*QUIET, *FLUTTER])


def _reference_psd(model, f):
    """``sum_d |H_d(f)|^2 S sinc(f / fs)^4`` per sensor ``(3, n_f)``: the receptance from each disk's
    sector force, and the first-order hold's power gain."""
    h = receptance(model, SPEED_RPM * np.pi / 30.0, f, flutter_directions(model), sensor_rows(model))
    hold = np.sinc(f / model.config.vibrometer.sample_rate_hz) ** 4
    return np.sum(np.abs(h) ** 2, axis=1) * S * hold


def test_without_flutter_the_rig_has_no_flutter_channel():
    assert SpindleSimulator(load_config(EXAMPLE2)).flutter is None


def test_variance_over_a_period_is_the_receptance_integral(one_period):
    """Over one whole period (16 s) the record's variance is its lines' sum (Parseval, no statistical
    scatter): it equals int sum_d |H_d|^2 S sinc^4 df (trapezoid on 0.1 Hz, 30 lines per half-power
    width of the sharpest mode) to the line grid's Riemann error and the hold's images: within 2e-4
    (measured 2e-5)."""
    sim, signals, _ = one_period
    f = np.arange(200.0, 4000.0 + 1e-9, 0.1)
    want = scipy.integrate.trapezoid(_reference_psd(sim.model, f), f, axis=1)
    got = np.var(signals[:-EXTRA], axis=0)
    assert got == pytest.approx(want, rel=2e-4)
    assert got[0] > 1e-14 and got[1] > 1e-18     # the sector rocks the hub: the probes see it too


def test_welch_psd_matches_the_receptance_around_the_resonance(one_period):
    """Welch (4096-sample Hann segments, 4 Hz bins, 127 segments) integrated over +-40 Hz about the LDV's
    strongest resonance in the band, and over two smooth 400 Hz bands: within 5 % of the reference
    (scatter of a 20-bin band sum ~1/sqrt(127 * 20 / 2) ~ 3 %, plus the window's smoothing at the band's
    edges)."""
    sim, signals, _ = one_period
    fs = sim.sample_rate_hz
    f, p = scipy.signal.welch(signals[:-EXTRA, 0], fs=fs, window="hann", nperseg=4096, noverlap=2048, detrend=False)
    fine = np.arange(200.0, 4000.0, 0.1)
    ref = _reference_psd(sim.model, fine)[0]
    peak = fine[np.argmax(ref)]
    for lo, hi in [(peak - 40.0, peak + 40.0), (1000.0, 1400.0), (2400.0, 2800.0)]:
        sel, ref_sel = (f >= lo) & (f < hi), (fine >= lo) & (fine < hi)
        got = np.sum(p[sel]) * (f[1] - f[0])
        want = scipy.integrate.trapezoid(ref[ref_sel], fine[ref_sel])
        assert got == pytest.approx(want, rel=0.05), (lo, hi)


def test_nrro_3sigma_of_an_angle_locked_record_is_3_rms(one_period):
    """The period's 1920 revolutions resampled on the rotor angle (256 per revolution) and analysed as a
    runout step: its NRRO 3 sigma is 3 x the rms of the reference (flutter is all NRRO but for the lines
    that fall on a harmonic, 32 of the ~60800), and the unbiased sigma's sqrt(R / (R - 1)) = 1 + 2.6e-4:
    within 1e-3 (measured 2e-4)."""
    sim, signals, phi = one_period
    f = np.arange(200.0, 4000.0 + 1e-9, 0.1)
    want = np.sqrt(scipy.integrate.trapezoid(_reference_psd(sim.model, f), f, axis=1))
    t = np.arange(len(phi)) / sim.sample_rate_hz
    for j, sensor in enumerate(SENSORS):
        locked, times = resample_on_angle(phi, signals[:, j], 256, t)
        result = analyze_runout(locked, SPEED_RPM / 60.0, sensor=sensor, times_s=times)
        assert result.revolutions >= 1919
        assert result.nrro_3sigma_m == pytest.approx(3.0 * want[j], rel=1e-3), sensor


def test_same_samples_whatever_the_block_size():
    """The force is a function of the absolute sample index: blocks of 1000 and of 8192 samples give
    the same record (to the recursion's round-off)."""
    _, a, _ = _simulate([*QUIET, *FLUTTER], n_samples=20000, block=1000)
    _, b, _ = _simulate([*QUIET, *FLUTTER], n_samples=20000, block=8192)
    assert np.abs(a - b).max() < 1e-9 * np.abs(a).max()


def test_doubling_the_psd_doubles_the_nrro_variance_and_leaves_the_rest():
    """With an unbalance, a disk runout and the waviness on as well (noise off): the flutter's part of each
    quantity scales as the force (sqrt 2) or its square (the NRRO variance, x 2, to 1e-6). Over one whole
    period (1920 revolutions) every line of the force off a harmonic averages out of the synchronous
    average exactly, so the 1x (120 Hz, below the flutter band) stays to 1e-6 of itself (over a shorter
    record a random NRRO leaves ~sigma / sqrt(R) in any RRO estimate, as on a real tester)."""
    sources = ["unbalance.static_g_mm=0.5", "unbalance.couple_g_mm2=10", "disk_runout.axial_m=[2e-7, 5e-8]",
               "disk_runout.phase_deg=[20, 100]", "waviness.enabled=true"]
    runs = {}
    for scale in (0.0, 1.0, 2.0):
        flutter = [f"disk_flutter.psd_n2_per_hz={S * scale}", *FLUTTER[1:]]
        sim, signals, phi = _simulate([*QUIET, *sources, *flutter])
        t = np.arange(len(phi)) / sim.sample_rate_hz
        locked, times = resample_on_angle(phi, signals[:, 0], 256, t)
        runs[scale] = (signals, analyze_runout(locked, SPEED_RPM / 60.0, times_s=times))
    base, single, double = (runs[s][0] for s in (0.0, 1.0, 2.0))
    assert np.abs((double - base) - np.sqrt(2.0) * (single - base)).max() < 1e-9 * np.abs(single - base).max()
    var = {s: (runs[s][1].nrro_3sigma_m / 3.0) ** 2 for s in runs}
    assert var[2.0] - var[0.0] == pytest.approx(2.0 * (var[1.0] - var[0.0]), rel=1e-6)
    assert var[1.0] > 10 * var[0.0]
    one_x = {s: runs[s][1].orders[0] for s in runs}
    for s in (1.0, 2.0):
        assert one_x[s].amplitude_m == pytest.approx(one_x[0.0].amplitude_m, rel=1e-6)
        assert one_x[s].phase_deg == pytest.approx(one_x[0.0].phase_deg, abs=1e-4)


def test_the_runout_prediction_gives_the_rigs_nrro(one_period):
    """`hdd-spindle-rig runout`'s flutter rms (the physical force, no hold) against the rig's NRRO 3 sigma
    over the period's 1920 revolutions: 3 sigma = 3 x rms, less the rig's first-order hold (sinc^2 of the
    resonance near 600 Hz: 0.4 % low in amplitude, more above it): within 1 % (measured 0.5-0.6 % low)."""
    from hdd_spindle_sim.solve.runout_prediction import flutter_nrro_rms_m

    sim, signals, phi = one_period
    predicted = flutter_nrro_rms_m(sim.model, SPEED_RPM * np.pi / 30.0)
    t = np.arange(len(phi)) / sim.sample_rate_hz
    for j, sensor in enumerate(SENSORS):
        locked, times = resample_on_angle(phi, signals[:, j], 256, t)
        result = analyze_runout(locked, SPEED_RPM / 60.0, sensor=sensor, times_s=times)
        assert result.nrro_3sigma_m == pytest.approx(3.0 * predicted[sensor], rel=0.01), sensor


def test_an_impact_sweeps_hammer_and_the_flutter_superpose():
    """In an impact sweep too (no runout channel): a hammer hit with flutter on (the contact's sub-sample
    stepping, the ramp's held speeds) is the hit without flutter plus the flutter without a hit, to the
    recursion's round-off."""
    base = ["waviness.enabled=false", "vibrometer.noise_floor_m=0", "sweep.start_speed_rpm=7000"]

    def record(flutter_psd, hit):
        sim = SpindleSimulator(load_config(EXAMPLE2, [*base, f"disk_flutter.psd_n2_per_hz={flutter_psd}", *FLUTTER[1:]]))
        sim.command_speed(SPEED_RPM * np.pi / 30.0)      # ramps from 7000 rpm over the record
        sim.advance(500)
        if hit:
            sim.trigger_impact()
        block = sim.advance(4000)
        assert block.probe_m is None
        return block.displacement_m

    both, hit_only, flutter_only = record(S, True), record(0.0, True), record(S, False)
    assert np.abs(both - hit_only - flutter_only).max() < 1e-9 * np.abs(hit_only).max()
    assert np.abs(flutter_only).max() > 1e-3 * np.abs(hit_only).max()
