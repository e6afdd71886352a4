"""Unit conversions at the edges of the package (YAML, CLI, ROS parameters, reports).

Everything inside the package is SI: rad/s for spindle speeds and angular frequencies, metres,
newtons, seconds. rpm and Hz appear only in names that cross a boundary (``speed_rpm``,
``frequency_hz``) and are converted here and nowhere else; so are magnitudes shown in decibels.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

TWO_PI = 2.0 * math.pi
RPM_PER_RAD_S = 60.0 / TWO_PI


def _scaled(value: float | npt.ArrayLike, factor: float) -> float | np.ndarray:
    if np.ndim(value) == 0:
        return float(value) * factor
    return np.asarray(value, dtype=float) * factor


def rpm_to_rad_s(speed_rpm: float | npt.ArrayLike) -> float | np.ndarray:
    """Convert a spindle speed from rev/min to rad/s."""
    return _scaled(speed_rpm, 1.0 / RPM_PER_RAD_S)


def rad_s_to_rpm(speed_rad_s: float | npt.ArrayLike) -> float | np.ndarray:
    """Convert a spindle speed from rad/s to rev/min."""
    return _scaled(speed_rad_s, RPM_PER_RAD_S)


REPORTED_RPM_RTOL = 1e-12   # a written speed may differ from the exact conversion by this much (relative)


def reported_rpm(speed_rad_s: float) -> float:
    """A speed [rad/s] as the rpm a report or ``--json`` writes: :func:`rad_s_to_rpm`, then the shortest decimal
    within :data:`REPORTED_RPM_RTOL` (relative) of it.

    The sweep's speeds are formed in rad/s (``start + k * step``, each converted from the config's rpm)
    and converting one back gives, e.g., 7779.999999999999 for the commanded 7780 rpm: a few ulps (about
    1e-16 relative) of rounding in the round trip, far inside the tolerance, which no written speed
    moves by more than (13 significant digits always meet it)."""
    rpm = float(speed_rad_s) * RPM_PER_RAD_S
    if not math.isfinite(rpm) or rpm == 0.0:
        return rpm
    for digits in range(1, 18):
        short = float(f"{rpm:.{digits}g}")
        if abs(short - rpm) <= REPORTED_RPM_RTOL * abs(rpm):
            return short
    return rpm


def rad_s_to_hz(omega_rad_s: float | npt.ArrayLike) -> float | np.ndarray:
    """Convert an angular frequency [rad/s] to a frequency [Hz] (a spindle speed as its rotation frequency)."""
    return _scaled(omega_rad_s, 1.0 / TWO_PI)


def m_to_um(length_m: float | npt.ArrayLike) -> float | np.ndarray:
    """Convert a length from m to µm (displacements shown to people, e.g. in the Rerun viewer)."""
    return _scaled(length_m, 1e6)


DB_FLOOR = 1e-30
"""Magnitudes below this are shown as ``20 log10(DB_FLOOR)`` = -600 dB: finite where ``|H|`` is exactly 0
(e.g. a velocity FRF at 0 Hz), and far below what the rig measures (Example 2: 5e-9 to 8e-3 m/N)."""


def magnitude_db(value: npt.ArrayLike) -> np.ndarray:
    """Convert a (complex) magnitude to decibels, ``20 log10 max(|value|, DB_FLOOR)`` [dB re 1 unit of value]."""
    return 20.0 * np.log10(np.maximum(np.abs(np.asarray(value)), DB_FLOOR))
