"""The runout part of the run report (docs/runout.md): ``report.json`` keys and ``report.md`` section, PNGs.

- ``runout``: per step (in step order) and sensor, the measured runout
  (:meth:`~hdd_spindle_sim.analysis.runout.RunoutResult.to_dict`: exactly ``sensor``, ``speed_rpm``
  and the runout's names);
- ``runout_settings``: the record's shape, once per run;
- ``runout_predicted``: per step and sensor (the rows of ``runout``, in their order), the model's
  steady-state prediction at the step's speed (:func:`~hdd_spindle_sim.solve.runout_prediction.predict_runout`,
  what ``hdd-spindle-rig runout`` prints) beside the measured 1x RRO (amplitude and phase) and each
  configured NRRO line (amplitude), with the relative difference ``(measured - predicted) / predicted``
  (the phase's difference in degrees, wrapped to [-180, 180)).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

from ..analysis.runout import UNEXPLAINED
from ..config import SpindleConfig
from ..model.spindle import SpindleModel
from ..units import rad_s_to_rpm

NM = 1e9


def _steps_in_order(steps: Sequence[Any]) -> list[Any]:
    return sorted(steps, key=lambda s: s.step_index)


def runout_section(steps: Sequence[Any]) -> list[dict[str, Any]]:
    """``report.json`` key ``runout``: per step (in step order) and sensor, the runout's dict
    (:meth:`~hdd_spindle_sim.analysis.runout.RunoutResult.to_dict`: ``sensor``, ``speed_rpm`` and the
    runout's names)."""
    return [r.to_dict() for step in _steps_in_order(steps) for r in step.results]


def runout_settings_section(config: SpindleConfig) -> dict[str, Any]:
    """``report.json`` key ``runout_settings``: what every step's record was analysed with, once per run
    (``sweep.runout_revolutions`` whole revolutions at ``sweep.samples_per_revolution`` angles)."""
    return {"revolutions": config.sweep.runout_revolutions,
            "samples_per_revolution": config.sweep.samples_per_revolution}


def _relative(measured: float | None, predicted: float) -> float | None:
    return None if measured is None or predicted == 0.0 else (measured - predicted) / predicted


def _compare(result: Any, orders: Sequence[Any], lines: Sequence[Any]) -> dict[str, Any]:
    """One sensor's measured ``result`` (a RunoutResult) beside its predicted ``orders`` and ``lines``."""
    measured = next((o for o in result.orders if o.order == 1), None)
    predicted = next(o for o in orders if o.order == 1)
    one = {"predicted_amplitude_m": predicted.amplitude_m, "predicted_phase_deg": predicted.phase_deg,
           "measured_amplitude_m": None if measured is None else measured.amplitude_m,
           "measured_phase_deg": None if measured is None else measured.phase_deg,
           "amplitude_relative_difference": _relative(None if measured is None else measured.amplitude_m,
                                                      predicted.amplitude_m),
           "phase_difference_deg": None if measured is None else
           float((measured.phase_deg - predicted.phase_deg + 180.0) % 360.0 - 180.0)}
    got = {ln.name: ln for ln in result.nrro_lines}
    rows = []
    for want in lines:
        ln = got.get(want.name)
        amp = None if ln is None else ln.amplitude_m
        rows.append({"name": want.name, "frequency_hz": want.frequency_hz, "predicted_amplitude_m": want.amplitude_m,
                     "measured_amplitude_m": amp, "relative_difference": _relative(amp, want.amplitude_m)})
    return {"sensor": result.sensor, "speed_rpm": result.speed_rpm, "order_1": one, "nrro_lines": rows}


def runout_predicted_section(model: SpindleModel, steps: Sequence[Any]) -> list[dict[str, Any]]:
    """``report.json`` key ``runout_predicted`` (module docstring): the rows of ``runout``, in order."""
    from ..solve.runout_prediction import predict_runout

    out = []
    for step in _steps_in_order(steps):
        pred = predict_runout(model, step.speed_rad_s, flutter=False)
        out += [_compare(r, pred.orders[r.sensor], pred.lines[r.sensor]) for r in step.results]
    return out


def runout_sections(config: SpindleConfig, model: SpindleModel, steps: Sequence[Any]) -> dict[str, Any]:
    """The report's runout keys: ``runout_settings``, ``runout`` and ``runout_predicted``."""
    return {"runout_settings": runout_settings_section(config), "runout": runout_section(steps),
            "runout_predicted": runout_predicted_section(model, steps)}


def write_runout_plots(out_dir: str | os.PathLike[str], config: SpindleConfig, steps: Sequence[Any]) -> list[Path]:
    """A runout sweep's PNGs (:mod:`hdd_spindle_sim.io.runout_plots`): the NRRO spectrum with its lines,
    RRO and NRRO against rpm, the 1x Bode plot, the RRO polar plot (spectrum and polar at the middle step)."""
    from ..io.runout_plots import plot_1x_bode, plot_nrro_spectrum, plot_rro_polar, plot_runout_vs_speed

    rows = runout_section(steps)
    if not rows:
        return []
    out, name = Path(out_dir), config.name
    middle = _steps_in_order(steps)[len(steps) // 2]
    at = f"{rad_s_to_rpm(middle.speed_rad_s):.0f} rpm"
    spectra = {r.sensor: (r.nrro_spectrum_frequency_hz, r.nrro_spectrum_m) for r in middle.results}
    return [plot_nrro_spectrum(out / "runout_nrro_spectrum.png", [r.to_dict() for r in middle.results], spectra,
                               title=f"{name}: NRRO spectrum at {at}"),
            plot_runout_vs_speed(out / "runout_vs_speed.png", rows, title=f"{name}: RRO and NRRO against speed"),
            plot_1x_bode(out / "runout_1x_bode.png", rows, title=f"{name}: 1x RRO"),
            plot_rro_polar(out / "runout_polar.png", rows, {r.sensor: r.rro_m for r in middle.results},
                           title=f"{name}: RRO at {at}")]


def _measured_table(rows: Sequence[dict[str, Any]], settings: dict[str, Any]) -> list[str]:
    record = (f" Each step's record: {settings['revolutions']} whole revolutions at {settings['samples_per_revolution']} "
              "angles per revolution from the index." if settings else "")
    out = ["## Runout", "",
           "Zero-to-peak amplitudes, phases of a cosine from the index in the direction of rotation "
           "(docs/runout.md). RRO by synchronous averaging, NRRO = total - RRO." + record, "",
           "| speed [rpm] | sensor | RRO p-p [nm] | RRO p-p w/o 1x [nm] | NRRO 3 sigma [nm] | "
           "NRRO p-p [nm] | 1x [nm] | 1x phase [deg] | largest line |", "|---:|---|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        one = r["orders"][0] if r["orders"] else {"amplitude_m": 0.0, "phase_deg": 0.0}
        lines = [ln for ln in r["nrro_lines"] if ln["amplitude_m"] is not None and ln["name"] != UNEXPLAINED]
        top = max(lines, key=lambda ln: ln["amplitude_m"], default=None)
        line = "-" if top is None else f"{top['name']} {top['frequency_hz']:.1f} Hz, {NM * top['amplitude_m']:.3g} nm"
        out.append(f"| {r['speed_rpm']:.0f} | {r['sensor']} | {NM * r['rro_peak_to_peak_m']:.4g} | "
                   f"{NM * r['rro_peak_to_peak_without_1x_m']:.4g} | {NM * r['nrro_3sigma_m']:.4g} | "
                   f"{NM * r['nrro_peak_to_peak_m']:.4g} | {NM * one['amplitude_m']:.4g} | {one['phase_deg']:.1f} | "
                   f"{line} |")
    return out + [""]


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:+.2f} %"


def _nm(x: float | None) -> str:
    return "-" if x is None else f"{NM * x:.4g}"


def _predicted_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    out = ["### Predicted beside measured", "",
           "The model's steady state at each step's speed (`hdd-spindle-rig runout`, from the receptances) beside "
           "the measured: measured (predicted), difference relative to the prediction.", "",
           "| speed [rpm] | sensor | 1x [nm] | diff | 1x phase [deg] | diff [deg] | NRRO lines [nm] |",
           "|---:|---|---:|---:|---:|---:|---|"]
    for r in rows:
        one = r["order_1"]
        phase = "-" if one["measured_phase_deg"] is None else f"{one['measured_phase_deg']:.2f}"
        dphase = "-" if one["phase_difference_deg"] is None else f"{one['phase_difference_deg']:+.3f}"
        lines = "; ".join(f"{ln['name']} {_nm(ln['measured_amplitude_m'])} ({_nm(ln['predicted_amplitude_m'])}) "
                          f"{_pct(ln['relative_difference'])}" for ln in r["nrro_lines"]) or "-"
        out.append(f"| {r['speed_rpm']:.0f} | {r['sensor']} | {_nm(one['measured_amplitude_m'])} "
                   f"({_nm(one['predicted_amplitude_m'])}) | {_pct(one['amplitude_relative_difference'])} | "
                   f"{phase} ({one['predicted_phase_deg']:.2f}) | {dphase} | {lines} |")
    return out + [""]


def runout_markdown(report: dict[str, Any]) -> list[str]:
    """The report's runout section (docs/runout.md): per step and sensor, RRO and NRRO and the 1x, then
    the prediction beside the measured (nothing without a runout)."""
    rows = report.get("runout") or []
    if not rows:
        return []
    predicted = report.get("runout_predicted") or []
    return _measured_table(rows, report.get("runout_settings") or {}) + (_predicted_table(predicted) if predicted else [])
