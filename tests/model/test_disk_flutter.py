"""Disk flutter's forcing (model/disk_flutter.py): the random force and its load shape.

References, independent of the code under test: the PSD estimated by Welch's method
(scipy.signal.welch, Hann window) against the configured one-sided PSD; Parseval (the variance of a
band-limited process with a flat one-sided PSD S is S times the bandwidth); the Gaussian law's
moments; virtual work of rigid-body motions (a uniform pressure's resultant on the hub's axial
translation, its moment on the tilts through the sector's centroid, closed form); a brute-force
midpoint quadrature of the point-force rows over the sector.
"""

import math

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.coordinates import TX, TY, Z
from hdd_spindle_sim.model.disk_flutter import FlutterForce, flutter_directions, period_samples, sector_area_m2
from hdd_spindle_sim.model.spindle import assemble_spindle

FS = 16384.0
S = 2.0e-6            # N^2/Hz
F_LOW, F_HIGH = 300.0, 2500.0


def _force(seed=7, disks=(0, 1, 2)):
    return FlutterForce(S, F_LOW, F_HIGH, FS, seed, disks)


def test_period_is_a_power_of_two_of_at_least_16_s():
    assert period_samples(FS) == 2**18
    assert period_samples(1000.0) == 2**14      # 16.384 s
    assert period_samples(1000.0) / 1000.0 >= 16.0


