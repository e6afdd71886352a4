"""Runout analysis of one sensor's record: RRO and NRRO, orders, bearing lines (pure numpy/scipy).

Input is **angle-locked**: ``samples[r, j]`` is revolution ``r`` at the rotor angle
``theta_j = 2 pi j / N`` after the index (``N = samples_per_revolution``), as a runout tester samples
against its once-per-revolution index. :func:`resample_on_angle` and :func:`resample_on_index` make
such a record from a uniformly sampled signal and the rotor angle or the index times.

- **RRO** by synchronous averaging: ``rro_j = mean_r samples[r, j]``. Equivalently, on whole
  revolutions, the spectral lines at ``k f_spin``: the average is the projection of the record onto the
  revolution-periodic sequences, which the harmonics ``k = 0 .. N/2`` span. Without the index,
  :func:`harmonic_separation` fits those lines by least squares to a uniformly sampled series over
  whole revolutions; the two agree.
- **NRRO** = total - RRO. ``nrro_3sigma_m`` is 3 sigma with the unbiased
  ``sigma^2 = sum nrro^2 / (N (R - 1))`` (each angle's mean uses one of its ``R`` samples' degrees of
  freedom); ``nrro_peak_to_peak_m`` is the spread over revolutions at each angle, maximised over angle.
- **orders**: ``c_k = (2/N) sum_j rro_j e^{-i k theta_j}``; the RRO is ``sum_k A_k cos(k theta + psi_k)``
  with ``amplitude_m = A_k = |c_k|`` (zero-to-peak) and ``phase_deg = psi_k = angle(c_k)``, of a cosine
  of the rotor angle from the index (docs/runout.md).
- **nrro_lines**: each known line (a bearing defect frequency) by least squares at its frequency over
  the whole revolutions of the record (no window, so no window loss). The fit is on the NRRO, with each
  line's own RRO part removed the same way (Frisch-Waugh-Lovell: the same amplitudes as a joint fit of
  lines and harmonics, so a line is recovered exactly even though it leaks into the average). A line
  on a harmonic cannot be told from RRO: its amplitude is None.
- the **largest unexplained peaks** of what the lines leave of the NRRO (amplitude spectrum of the whole
  record, rectangular window).
- the **NRRO spectrum**: the amplitude spectrum ``2 |X_m| / L`` (zero-to-peak) of the NRRO over the
  record's ``L = R N`` samples (whole revolutions, rectangular window), at ``f_m = m f_spin / R``
  (``m = 0 .. L/2``): a line on this grid reads its amplitude, and the harmonics' bins ``m = k R`` are
  zero (the average took them). Half the sum of its squares is the NRRO's mean square (Parseval).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import numpy.typing as npt

from .. import units
from ..units import TWO_PI
from .peak_finding import local_maxima

FloatArray = npt.NDArray[np.float64]

MAX_ORDER = 16            # orders reported by default
N_PEAKS = 5               # unexplained NRRO peaks reported by default
ON_HARMONIC = 1e-3        # a line whose NRRO part is below this fraction of its norm sits on a harmonic
UNEXPLAINED = "unexplained"   # the name of an unexplained NRRO peak among the report's nrro_lines


@dataclass(frozen=True)
class RunoutOrder:
    """One RRO order: ``amplitude_m`` (zero-to-peak) and ``phase_deg`` of ``A cos(k theta + psi)``."""

    order: int
    amplitude_m: float
    phase_deg: float


@dataclass(frozen=True)
class NrroLine:
    """A known NRRO line: its amplitude [m] by least squares at ``frequency_hz``; None on a harmonic."""

    name: str
    frequency_hz: float
    amplitude_m: float | None


@dataclass(frozen=True)
class NrroPeak:
    """A peak of the NRRO spectrum that no known line explains."""

    frequency_hz: float
    amplitude_m: float


@dataclass(frozen=True)
class RunoutResult:
    """The runout of one sensor at one speed (module docstring). ``rro_m`` is the averaged revolution."""

    sensor: str
    speed_rpm: float
    revolutions: int
    samples_per_revolution: int
    rro_m: FloatArray
    rro_peak_to_peak_m: float
    rro_peak_to_peak_without_1x_m: float
    nrro_3sigma_m: float
    nrro_peak_to_peak_m: float
    orders: tuple[RunoutOrder, ...]
    nrro_lines: tuple[NrroLine, ...]
    nrro_peaks: tuple[NrroPeak, ...]
    nrro_spectrum_m: FloatArray = field(default_factory=lambda: np.zeros(0))   # at nrro_spectrum_frequency_hz
    nrro_spectrum_resolution_hz: float = 0.0   # f_spin / R; 0 with no spectrum (read from an older bag)
    # the NRRO itself (R, N) and the time of each sample [s]: for the viewer, not on the wire (empty when read)
    nrro_m: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    times_s: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def nrro_spectrum_frequency_hz(self) -> FloatArray:
        """The NRRO spectrum's frequencies ``m * nrro_spectrum_resolution_hz`` [Hz]."""
        return np.arange(len(self.nrro_spectrum_m)) * self.nrro_spectrum_resolution_hz

    def to_dict(self) -> dict:
        """The report's form (``report.json`` key ``runout``): ``sensor``, ``speed_rpm`` and the runout's
        names, units in the names, no waveform. ``nrro_lines`` holds the known lines, then the largest
        unexplained peaks as lines named :data:`UNEXPLAINED`. The record's revolutions and samples per
        revolution are the run's settings (``report.json`` key ``runout_settings``), not a row's."""
        return {"sensor": self.sensor, "speed_rpm": self.speed_rpm,
                "rro_peak_to_peak_m": self.rro_peak_to_peak_m,
                "rro_peak_to_peak_without_1x_m": self.rro_peak_to_peak_without_1x_m,
                "nrro_3sigma_m": self.nrro_3sigma_m, "nrro_peak_to_peak_m": self.nrro_peak_to_peak_m,
                "orders": [vars(o) for o in self.orders],
                "nrro_lines": [vars(ln) for ln in self.nrro_lines]
                + [{"name": UNEXPLAINED, **vars(p)} for p in self.nrro_peaks]}


