"""PNG figures of a runout sweep, from the report's ``runout`` rows (``report.json``; docs/runout.md).

- ``runout_nrro_lines.png``: each sensor's NRRO line spectrum at one step, the bearing lines
  (labelled) and the largest unexplained peaks as stems [nm];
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


def _by_sensor(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        out.setdefault(row["sensor"], []).append(row)
    return {s: sorted(out[s], key=lambda r: r["speed_rpm"]) for s in SENSOR_ORDER if s in out}


def plot_nrro_lines(path: str | Path, rows: Sequence[dict[str, Any]], *, title: str) -> Path:
    """The NRRO lines and unexplained peaks of each sensor at the middle step (module docstring)."""
    plt = _pyplot()
    sensors = _by_sensor(rows)
    fig, axes = plt.subplots(len(sensors), 1, figsize=(8, 2.6 * len(sensors)), squeeze=False)
    for ax, (sensor, series) in zip(axes[:, 0], sensors.items()):
        row = series[len(series) // 2]
        known = [ln for ln in row["nrro_lines"] if ln["amplitude_m"] is not None and ln["name"] != UNEXPLAINED]
        if known:   # none without waviness
            ax.stem([ln["frequency_hz"] for ln in known], [NM * ln["amplitude_m"] for ln in known], linefmt="C0-",
                    markerfmt="C0o", basefmt=" ", label="bearing lines")
        for ln in known:
            ax.annotate(ln["name"], (ln["frequency_hz"], NM * ln["amplitude_m"]), textcoords="offset points",
                        xytext=(3, 3), fontsize=7)
        peaks = [ln for ln in row["nrro_lines"] if ln["name"] == UNEXPLAINED]
        if peaks:
            ax.stem([p["frequency_hz"] for p in peaks], [NM * p["amplitude_m"] for p in peaks], linefmt="C3-",
                    markerfmt="C3x", basefmt=" ", label="largest unexplained peaks")
        ax.set_yscale("log")
        ax.set_ylabel(f"{sensor} [nm]")
        ax.set_title(f"{sensor} at {row['speed_rpm']:.0f} rpm: NRRO 3 sigma {NM * row['nrro_3sigma_m']:.3g} nm",
                     fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("frequency [Hz]")
    fig.suptitle(title)
    return _save(fig, path)


def plot_runout_vs_speed(path: str | Path, rows: Sequence[dict[str, Any]], *, title: str) -> Path:
    """3-sigma NRRO and RRO p-p (with and without 1x) of each sensor against rpm."""
    plt = _pyplot()
    fig, (ax_r, ax_n) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, (sensor, series) in enumerate(_by_sensor(rows).items()):
        rpm = [r["speed_rpm"] for r in series]
        ax_r.plot(rpm, [NM * r["rro_peak_to_peak_m"] for r in series], f"C{k}-", label=f"{sensor}")
        ax_r.plot(rpm, [NM * r["rro_peak_to_peak_without_1x_m"] for r in series], f"C{k}--",
                  label=f"{sensor} without 1x")
        ax_n.plot(rpm, [NM * r["nrro_3sigma_m"] for r in series], f"C{k}-", label=sensor)
    ax_r.set_ylabel("RRO p-p [nm]")
    ax_n.set_ylabel("NRRO 3 sigma [nm]")
    ax_n.set_xlabel("speed [rpm]")
    for ax in (ax_r, ax_n):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def plot_1x_bode(path: str | Path, rows: Sequence[dict[str, Any]], *, title: str) -> Path:
    """The 1x RRO amplitude [nm] and phase [deg] of each sensor against rpm."""
    plt = _pyplot()
    fig, (ax_a, ax_p) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, (sensor, series) in enumerate(_by_sensor(rows).items()):
        rpm = [r["speed_rpm"] for r in series]
        ax_a.plot(rpm, [NM * r["orders"][0]["amplitude_m"] for r in series], f"C{k}.-", label=sensor)
        ax_p.plot(rpm, [r["orders"][0]["phase_deg"] for r in series], f"C{k}.-", label=sensor)
    ax_a.set_ylabel("1x amplitude [nm]")
    ax_p.set_ylabel("1x phase [deg]")
    ax_p.set_xlabel("speed [rpm]")
    for ax in (ax_a, ax_p):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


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
