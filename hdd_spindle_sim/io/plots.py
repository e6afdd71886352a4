"""PNG figures of the results people look at: Campbell diagram, spin-up waterfall, FRF, bearing lines.

Headless (matplotlib's Agg backend); every function writes one PNG and returns its path. Axes are
labelled with units; speeds are shown in rpm and frequencies in Hz (the edge units).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import numpy.typing as npt

from ..units import magnitude_db, rad_s_to_rpm
from .atomic import atomic_path
from .mode_colours import family_hex

BearingLinesFn = Callable[[float], "Sequence[tuple[str, float]]"]
"""Maps a speed [rad/s] to ``[(name, frequency_hz), ...]`` (e.g. from ``defect_frequencies(...).lines()``)."""

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path) -> Path:
    """Save atomically: a reader never sees a half-written PNG. Then close the figure (no ``clf``
    first: clearing each axes before the figure is dropped cost about 0.02 s an axes)."""
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    finally:
        _pyplot().close(fig)
    return Path(path)


def spread_positions(x: npt.ArrayLike, min_gap: float, low: float, high: float) -> np.ndarray:
    """Move sorted-by-value positions apart to at least ``min_gap``, inside ``[low, high]``, as little as
    possible (in the order of ``x``): label positions that do not overlap."""
    x = np.asarray(x, dtype=float)
    order = np.argsort(x, kind="stable")
    y = np.clip(x[order], low, high)
    for i in range(1, len(y)):
        y[i] = max(y[i], y[i - 1] + min_gap)
    if len(y) and y[-1] > high:
        y[-1] = high
        for i in range(len(y) - 2, -1, -1):
            y[i] = min(y[i], y[i + 1] - min_gap)
    out = np.empty_like(y)
    out[order] = y
    return out


def _line_labels(ax, ends: Sequence[tuple[str, float]], *, along_x: bool, fontsize: float = 7.0) -> None:
    """Label line ends outside the axes (above for ``along_x``, else right), spread so none overlap,
    each joined to its line by a thin leader."""
    if not ends:
        return
    fig = ax.figure
    lo, hi = ax.get_xlim() if along_x else ax.get_ylim()
    size_in = ax.get_position().width * fig.get_figwidth() if along_x else \
        ax.get_position().height * fig.get_figheight()
    gap = (hi - lo) * (1.25 * fontsize / 72.0) / max(size_in, 1e-6)
    inside = [(name, v) for name, v in ends if lo <= v <= hi]
    pos = spread_positions([v for _, v in inside], gap, lo + gap / 2, hi - gap / 2)
    from matplotlib.lines import Line2D

    # text plus a plain leader line (an artist: the data limits stay as they are): an annotate() arrow
    # clips its path against the text box (bezier splitting), a third of the waterfall's drawing time
    along = ax.get_xaxis_transform() if along_x else ax.get_yaxis_transform()
    for (name, v), p in zip(inside, pos):
        if along_x:
            ax.text(p, 1.06, name, transform=along, rotation=90, ha="center", va="bottom", fontsize=fontsize)
            leader = Line2D([v, p], [1.0, 1.06])
        else:
            ax.text(1.03, p, name, transform=along, ha="left", va="center", fontsize=fontsize)
            leader = Line2D([1.0, 1.03], [v, p])
        leader.set(transform=along, color="0.3", lw=0.5, clip_on=False)
        ax.add_artist(leader)


def _bearing_overlay(ax, speeds_rad_s: npt.NDArray[np.float64], bearing_lines_fn: BearingLinesFn | None,
                     y_is_speed: bool, orders: Sequence[int] = (), colour: str = "k") -> list[tuple[str, float]]:
    """Draw the bearing lines (dashed) and the ``orders`` (1x, 2x ... running speed, dotted); return
    ``(label, frequency at the top speed)`` of each for :func:`_line_labels`."""
    if len(speeds_rad_s) < 2:
        return []
    speeds = np.linspace(float(np.min(speeds_rad_s)), float(np.max(speeds_rad_s)), 50)
    rpm = rad_s_to_rpm(speeds)
    curves = []
    if bearing_lines_fn is not None:
        table = [bearing_lines_fn(s) for s in speeds]
        curves += [(name.replace("_", " "), np.array([row[k][1] for row in table]), "--")
                   for k, (name, _) in enumerate(table[0])]
    curves += [(f"{k}x", k * rpm / 60.0, ":") for k in orders]
    ends = []
    for name, f, style in curves:
        xy = (f, rpm) if y_is_speed else (rpm, f)
        ax.plot(*xy, style, color=colour, lw=1.0, alpha=0.8)
        ends.append((name, float(f[-1])))
    return ends


def plot_campbell(path: str | Path, campbell_result, *, bearing_lines_fn: BearingLinesFn | None = None,
                  title: str = "Campbell diagram", max_frequency_hz: float | None = None,
                  orders: Sequence[int] = (), unsafe_ranges_rpm: Sequence[tuple[float, float]] = (),
                  crossings: Sequence[tuple[float, float]] = (), min_log_decrement: float | None = None) -> Path:
    """Modal frequencies [Hz] against speed [rpm], coloured by family, with bearing defect lines dashed,
    ``orders`` (1x, 2x running speed) dotted, all labelled at the right without overlap; ``crossings``
    ``(speed_rpm, frequency_hz)`` marked and ``unsafe_ranges_rpm`` hatched. A lower panel shows each
    mode's logarithmic decrement (negative: unstable), the onset of instability of
    ``campbell_result.stability`` and the margin ``min_log_decrement``."""
    plt = _pyplot()
    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(8, 7.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.2]})
    speed_rpm = rad_s_to_rpm(campbell_result.speed_rad_s)
    labels = np.array(campbell_result.labels)
    freq = campbell_result.frequency_hz
    for label in sorted(set(labels)):
        sel = labels == label
        if max_frequency_hz:
            sel &= freq <= max_frequency_hz
        marker = "^" if "forward" in label else ("v" if "backward" in label else "o")
        face = "none" if "balanced" in label and "unbalanced" not in label else None
        colour = family_hex(label)
        ax.scatter(speed_rpm[sel], freq[sel], s=9, marker=marker, label=label, color=colour, facecolors=face)
        ax_d.scatter(speed_rpm[sel], campbell_result.log_decrement[sel], s=6, marker=marker, color=colour,
                     facecolors=face)
    ends = _bearing_overlay(ax, campbell_result.speed_rad_s, bearing_lines_fn, y_is_speed=False, orders=orders)
    for a, b in unsafe_ranges_rpm:
        for axis in (ax, ax_d):
            axis.axvspan(a, b, facecolor="none", edgecolor="r", hatch="//", lw=0.0, alpha=0.4,
                         label="unsafe speeds" if a == unsafe_ranges_rpm[0][0] and axis is ax else None)
    if crossings:
        ax.plot([c[0] for c in crossings], [c[1] for c in crossings], "x", color="r", ms=7, mew=1.5,
                label="crossing: bearing line x excitable mode")
    _stability_marks(ax, ax_d, campbell_result, min_log_decrement)
    ax_d.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax_d.set_ylabel("log decrement [-]")
    shown = campbell_result.log_decrement[np.isfinite(campbell_result.log_decrement)]
    if shown.size and shown.max() > LOG_DECREMENT_TOP:   # overdamped modes would squash the stability margin
        ax_d.set_ylim(min(float(shown.min()), 0.0) - 0.1 * LOG_DECREMENT_TOP, LOG_DECREMENT_TOP)
        ax_d.set_ylabel(f"log decrement [-] (to {LOG_DECREMENT_TOP:g})")
    if max_frequency_hz:
        ax.set_ylim(0, max_frequency_hz)
    _line_labels(ax, ends, along_x=False)
    ax.set_title(title)
    for axis in (ax, ax_d):
        axis.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2, loc="upper left", markerscale=1.5)
    return _save(fig, path)


LOG_DECREMENT_TOP = 5.0   # the Campbell plot's log-decrement panel is cut here when a mode is damped more


def _stability_marks(ax, ax_d, campbell_result, min_log_decrement: float | None) -> None:
    """The zero and margin lines of the log-decrement panel, and the onset of instability (a vertical line
    in both panels, the whirl frequency marked)."""
    ax_d.axhline(0.0, color="k", lw=0.8)
    if min_log_decrement:
        ax_d.axhline(min_log_decrement, color="r", lw=0.8, ls="--", label=f"margin {min_log_decrement:g}")
    onset = getattr(campbell_result, "stability", None)
    if onset is not None:
        rpm = float(rad_s_to_rpm(onset.speed_rad_s))
        ax.axvline(rpm, color="r", lw=1.0)
        ax_d.axvline(rpm, color="r", lw=1.0, label=f"onset {rpm:.0f} rpm")
        ax.plot([rpm], [onset.whirl_frequency_hz], "*", color="r", ms=11,
                label=f"onset {rpm:.0f} rpm: {onset.mode_label}")
    if min_log_decrement or onset is not None:
        ax_d.legend(fontsize=6, loc="lower left")


def plot_fluid_bearing_coefficients(path: str | Path, speeds_rad_s: npt.ArrayLike,
                                    tables: Sequence[dict[str, dict[str, float]]], *,
                                    title: str = "Fluid-dynamic bearing coefficients") -> Path:
    """The journals' stiffness [N/m] and damping [N s/m] coefficients against speed [rpm], lower and upper
    journal side by side; ``tables[i]`` is ``JournalCoefficients.as_tables()`` at ``speeds_rad_s[i]``."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    rpm = rad_s_to_rpm(np.asarray(speeds_rad_s, dtype=float))
    for col, journal in enumerate(("lower", "upper")):
        for row, kind in enumerate(("k", "c")):
            ax = axes[row, col]
            for key in tables[0][journal]:
                if key.startswith(kind):
                    ax.plot(rpm, [t[journal][key] for t in tables], label=key.split("_")[0])
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_ylabel("stiffness [N/m]" if kind == "k" else "damping [N s/m]")
            ax.set_title(f"{journal} journal", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("spindle speed [rpm]")
    fig.suptitle(title)
    return _save(fig, path)


def plot_waterfall(path: str | Path, speeds_rad_s: npt.ArrayLike, frequency_hz: npt.ArrayLike,
                   magnitude_db: npt.ArrayLike, *, bearing_lines: BearingLinesFn | None = None,
                   title: str = "Spin-up waterfall", max_frequency_hz: float | None = None,
                   mode_tracks: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
                   coherence: npt.ArrayLike | None = None, orders: Sequence[int] = (1, 2),
                   unsafe_ranges_rpm: Sequence[tuple[float, float]] = (),
                   crossings: Sequence[tuple[float, float]] = ()) -> Path:
    """FRF magnitude [dB re 1 m/N] over frequency (x) and speed [rpm] (y) as an image.

    Bearing lines dashed and running-speed orders (``orders``: 1x, 2x) dotted, labelled above the
    plot without overlap; ``crossings`` ``(speed_rpm, frequency_hz)`` marked with crosses; the
    ``unsafe_ranges_rpm`` hatched (and named in the legend). With ``coherence``
    ``(n_speeds, n_freq)`` a second panel shows it on the same axes.
    ``magnitude_db`` is ``(n_speeds, n_freq)``; ``mode_tracks`` maps a label to ``(speed_rad_s, freq_hz)``.
    """
    plt = _pyplot()
    speeds = np.asarray(speeds_rad_s, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    mag = np.asarray(magnitude_db, dtype=float)
    panels = 2 if coherence is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(8 * panels, 6.5), squeeze=False)
    rpm = rad_s_to_rpm(speeds)
    if len(rpm) > 1:
        half = np.diff(rpm).mean() / 2
        extent = [f[0], f[-1], rpm[0] - half, rpm[-1] + half]
    else:
        extent = [f[0], f[-1], rpm[0] - 50, rpm[0] + 50]
    finite = mag[np.isfinite(mag)]
    vmax = float(np.max(finite)) if finite.size else 0.0
    images = [(mag, "viridis", vmax - 60, vmax, "|H| [dB re 1 m/N]", title, "w")]
    if coherence is not None:
        images.append((np.asarray(coherence, dtype=float), "magma", 0.0, 1.0, "coherence [-]",
                       "coherence (low: response not caused by the hammer)", "tab:blue"))
    # only the shown frequencies go into the image (resampling the rest is most of its drawing time)
    shown = slice(0, len(f) if not max_frequency_hz else min(len(f), int(np.searchsorted(f, max_frequency_hz)) + 2))
    if len(f) > 1:
        extent[1] = f[shown][-1]
    for ax, (data, cmap, lo, hi, label, name, colour) in zip(axes[0], images):
        im = ax.imshow(data[:, shown], aspect="auto", origin="lower", extent=extent, cmap=cmap, vmin=lo, vmax=hi,
                       interpolation="nearest")
        fig.colorbar(im, ax=ax, label=label, pad=0.02)
        ends = _bearing_overlay(ax, speeds, bearing_lines, y_is_speed=True, orders=orders, colour=colour)
        for a, b in unsafe_ranges_rpm:
            ax.axhspan(max(a, extent[2]), min(b, extent[3]), facecolor="none", edgecolor="r", hatch="//",
                       lw=0.0, alpha=0.5, label="unsafe speeds (bearing line near an excitable mode)")
        if crossings:
            ax.plot([c[1] for c in crossings], [c[0] for c in crossings], "x", color="r", ms=7, mew=1.5,
                    label="crossing: bearing line x excitable mode")
        for track, (s, fr) in (mode_tracks or {}).items():
            ax.plot(fr, rad_s_to_rpm(s), ".", ms=3, alpha=0.6, label=track)
        ax.set_xlim(f[0], max_frequency_hz or f[-1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("spindle speed [rpm]")
        _line_labels(ax, ends, along_x=True)
        longest = max((len(n) for n, _ in ends), default=0)
        ax.set_title(name, pad=30 + 4.4 * longest if ends else 6)   # above the rotated line labels (7 pt)
        handles, labels = ax.get_legend_handles_labels()
        if handles:
            unique = dict(zip(labels, handles))
            ax.legend(unique.values(), unique.keys(), fontsize=6, loc="lower right", framealpha=0.8)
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
        ax_m.plot(f, magnitude_db(h), lw=1, label=name)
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


def _label_speed_axes(ax, ylabel: str, title: str) -> None:
    """Label a plot against speed: x in rpm, ``ylabel``, ``title``, a light grid and the legend."""
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def plot_bearing_lines(path: str | Path, speeds_rad_s: npt.ArrayLike, bearing_lines_fn: BearingLinesFn, *,
                       title: str = "Bearing defect frequencies") -> Path:
    """Bearing defect line frequencies [Hz] against speed [rpm]."""
    plt = _pyplot()
    speeds = np.asarray(speeds_rad_s, dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    table = [bearing_lines_fn(s) for s in speeds]
    for k, (name, _) in enumerate(table[0]):
        ax.plot(rad_s_to_rpm(speeds), [row[k][1] for row in table], label=name.replace("_", " "))
    _label_speed_axes(ax, "frequency [Hz]", title)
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
        _line_labels(ax, _bearing_overlay(ax, np.concatenate(all_speeds), bearing_lines_fn, y_is_speed=False),
                     along_x=False)
    _label_speed_axes(ax, ylabel, title)
    return _save(fig, path)


def plot_step_modes(path: str | Path, step_modes: Sequence, *, title: str = "Identified modes") -> Path:
    """Identified against model damped frequency and damping ratio, in per cent, over speed [rpm], per mode.

    ``step_modes`` are :class:`~hdd_spindle_sim.analysis.step_modes.StepModes`; points of modes near a
    bearing-line crossing are hollow.
    """
    plt = _pyplot()
    fig, (ax_f, ax_z) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    by_label: dict[str, list] = {}
    for sm in step_modes:
        rpm = float(rad_s_to_rpm(sm.speed_rad_s))
        for k, label in enumerate(sm.labels):
            by_label.setdefault(label, []).append((rpm, 100 * sm.frequency_error[k], 100 * sm.damping_error[k],
                                                   bool(sm.crossing_lines[k])))
    cmap = plt.get_cmap("tab20")
    for i, (label, pts) in enumerate(sorted(by_label.items())):
        a = np.array(pts, dtype=float)
        colour = cmap(i % 20)
        for near, face in ((0.0, colour), (1.0, "none")):
            sel = a[:, 3] == near
            if np.any(sel):
                kw = {"label": label} if near == 0.0 or not np.any(a[:, 3] == 0.0) else {}
                ax_f.scatter(a[sel, 0], a[sel, 1], s=12, facecolors=face, edgecolors=colour, **kw)
                ax_z.scatter(a[sel, 0], a[sel, 2], s=12, facecolors=face, edgecolors=colour)
    for ax, lim, name in ((ax_f, 0.05, "frequency error [%]"), (ax_z, 5.0, "damping ratio error [%]")):
        ax.axhspan(-lim, lim, color="g", alpha=0.12, lw=0)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    ax_f.set_ylim(-0.25, 0.25)
    ax_z.set_ylim(-25, 25)
    ax_z.set_xlabel("spindle speed [rpm]")
    ax_f.set_title(title + " (hollow: a bearing line near the mode; green: +/-0.05 % and +/-5 %)")
    ax_f.legend(fontsize=6, ncol=3, loc="upper left")
    return _save(fig, path)