def _angle_locked(samples: npt.ArrayLike) -> FloatArray:
    x = np.asarray(samples, dtype=float)
    if x.ndim != 2 or x.shape[0] < 2 or x.shape[1] < 4:
        raise ValueError(f"samples of shape {x.shape}: must be (revolutions >= 2, samples_per_revolution >= 4)")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples: must be finite")
    return x


def resample_on_angle(phi_rad: npt.ArrayLike, x: npt.ArrayLike, samples_per_revolution: int,
                      t_s: npt.ArrayLike | None = None) -> tuple[FloatArray, FloatArray | None]:
    """Angle-locked samples ``(R, N)`` of a signal ``x`` given the unwrapped rotor angle ``phi_rad`` of
    each sample (increasing): the whole revolutions between index crossings (``phi = 2 pi m``), at the
    angles ``2 pi (m + j / N)``, by cubic-spline interpolation in angle. With the sample times ``t_s``
    also returns the time of each angle-locked sample (else None)."""
    from scipy.interpolate import CubicSpline

    phi = np.asarray(phi_rad, dtype=float)
    if phi.ndim != 1 or len(phi) < 4 or np.any(np.diff(phi) <= 0):
        raise ValueError("phi_rad: must be a 1-D increasing rotor angle with at least 4 samples")
    first, last = int(np.ceil(phi[0] / TWO_PI - 1e-12)), int(np.floor(phi[-1] / TWO_PI + 1e-12))
    n_rev = last - first
    if n_rev < 1:
        raise ValueError("phi_rad: covers no whole revolution between two index crossings")
    n = int(samples_per_revolution)
    targets = TWO_PI * (first + np.arange(n_rev * n) / n)
    out = CubicSpline(phi, np.asarray(x, dtype=float))(targets).reshape(n_rev, n)
    times = None if t_s is None else CubicSpline(phi, np.asarray(t_s, dtype=float))(targets).reshape(n_rev, n)
    return out, times


def resample_on_index(t_s: npt.ArrayLike, x: npt.ArrayLike, index_times_s: npt.ArrayLike,
                      samples_per_revolution: int) -> tuple[FloatArray, FloatArray]:
    """Angle-locked samples ``(R, N)`` and their times from a signal sampled at ``t_s`` and the index
    pulse times: the rotor angle is taken as uniform within each revolution (between two pulses), and
    in the first and last revolution's rate for the samples just outside the first and last pulse, so
    every revolution between two pulses is kept (``R = len(index_times_s) - 1`` when the samples reach
    beyond both ends) although no sample falls on a pulse."""
    t, idx = np.asarray(t_s, dtype=float), np.asarray(index_times_s, dtype=float)
    if idx.ndim != 1 or len(idx) < 2 or np.any(np.diff(idx) <= 0):
        raise ValueError("index_times_s: must be at least two increasing index times")
    lo = max(int(np.searchsorted(t, idx[0], side="right")) - 1, 0)        # the last sample at or before it
    hi = min(int(np.searchsorted(t, idx[-1], side="left")) + 1, len(t))   # the first at or after the last
    tt = t[lo:hi]
    phi = np.interp(tt, idx, TWO_PI * np.arange(len(idx)))
    before, after = tt < idx[0], tt > idx[-1]
    phi[before] = TWO_PI * (tt[before] - idx[0]) / (idx[1] - idx[0])
    phi[after] = TWO_PI * (len(idx) - 1 + (tt[after] - idx[-1]) / (idx[-1] - idx[-2]))
    return resample_on_angle(phi, np.asarray(x, dtype=float)[lo:hi], samples_per_revolution, tt)


