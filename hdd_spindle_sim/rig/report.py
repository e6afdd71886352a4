"""Run report of a spin-up test: FRF peaks against the model's modes, run statistics, PNG plots.

``report.json`` holds everything; ``report.md`` is the same for people. Peaks are the local maxima of
``|H|`` that stand ``min_prominence_db`` above their surroundings, below ``max_frequency_hz``; each
is matched with the nearest eigenfrequency of :func:`~hdd_spindle_sim.solve.modal.modes` at the
step's measured speed, and the distance is given in frequency bins.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt
import scipy.signal

from ..analysis.spinup import StepFrf
from ..config import SpindleConfig
from ..io.atomic import atomic_path
from ..model.bearings import defect_frequencies
from ..model.spindle import SpindleModel
from ..solve.campbell import campbell
from ..solve.modal import modes
from ..units import rad_s_to_rpm

DISK_FAMILIES = ("(0,0)", "(0,1)", "(0,2)", "(0,3)")


def magnitude_db(H: npt.ArrayLike) -> np.ndarray:
    """``20 log10 |H|`` [dB re 1 m/N], floored at -400 dB."""
    return 20.0 * np.log10(np.maximum(np.abs(np.asarray(H)), 1e-20))


def frf_peaks(frequency_hz: npt.ArrayLike, H: npt.ArrayLike, *, max_frequency_hz: float,
              min_prominence_db: float = 6.0) -> np.ndarray:
    """Frequencies [Hz] of the resonance peaks of ``|H|`` (1-D) below ``max_frequency_hz``."""
    f = np.asarray(frequency_hz, dtype=float)
    db = magnitude_db(H)
    idx, _ = scipy.signal.find_peaks(db, prominence=min_prominence_db)
    return f[idx[(f[idx] > 0.0) & (f[idx] <= max_frequency_hz)]]


def disk_mode_limit_hz(model: SpindleModel, speed_rad_s: float, margin: float = 1.15) -> float:
    """Upper frequency of the disk families (0,0)..(0,3) at ``speed_rad_s``, times ``margin`` [Hz]."""
    m = modes(model, speed_rad_s)
    disk = [f for f, lab in zip(m.frequency_hz, m.labels) if lab.split(" ")[0] in DISK_FAMILIES]
    return margin * max(disk) if disk else float(m.frequency_hz.max())


def step_rows(model: SpindleModel, frfs: Sequence[StepFrf]) -> list[dict[str, Any]]:
    """One row per step: speed, averages and each FRF peak with its nearest model mode."""
    rows = []
    for frf in frfs:
        est = frf.estimate
        f = est.frequency_hz
        df = float(f[1] - f[0]) if f.size > 1 else float("nan")
        m = modes(model, frf.speed_rad_s)
        peaks = []
        for fp in frf_peaks(f, est.H[0, 0], max_frequency_hz=disk_mode_limit_hz(model, frf.speed_rad_s)):
            j = int(np.argmin(np.abs(m.frequency_hz - fp)))
            peaks.append({"frequency_hz": float(fp), "mode_frequency_hz": float(m.frequency_hz[j]),
                          "mode_label": m.labels[j], "error_bins": float(abs(fp - m.frequency_hz[j]) / df)})
        rows.append({"step_index": frf.step_index, "speed_rad_s": frf.speed_rad_s,
                     "speed_rpm": float(rad_s_to_rpm(frf.speed_rad_s)), "n_averages": est.n_averages,
                     "n_records": frf.n_records, "n_rejected": frf.n_rejected,
                     "frequency_resolution_hz": df, "peaks": peaks})
    return rows


def waterfall_matrix(frfs: Sequence[StepFrf]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(speeds_rad_s, frequency_hz, |H| (n_steps, n_freq))`` of the steps, ordered by step."""
    frfs = sorted(frfs, key=lambda s: s.step_index)
    freq = frfs[0].estimate.frequency_hz
    same = [s for s in frfs if s.estimate.frequency_hz.shape == freq.shape]
    return (np.array([s.speed_rad_s for s in same]), freq,
            np.array([np.abs(s.estimate.H[0, 0]) for s in same]))


def write_plots(out_dir: str | os.PathLike[str], config: SpindleConfig, model: SpindleModel,
                frfs: Sequence[StepFrf]) -> list[Path]:
    """Write ``waterfall.png`` (measured FRFs) and ``campbell.png`` (model), bearing lines overlaid."""
    from ..io.plots import plot_campbell, plot_waterfall

    out = Path(out_dir)

    def lines(speed_rad_s: float) -> list[tuple[str, float]]:
        return [(ln.name, ln.frequency_hz) for ln in defect_frequencies(config.bearings, speed_rad_s).lines()]

    written = []
    speeds = np.asarray(config.sweep.speeds_rad_s(), dtype=float)
    if frfs:
        s, f, mag = waterfall_matrix(frfs)
        limit = disk_mode_limit_hz(model, float(s.max())) * 1.3
        written.append(plot_waterfall(out / "waterfall.png", s, f, magnitude_db(mag), bearing_lines=lines,
                                      title=f"{config.name}: spin-up waterfall", max_frequency_hz=limit))
        speeds = s
    grid = np.linspace(float(speeds.min()), float(speeds.max()), min(60, max(2, speeds.size)))
    result = campbell(model, grid)
    written.append(plot_campbell(out / "campbell.png", result, bearing_lines_fn=lines,
                                 title=f"{config.name}: Campbell diagram",
                                 max_frequency_hz=disk_mode_limit_hz(model, float(grid.max())) * 1.3))
    return written


