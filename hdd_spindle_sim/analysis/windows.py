"""Time windows for impact (hammer) testing and the damping correction they require.

Two windows are used in impact testing ([1]_, [2]_; windowing for impact excitation):

* the **force window**: 1 over the hammer pulse, 0 elsewhere, with optional half-cosine tapers;
  it removes the force channel's noise after the pulse and leaves the pulse itself untouched;
* the **exponential window** ``w(t) = exp(-(t - t0)/tau)`` for ``t >= t0`` (1 before ``t0``),
  applied **identically to force and response**, so that a lightly damped response decays inside
  the record (no leakage).

Amplitude: no correction
------------------------
For a linear system ``y(t) = int h(s) x(t - s) ds``, multiplying both signals by the same
exponential gives, exactly, ``y(t) w(t) = int [h(s) e^{-s/tau}] [x(t - s) w(t - s)] ds``.
The ratio of the windowed spectra is therefore the FRF of the windowed impulse response
``h(t) e^{-t/tau}``, i.e. the Laplace transform of ``h`` evaluated off the imaginary axis::

    H_w(i w) = Y_w / X_w = H(s = i w + 1/tau).

Every pole ``lambda_r`` moves to ``lambda_r - 1/tau`` and every residue is unchanged: the window
adds damping and nothing else. Because ``H_w`` is a *ratio* of two spectra windowed alike, **no
amplitude ("coherent gain") factor** may be applied to it: such factors (``N / sum(w)``) correct the
amplitude of a single windowed sinusoid's spectrum and cancel between numerator and denominator.
A force window that is 1 over the whole pulse changes ``X`` by nothing either (only the noise after
the pulse), so it needs no factor as well. (pyFRF 1.5.0 multiplies ``H`` by the ratio of its two
per-channel factors, ``N / sum(w_exp)`` for ``window=("force:...", "exponential:...")``; see
``tests/analysis/test_frf_estimate.py``.)

Damping correction
------------------
With ``lambda = -zeta w_n + i w_d``, the window shifts ``sigma = zeta w_n`` by ``1/tau`` and keeps
``w_d``. To first order in ``zeta`` ([1]_, [2]_, exponential-window damping correction)::

    zeta_true = zeta_measured - 1 / (tau * w_n).

:func:`exponential_window_pole_correction` undoes the shift exactly.

References
----------
.. [1] D. J. Ewins, *Modal Testing: Theory, Practice and Application*, 2nd ed., Research Studies
   Press, 2000 (chapter on mobility measurement: transient excitation and windows).
.. [2] P. Avitabile, *Modal Testing: A Practitioner's Guide*, Wiley, 2018 (impact testing
   chapter: force and exponential windows).

(Section and equation numbers are deliberately not quoted: they were not checked against the
books. The statements above are derived in these notes and pinned by the tests.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.errors import ConfigError

__all__ = [
    "ImpactWindow",
    "force_window",
    "exponential_window",
    "exponential_tau_for_end_value",
    "impact_windows",
    "exponential_window_added_damping",
    "exponential_window_damping_correction",
    "exponential_window_pole_correction",
]


def _check_positive(value: float, name: str) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ConfigError(f"{name}={value!r}: must be a finite number > 0")
    return value


def _check_count(value: int, name: str, minimum: int = 0) -> int:
    if int(value) != value or value < minimum:
        raise ConfigError(f"{name}={value!r}: must be an integer >= {minimum}")
    return int(value)


@dataclass(frozen=True)
class ImpactWindow:
    """Windows for an impact record: a force window and an exponential window.

    Attributes
    ----------
    exponential_tau_s : float or None
        Time constant of the exponential window [s], applied to force *and* response. ``None``:
        no exponential window.
    force_flat_s : float or None
        Length of the force window's flat part [s], counted from ``start_s``. ``None``: no force
        window. Must cover the whole hammer pulse.
    force_taper_s : float
        Length of each half-cosine taper of the force window [s], outside the flat part.
    start_s : float
        Time from the first sample of the record at which both windows start [s] (``t0``);
        normally a little before the pulse (the pre-trigger time minus a margin).
    """

    exponential_tau_s: float | None = None
    force_flat_s: float | None = None
    force_taper_s: float = 0.0
    start_s: float = 0.0

    def __post_init__(self) -> None:
        if self.exponential_tau_s is not None:
            _check_positive(self.exponential_tau_s, "window.exponential_tau_s")
        if self.force_flat_s is not None:
            _check_positive(self.force_flat_s, "window.force_flat_s")
        if not np.isfinite(self.force_taper_s) or self.force_taper_s < 0.0:
            raise ConfigError(f"window.force_taper_s={self.force_taper_s!r}: must be >= 0")
        if not np.isfinite(self.start_s) or self.start_s < 0.0:
            raise ConfigError(f"window.start_s={self.start_s!r}: must be >= 0")


def force_window(
    n_samples: int, start_index: int, n_flat: int, *, n_taper: int = 0
) -> npt.NDArray[np.float64]:
    """Return a force window: 1 on ``[start_index, start_index + n_flat)``, 0 elsewhere.

    Parameters
    ----------
    n_samples : int
        Window length [samples].
    start_index : int
        First sample of the flat part.
    n_flat : int
        Length of the flat part [samples], >= 1.
    n_taper : int, optional
        Length of the half-cosine taper on each side of the flat part [samples]; the taper lies
        outside the flat part and is cut at the record ends.

    Returns
    -------
    w : (n_samples,) ndarray [-]

    Notes
    -----
    The taper is ``0.5 (1 + cos(pi k / (n_taper + 1)))`` for ``k = 1..n_taper`` samples away
    from the flat part, so it never reaches exactly 0 or 1 inside the taper.
    """
    n_samples = _check_count(n_samples, "n_samples", 1)
    start_index = _check_count(start_index, "start_index", 0)
    n_flat = _check_count(n_flat, "n_flat", 1)
    n_taper = _check_count(n_taper, "n_taper", 0)
    if start_index >= n_samples:
        raise ConfigError(f"start_index={start_index}: must be < n_samples={n_samples}")
    w = np.zeros(n_samples)
    stop = min(start_index + n_flat, n_samples)
    w[start_index:stop] = 1.0
    if n_taper:
        k = np.arange(1, n_taper + 1)
        taper = 0.5 * (1.0 + np.cos(np.pi * k / (n_taper + 1)))
        after = stop - 1 + k
        keep = after < n_samples
        w[after[keep]] = taper[keep]
        before = start_index - k
        keep = before >= 0
        w[before[keep]] = taper[keep]
    return w


def exponential_window(
    n_samples: int, sample_rate_hz: float, tau_s: float, *, start_index: int = 0
) -> npt.NDArray[np.float64]:
    """Return the exponential window ``exp(-(t - t0)/tau)`` for ``t >= t0``, 1 before ``t0``.

    Parameters
    ----------
    n_samples : int
        Window length [samples].
    sample_rate_hz : float
        Sample rate [Hz]; sample ``n`` is at ``t = n / sample_rate_hz``.
    tau_s : float
        Time constant [s].
    start_index : int, optional
        Sample of ``t0``.

    Returns
    -------
    w : (n_samples,) ndarray [-]

    Notes
    -----
    Apply the same window to force and response; then ``Y_w / X_w = H(i w + 1/tau)`` exactly (see
    the module notes) as long as both signals are zero before ``t0``.
    """
    n_samples = _check_count(n_samples, "n_samples", 1)
    fs = _check_positive(sample_rate_hz, "sample_rate_hz")
    tau_s = _check_positive(tau_s, "tau_s")
    start_index = _check_count(start_index, "start_index", 0)
    t_s = (np.arange(n_samples) - start_index) / fs
    return np.exp(-np.clip(t_s, 0.0, None) / tau_s)


def exponential_tau_for_end_value(
    n_samples: int, sample_rate_hz: float, end_value: float, *, start_index: int = 0
) -> float:
    """Return the time constant [s] at which the exponential window ends at ``end_value``.

    ``end_value`` is the window's value at the last sample, ``0 < end_value < 1`` (pyFRF's
    ``"exponential:0.01"`` means ``end_value=0.01`` with ``start_index=0``).
    """
    n_samples = _check_count(n_samples, "n_samples", 2)
    fs = _check_positive(sample_rate_hz, "sample_rate_hz")
    if not 0.0 < end_value < 1.0:
        raise ConfigError(f"end_value={end_value!r}: must be in (0, 1)")
    start_index = _check_count(start_index, "start_index", 0)
    if start_index >= n_samples - 1:
        raise ConfigError(f"start_index={start_index}: must be < n_samples - 1={n_samples - 1}")
    return (n_samples - 1 - start_index) / fs / -np.log(end_value)


def impact_windows(
    n_samples: int, sample_rate_hz: float, window: ImpactWindow | None
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Return the force-channel and response-channel windows of an :class:`ImpactWindow`.

    Returns
    -------
    w_force, w_response : (n_samples,) ndarray [-]
        ``w_force = force window * exponential``, ``w_response = exponential``; all ones for
        ``window=None``.
    """
    n_samples = _check_count(n_samples, "n_samples", 1)
    fs = _check_positive(sample_rate_hz, "sample_rate_hz")
    ones = np.ones(n_samples)
    if window is None:
        return ones, ones
    start_index = int(round(window.start_s * fs))
    if start_index >= n_samples:
        raise ConfigError(
            f"window.start_s={window.start_s!r}: must be < record length {n_samples / fs!r} s"
        )
    w_exp = ones
    if window.exponential_tau_s is not None:
        w_exp = exponential_window(n_samples, fs, window.exponential_tau_s, start_index=start_index)
    w_force = w_exp
    if window.force_flat_s is not None:
        n_flat = max(1, int(round(window.force_flat_s * fs)))
        n_taper = int(round(window.force_taper_s * fs))
        w_force = w_exp * force_window(n_samples, start_index, n_flat, n_taper=n_taper)
    return w_force, w_exp


