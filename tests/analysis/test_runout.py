"""The runout analysis on synthetic signals whose RRO, NRRO lines and noise are known by construction.

References: the signals are built here from chosen harmonics (amplitude, phase of a cosine of the
rotor angle), sinusoids at chosen non-synchronous frequencies and seeded Gaussian noise of known
sigma; the expected numbers are those choices, the unbiased variance's expectation sigma^2 (which a
variance over all samples without the per-angle degree of freedom misses by (R - 1) / R), the
Dirichlet kernel of an average over R revolutions, and peak-to-peak values of dense evaluations of the
chosen waveforms.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis.runout import (analyze_runout, harmonic_separation, resample_on_angle,
                                             resample_on_index, synchronous_average)

SPIN_HZ = 120.0
N = 128
HARMONICS = {1: (50e-9, 30.0), 3: (10e-9, -120.0), 7: (5e-9, 170.0)}   # order: (amplitude_m, phase_deg)


def _rro(phi):
    return sum(a * np.cos(k * phi + math.radians(p)) for k, (a, p) in HARMONICS.items())


def _lines(t, lines):
    return sum(a * np.cos(2 * np.pi * f * t + p) for f, a, p in lines)


def _record(n_rev, lines=(), sigma=0.0, seed=0):
    """Angle-locked samples at constant speed: revolution r, angle 2 pi j / N, time (r N + j) / (N f_spin)."""
    j = np.arange(n_rev * N)
    phi, t = 2 * np.pi * j / N, j / (N * SPIN_HZ)
    x = _rro(phi) + _lines(t, lines) + sigma * np.random.default_rng(seed).standard_normal(len(j))
    return x.reshape(n_rev, N)


def _orders(result):
    return {o.order: (o.amplitude_m, o.phase_deg) for o in result.orders}


def test_harmonics_and_lines_on_the_record_grid_are_recovered_exactly():
    """Lines at m + q/R spin orders average out over R revolutions, so the RRO is exact, and each line's
    least squares over whole revolutions is exact."""
    n_rev = 16
    lines = [(SPIN_HZ * (4 + 5 / 16), 8e-9, 0.7), (SPIN_HZ * (5 + 11 / 16), 3e-9, -2.0)]
    res = analyze_runout(_record(n_rev, lines), SPIN_HZ, sensor="probe_x",
                         lines=[("outer_backward", lines[0][0]), ("outer_forward", lines[1][0])])
    got = _orders(res)
    for k in range(1, 17):
        a, p = HARMONICS.get(k, (0.0, 0.0))
        assert got[k][0] == pytest.approx(a, abs=1e-20)
        if a:
            assert got[k][1] == pytest.approx(p, abs=1e-9)
    assert [ln.amplitude_m for ln in res.nrro_lines] == pytest.approx([8e-9, 3e-9], rel=1e-9)
    assert res.nrro_lines[0].frequency_hz == lines[0][0] and res.nrro_lines[0].name == "outer_backward"
    assert res.sensor == "probe_x" and res.speed_rpm == pytest.approx(7200.0)
    assert (res.revolutions, res.samples_per_revolution) == (16, N)


def test_off_grid_lines_leak_into_the_average_but_are_fitted_exactly():
    """A line amp cos(2 pi f t + p) at f = (m + delta) f_spin leaks into the average's order m as the
    whole record's DFT at the harmonic bin m R (L = R N samples, the line at nu = (m + delta) R bins):
    amp / L (e^{ip} S(nu - m R) + e^{-ip} S(-nu - m R)) with the geometric sum
    S(mu) = (e^{2 pi i mu} - 1) / (e^{2 pi i mu / L} - 1); its least squares on the NRRO is exact all the same."""
    n_rev, m, delta, amp, p = 8, 4, 0.37, 6e-9, 0.4
    f = SPIN_HZ * (m + delta)
    res = analyze_runout(_record(n_rev, [(f, amp, p)]), SPIN_HZ, lines=[("ball_forward", f)])
    assert res.nrro_lines[0].amplitude_m == pytest.approx(amp, rel=1e-9)
    length, nu = n_rev * N, (m + delta) * n_rev
    geo = lambda mu: (np.exp(2j * np.pi * mu) - 1) / (np.exp(2j * np.pi * mu / length) - 1)  # noqa: E731
    leak = amp / length * (np.exp(1j * p) * geo(nu - m * n_rev) + np.exp(-1j * p) * geo(-nu - m * n_rev))
    assert _orders(res)[m][0] == pytest.approx(abs(leak), rel=1e-9)
    assert _orders(res)[m][1] == pytest.approx(math.degrees(np.angle(leak)), abs=1e-6)


def test_a_line_on_a_harmonic_cannot_be_told_from_rro():
    res = analyze_runout(_record(8), SPIN_HZ, lines=[("inner", 3 * SPIN_HZ)])
    assert res.nrro_lines[0].amplitude_m is None
    assert _orders(res)[3][0] == pytest.approx(10e-9, rel=1e-12)


def test_nrro_sigma_is_unbiased():
    """E[sigma^2] = sigma0^2 over seeds with few revolutions (R = 4: the biased estimate is 25 % low)."""
    sigma0 = 2e-9
    estimates = [(analyze_runout(_record(4, sigma=sigma0, seed=s), SPIN_HZ).nrro_3sigma_m / 3) ** 2
                 for s in range(300)]
    # each estimate has N (R - 1) = 384 degrees of freedom: relative sd sqrt(2/384) = 7 %, of the mean 0.4 %
    assert np.mean(estimates) / sigma0**2 == pytest.approx(1.0, abs=0.02)


def test_noise_spreads_around_the_exact_rro():
    res = analyze_runout(_record(32, sigma=1e-9, seed=3), SPIN_HZ)
    got = _orders(res)
    # each order's error ~ sigma sqrt(2 / (R N)) = 0.022 nm
    for k, (a, p) in HARMONICS.items():
        assert got[k][0] == pytest.approx(a, abs=1.5e-10)
    assert res.nrro_3sigma_m == pytest.approx(3e-9, rel=0.05)


def test_peak_to_peak_values():
    """RRO p-p with and without 1x against a dense evaluation of the waveform; NRRO p-p from a pattern
    whose spread over revolutions is known at every angle."""
    n_rev = 5
    theta = 2 * np.pi * np.arange(N) / N
    shape = np.cos(2 * theta) ** 2 + 0.5                       # >= 0.5: the spread at angle j is 1.2 shape_j
    offsets = np.array([0.0, 0.7, -0.5, 0.2, 0.1])[:, None]    # mean 0.1, range 1.2
    x = _rro(theta)[None, :] + 1e-9 * (offsets - offsets.mean()) * shape[None, :]
    res = analyze_runout(x, SPIN_HZ)
    # the N samples' p-p is below the waveform's by at most its curvature over half a sample spacing,
    # (h / 2)^2 / 2 max|f''| on each side, with max|f''| <= sum k^2 a_k
    dense = np.linspace(0, 2 * np.pi, 200001)
    a1, p1 = HARMONICS[1]
    bound = 2 * (np.pi / N) ** 2 / 2 * sum(k**2 * a for k, (a, _) in HARMONICS.items())
    for got, wave in ((res.rro_peak_to_peak_m, _rro(dense)),
                      (res.rro_peak_to_peak_without_1x_m, _rro(dense) - a1 * np.cos(dense + math.radians(p1)))):
        assert np.ptp(wave) - bound <= got <= np.ptp(wave) + 1e-18
    assert res.nrro_peak_to_peak_m == pytest.approx(1.2e-9 * shape.max(), rel=1e-12)


def test_unexplained_peaks_find_a_line_nobody_configured():
    n_rev, f_unknown = 16, SPIN_HZ * (6 + 3 / 16)
    lines = [(SPIN_HZ * (4 + 5 / 16), 8e-9, 0.7), (f_unknown, 2e-9, 1.1)]
    res = analyze_runout(_record(n_rev, lines, sigma=1e-11, seed=1), SPIN_HZ, lines=[("outer_backward", lines[0][0])])
    top = max(res.nrro_peaks, key=lambda p: p.amplitude_m)
    assert top.frequency_hz == pytest.approx(f_unknown, abs=1e-9)
    assert top.amplitude_m == pytest.approx(2e-9, rel=0.01)
    assert all(abs(p.frequency_hz - lines[0][0]) > 1.0 or p.amplitude_m < 1e-10 for p in res.nrro_peaks)


def test_nrro_spectrum_reads_lines_on_its_grid_and_keeps_the_nrro_power():
    """The NRRO spectrum over R revolutions: resolution f_spin / R, a line on that grid reads its amplitude
    at its frequency, the harmonics' bins are empty, and half the sum of its squares is the mean square
    of the NRRO computed here (record less its per-angle mean; Parseval)."""
    n_rev = 16
    lines = [(SPIN_HZ * (4 + 5 / 16), 8e-9, 0.7), (SPIN_HZ * (9 + 1 / 16), 3e-9, -2.0)]
    x = _record(n_rev, lines, sigma=1e-10, seed=3)
    res = analyze_runout(x, SPIN_HZ)
    f, a = res.nrro_spectrum_frequency_hz, res.nrro_spectrum_m
    assert res.nrro_spectrum_resolution_hz == pytest.approx(SPIN_HZ / n_rev, rel=1e-15)
    assert len(a) == n_rev * N // 2 + 1 and f[-1] == pytest.approx(N * SPIN_HZ / 2, rel=1e-12)
    for freq, amp, _ in lines:
        m = int(round(freq / res.nrro_spectrum_resolution_hz))
        assert f[m] == pytest.approx(freq, rel=1e-12)
        assert a[m] == pytest.approx(amp, abs=4 * 1e-10 * math.sqrt(2 / (n_rev * N)))   # the noise's bin spread
    assert np.max(a[::n_rev]) < 1e-22   # the orders' bins: the RRO took them
    nrro = x - x.mean(axis=0)
    assert np.sum(a**2) / 2 == pytest.approx(np.mean(nrro**2), rel=1e-12)
    clean = analyze_runout(_record(n_rev, lines), SPIN_HZ)   # without noise: exact on the grid
    for freq, amp, _ in lines:
        assert clean.nrro_spectrum_m[int(round(freq * n_rev / SPIN_HZ))] == pytest.approx(amp, rel=1e-12)


def test_phase_is_that_of_a_cosine_from_the_index():
    """A bump that peaks d degrees after the index, once per revolution, has the 1x phase -d."""
    theta = 2 * np.pi * np.arange(N) / N
    d = 72.0
    x = np.tile(np.exp(3 * np.cos(theta - math.radians(d))), (3, 1))
    assert _orders(analyze_runout(x, SPIN_HZ))[1][1] == pytest.approx(-d, abs=1e-9)


def _uniform_series(fs, duration, phi0, lines=(), sigma=0.0):
    t = np.arange(int(duration * fs)) / fs
    phi = phi0 + 2 * np.pi * SPIN_HZ * t
    x = _rro(phi) + _lines(t, lines) + sigma * np.random.default_rng(7).standard_normal(len(t))
    return t, phi, x


def test_synchronous_average_and_harmonic_separation_agree():
    """A uniformly sampled series (16384 Hz: 136.5 samples per revolution) starting at a rotor angle phi0:
    the angle-locked average (resampled on the index) and the harmonic least squares without the index
    give the same RRO, and both the chosen one."""
    fs, phi0 = 16384.0, 1.1
    t, phi, x = _uniform_series(fs, 0.2, phi0, sigma=1e-10)
    index = (2 * np.pi * np.arange(1, 25) - phi0) / (2 * np.pi * SPIN_HZ)        # phi = 2 pi m
    locked, _ = resample_on_index(t, x, index[index <= t[-1]], N)
    rro_sync = synchronous_average(locked)
    rro_harm, c = harmonic_separation(x, fs, SPIN_HZ, N, start_angle_rad=phi0)
    theta = 2 * np.pi * np.arange(N) / N
    assert_allclose(rro_sync, _rro(theta), atol=5e-11)
    assert_allclose(rro_harm, _rro(theta), atol=5e-11)
    assert_allclose(rro_sync, rro_harm, atol=5e-11)
    for k, (a, p) in HARMONICS.items():
        assert abs(c[k - 1]) == pytest.approx(a, abs=5e-11)
        assert math.degrees(np.angle(c[k - 1])) == pytest.approx(p, abs=0.01 if a > 2e-8 else 0.1)


def test_resampling_on_the_index_keeps_every_revolution_between_pulses():
    """Pulses that fall between samples: every one of the len(index) - 1 revolutions is kept, the first
    starting at the first pulse (its samples at the times of angles 2 pi j / N after it, exactly at a
    constant speed)."""
    fs, phi0 = 16384.0, 1.1
    t, phi, x = _uniform_series(fs, 0.2, phi0, sigma=0.0)
    index = (2 * np.pi * np.arange(1, 21) - phi0) / (2 * np.pi * SPIN_HZ)
    assert np.min(np.abs(np.subtract.outer(index, t))) > 1e-6       # no sample on a pulse
    locked, times = resample_on_index(t, x, index, N)
    assert locked.shape == (len(index) - 1, N)
    assert_allclose(times[:, 0], index[:-1], atol=1e-12)
    theta = 2 * np.pi * np.arange(N) / N
    assert_allclose(locked, np.tile(_rro(theta), (len(index) - 1, 1)), atol=1e-4 * 50e-9)


def test_resampling_on_the_rotor_angle_follows_a_speed_ramp():
    """On a ramp the samples are not uniform in angle; resampled on the angle, the RRO is a function of
    angle alone again (cubic-spline error at 16384 Hz: < 1e-4 of the amplitude)."""
    fs = 16384.0
    t = np.arange(int(0.3 * fs)) / fs
    w0, acc = 2 * np.pi * 80.0, 2 * np.pi * 200.0          # 80 -> 140 rev/s
    phi = 0.3 + w0 * t + 0.5 * acc * t**2
    locked, times = resample_on_angle(phi, _rro(phi), N, t)
    theta = 2 * np.pi * np.arange(N) / N
    assert_allclose(locked, np.tile(_rro(theta), (len(locked), 1)), atol=1e-4 * 50e-9)
    target = 2 * np.pi * (1 + np.arange(locked.size) / N)     # first whole revolution starts at phi = 2 pi
    exact_t = (-w0 + np.sqrt(w0**2 + 2 * acc * (target - 0.3))) / acc
    assert_allclose(times.ravel(), exact_t, atol=1e-9)


@pytest.mark.parametrize("bad", [np.zeros((1, 64)), np.zeros(64), np.full((3, 64), np.nan)])
def test_a_record_that_is_not_angle_locked_is_refused(bad):
    with pytest.raises(ValueError, match="samples"):
        analyze_runout(bad, SPIN_HZ)


def test_sample_times_of_another_shape_are_refused():
    with pytest.raises(ValueError, match=r"times_s of shape \(3, 64\): must be the samples' shape \(4, 64\)"):
        analyze_runout(np.zeros((4, 64)), SPIN_HZ, times_s=np.zeros((3, 64)))
