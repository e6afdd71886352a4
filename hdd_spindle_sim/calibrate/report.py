"""What a calibration writes: the fitted config, ``calibration.json``, ``report.md`` and its PNGs.

* ``fitted.yaml``: the whole config with the fitted values; each fitted key carries a comment with
  its standard error and initial value, a key the data could not identify its reason (and keeps
  its initial value). ``load_config`` reads it back.
* ``calibration.json``: :func:`calibration_payload`, one entry per key with ``initial``,
  ``fitted``, ``standard_error`` and ``bound_hit``, the correlation matrix, the residual rms of
  each group before and after, the misfit (:func:`~.uncertainty.misfit_summary`: reduced chi-square,
  normalised residuals by speed, their whiteness over speed, the covariance's clusters, and the
  model-form warning), and the safe operating window before and after.
* ``report.md`` with ``waterfall_overlay.png`` (measured waterfall, the initial and fitted models'
  paired mode frequencies on it), ``campbell_overlay.png`` (identified poles over both models'
  modes) and ``residuals.png`` (pole-frequency residuals before and after, against speed).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hdd_spindle_sim.config import config_to_dict
from hdd_spindle_sim.io.atomic import atomic_path
from hdd_spindle_sim.model.spindle import SpindleModel
from hdd_spindle_sim.rig.report import safe_window_section
from hdd_spindle_sim.units import magnitude_db, reported_rpm

__all__ = ["calibration_payload", "fitted_yaml", "write_calibration"]


def _scalar(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    return yaml.safe_dump(value, default_flow_style=True, width=1000).strip().removesuffix("...").strip()


def fitted_yaml(cal) -> str:
    """The fitted config as YAML text, fitted keys commented (module notes)."""
    notes = {}
    for e in cal.fit.estimates:
        if e.identifiable:
            notes[e.key] = (f"fitted: {e.fitted:.6g} +- {e.standard_error:.2g} (1 sigma), initial {e.initial:.6g}"
                            + (", at a bound" if e.bound_hit else ""))
        else:
            notes[e.key] = f"NOT identified by the data ({e.reason}); initial value kept"
    data = config_to_dict(cal.fitted_config)
    lines = [f"# {cal.config.name} calibrated to {cal.measurement.path} ({cal.measurement.source}, "
             f"{len(cal.measurement.waterfall.speed_rad_s)} speeds) by hdd-spindle-rig calibrate",
             f"name: {_scalar(data['name'])}", f"seed: {_scalar(data['seed'])}"]
    for section, values in data.items():
        if not isinstance(values, dict):
            continue
        lines.append(f"{section}:")
        for key, value in values.items():
            note = notes.get(f"{section}.{key}")
            lines.append(f"  {key}: {_scalar(value)}" + (f"  # {note}" if note else ""))
    return "\n".join(lines) + "\n"


def _window(config, model: SpindleModel) -> dict[str, Any]:
    return safe_window_section(config, model)


def calibration_payload(cal) -> dict[str, Any]:
    """The JSON-ready result of a calibration (module notes)."""
    fit = cal.fit
    res = fit.result
    return {
        "config": cal.config.name, "measured": cal.measurement.path, "source": cal.measurement.source,
        "n_speeds": int(len(cal.measurement.waterfall.speed_rad_s)),
        "speed_rpm": [reported_rpm(s) for s in cal.measurement.waterfall.speed_rad_s],
        "residuals": list(cal.kinds), "n_poles": 0 if cal.poles is None else len(cal.poles),
        "n_bands": len(cal.bands),
        "parameters": {e.key: e.as_dict() for e in fit.estimates},
        "unidentifiable": list(fit.unidentifiable),
        "correlation": {"keys": [e.key for e in fit.estimates],
                        "matrix": [[None if not math.isfinite(v) else float(v) for v in row] for row in fit.correlation]},
        "resolution": fit.sigma, "rms_initial": fit.initial_rms, "rms_fitted": fit.fitted_rms,
        "optimizer": {"status": int(res.status), "message": str(res.message), "cost": float(res.cost),
                      "nfev": int(res.nfev), "n_evaluations": int(fit.n_evaluations),
                      "n_jacobians": int(fit.n_jacobians), "starts": fit.starts},
        "safe_window_initial": _window(cal.config, cal.initial_model),
        "safe_window_fitted": _window(cal.fitted_config, cal.fitted_model),
        "misfit": cal.misfit,
        "wall_s": cal.wall_s,
    }


def _paired_frequencies(cal, model: SpindleModel) -> np.ndarray:
    return cal.residual.paired_poles(model)[0]


def _plots(out: Path, cal) -> list[str]:
    from hdd_spindle_sim.io.plots import plot_speed_series, plot_waterfall

    wf = cal.measurement.waterfall
    top = max(b.band_hz[1] for b in cal.bands)
    written = []
    if cal.poles is None or not len(cal.poles):
        plot_waterfall(out / "waterfall_overlay.png", wf.speed_rad_s, wf.frequency_hz, magnitude_db(wf.H),
                       title=f"{cal.config.name}: measured waterfall", max_frequency_hz=top)
        return ["waterfall_overlay.png"]
    p = cal.poles
    f0, f1 = _paired_frequencies(cal, cal.initial_model), _paired_frequencies(cal, cal.fitted_model)
    plot_waterfall(out / "waterfall_overlay.png", wf.speed_rad_s, wf.frequency_hz, magnitude_db(wf.H),
                   title=f"{cal.config.name}: measured waterfall, model modes before and after the fit",
                   max_frequency_hz=top, mode_tracks={"initial model": (p.speed_rad_s, f0),
                                                      "fitted model": (p.speed_rad_s, f1)})
    written.append("waterfall_overlay.png")
    plot_speed_series(out / "campbell_overlay.png",
                      {"identified poles": (p.speed_rad_s, p.frequency_hz, "ko"),
                       "initial model": (p.speed_rad_s, f0, "bx"), "fitted model": (p.speed_rad_s, f1, "r+")},
                      ylabel="frequency [Hz]", title=f"{cal.config.name}: Campbell, measured against the model")
    written.append("campbell_overlay.png")
    plot_speed_series(out / "residuals.png",
                      {"initial model - measured": (p.speed_rad_s, f0 - p.frequency_hz, "bx"),
                       "fitted model - measured": (p.speed_rad_s, f1 - p.frequency_hz, "r+")},
                      ylabel="pole frequency residual [Hz]", title=f"{cal.config.name}: pole residuals")
    written.append("residuals.png")
    return written


def _markdown(payload: dict[str, Any], pngs: list[str]) -> str:
    lines = [f"# Calibration of {payload['config']}", "",
             f"- measured: `{payload['measured']}` ({payload['source']}, {payload['n_speeds']} speeds, "
             f"{payload['speed_rpm'][0]:.0f}-{payload['speed_rpm'][-1]:.0f} rpm)",
             f"- residuals fitted: {', '.join(payload['residuals'])}; {payload['n_poles']} identified poles, "
             f"{payload['n_bands']} resonance bands",
             f"- optimizer: {payload['optimizer']['message']} (cost {payload['optimizer']['cost']:.4g}, "
             f"{payload['optimizer']['n_evaluations']} model evaluations and "
             f"{payload['optimizer']['n_jacobians']} Jacobians, {payload['wall_s']:.1f} s)", "",
             "## Parameters", "", "| key | initial | fitted | standard error | 95 % interval | bound hit |",
             "|---|---:|---:|---:|---:|---|"]
    for key, e in payload["parameters"].items():
        if e["fitted"] is None:
            lines.append(f"| {key} | {e['initial']:.6g} | **not identifiable** ({e['reason']}) | - | - | - |")
        else:
            lo, hi = e["interval_95"]
            lines.append(f"| {key} | {e['initial']:.6g} | {e['fitted']:.6g} | {e['standard_error']:.2g} | "
                         f"{lo:.6g} to {hi:.6g} | {'yes' if e['bound_hit'] else 'no'} |")
    lines += _misfit_markdown(payload["misfit"])
    keys = payload["correlation"]["keys"]
    lines += ["", "## Correlation of the estimates", "", "| | " + " | ".join(keys) + " |",
              "|---|" + "---:|" * len(keys)]
    for key, row in zip(keys, payload["correlation"]["matrix"]):
        lines.append(f"| {key} | " + " | ".join("-" if v is None else f"{v:+.3f}" for v in row) + " |")
    lines += ["", "## Residuals (rms per group)", "", "| group | resolution | before | after |", "|---|---:|---:|---:|"]
    for g, s in payload["resolution"].items():
        lines.append(f"| {g} | {s:.3g} | {payload['rms_initial'][g]:.3g} | {payload['rms_fitted'][g]:.3g} |")
    lines += ["", "Pole frequencies in Hz, pole damping as a fraction of the measured damping ratio, FRF lines as a "
              "fraction of their band's rms receptance.", "", "## Safe operating window (model), before and after", ""]
    for name, key in (("initial", "safe_window_initial"), ("fitted", "safe_window_fitted")):
        w = payload[key]
        ranges = ", ".join(f"{a:.0f}-{b:.0f} rpm" for a, b in w["safe_ranges_rpm"]) or "none"
        lines.append(f"- {name} model ({w['margin']}): **{ranges}**")
    lines.append("")
    for png in pngs:
        lines += [f"![{png}]({png})", ""]
    return "\n".join(lines)


def _misfit_markdown(misfit: dict | None) -> list[str]:
    if misfit is None:
        return []
    cov, chi2, white = misfit["covariance"], misfit["reduced_chi_square"], misfit["whiteness"]
    lines = ["", "## Misfit", "",
             f"- standard errors: {cov['kind']} ({cov['n_clusters']} bands, bandwidth {cov['bandwidth_speeds']} "
             f"speeds), widened {misfit['scale_factor']:.3g} times (the Birge ratio); 95 % intervals with "
             f"Student's t, {cov['t_dof']} degrees of freedom (t = {cov['t_95']:.3g})",
             "- reduced chi-square of the FRF lines against the noise the coherence implies: "
             + (f"**{chi2:.3g}** over {misfit['n_lines']} lines (1 when the model holds)" if chi2 is not None
                else "not available (no noise reference: one average per FRF, or unknown averages)")]
    if white and white["p_value"] is not None:
        lines.append(f"- whiteness over speed of the residual scores: lag-1 autocorrelation "
                     f"{white['lag1_autocorrelation']:.3f} over {white['n_pairs']} pairs, p = {white['p_value']:.3g}")
    if misfit["warning"]:
        lines += ["", f"**Warning**: {misfit['warning']}."]
    return lines


def write_calibration(out_dir: str | os.PathLike[str], cal) -> dict[str, Any]:
    """Write ``fitted.yaml``, ``calibration.json``, ``report.md`` and the PNGs into ``out_dir``; return the payload."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    payload = calibration_payload(cal)
    with atomic_path(out / "fitted.yaml") as tmp:
        tmp.write_text(fitted_yaml(cal), encoding="utf-8")
    with atomic_path(out / "calibration.json") as tmp:
        tmp.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    pngs = _plots(out, cal)
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(_markdown(payload, pngs), encoding="utf-8")
    return payload
