"""Run report of a spin-up test: status, FRF settings, modal identification against the model, FRF
peaks, run statistics, PNG plots.

``report.json`` holds everything; ``report.md`` is the same for people. Peaks are the local maxima of
``|H|`` that stand ``min_prominence_db`` above their surroundings, below ``max_frequency_hz``; each
is matched with the nearest eigenfrequency of :func:`~hdd_spindle_sim.solve.modal.modes` at the
step's measured speed, and the distance is given in frequency bins. The modal identification is the
analyzer's per step (:mod:`~hdd_spindle_sim.analysis.step_modes`): identified against model
frequency and damping per visible mode, with the modes near a bearing-line crossing set apart and
their coherence shown. :func:`run_status` says whether every planned step has its FRF.

With fluid-dynamic bearings each step also has a ``status``: ``unstable`` when a mode grows at its
speed (the model's eigenvalues there; :mod:`~hdd_spindle_sim.analysis.step_stability`), with the
growing mode, else ``ok``; the report's ``stability`` section lists the unstable planned steps, whether
each was run, and where a sweep with ``bearings.fdb.on_unstable: stop`` ended.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

from ..analysis.peak_finding import prominent_peaks
from ..analysis.spinup import StepFrf
from ..analysis.waterfall import build_waterfall
from ..analysis.step_stability import growing_mode, stop_message, sweep_plan, unstable_steps
from ..config import SpindleConfig
from ..io.atomic import atomic_path
from ..model.bearings import line_frequencies
from ..model.spindle import SpindleModel
from ..solve.campbell import campbell
from ..solve.modal import modes
from ..units import magnitude_db, rad_s_to_rpm, reported_rpm
from .runout_report import runout_markdown, runout_sections

DISK_FAMILIES = ("(0,0)", "(0,1)", "(0,2)", "(0,3)")


def frf_peaks(frequency_hz: npt.ArrayLike, H: npt.ArrayLike, *, max_frequency_hz: float,
              min_prominence_db: float = 6.0, indices: npt.ArrayLike | None = None) -> np.ndarray:
    """Frequencies [Hz] of the resonance peaks of ``|H|`` (1-D) below ``max_frequency_hz``: those of
    ``scipy.signal.find_peaks`` on ``20 log10 |H|`` with ``prominence=min_prominence_db``
    (:mod:`hdd_spindle_sim.analysis.peak_finding`, without scipy.signal's 1.9 s of imports);
    ``indices``: :func:`peak_indices` of ``H`` at this prominence, if computed already."""
    f = np.asarray(frequency_hz, dtype=float)
    idx = np.asarray(indices) if indices is not None else peak_indices(H, min_prominence_db)
    return f[idx[(f[idx] > 0.0) & (f[idx] <= max_frequency_hz)]]


def peak_indices(H: npt.ArrayLike, min_prominence_db: float = 6.0) -> np.ndarray:
    """Indices of all the resonance peaks of ``|H|`` (1-D), at any frequency (:func:`frf_peaks` cuts them)."""
    return prominent_peaks(magnitude_db(H), min_prominence_db)


@dataclass(frozen=True)
class StepModel:
    """A step's model modes at its measured speed and its FRF's peaks at any frequency: what the
    report's row (:func:`step_rows`) and the ``.rrd`` view's FRF panel of the step both need, computed
    once (the launcher sends them to its export process, rig/rerun_export.send_step_models)."""

    step_index: int
    speed_rad_s: float
    modes: Any               # solve.modal.modes(model, speed_rad_s)
    peak_indices: np.ndarray


def step_models(model: SpindleModel, frfs: Sequence[StepFrf]) -> list[StepModel]:
    """:class:`StepModel` of each step of ``frfs``, in their order (one eigenproblem per step)."""
    return [StepModel(frf.step_index, frf.speed_rad_s, modes(model, frf.speed_rad_s),
                      peak_indices(frf.estimate.H[0, 0])) for frf in frfs]


def disk_mode_limit_hz(model: SpindleModel, speed_rad_s: float, margin: float = 1.15, *,
                       model_modes: Any | None = None) -> float:
    """Upper frequency of the disk families (0,0)..(0,3) at ``speed_rad_s``, times ``margin`` [Hz];
    ``model_modes``: ``modes(model, speed_rad_s)`` if the caller has them already."""
    m = model_modes if model_modes is not None else modes(model, speed_rad_s)
    disk = [f for f, lab in zip(m.frequency_hz, m.labels) if lab.split(" ")[0] in DISK_FAMILIES]
    return margin * max(disk) if disk else float(m.frequency_hz.max())


def step_rows(model: SpindleModel, frfs: Sequence[StepFrf],
              models: Sequence[StepModel] | None = None) -> list[dict[str, Any]]:
    """One row per step: speed, averages and each FRF peak with its nearest model mode; ``models``:
    :func:`step_models` of ``frfs``, if computed already."""
    rows = []
    for frf, sm in zip(frfs, models if models is not None else step_models(model, frfs)):
        est = frf.estimate
        f = est.frequency_hz
        df = float(f[1] - f[0]) if f.size > 1 else float("nan")
        m = sm.modes
        peaks = []
        limit_hz = disk_mode_limit_hz(model, frf.speed_rad_s, model_modes=m)   # one eigenproblem per step
        for fp in frf_peaks(f, est.H[0, 0], max_frequency_hz=limit_hz, indices=sm.peak_indices):
            j = int(np.argmin(np.abs(m.frequency_hz - fp)))
            peaks.append({"frequency_hz": float(fp), "mode_frequency_hz": float(m.frequency_hz[j]),
                          "mode_label": m.labels[j], "error_bins": float(abs(fp - m.frequency_hz[j]) / df)})
        rows.append({"step_index": frf.step_index, "speed_rad_s": frf.speed_rad_s,
                     "speed_rpm": reported_rpm(frf.speed_rad_s), "n_averages": est.n_averages,
                     "n_records": frf.n_records, "n_rejected": frf.n_rejected,
                     "rejection_reasons": list(frf.reasons),
                     "frequency_resolution_hz": df, "peaks": peaks})
        if model.fluid is not None:      # fluid-dynamic bearings: is the step's measured speed unstable?
            g = growing_mode(model, frf.speed_rad_s)
            rows[-1]["status"] = "ok" if g is None else "unstable"
            rows[-1]["growing_mode"] = None if g is None else g.as_dict()
    return rows


def stability_section(config: SpindleConfig, model: SpindleModel, frfs: Sequence[StepFrf]) -> dict[str, Any] | None:
    """Fluid-dynamic bearings: the planned steps at an unstable speed (with the growing mode, and
    whether the step was run) and the step a sweep with ``on_unstable: stop`` ended before; None with
    ball bearings."""
    if model.fluid is None:
        return None
    run = {int(s.step_index) for s in frfs}
    steps = [{"step_index": i, "run": i in run, **g.as_dict()}
             for i, g in unstable_steps(model, config.sweep.speeds_rad_s()).items()]
    _, stop = sweep_plan(config, model)
    return {"on_unstable": config.bearings.fdb.on_unstable, "unstable_steps": steps,
            "stopped_before_step_index": None if stop is None else stop[0]}


def unsafe_ranges_rpm(safe_ranges_rpm: Sequence[Sequence[float]], start_rpm: float, stop_rpm: float) -> list:
    """The speed ranges [rpm] of ``[start_rpm, stop_rpm]`` outside every safe range."""
    out, at = [], start_rpm
    for a, b in sorted(safe_ranges_rpm):
        if a > at:
            out.append((at, min(a, stop_rpm)))
        at = max(at, b)
    if at < stop_rpm:
        out.append((at, stop_rpm))
    return [(a, b) for a, b in out if b > a]


def write_plots(out_dir: str | os.PathLike[str], config: SpindleConfig, model: SpindleModel,
                frfs: Sequence[StepFrf], *, step_modes: Sequence[Any] | None = None,
                safe_window: dict[str, Any] | None = None, campbell_png: Path | None = None) -> list[Path]:
    """Write ``waterfall.png`` (measured |H| and coherence, bearing and 1x/2x order lines, crossings,
    unsafe speeds), ``campbell.png`` (model: :func:`write_campbell_plot`, or the file ``campbell_png``
    it wrote before, moved into place) and, with ``step_modes``, ``modes.png`` (identified against
    model frequency and damping over speed)."""
    from ..io.plots import plot_step_modes, plot_waterfall

    out = Path(out_dir)
    written = []
    window = safe_window if safe_window is not None else safe_window_section(config, model)
    crossings = [(c["speed_rpm"], c["frequency_hz"]) for c in window["crossings"]]
    if frfs:
        by_step = sorted(frfs, key=lambda s: s.step_index)
        lines = by_step[0].estimate.frequency_hz.shape   # a step on another frequency axis is left out
        wf = build_waterfall(s for s in by_step if s.estimate.frequency_hz.shape == lines)
        limit = disk_mode_limit_hz(model, float(wf.speed_rad_s.max())) * 1.3
        rpm = rad_s_to_rpm(wf.speed_rad_s)
        unsafe = unsafe_ranges_rpm(window["safe_ranges_rpm"], float(rpm.min()), float(rpm.max())) \
            if len(rpm) > 1 else []
        written.append(plot_waterfall(out / "waterfall.png", wf.speed_rad_s, wf.frequency_hz, wf.magnitude_db,
                                      bearing_lines=lambda w: line_frequencies(config, w),
                                      title=f"{config.name}: spin-up waterfall |H|", max_frequency_hz=limit,
                                      coherence=wf.coherence, unsafe_ranges_rpm=unsafe, crossings=crossings))
        if step_modes:
            written.append(plot_step_modes(out / "modes.png", step_modes, title=f"{config.name}: identified "
                                           f"modes against the model"))
    if campbell_png is not None and campbell_png.is_file():
        os.replace(campbell_png, out / "campbell.png")
        written.append(out / "campbell.png")
    else:
        written.append(write_campbell_plot(out / "campbell.png", config, model, window))
    return written


def write_campbell_plot(path: str | os.PathLike[str], config: SpindleConfig, model: SpindleModel,
                        safe_window: dict[str, Any] | None = None) -> Path:
    """The model's Campbell diagram over the planned sweep (60 speeds), with the bearing and 1x/2x
    order lines, the crossings and the unsafe speeds of ``safe_window`` (:func:`safe_window_section`)."""
    from ..io.plots import plot_campbell

    window = safe_window if safe_window is not None else safe_window_section(config, model)
    speeds = np.asarray(config.sweep.speeds_rad_s(), dtype=float)
    grid = np.linspace(float(speeds.min()), float(speeds.max()), min(60, max(2, speeds.size)))
    grid_rpm = rad_s_to_rpm(grid)
    unsafe = unsafe_ranges_rpm(window["safe_ranges_rpm"], float(grid_rpm.min()), float(grid_rpm.max())) \
        if grid_rpm.max() > grid_rpm.min() else []
    return plot_campbell(path, campbell(model, grid), bearing_lines_fn=lambda w: line_frequencies(config, w),
                         title=f"{config.name}: Campbell diagram",
                         max_frequency_hz=disk_mode_limit_hz(model, float(grid.max())) * 1.3, orders=(1, 2),
                         unsafe_ranges_rpm=unsafe,
                         crossings=[(c["speed_rpm"], c["frequency_hz"]) for c in window["crossings"]],
                         min_log_decrement=config.bearings.min_log_decrement or None)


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
    return {"margin": window.margin_description,
            "lines": list(config.waviness.lines) if config.bearings.type == "ball" else [],
            "n_harmonics": config.waviness.n_harmonics,
            "safe_ranges_rpm": [[float(a), float(b)] for a, b in window.safe_ranges_rpm],
            "crossings": [{"speed_rpm": c.speed_rpm, "line": c.line_name, "mode_label": c.mode_label,
                           "frequency_hz": c.frequency_hz} for c in window.crossings],
            "excitable_modes": list(window.excitable_labels),
            "min_log_decrement": window.min_log_decrement,
            "stability_limits": [{"start_rpm": lim.start_rpm, "stop_rpm": lim.stop_rpm, "reason": lim.reason,
                                  "mode_label": lim.mode_label, "least_log_decrement": _finite(lim.least_log_decrement)}
                                 for lim in window.stability_limits]}


def run_status(config: SpindleConfig, frfs: Sequence[Any], model: SpindleModel | None = None,
               what: str = "FRF") -> tuple[str, str]:
    """``("ok", note)`` if every step the sweep was to run has its FRF (or, ``what``, its runout: any
    results with a ``step_index``), else ``("incomplete", reason)``.

    With fluid-dynamic bearings and ``on_unstable: stop`` the sweep ends before its first unstable step
    (:func:`~hdd_spindle_sim.analysis.step_stability.sweep_plan`; ``model`` is built when not given): the
    steps from there on are not missing, and the note says where and why it stopped.
    """
    planned, note = len(config.sweep.speeds_rad_s()), ""
    if config.bearings.type == "fdb":
        if model is None:
            from ..model.spindle import assemble_spindle

            model = assemble_spindle(config)
        speeds, stop = sweep_plan(config, model)
        planned = len(speeds)
        if stop is not None:
            note = stop_message(stop)
    have = {int(s.step_index) for s in frfs}
    missing = sorted(set(range(planned)) - have)
    if not missing:
        return "ok", note
    shown = ", ".join(map(str, missing[:10])) + (", ..." if len(missing) > 10 else "")
    article = "an" if what == "FRF" else "a"
    return "incomplete", (f"{planned - len(missing)} of {planned} planned steps have {article} {what}; no {what} for "
                          f"step_index {shown}")


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def modal_section(step_modes: Sequence[Any]) -> dict[str, Any]:
    """The modal identification per step and mode, and per mode a summary over the steps away from
    bearing-line crossings (largest frequency and damping errors) and near them (count, lowest coherence)."""
    rows, by_label = [], {}
    for sm in sorted(step_modes, key=lambda m: m.step_index):
        for k, label in enumerate(sm.labels):
            row = {"step_index": sm.step_index, "speed_rpm": reported_rpm(sm.speed_rad_s), "mode_label": label,
                   "model_frequency_hz": float(sm.model_frequency_hz[k]),
                   "frequency_hz": _finite(sm.frequency_hz[k]),
                   "frequency_error": _finite(sm.frequency_error[k]),
                   "model_damping_ratio": float(sm.model_damping_ratio[k]),
                   "damping_ratio": _finite(sm.damping_ratio[k]), "damping_error": _finite(sm.damping_error[k]),
                   "min_coherence": _finite(sm.min_coherence[k]), "crossing_line": sm.crossing_lines[k]}
            rows.append(row)
            by_label.setdefault(label, []).append(row)
    summary = []
    for label, rs in by_label.items():
        clear = [r for r in rs if not r["crossing_line"]]
        fe = [abs(r["frequency_error"]) for r in clear if r["frequency_error"] is not None]
        de = [abs(r["damping_error"]) for r in clear if r["damping_error"] is not None]
        near = [r for r in rs if r["crossing_line"]]
        cohs = [r["min_coherence"] for r in near if r["min_coherence"] is not None]
        summary.append({"mode_label": label, "n_steps": len(rs), "n_steps_clear": len(clear),
                        "n_identified_clear": len(fe),
                        "max_abs_frequency_error": max(fe) if fe else None,
                        "max_abs_damping_error": max(de) if de else None,
                        "n_steps_near_crossing": len(near),
                        "min_coherence_near_crossing": min(cohs) if cohs else None,
                        "crossing_lines": sorted({r["crossing_line"] for r in near})})
    summary.sort(key=lambda r: next(x["model_frequency_hz"] for x in by_label[r["mode_label"]]))
    return {"summary": summary, "steps": rows}


def frf_settings_section(config: SpindleConfig, frfs: Sequence[StepFrf]) -> dict[str, Any]:
    """The FRF settings of the run (what each step's FRF was estimated with) and the lines they give."""
    sw, frf = config.sweep, config.frf
    est = frfs[0].estimate if frfs else None
    return {"record_length_s": sw.record_length_s, "pre_trigger_s": sw.pre_trigger_s,
            "impacts_per_step": sw.impacts_per_step, "estimator": frf.estimator, "window": frf.window,
            "exponential_end_value": frf.exponential_end_value if frf.window != "rectangular" else None,
            "exponential_tau_s": est.exponential_tau_s if est is not None else None,
            "hv_noise_ratio": frf.hv_noise_ratio if frf.estimator == "Hv" else None,
            "frequency_resolution_hz": float(1.0 / sw.record_length_s),
            "as_measured": sw.record_length_s <= 0.1 and sw.impacts_per_step == 1}


def build_report(config: SpindleConfig, model: SpindleModel, frfs: Sequence[StepFrf], *,
                 stats: dict[str, Any] | None = None, exit_status: str = "ok",
                 message: str = "", step_modes: Sequence[Any] | None = None,
                 safe_window: dict[str, Any] | None = None, runout: Sequence[Any] | None = None,
                 models: Sequence[StepModel] | None = None) -> dict[str, Any]:
    """Assemble the report dictionary (what ``report.json`` holds); ``safe_window``: the model's
    :func:`safe_window_section`, if computed already; ``runout``: a runout sweep's steps
    (:class:`~hdd_spindle_sim.analysis.runout_steps.StepRunout`), keys ``runout_settings``, ``runout``
    and ``runout_predicted`` (:func:`~hdd_spindle_sim.rig.runout_report.runout_sections`; none without);
    ``models``: :func:`step_models` of ``frfs``, if computed already."""
    rows = step_rows(model, frfs, models)
    extra = {} if runout is None else {"n_steps": len(runout), **runout_sections(config, model, runout)}
    return {"config_name": config.name, "seed": config.seed,
            "n_steps_planned": len(config.sweep.speeds_rad_s()), "n_steps": len(frfs),
            "exit_status": exit_status, "message": message,
            "n_records": int(sum(r["n_records"] for r in rows)),
            "n_rejected": int(sum(r["n_rejected"] for r in rows)),
            "frf_settings": frf_settings_section(config, frfs), "stats": stats or {},
            "safe_window": safe_window if safe_window is not None else safe_window_section(config, model),
            "modal_identification": modal_section(step_modes or []),
            "steps": rows, **({} if model.fluid is None else {"stability": stability_section(config, model, frfs)}),
            **extra}


def write_report(out_dir: str | os.PathLike[str], report: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``report.json`` and ``report.md`` into ``out_dir``, each atomically; return their paths."""
    out = Path(out_dir)
    json_path, md_path = out / "report.json", out / "report.md"
    for path, text in ((json_path, json.dumps(report, indent=2, default=float) + "\n"), (md_path, _markdown(report))):
        with atomic_path(path) as tmp:   # never a half-written report (OutputError on a full disk)
            tmp.write_text(text, encoding="utf-8")
    return json_path, md_path


def _pct(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{100 * x:.{digits}f} %"


def _markdown(report: dict[str, Any]) -> str:
    lines = [f"# Spin-up test report: {report['config_name']}", "",
             f"- exit status: **{report['exit_status']}**" + (f" ({report['message']})" if report["message"] else ""),
             f"- steps: {report['n_steps']} of {report['n_steps_planned']} planned",
             f"- impact records: {report.get('n_records', 0)}, of which {report.get('n_rejected', 0)} rejected "
             f"(double hit or clipping; left out of the averages)",
             f"- seed: {report['seed']}", ""]
    fs = report.get("frf_settings")
    if fs:
        window = fs["window"] + (f" (exponential to {fs['exponential_end_value']:g} at the record end, "
                                 f"tau = {fs['exponential_tau_s']:.4g} s, its damping removed from the fits)"
                                 if fs["window"] != "rectangular" and fs["exponential_tau_s"] else "")
        lines += ["## FRF settings", "",
                  f"{fs['estimator']} over {fs['impacts_per_step']} hit(s) per step, records of "
                  f"{fs['record_length_s']:g} s ({fs['frequency_resolution_hz']:g} Hz lines), pre-trigger "
                  f"{fs['pre_trigger_s']:g} s, window {window}"
                  + (f", Hv noise ratio {fs['hv_noise_ratio']:g} (m/N)^2" if fs["hv_noise_ratio"] else "") + "."]
        if fs["as_measured"]:
            lines += ["", "This is the paper's as-measured setting (one 0.1 s record per step): its |H| is "
                      "several per cent off at the resonances, close modes merge, and its coherence is 1 by "
                      "construction (see docs/frf_settings.md)."]
        lines.append("")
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
    lines += _stability_markdown(report.get("stability"))
    window = report.get("safe_window")
    if window:
        ranges = ", ".join(f"{a:.0f}-{b:.0f} rpm" for a, b in window["safe_ranges_rpm"]) or "none"
        lines += ["## Safe operating window (model)", ""]
        if window["lines"]:
            lines += [f"Bearing lines {', '.join(window['lines'])} (harmonics 1-{window['n_harmonics']}) against the "
                      f"bearing-excitable modes, {window['margin']}: **{ranges}**.", ""]
        else:
            lines += [f"No bearing defect lines (fluid-dynamic bearings); stable speeds with every hub mode's log "
                      f"decrement above {window.get('min_log_decrement', 0.0):g}: **{ranges}**.", ""]
        if window.get("stability_limits"):
            lines += ["| unsafe speeds [rpm] | reason | least damped mode | its log decrement |", "|---|---|---|---:|"]
            lines += [f"| {lim['start_rpm']:.0f}-{lim['stop_rpm']:.0f} | {lim['reason']} | {lim['mode_label']} | "
                      + ("-inf" if lim["least_log_decrement"] is None else f"{lim['least_log_decrement']:.3f}") + " |"
                      for lim in window["stability_limits"]]
            lines.append("")
        if window["crossings"]:
            lines += ["| crossing speed [rpm] | line | mode | frequency [Hz] |", "|---:|---|---|---:|"]
            lines += [f"| {c['speed_rpm']:.0f} | {c['line']} | {c['mode_label']} | {c['frequency_hz']:.1f} |"
                      for c in window["crossings"]]
            lines.append("")
    modal = report.get("modal_identification") or {}
    if modal.get("summary"):
        lines += ["## Modal identification against the model", "",
                  "Per visible mode, over the steps where no bearing line is near it (\"clear\"): the largest "
                  "error of the identified damped frequency and damping ratio against the model's eigenvalue. "
                  "Near a bearing-line crossing the waviness response, which the hammer does not cause, "
                  "disturbs the FRF: those steps are counted apart, with the lowest coherence there.", "",
                  "| mode | clear steps (identified) | max freq. error | max damping error | steps near a crossing "
                  "| lines | lowest coherence there |", "|---|---:|---:|---:|---:|---|---:|"]
        for r in modal["summary"]:
            coh = "-" if r["min_coherence_near_crossing"] is None else f"{r['min_coherence_near_crossing']:.3f}"
            lines.append(f"| {r['mode_label']} | {r['n_steps_clear']} ({r['n_identified_clear']}) | "
                         f"{_pct(r['max_abs_frequency_error'])} | {_pct(r['max_abs_damping_error'], 2)} | "
                         f"{r['n_steps_near_crossing']} | {', '.join(r['crossing_lines']) or '-'} | {coh} |")
        lines += ["", "### Per step", "",
                  "| step | speed [rpm] | mode | model f [Hz] | identified f [Hz] | error | model zeta | "
                  "identified zeta | error | min coherence | near line |",
                  "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---|"]
        for r in modal["steps"]:
            f_id = "-" if r["frequency_hz"] is None else f"{r['frequency_hz']:.2f}"
            z_id = "-" if r["damping_ratio"] is None else f"{r['damping_ratio']:.5f}"
            coh = "-" if r["min_coherence"] is None else f"{r['min_coherence']:.3f}"
            lines.append(f"| {r['step_index']} | {r['speed_rpm']:.0f} | {r['mode_label']} | "
                         f"{r['model_frequency_hz']:.2f} | {f_id} | {_pct(r['frequency_error'])} | "
                         f"{r['model_damping_ratio']:.5f} | {z_id} | {_pct(r['damping_error'], 2)} | {coh} | "
                         f"{('**' + r['crossing_line'] + '**') if r['crossing_line'] else ''} |")
        lines.append("")
    lines += runout_markdown(report)
    lines += ["## FRF peaks against the model", "",
              "| step | speed [rpm] | averages | rejected | peak [Hz] | model mode [Hz] | label | error [bins] |",
              "|---:|---:|---:|---:|---:|---:|---|---:|"]
    for row in report["steps"]:
        first = True
        for p in row["peaks"] or [None]:
            head = (f"| {row['step_index']} | {row['speed_rpm']:.0f} | {row['n_averages']} | "
                    f"{row.get('n_rejected', 0)} " if first else "| | | | ")
            first = False
            if p is None:
                lines.append(head + "| - | - | - | - |")
            else:
                lines.append(head + f"| {p['frequency_hz']:.1f} | {p['mode_frequency_hz']:.1f} | "
                             f"{p['mode_label']} | {p['error_bins']:.2f} |")
    return "\n".join(lines) + "\n"


def _stability_markdown(stability: dict[str, Any] | None) -> list[str]:
    """The report's stability section (fluid-dynamic bearings) for people."""
    if not stability:
        return []
    steps = stability["unstable_steps"]
    out = ["## Stability (fluid-dynamic bearings)", ""]
    if not steps:
        return out + ["Every planned step runs at a stable speed (every eigenvalue in the left half plane).", ""]
    stop = stability["stopped_before_step_index"]
    out += [f"{len(steps)} planned step(s) at an unstable speed (a mode grows; the model's eigenvalues at the "
            f"step's speed); on_unstable: {stability['on_unstable']}"
            + (f", so the sweep ended before step_index {stop}." if stop is not None else "."), "",
            "| step | speed [rpm] | run | status | growing mode | frequency [Hz] | log decrement | growth rate [1/s] |",
            "|---:|---:|---|---|---|---:|---:|---:|"]
    out += [f"| {r['step_index']} | {r['speed_rpm']:.0f} | {'yes' if r['run'] else 'no'} | unstable | "
            f"{r['mode_label']} | {r['frequency_hz']:.2f} | "
            + ("-inf" if r["log_decrement"] is None else f"{r['log_decrement']:.4f}")
            + f" | {r['growth_rate_1_s']:.4g} |" for r in steps]
    return out + [""]
