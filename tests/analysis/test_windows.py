"""Tests of hdd_spindle_sim.analysis.windows (window shapes and the exponential-window damping
correction). The FRF-level checks of the windows are in test_frf_estimate.py."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis import (
    ImpactWindow,
    exponential_tau_for_end_value,
    exponential_window,
    exponential_window_added_damping,
    exponential_window_damping_correction,
    exponential_window_pole_correction,
    force_window,
    impact_windows,
)
from hdd_spindle_sim.errors import ConfigError


def test_force_window_shape():
    """Reference: scipy.signal.windows.tukey, the flat-topped window with half-cosine tapers: the
    force window (flat 4 samples from index 5, 3-sample tapers) is a 12-point Tukey window whose
    tapers span alpha (M - 1) / 2 = 4 intervals, placed at index 1, and 0 elsewhere."""
    from scipy.signal.windows import tukey

    w = force_window(20, 5, 4, n_taper=3)
    assert_allclose(w[1:13], tukey(12, alpha=8 / 11), rtol=1e-12, atol=1e-15)
    assert np.all(w[:1] == 0) and np.all(w[13:] == 0)
    assert_allclose(force_window(6, 4, 10), [0, 0, 0, 0, 1, 1])  # cut at the record end


def test_exponential_window_and_end_value():
    """Reference: definition exp(-(t - t0)/tau), 1 before t0; pyFRF's 'exponential:p' end value."""
    fs, tau = 1000.0, 0.01
    w = exponential_window(50, fs, tau, start_index=10)
    assert_allclose(w[:11], 1.0)
    assert_allclose(w[10:], np.exp(-np.arange(40) / fs / tau))
    tau_end = exponential_tau_for_end_value(100, fs, 0.01)
    assert_allclose(exponential_window(100, fs, tau_end)[-1], 0.01)


def test_impact_windows_force_gets_both_response_gets_exponential():
    """Reference: modal practice: the same exponential on force and response, force window on force."""
    fs = 1000.0
    win = ImpactWindow(exponential_tau_s=0.02, force_flat_s=0.005, start_s=0.003)
    wf, wr = impact_windows(40, fs, win)
    expo = exponential_window(40, fs, 0.02, start_index=3)
    assert_allclose(wr, expo)
    assert_allclose(wf, expo * force_window(40, 3, 5))
    ones_f, ones_r = impact_windows(8, fs, None)
    assert np.all(ones_f == 1) and np.all(ones_r == 1)


def test_damping_correction_first_order_vs_exact_pole_shift():
    """Reference: pole lambda = -zeta wn + i wd; window adds 1/tau to -Re(lambda), keeps wd."""
    wn, zeta, tau = 2 * np.pi * 400.0, 0.003, 0.05
    pole = -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)
    pole_w = pole - 1 / tau
    wn_w, zeta_w = abs(pole_w), -pole_w.real / abs(pole_w)
    assert_allclose(exponential_window_pole_correction(pole_w, tau), pole, rtol=1e-12)
    approx = exponential_window_damping_correction(zeta_w, wn_w, tau)
    assert abs(approx / zeta - 1) < 0.02  # first order: error O(zeta_w^2) relative to zeta_w



def test_window_damping_measured_on_a_windowed_free_decay():
    """Reference: a measurement, not the formula: a sampled free decay exp(-zeta wn t) sin(wd t) times
    the exponential window; its decay rate is read from the successive maxima (logarithmic decrement)
    and its frequency from the zero crossings. The added damping ratio and the corrected damping must
    match what was simulated, to the first order the functions claim (O(zeta^2) relative)."""
    from scipy.signal import argrelmax

    fs, wn, tau = 65536.0, 2 * np.pi * 400.0, 0.05
    t = np.arange(int(0.1 * fs)) / fs
    for zeta in (0.003, 0.01, 0.02):
        sigma, wd = zeta * wn, wn * np.sqrt(1 - zeta**2)
        x = np.exp(-sigma * t) * np.sin(wd * t) * exponential_window(t.size, fs, tau)
        peaks = argrelmax(x)[0]
        sigma_w = -np.polyfit(t[peaks], np.log(x[peaks]), 1)[0]
        up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
        crossings = t[up] - x[up] / (x[up + 1] - x[up]) * fs**-1
        wd_w = 2 * np.pi / np.mean(np.diff(crossings))
        wn_w = np.hypot(sigma_w, wd_w)
        zeta_w = sigma_w / wn_w
        assert zeta_w - zeta == pytest.approx(exponential_window_added_damping(tau, wn), rel=2e-3)
        assert exponential_window_damping_correction(zeta_w, wn_w, tau) == pytest.approx(zeta, rel=0.02 + zeta)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: force_window(10, 10, 2), r"start_index=10: must be < n_samples=10"),
        (lambda: force_window(10, 0, 0), r"n_flat=0: must be an integer >= 1"),
        (lambda: exponential_window(10, 1000.0, -1.0), r"tau_s=-1.0: must be a finite number > 0"),
        (lambda: exponential_window(10, 0.0, 1.0), r"sample_rate_hz=0.0: must be a finite number > 0"),
        (lambda: exponential_tau_for_end_value(10, 1e3, 1.5), r"end_value=1.5: must be in \(0, 1\)"),
        (lambda: ImpactWindow(exponential_tau_s=0.0), r"window.exponential_tau_s=0.0: must be"),
        (lambda: ImpactWindow(force_taper_s=-1.0), r"window.force_taper_s=-1.0: must be >= 0"),
        (lambda: impact_windows(10, 1000.0, ImpactWindow(start_s=0.5)),
         r"window.start_s=0.5: must be < record length 0.01 s"),
        (lambda: exponential_window_damping_correction(0.001, 100.0, 1.0),
         r"zeta_measured=0.001: must be >= the window's added damping"),
        (lambda: exponential_window_pole_correction(-1 + 5j, 0.1),
         r"real part must be <= -1/tau_s=-10.0"),
        (lambda: exponential_window_added_damping(0.1, -3.0), r"omega_n_rad_s=-3.0: must be > 0"),
    ],
)
def test_window_errors(call, match):
    """Reference: the error convention of docs/design.md (field=value: allowed range, one line)."""
    with pytest.raises(ConfigError, match=match):
        call()
