"""The hammer pulse and its anti-aliased gauge samples (rig/hammer.py)."""

import numpy as np
from numpy.testing import assert_allclose

from hdd_spindle_sim.rig.hammer import LEAD_SAMPLES, band_limited_kernel, half_sine_spectrum


def test_half_sine_spectrum_matches_quadrature():
    """Reference: direct numerical Fourier integral of sin(pi t / T) on [0, T], including 2 f T = 1."""
    duration = 2.5e-4
    t = np.linspace(0.0, duration, 200001)
    for f in (0.0, 1000.0, 1.0 / (2 * duration), 3000.0, 9000.0):
        direct = np.trapezoid(np.sin(np.pi * t / duration) * np.exp(-2j * np.pi * f * t), t)
        assert_allclose(half_sine_spectrum(f, duration), direct, rtol=1e-6, atol=1e-12)


def test_gauge_samples_have_the_continuous_spectrum_below_nyquist():
    """The anti-aliased samples' DFT (times dt) equals the continuous pulse spectrum F(f) for |f| < fs/2,
    to the truncation of the kernel (< 1e-3 relative), while plain point samples alias (~1 % at 4 kHz)."""
    duration, fs = 2.5e-4, 16384.0
    kernel = band_limited_kernel(duration, fs)
    n = 4096
    x = np.zeros(n)
    x[:len(kernel)] = kernel
    f = np.fft.rfftfreq(n, 1 / fs)
    shift = np.exp(-2j * np.pi * f * LEAD_SAMPLES / fs)  # the contact starts LEAD_SAMPLES into the record
    band = f < 5000.0
    exact = half_sine_spectrum(f[band], duration) * shift[band]
    dft = np.fft.rfft(x)[band] / fs
    assert np.max(np.abs(dft - exact)) < 1e-3 * np.max(np.abs(exact))
    point = np.zeros(n)
    k = np.arange(int(duration * fs) + 1)
    point[LEAD_SAMPLES + k] = np.sin(np.pi * k / fs / duration)
    aliased = np.fft.rfft(point)[band] / fs
    assert np.max(np.abs(aliased - exact)) > 5e-3 * np.max(np.abs(exact))
