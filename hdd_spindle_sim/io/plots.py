"""PNG figures of the results people look at: Campbell diagram, spin-up waterfall, FRF, bearing lines.

Headless (matplotlib's Agg backend); every function writes one PNG and returns its path. Axes are
labelled with units; speeds are shown in rpm and frequencies in Hz (the edge units).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import numpy.typing as npt

from ..units import rad_s_to_rpm
from .atomic import atomic_path

BearingLinesFn = Callable[[float], "Sequence[tuple[str, float]]"]
"""Maps a speed [rad/s] to ``[(name, frequency_hz), ...]`` (e.g. from ``defect_frequencies(...).lines()``)."""

_FAMILY_COLOURS = {"(0,0)": "tab:blue", "(0,1)": "tab:orange", "(0,2)": "tab:green", "(0,3)": "tab:red",
                   "rocking": "tab:purple", "lateral": "tab:brown", "axial": "tab:gray"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path) -> Path:
    """Save atomically: a reader never sees a half-written PNG."""
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    finally:
        fig.clf()
        _pyplot().close(fig)
    return Path(path)


def _bearing_overlay(ax, speeds_rad_s: npt.NDArray[np.float64], bearing_lines_fn: BearingLinesFn | None,
                     y_is_speed: bool) -> None:
    if bearing_lines_fn is None or len(speeds_rad_s) < 2:
        return
    speeds = np.linspace(float(np.min(speeds_rad_s)), float(np.max(speeds_rad_s)), 50)
    table = [bearing_lines_fn(s) for s in speeds]
    for k, (name, _) in enumerate(table[0]):
        f = np.array([row[k][1] for row in table])
        rpm = rad_s_to_rpm(speeds)
        xy = (f, rpm) if y_is_speed else (rpm, f)
        ax.plot(*xy, "--", color="k", lw=1.0, alpha=0.7)
        ax.annotate(name.replace("_", " "), xy=(xy[0][-1], xy[1][-1]), fontsize=7, alpha=0.8)


def plot_campbell(path: str | Path, campbell_result, *, bearing_lines_fn: BearingLinesFn | None = None,
                  title: str = "Campbell diagram", max_frequency_hz: float | None = None) -> Path:
    """Modal frequencies [Hz] against speed [rpm], coloured by family, with bearing defect lines dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    speed_rpm = rad_s_to_rpm(campbell_result.speed_rad_s)
    labels = np.array(campbell_result.labels)
    freq = campbell_result.frequency_hz
    for label in sorted(set(labels)):
        sel = labels == label
        family = label.split(" ")[0]
        marker = "^" if "forward" in label else ("v" if "backward" in label else "o")
        face = "none" if "balanced" in label and "unbalanced" not in label else None
        ax.scatter(speed_rpm[sel], freq[sel], s=9, marker=marker, label=label,
                   color=_FAMILY_COLOURS.get(family, "tab:olive"), facecolors=face)
    _bearing_overlay(ax, campbell_result.speed_rad_s, bearing_lines_fn, y_is_speed=False)
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    if max_frequency_hz:
        ax.set_ylim(0, max_frequency_hz)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2, loc="upper left", markerscale=1.5)
    return _save(fig, path)