def safe_window_section(config: SpindleConfig, model: SpindleModel) -> dict[str, Any]:
    """The spindle's safe operating window over the sweep range (paper Sec. 6.2), from the model.

    Speeds where no configured bearing defect line (with ``waviness.n_harmonics`` harmonics) comes
    within ``waviness.window_margin_fraction`` of a mode the bearings can excite
    (:func:`~hdd_spindle_sim.analysis.safe_window.safe_operating_window`), with the crossings found.
    """
    from ..analysis.safe_window import safe_operating_window

    sw = config.sweep
    speeds = np.linspace(sw.start_speed_rad_s, sw.stop_speed_rad_s, 120) if sw.stop_speed_rad_s > sw.start_speed_rad_s \
        else np.array([sw.start_speed_rad_s, sw.start_speed_rad_s + 1.0])
    window = safe_operating_window(model, speeds, lines=config.waviness.lines, n_harmonics=config.waviness.n_harmonics,
                                   margin_fraction=config.waviness.window_margin_fraction)
    return {"margin": window.margin_description, "lines": list(config.waviness.lines),
            "n_harmonics": config.waviness.n_harmonics,
            "safe_ranges_rpm": [[float(a), float(b)] for a, b in window.safe_ranges_rpm],
            "crossings": [{"speed_rpm": c.speed_rpm, "line": c.line_name, "mode_label": c.mode_label,
                           "frequency_hz": c.frequency_hz} for c in window.crossings],
            "excitable_modes": list(window.excitable_labels)}


def build_report(config: SpindleConfig, model: SpindleModel, frfs: Sequence[StepFrf], *,
                 stats: dict[str, Any] | None = None, exit_status: str = "ok",
                 message: str = "") -> dict[str, Any]:
    """Assemble the report dictionary (what ``report.json`` holds)."""
    return {"config_name": config.name, "seed": config.seed,
            "n_steps_planned": len(config.sweep.speeds_rad_s()), "n_steps": len(frfs),
            "exit_status": exit_status, "message": message, "stats": stats or {},
            "safe_window": safe_window_section(config, model),
            "steps": step_rows(model, frfs)}


def write_report(out_dir: str | os.PathLike[str], report: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``report.json`` and ``report.md`` into ``out_dir``, each atomically; return their paths."""
    out = Path(out_dir)
    json_path, md_path = out / "report.json", out / "report.md"
    for path, text in ((json_path, json.dumps(report, indent=2, default=float) + "\n"), (md_path, _markdown(report))):
        with atomic_path(path) as tmp:   # never a half-written report (OutputError on a full disk)
            tmp.write_text(text, encoding="utf-8")
    return json_path, md_path


def _markdown(report: dict[str, Any]) -> str:
    lines = [f"# Spin-up test report: {report['config_name']}", "",
             f"- seed: {report['seed']}", f"- steps: {report['n_steps']} of {report['n_steps_planned']} planned",
             f"- exit status: **{report['exit_status']}**" + (f" ({report['message']})" if report["message"] else ""),
             ""]
    stats = report.get("stats") or {}
    if stats:
        lines += ["## Run statistics", "", "| quantity | value |", "|---|---|"]
        for key, value in stats.items():
            if isinstance(value, dict):
                value = ", ".join(f"{k}: {v:.3g}" if isinstance(v, float) else f"{k}: {v}" for k, v in value.items())
            elif isinstance(value, float):
                value = f"{value:.4g}"
            lines.append(f"| {key} | {value} |")
        lines.append("")
    window = report.get("safe_window")
    if window:
        ranges = ", ".join(f"{a:.0f}-{b:.0f} rpm" for a, b in window["safe_ranges_rpm"]) or "none"
        lines += ["## Safe operating window (model)", "",
                  f"Bearing lines {', '.join(window['lines'])} (harmonics 1-{window['n_harmonics']}) against the "
                  f"bearing-excitable modes, {window['margin']}: **{ranges}**.", ""]
        if window["crossings"]:
            lines += ["| crossing speed [rpm] | line | mode | frequency [Hz] |", "|---:|---|---|---:|"]
            lines += [f"| {c['speed_rpm']:.0f} | {c['line']} | {c['mode_label']} | {c['frequency_hz']:.1f} |"
                      for c in window["crossings"]]
            lines.append("")
    lines += ["## FRF peaks against the model", "",
              "| step | speed [rpm] | averages | peak [Hz] | model mode [Hz] | label | error [bins] |",
              "|---:|---:|---:|---:|---:|---|---:|"]
    for row in report["steps"]:
        first = True
        for p in row["peaks"] or [None]:
            head = (f"| {row['step_index']} | {row['speed_rpm']:.0f} | {row['n_averages']} " if first
                    else "| | | ")
            first = False
            if p is None:
                lines.append(head + "| - | - | - | - |")
            else:
                lines.append(head + f"| {p['frequency_hz']:.1f} | {p['mode_frequency_hz']:.1f} | "
                             f"{p['mode_label']} | {p['error_bins']:.2f} |")
    return "\n".join(lines) + "\n"
