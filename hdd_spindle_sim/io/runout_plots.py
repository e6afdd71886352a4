"""PNG figures of a runout sweep, from the report's ``runout`` rows (``report.json``; docs/runout.md).

- ``runout_nrro_spectrum.png``: each sensor's NRRO amplitude spectrum at one step, the configured
  bearing lines labelled at their least-squares amplitudes and the largest unexplained peaks marked [nm];
- ``runout_vs_speed.png``: 3-sigma NRRO and RRO peak-to-peak (with and without 1x) against rpm;
- ``runout_1x_bode.png``: the 1x RRO amplitude and phase against rpm;
- ``runout_polar.png``: each sensor's averaged revolution (the RRO) as a polar plot at one step,
  about a mean radius (the RRO's phase reference: the index at 0 deg, in the direction of rotation).

Headless (:mod:`.plots`' Agg backend and atomic save); amplitudes zero-to-peak, in nm.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..analysis.runout import UNEXPLAINED
from .plots import _pyplot, _save

SENSOR_ORDER = ("ldv_axial", "probe_x", "probe_y")
NM = 1e9
HARMONIC_BIN = 1e-10   # a spectrum bin below this fraction of its largest is an order's (0 to rounding)


def _by_sensor(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        out.setdefault(row["sensor"], []).append(row)
    return {s: sorted(out[s], key=lambda r: r["speed_rpm"]) for s in SENSOR_ORDER if s in out}


def _known_and_unexplained(row: dict[str, Any]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """A row's configured lines with an amplitude (not on a harmonic) and its unexplained peaks."""
    lines = row["nrro_lines"]
    return ([ln for ln in lines if ln["name"] != UNEXPLAINED and ln["amplitude_m"] is not None],
            [ln for ln in lines if ln["name"] == UNEXPLAINED])


def plot_nrro_spectrum(path: str | Path, rows: Sequence[dict[str, Any]],
                       spectra: dict[str, tuple[np.ndarray, np.ndarray]], *, title: str) -> Path:
    """Each sensor's NRRO amplitude spectrum ``spectra[sensor] = (frequency_hz, amplitude_m)`` at one step
    (``rows``: that step's rows), the configured bearing lines marked and labelled at their least-squares
    amplitudes, the largest unexplained peaks marked (module docstring)."""
    plt = _pyplot()
    sensors = {r["sensor"]: r for r in rows if r["sensor"] in spectra}
    fig, axes = plt.subplots(len(sensors), 1, figsize=(8, 2.8 * len(sensors)), squeeze=False)
    for ax, (sensor, row) in zip(axes[:, 0], sensors.items()):
        f, a = (np.asarray(v, dtype=float) for v in spectra[sensor])
        shown = a > HARMONIC_BIN * (a.max() if a.size else 0.0)   # not the orders' bins (the RRO took them)
        ax.semilogy(f[shown], NM * a[shown], "0.4", lw=0.6, label="NRRO spectrum")
        known, peaks = _known_and_unexplained(row)
        if known:   # none without waviness
            ax.plot([ln["frequency_hz"] for ln in known], [NM * ln["amplitude_m"] for ln in known], "C0o",
                    mfc="none", label="bearing lines (least squares)")
        for ln in known:
            ax.annotate(ln["name"], (ln["frequency_hz"], NM * ln["amplitude_m"]), textcoords="offset points",
                        xytext=(3, 3), fontsize=7, color="C0")
        if peaks:
            ax.plot([p["frequency_hz"] for p in peaks], [NM * p["amplitude_m"] for p in peaks], "C3x",
                    label="largest unexplained peaks (of what the lines leave)")
        ax.set_ylabel(f"{sensor} [nm]")
        ax.set_title(f"{sensor} at {row['speed_rpm']:.0f} rpm: NRRO 3 sigma {NM * row['nrro_3sigma_m']:.3g} nm",
                     fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("frequency [Hz]")
    fig.suptitle(title)
    return _save(fig, path)


def _two_panels_against_rpm(path: str | Path, rows: Sequence[dict[str, Any]], curves, labels: tuple[str, str], *,
                            title: str) -> Path:
    """Two panels against rpm sharing the frame: ``curves`` are ``(panel, value(row), style, label suffix)``,
    drawn for each sensor in its colour; ``labels`` the panels' y labels."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, (sensor, series) in enumerate(_by_sensor(rows).items()):
        rpm = [r["speed_rpm"] for r in series]
        for panel, value, style, suffix in curves:
            axes[panel].plot(rpm, [value(r) for r in series], f"C{k}{style}", label=sensor + suffix)
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[1].set_xlabel("speed [rpm]")
    fig.suptitle(title)
    return _save(fig, path)


def plot_runout_vs_speed(path: str | Path, rows: Sequence[dict[str, Any]], *, title: str) -> Path:
    """3-sigma NRRO and RRO p-p (with and without 1x) of each sensor against rpm."""
    return _two_panels_against_rpm(path, rows, [
        (0, lambda r: NM * r["rro_peak_to_peak_m"], "-", ""),
        (0, lambda r: NM * r["rro_peak_to_peak_without_1x_m"], "--", " without 1x"),
        (1, lambda r: NM * r["nrro_3sigma_m"], "-", "")], ("RRO p-p [nm]", "NRRO 3 sigma [nm]"), title=title)


def plot_1x_bode(path: str | Path, rows: Sequence[dict[str, Any]], *, title: str) -> Path:
    """The 1x RRO amplitude [nm] and phase [deg] of each sensor against rpm."""
    return _two_panels_against_rpm(path, rows, [
        (0, lambda r: NM * r["orders"][0]["amplitude_m"], ".-", ""),
        (1, lambda r: r["orders"][0]["phase_deg"], ".-", "")], ("1x amplitude [nm]", "1x phase [deg]"), title=title)


def plot_rro_polar(path: str | Path, rows: Sequence[dict[str, Any]], rro_m: dict[str, np.ndarray], *,
                   title: str) -> Path:
    """Each sensor's averaged revolution ``rro_m[sensor]`` [m] about a mean radius, at the middle step."""
    plt = _pyplot()
    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    spans = [float(np.ptp(r)) for r in rro_m.values() if len(r)]
    base = NM * (max(spans) if spans else 1.0)
    for k, (sensor, revolution) in enumerate(rro_m.items()):
        theta = 2 * np.pi * np.arange(len(revolution) + 1) / len(revolution)
        ax.plot(theta, base + NM * np.append(revolution, revolution[0]), f"C{k}-", label=sensor)
    ax.set_rticks([])
    ax.set_title(f"{title}\nRRO about {base:.3g} nm (index at 0 deg, rotation counter-clockwise)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    return _save(fig, path)