def exponential_window_added_damping(
    tau_s: float | npt.ArrayLike, omega_n_rad_s: float | npt.ArrayLike
) -> float | np.ndarray:
    """Return the damping ratio an exponential window adds to a mode, ``1 / (tau * w_n)`` [-].

    First order in the damping ratio (module notes); exact for ``sigma = zeta w_n``:
    the window adds ``1/tau`` to ``sigma``.
    """
    tau = np.asarray(tau_s, dtype=float)
    omega = np.asarray(omega_n_rad_s, dtype=float)
    if np.any(~np.isfinite(tau)) or np.any(tau <= 0):
        raise ConfigError(f"tau_s={tau_s!r}: must be > 0")
    if np.any(~np.isfinite(omega)) or np.any(omega <= 0):
        raise ConfigError(f"omega_n_rad_s={omega_n_rad_s!r}: must be > 0")
    out = 1.0 / (tau * omega)
    return float(out) if out.ndim == 0 else out


def exponential_window_damping_correction(
    zeta_measured: float | npt.ArrayLike,
    omega_n_rad_s: float | npt.ArrayLike,
    tau_s: float | npt.ArrayLike,
) -> float | np.ndarray:
    """Remove an exponential window's damping: ``zeta_true = zeta_measured - 1/(tau w_n)``.

    Parameters
    ----------
    zeta_measured : float or array_like
        Damping ratio identified from the windowed FRF [-].
    omega_n_rad_s : float or array_like
        Natural frequency identified from the windowed FRF [rad/s].
    tau_s : float or array_like
        Exponential window time constant [s] (the same on force and response).

    Returns
    -------
    zeta_true : float or ndarray [-]

    Raises
    ------
    ConfigError
        If the window's damping exceeds the measured damping (the result would be negative).

    Notes
    -----
    First order in ``zeta`` (module notes); the neglected term is ``O(zeta**2)`` relative, from
    the natural frequency changing with ``sigma`` at fixed ``w_d``. Use
    :func:`exponential_window_pole_correction` for the exact correction.
    """
    zeta = np.asarray(zeta_measured, dtype=float)
    added = np.asarray(exponential_window_added_damping(tau_s, omega_n_rad_s))
    out = zeta - added
    if np.any(out < 0):
        raise ConfigError(
            f"zeta_measured={zeta_measured!r}: must be >= the window's added damping "
            f"1/(tau_s*omega_n_rad_s)={added.tolist()!r}"
        )
    return float(out) if out.ndim == 0 else out


def exponential_window_pole_correction(
    pole_rad_s: complex | npt.ArrayLike, tau_s: float
) -> complex | np.ndarray:
    """Undo an exponential window's pole shift exactly: ``lambda_true = lambda_measured + 1/tau``.

    Parameters
    ----------
    pole_rad_s : complex or array_like
        Poles ``-zeta w_n +/- i w_d`` identified from the windowed FRF [rad/s].
    tau_s : float
        Exponential window time constant [s].

    Returns
    -------
    pole_true : complex or ndarray [rad/s]
        Then ``w_n = abs(pole_true)``, ``zeta = -pole_true.real / abs(pole_true)``.
    """
    tau = _check_positive(tau_s, "tau_s")
    pole = np.asarray(pole_rad_s, dtype=complex) + 1.0 / tau
    if np.any(pole.real > 0):
        raise ConfigError(
            f"pole_rad_s={pole_rad_s!r}: real part must be <= -1/tau_s={-1.0 / tau!r}"
        )
    return complex(pole) if pole.ndim == 0 else pole