def test_welch_psd_is_s_in_band_and_none_outside():
    """One period (16 s) per disk, Welch with 1024-sample Hann segments (16 Hz bins, 511 segments at half
    overlap). The statistical scatter of one bin is ~1/sqrt(511 * 0.9) ~ 5 %; of a 20-bin mean (320 Hz)
    ~1.1 %, of the whole band's mean (~130 bins) ~0.4 %: tolerances 4 % (sub-bands, ~3.5 sigma) and
    1.5 % (band). Outside the band, more than 4 bins (64 Hz) from its edges, Hann leakage and nothing
    else: below 1e-4 S."""
    force = _force()
    x = force.samples(np.arange(force.n_period))
    for j in range(3):
        f, p = scipy.signal.welch(x[:, j], fs=FS, window="hann", nperseg=1024, noverlap=512, detrend=False)
        df = f[1] - f[0]
        inside = (f > F_LOW + 2 * df) & (f < F_HIGH - 2 * df)
        assert np.mean(p[inside]) / S == pytest.approx(1.0, abs=0.015)
        bins = p[inside][: (inside.sum() // 20) * 20].reshape(-1, 20).mean(axis=1)
        assert np.max(np.abs(bins / S - 1.0)) < 0.04
        outside = (f < F_LOW - 4 * df) | (f > F_HIGH + 4 * df)
        assert np.max(p[outside]) < 1e-4 * S


def test_variance_is_psd_times_bandwidth():
    """Over a period, exactly (Parseval, to round-off); over each 1 s of it, the sample variance of a
    Gaussian process of bandwidth B = 2200 Hz scatters by ~sqrt(1 / (B T)) ~ 2 %: within 8 % (4 sigma)."""
    force = _force()
    x = force.samples(np.arange(force.n_period))
    assert np.mean(x**2, axis=0) == pytest.approx(np.full(3, S * (F_HIGH - F_LOW)), rel=1e-12)
    assert np.abs(np.mean(x, axis=0)).max() < 1e-12 * math.sqrt(S * (F_HIGH - F_LOW))
    seconds = x[: 16 * int(FS)].reshape(16, int(FS), 3)
    assert np.max(np.abs(np.var(seconds, axis=1) / (S * (F_HIGH - F_LOW)) - 1.0)) < 0.08


def test_gaussian_moments():
    """A Gaussian's kurtosis is 3 and its skewness 0; two-sided exceedance of 3 sigma is 0.27 %."""
    x = _force().samples(np.arange(2**18))[:, 0]
    sigma = math.sqrt(S * (F_HIGH - F_LOW))
    assert scipy.stats.kurtosis(x, fisher=False) == pytest.approx(3.0, abs=0.05)
    assert abs(scipy.stats.skew(x)) < 0.03
    assert np.mean(np.abs(x) > 3 * sigma) == pytest.approx(0.0027, abs=0.0006)


def test_same_samples_whatever_the_blocks_and_seed_repeats():
    """A function of the absolute sample index: blocks of any size concatenate to the same samples, and
    indices beyond the period wrap onto it; the same seed repeats them, another gives other samples."""
    force = _force()
    whole = force.samples(np.arange(50000))
    for block in (1, 777, 8192):
        parts = [force.samples(np.arange(k, min(k + block, 50000))) for k in range(0, 50000, block)]
        assert np.array_equal(np.concatenate(parts), whole)
    assert np.array_equal(force.samples(np.arange(10) + 3 * force.n_period), whole[:10])
    assert np.array_equal(_force().samples(np.arange(1000)), whole[:1000])
    other = _force(seed=8).samples(np.arange(force.n_period))
    assert abs(np.mean(other[:, 0] * force.samples(np.arange(force.n_period))[:, 0])) < 0.02 * S * (F_HIGH - F_LOW)


def test_disks_are_uncorrelated():
    """The disks share no line of the grid: their forces are orthogonal over a period (to round-off)."""
    force = _force()
    x = force.samples(np.arange(force.n_period))
    c = x.T @ x / force.n_period / (S * (F_HIGH - F_LOW))
    assert np.abs(c - np.eye(3)).max() < 1e-12


def _model(*overrides):
    return assemble_spindle(load_config(None, ["disk_flutter.psd_n2_per_hz=1e-9", *overrides]))


def test_whole_face_pressure_drives_only_the_axisymmetric_modes_and_the_hub_axially():
    """A unit resultant spread uniformly over the face: virtual work of the hub's axial translation is
    the resultant (1 N); no moment on the tilts, no lateral force, nothing on the nodal-diameter modes."""
    model = _model()
    b = flutter_directions(model)
    n_disks = model.config.stack.n_disks
    assert b.shape == (model.n_dof, n_disks)
    assert b[Z] == pytest.approx(np.ones(n_disks), rel=1e-12)
    scale = np.abs(b).max()
    for fam in model.families:
        rows = [fam.cos_index] + ([fam.sin_index] if fam.sin_index is not None else [])
        for j in range(n_disks):
            if fam.n_diameters > 0 or fam.disk_index != j:
                assert np.abs(b[rows, j]).max() < 1e-12 * scale
            else:
                assert abs(b[fam.cos_index, j]) > 1e-3 * scale
    assert np.abs(b[[0, 1, TX, TY]]).max() < 1e-12 * scale


def test_sector_pressure_acts_through_its_centroid():
    """A 60-deg sector centred at 30 deg, from 30 mm to the rim: the rigid tilts feel the resultant at the
    centroid, radius (2/3)(Ro^3 - ri^3)/(Ro^2 - ri^2) sin(D/2)/(D/2) (closed form), as a point force there
    (w = z + y theta_x - x theta_y); every coordinate agrees with a 48 x 48 midpoint rule over the sector
    (its error ~h^2: 1e-3 of the largest)."""
    model = _model("disk_flutter.sector_deg=60", "disk_flutter.angle_deg=30", "disk_flutter.inner_radius_m=0.03",
                   "disk_flutter.disks=[2]")
    b = flutter_directions(model)[:, 0]
    ri, ro, half = 0.03, model.config.disk.outer_radius_m, math.radians(30.0)
    rc = 2.0 / 3.0 * (ro**3 - ri**3) / (ro**2 - ri**2) * math.sin(half) / half
    xc, yc = rc * math.cos(math.radians(30)), rc * math.sin(math.radians(30))
    assert b[Z] == pytest.approx(1.0, rel=1e-12)
    assert b[TX] == pytest.approx(yc, rel=1e-10)
    assert b[TY] == pytest.approx(-xc, rel=1e-10)
    assert sector_area_m2(model.config) == pytest.approx(math.radians(60) * (ro**2 - ri**2) / 2, rel=1e-12)
    n = 48
    r = ri + (np.arange(n) + 0.5) * (ro - ri) / n
    theta = math.radians(30) - half + (np.arange(n) + 0.5) * 2 * half / n
    cell = (ro - ri) / n * (2 * half) / n
    brute = sum(model.point_vector(2, float(rr), float(t))[0] * rr for rr in r for t in theta) * cell
    brute /= 2 * half * (ro**2 - ri**2) / 2
    assert np.abs(brute - b).max() < 1e-3 * np.abs(b).max()