def plot_waterfall(path: str | Path, speeds_rad_s: npt.ArrayLike, frequency_hz: npt.ArrayLike,
                   magnitude_db: npt.ArrayLike, *, bearing_lines: BearingLinesFn | None = None,
                   title: str = "Spin-up waterfall", max_frequency_hz: float | None = None,
                   mode_tracks: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> Path:
    """FRF magnitude [dB re 1 m/N] over frequency (x) and speed (y) as an image, bearing lines dashed.

    ``magnitude_db`` is ``(n_speeds, n_freq)``; ``mode_tracks`` maps a label to ``(speed_rad_s, freq_hz)``.
    """
    plt = _pyplot()
    speeds = np.asarray(speeds_rad_s, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    mag = np.asarray(magnitude_db, dtype=float)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    rpm = rad_s_to_rpm(speeds)
    if len(rpm) > 1:
        half = np.diff(rpm).mean() / 2
        extent = [f[0], f[-1], rpm[0] - half, rpm[-1] + half]
    else:
        extent = [f[0], f[-1], rpm[0] - 50, rpm[0] + 50]
    finite = mag[np.isfinite(mag)]
    vmax = float(np.max(finite)) if finite.size else 0.0
    im = ax.imshow(mag, aspect="auto", origin="lower", extent=extent, cmap="viridis", vmin=vmax - 60, vmax=vmax,
                   interpolation="nearest")
    fig.colorbar(im, ax=ax, label="|H| [dB re 1 m/N]")
    _bearing_overlay(ax, speeds, bearing_lines, y_is_speed=True)
    for label, (s, fr) in (mode_tracks or {}).items():
        ax.plot(fr, rad_s_to_rpm(s), ".", ms=3, alpha=0.6, label=label)
    if mode_tracks:
        ax.legend(fontsize=6, loc="upper right")
    ax.set_xlim(f[0], max_frequency_hz or f[-1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("spindle speed [rpm]")
    ax.set_title(title)
    return _save(fig, path)


def plot_frf(path: str | Path, frequency_hz: npt.ArrayLike, curves: dict[str, npt.ArrayLike], *,
             title: str = "FRF", markers_hz: Sequence[tuple[str, float]] = (),
             max_frequency_hz: float | None = None) -> Path:
    """Magnitude [dB re 1 m/N] and phase [deg] of one or more complex FRFs, with labelled vertical markers."""
    plt = _pyplot()
    f = np.asarray(frequency_hz, dtype=float)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for name, h in curves.items():
        h = np.asarray(h)
        ax_m.plot(f, 20 * np.log10(np.maximum(np.abs(h), 1e-30)), lw=1, label=name)
        ax_p.plot(f, np.degrees(np.angle(h)), lw=1)
    for name, fm in markers_hz:
        ax_m.axvline(fm, color="k", lw=0.5, alpha=0.4)
        ax_m.annotate(name, (fm, ax_m.get_ylim()[1]), fontsize=6, rotation=90, va="top", alpha=0.7)
    ax_m.set_ylabel("|H| [dB re 1 m/N]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.set_title(title)
    ax_m.grid(alpha=0.3)
    ax_p.grid(alpha=0.3)
    ax_m.legend(fontsize=7)
    if max_frequency_hz:
        ax_p.set_xlim(f[0], max_frequency_hz)
    return _save(fig, path)


def plot_bearing_lines(path: str | Path, speeds_rad_s: npt.ArrayLike, bearing_lines_fn: BearingLinesFn, *,
                       title: str = "Bearing defect frequencies") -> Path:
    """Bearing defect line frequencies [Hz] against speed [rpm]."""
    plt = _pyplot()
    speeds = np.asarray(speeds_rad_s, dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    table = [bearing_lines_fn(s) for s in speeds]
    for k, (name, _) in enumerate(table[0]):
        ax.plot(rad_s_to_rpm(speeds), [row[k][1] for row in table], label=name.replace("_", " "))
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_speed_series(path: str | Path, series: dict[str, tuple[npt.ArrayLike, npt.ArrayLike, str]], *,
                      ylabel: str, title: str, bearing_lines_fn: BearingLinesFn | None = None) -> Path:
    """Quantities against speed [rpm]: ``series`` maps a legend name to ``(speed_rad_s, y, matplotlib format)``.

    E.g. identified poles as points over model Campbell curves (``"k."`` and ``"-"``), or
    residuals before and after a calibration.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    all_speeds = []
    for name, (s, y, fmt) in series.items():
        s = np.asarray(s, dtype=float)
        all_speeds.append(s)
        ax.plot(rad_s_to_rpm(s), np.asarray(y, dtype=float), fmt, ms=3, lw=0.8, label=name)
    if all_speeds:
        _bearing_overlay(ax, np.concatenate(all_speeds), bearing_lines_fn, y_is_speed=False)
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)