def synchronous_average(samples: npt.ArrayLike) -> FloatArray:
    """The RRO revolution ``(N,)``: the mean over revolutions at each angle."""
    return _angle_locked(samples).mean(axis=0)


def order_phasors(revolution: npt.ArrayLike, max_order: int) -> npt.NDArray[np.complex128]:
    """``c_k``, ``k = 1 .. max_order``, of one revolution sampled at ``theta_j = 2 pi j / N`` (``k < N / 2``)."""
    x = np.asarray(revolution, dtype=float)
    n = len(x)
    k_max = min(int(max_order), (n - 1) // 2)
    return (2.0 / n) * np.fft.rfft(x)[1:k_max + 1]


def waveform(phasors: npt.ArrayLike, samples_per_revolution: int, mean_m: float = 0.0) -> FloatArray:
    """One revolution ``mean + sum_k Re(c_k e^{i k theta_j})`` at ``N`` angles from orders ``c_1, c_2, ...``."""
    c = np.asarray(phasors, dtype=complex)
    theta = TWO_PI * np.arange(int(samples_per_revolution)) / samples_per_revolution
    k = np.arange(1, len(c) + 1)
    return mean_m + np.real(np.exp(1j * np.outer(theta, k)) @ c)


def rro_peak_to_peak(phasors: npt.ArrayLike, samples_per_revolution: int) -> tuple[float, float]:
    """``(rro_peak_to_peak_m, rro_peak_to_peak_without_1x_m)`` of the revolution of orders
    ``c_1, c_2, ...`` sampled at ``N`` angles, as an angle-locked record of ``N`` samples shows it."""
    c = np.array(phasors, dtype=complex)
    full = np.ptp(waveform(c, samples_per_revolution))
    c[:1] = 0.0
    return float(full), float(np.ptp(waveform(c, samples_per_revolution)))


def harmonic_separation(x: npt.ArrayLike, sample_rate_hz: float, spin_hz: float, samples_per_revolution: int,
                        start_angle_rad: float = 0.0,
                        max_order: int | None = None) -> tuple[FloatArray, npt.NDArray[np.complex128]]:
    """RRO without the index: least squares of the lines ``k f_spin`` over the whole revolutions of a
    uniformly sampled series ``x``. Returns the RRO revolution ``(N,)`` at ``theta_j = 2 pi j / N`` and
    the orders ``c_k`` referred to the index, given the rotor angle ``start_angle_rad`` at the first sample
    (``c_k`` of the series times ``e^{-i k phi_0}``). Orders up to ``N/2 - 1`` and below Nyquist."""
    y = np.asarray(x, dtype=float)
    per_rev = sample_rate_hz / spin_hz
    n_rev = int(np.floor(len(y) / per_rev + 1e-9))
    if n_rev < 1:
        raise ValueError(f"x: {len(y)} samples hold no whole revolution ({per_rev:g} samples each)")
    y = y[:int(round(n_rev * per_rev))]
    n = int(samples_per_revolution)
    k_max = min((n - 1) // 2, int(np.ceil(per_rev / 2.0)) - 1)
    if max_order is not None:
        k_max = min(k_max, int(max_order))
    k = np.arange(1, k_max + 1)
    arg = TWO_PI * spin_hz * np.arange(len(y))[:, None] / sample_rate_hz * k[None, :]
    design = np.hstack([np.ones((len(y), 1)), np.cos(arg), np.sin(arg)])
    coef = np.linalg.lstsq(design, y, rcond=None)[0]
    c = (coef[1:k_max + 1] - 1j * coef[k_max + 1:]) * np.exp(-1j * k * start_angle_rad)
    return waveform(c, n, float(coef[0])), c


def _tile_average(a: FloatArray, n_rev: int, n: int) -> FloatArray:
    """Each column of ``a`` (``(R N, m)``) less its synchronous average (its projection off the RRO)."""
    cube = a.reshape(n_rev, n, -1)
    return (cube - cube.mean(axis=0, keepdims=True)).reshape(n_rev * n, -1)


def fit_lines(nrro: FloatArray, times_s: FloatArray, frequencies_hz: Sequence[float]
              ) -> tuple[list[complex | None], FloatArray]:
    """Complex amplitudes of sinusoids at ``frequencies_hz`` in the NRRO ``(R, N)`` at ``times_s``
    (module docstring; None for a line on a harmonic), and the NRRO they leave ``(R N,)``."""
    n_rev, n = nrro.shape
    y = nrro.ravel()
    t = np.asarray(times_s, dtype=float).ravel()
    cols, kept = [], []
    for i, f in enumerate(frequencies_hz):
        pair = np.column_stack([np.cos(TWO_PI * f * t), np.sin(TWO_PI * f * t)])
        off = _tile_average(pair, n_rev, n)
        if np.linalg.norm(off) > ON_HARMONIC * np.linalg.norm(pair):
            cols.append(off)
            kept.append(i)
    out: list[complex | None] = [None] * len(frequencies_hz)
    if not cols:
        return out, y.copy()
    a = np.hstack(cols)
    coef = np.linalg.lstsq(a, y, rcond=None)[0]
    for j, i in enumerate(kept):
        out[i] = complex(coef[2 * j] - 1j * coef[2 * j + 1])
    return out, y - a @ coef


def amplitude_spectrum(x: npt.ArrayLike) -> FloatArray:
    """The one-sided amplitude spectrum ``2 |X_m| / L``, ``m = 0 .. L/2``, of the ``L`` samples ``x``
    (rectangular window): a sinusoid on the grid reads its zero-to-peak amplitude."""
    y = np.asarray(x, dtype=float)
    return 2.0 * np.abs(np.fft.rfft(y)) / len(y)


def unexplained_peaks(residual: FloatArray, sample_rate_hz: float, n_peaks: int) -> list[NrroPeak]:
    """The ``n_peaks`` largest local maxima of the amplitude spectrum ``2 |X| / L`` of ``residual``."""
    spectrum = amplitude_spectrum(residual)
    peaks = local_maxima(spectrum)
    peaks = peaks[np.argsort(spectrum[peaks])[::-1][:n_peaks]]
    return [NrroPeak(float(p * sample_rate_hz / len(residual)), float(spectrum[p])) for p in sorted(peaks)]


def analyze_runout(samples: npt.ArrayLike, spin_hz: float, *, sensor: str = "", speed_rpm: float | None = None,
                   lines: Sequence[tuple[str, float]] = (), times_s: npt.ArrayLike | None = None,
                   max_order: int = MAX_ORDER, n_peaks: int = N_PEAKS) -> RunoutResult:
    """RRO, NRRO, orders, known lines and unexplained peaks of an angle-locked record (module docstring).

    ``lines`` are ``(name, frequency_hz)``; ``times_s`` the time of each sample, ``(R, N)`` (default:
    a constant speed, ``t = (r N + j) / (N f_spin)``).
    """
    x = _angle_locked(samples)
    n_rev, n = x.shape
    rro = synchronous_average(x)
    nrro = x - rro
    c = order_phasors(rro, max_order)
    without_1x = rro - (waveform(c[:1], n) if len(c) else 0.0)
    times = np.arange(n_rev * n).reshape(n_rev, n) / (n * spin_hz) if times_s is None else \
        np.asarray(times_s, dtype=float)
    if times.shape != x.shape:
        raise ValueError(f"times_s of shape {times.shape}: must be the samples' shape {x.shape}")
    amps, residual = fit_lines(nrro, times, [f for _, f in lines])
    sigma = float(np.sqrt(np.sum(nrro**2) / (n * (n_rev - 1))))
    return RunoutResult(
        sensor=sensor, speed_rpm=float(units.rad_s_to_rpm(TWO_PI * spin_hz) if speed_rpm is None else speed_rpm), revolutions=n_rev,
        samples_per_revolution=n, rro_m=rro, rro_peak_to_peak_m=float(np.ptp(rro)),
        rro_peak_to_peak_without_1x_m=float(np.ptp(without_1x)), nrro_3sigma_m=3.0 * sigma,
        nrro_peak_to_peak_m=float(np.max(np.ptp(x, axis=0))),
        orders=tuple(RunoutOrder(k + 1, float(abs(ck)), float(np.degrees(np.angle(ck)))) for k, ck in enumerate(c)),
        nrro_lines=tuple(NrroLine(name, float(f), None if a is None else float(abs(a)))
                         for (name, f), a in zip(lines, amps)),
        nrro_peaks=tuple(unexplained_peaks(residual, n * spin_hz, n_peaks)),
        nrro_spectrum_m=amplitude_spectrum(nrro.ravel()), nrro_spectrum_resolution_hz=float(spin_hz / n_rev),
        nrro_m=nrro, times_s=times)
