"""The instrumented impact hammer as the rig's acquisition sees it.

The hammer applies a half-sine force of contact time ``T`` to the disk; the spindle feels that
continuous force (the simulator integrates it on a sub-sample grid). A real analyzer samples the
force gauge behind an anti-aliasing filter, and so does ours: the reported force samples are those
of the half-sine ideally band-limited to the Nyquist frequency,
``x(t) = int_{-fs/2}^{fs/2} F(f) e^{i 2 pi f t} df`` with the half-sine's spectrum
``F(f) = (T / pi) (1 + e^{-i 2 pi f T}) / (1 - (2 f T)^2)``.
The sampled force then has the DFT of the continuous force below Nyquist, so the FRF the analysis
estimates is the structure's own, not one distorted by force aliasing. The band-limited pulse
rings for a few samples before and after the contact; :data:`LEAD_SAMPLES` is how far ahead of the
contact an impact must be scheduled so that no ringing falls before the trigger.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import numpy.typing as npt

LEAD_SAMPLES = 48
"""Samples of anti-aliasing pre-ringing kept before the contact starts (tail < 1e-4 of the peak)."""


def half_sine_spectrum(frequency_hz: npt.ArrayLike, duration_s: float) -> npt.NDArray[np.complex128]:
    """Fourier transform ``F(f)`` [N s per N of peak] of the unit half-sine of length ``duration_s``."""
    f = np.asarray(frequency_hz, dtype=float)
    x = 2.0 * f * duration_s
    near = np.abs(np.abs(x) - 1.0) < 1e-6
    safe = np.where(near, 0.0, x)
    value = duration_s / np.pi * (1.0 + np.exp(-1j * np.pi * safe)) / (1.0 - safe**2)
    limit = -1j * duration_s / 2.0 * np.sign(x)  # the 0/0 limit at 2 f T = +-1 (l'Hopital)
    return np.where(near, limit, value)


@lru_cache(maxsize=16)
def band_limited_kernel(duration_s: float, sample_rate_hz: float) -> npt.NDArray[np.float64]:
    """Samples of the band-limited unit half-sine at offsets ``-LEAD_SAMPLES .. +LEAD_SAMPLES + contact``
    samples from the contact start (read-only array).

    Band-limiting is the convolution with the ideal low-pass ``h(t) = sin(2 pi B t) / (pi t)``,
    ``B = fs / 2``: ``x(t) = int_0^T sin(pi tau / T) h(t - tau) d tau``, a smooth integral over the
    contact evaluated by Gauss-Legendre quadrature (the inverse transform of :func:`half_sine_spectrum`).
    """
    n_contact = int(np.ceil(duration_s * sample_rate_hz))
    offsets = np.arange(-LEAD_SAMPLES, n_contact + LEAD_SAMPLES + 1)
    nodes, weights = np.polynomial.legendre.leggauss(64)
    tau = 0.5 * duration_s * (nodes + 1.0)
    bandwidth = sample_rate_hz / 2.0
    lag = offsets[:, None] / sample_rate_hz - tau[None, :]
    lowpass = 2.0 * bandwidth * np.sinc(2.0 * bandwidth * lag)      # sin(2 pi B t)/(pi t)
    values = lowpass @ (0.5 * duration_s * weights * np.sin(np.pi * tau / duration_s))
    values.setflags(write=False)
    return values
