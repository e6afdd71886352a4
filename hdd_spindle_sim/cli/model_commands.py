"""The model's subcommands: ``modes``, ``campbell``, ``frf``, ``bearing`` and ``runout`` (eigenvalues,
receptances and steady-state runout of the assembled spindle, eq. 21/31, at the speeds given in rpm)."""

from __future__ import annotations

import argparse
import math

import numpy as np

from .. import units
from ..config import SpindleConfig, parse_rpm_range
from .common import bearing_lines_fn, config_of, emit, model_of


def cmd_modes(args: argparse.Namespace) -> None:
    from ..solve.modal import modes

    cfg = config_of(args)
    speed = units.rpm_to_rad_s(args.rpm)
    md = modes(model_of(cfg, args.fixed_hub), speed, max_frequency_hz=args.max_frequency_hz)
    rows = [{"frequency_hz": float(f), "damping_ratio": float(z), "log_decrement": float(d), "label": lab,
             "family": fam, "group": grp, "direction": dr, "hub_energy_fraction": float(h)}
            for f, z, d, lab, fam, grp, dr, h in zip(md.frequency_hz, md.damping_ratio, md.log_decrement, md.labels,
                                                     md.family, md.group, md.direction, md.hub_energy_fraction)]
    text = [f"{cfg.name}: modes at {args.rpm:g} rpm{' (fixed hub)' if args.fixed_hub else ''}",
            f"{'frequency_hz':>13} {'damping_ratio':>13} {'log_decrement':>13}  label"]
    text += [f"{r['frequency_hz']:13.2f} {r['damping_ratio']:13.5f} {r['log_decrement']:13.5f}  {r['label']}"
             + ("  (unstable)" if r["damping_ratio"] < 0 else "") for r in rows]
    emit(args, {"config": cfg.name, "speed_rpm": args.rpm, "fixed_hub": args.fixed_hub, "modes": rows}, text)


def cmd_campbell(args: argparse.Namespace) -> None:
    from ..io.plots import plot_campbell
    from ..solve.campbell import campbell

    cfg = config_of(args)
    speeds_rpm = parse_rpm_range(args.rpm, "--rpm")
    result = campbell(model_of(cfg), units.rpm_to_rad_s(speeds_rpm), max_frequency_hz=args.max_frequency_hz)
    if args.png:
        plot_campbell(args.png, result, bearing_lines_fn=bearing_lines_fn(cfg), title=f"{cfg.name}: Campbell diagram",
                      max_frequency_hz=args.max_frequency_hz)
    rows = [{"speed_rpm": units.reported_rpm(s), "frequency_hz": float(f), "damping_ratio": float(z),
             "log_decrement": float(d), "label": lab}
            for s, f, z, d, lab in zip(result.speed_rad_s, result.frequency_hz, result.damping_ratio,
                                       result.log_decrement, result.labels)]
    stability = _stability_payload(result.stability)
    text = [f"{cfg.name}: Campbell diagram, {len(speeds_rpm)} speeds, {len(rows)} points"
            + (f", written to {args.png}" if args.png else ""), _stability_text(stability),
            f"{'speed_rpm':>10} {'frequency_hz':>13} {'damping_ratio':>13} {'log_decrement':>13}  label"]
    text += [f"{r['speed_rpm']:10.1f} {r['frequency_hz']:13.2f} {r['damping_ratio']:13.5f} "
             f"{r['log_decrement']:13.5f}  {r['label']}" for r in rows]
    emit(args, {"config": cfg.name, "speed_rpm": speeds_rpm.tolist(), "stability": stability, "points": rows}, text)


def _stability_payload(onset) -> dict | None:
    """The ``stability`` block of ``campbell --json``: the first mode to lose stability, or None."""
    if onset is None:
        return None
    return {"onset_speed_rpm": float(units.rad_s_to_rpm(onset.speed_rad_s)),
            "whirl_frequency_hz": onset.whirl_frequency_hz, "mode_label": onset.mode_label,
            "unstable_at_first_speed": onset.below_first_speed}


def _stability_text(stability: dict | None) -> str:
    if stability is None:
        return "stable at every speed"
    where = (f"unstable from the first speed, {stability['onset_speed_rpm']:.1f} rpm"
             if stability["unstable_at_first_speed"] else f"onset of instability at {stability['onset_speed_rpm']:.1f} rpm")
    return f"{where}: {stability['mode_label']} whirling at {stability['whirl_frequency_hz']:.2f} Hz"


def cmd_frf(args: argparse.Namespace) -> None:
    from ..io.plots import plot_frf
    from ..solve.frf import frf, hammer_point, vibrometer_point
    from ..solve.modal import modes

    cfg = config_of(args)
    model = model_of(cfg)
    speed = units.rpm_to_rad_s(args.rpm)
    f = np.linspace(args.max_frequency_hz / args.n_freq, args.max_frequency_hz, args.n_freq)
    h = frf(model, speed, f).H[0, 0]
    md = modes(model, speed, max_frequency_hz=args.max_frequency_hz)
    peaks = [{"frequency_hz": float(fr), "label": lab} for fr, lab in zip(md.frequency_hz, md.labels)]
    hp, vp = hammer_point(model), vibrometer_point(model)
    point = lambda p: {"disk_index": p.disk_index, "radius_m": p.radius_m,  # noqa: E731
                       "angle_deg": math.degrees(p.angle_rad)}
    if args.png:
        plot_frf(args.png, f, {f"{args.rpm:g} rpm": h}, title=f"{cfg.name}: receptance, hammer -> LDV",
                 markers_hz=[(p["label"], p["frequency_hz"]) for p in peaks])
    payload = {"config": cfg.name, "speed_rpm": args.rpm, "input": point(hp), "output": point(vp),
               "frequency_hz": f.tolist(), "magnitude_m_per_n": np.abs(h).tolist(),
               "phase_deg": np.degrees(np.angle(h)).tolist(), "modes": peaks}
    i_max = int(np.argmax(np.abs(h)))
    text = [f"{cfg.name}: receptance FRF hammer -> vibrometer at {args.rpm:g} rpm, {args.n_freq} lines to "
            f"{args.max_frequency_hz:g} Hz" + (f", written to {args.png}" if args.png else ""),
            f"largest peak {np.abs(h[i_max]):.3e} m/N at {f[i_max]:.1f} Hz; modes in band:"]
    text += [f"  {p['frequency_hz']:9.2f} Hz  {p['label']}" for p in peaks]
    emit(args, payload, text)


def cmd_bearing(args: argparse.Namespace) -> None:
    from ..io.plots import plot_bearing_lines
    from ..model.bearings import defect_frequencies

    cfg = config_of(args)
    speed = units.rpm_to_rad_s(args.rpm)
    if cfg.bearings.type == "fdb":
        _fluid_bearing(args, cfg, speed)
        return
    d = defect_frequencies(cfg.bearings, speed)
    lines = d.lines(("outer_backward", "outer_forward", "ball_backward", "ball_forward", "inner"),
                    cfg.waviness.n_harmonics)
    if args.png:
        plot_bearing_lines(args.png, np.linspace(0.0, max(speed, 1.0), 50), bearing_lines_fn(cfg),
                           title=f"{cfg.name}: bearing defect frequencies")
    fields = {name: float(getattr(d, name)) for name in
              ("rotation_hz", "cage_hz", "outer_race_vs_cage_hz", "ball_spin_hz")}
    rows = [{"name": ln.name, "frequency_hz": ln.frequency_hz,
             "direction": {1: "forward", -1: "backward", 0: ""}[ln.direction]} for ln in lines]
    text = [f"{cfg.name}: bearing frequencies at {args.rpm:g} rpm (outer race rotating, inner fixed)"]
    text += [f"  {k:<24} {v:10.2f} Hz" for k, v in fields.items()]
    text += [f"  {r['name']:<24} {r['frequency_hz']:10.2f} Hz  {r['direction']}" for r in rows]
    emit(args, {"config": cfg.name, "speed_rpm": args.rpm, **fields, "lines": rows}, text)


def _fluid_bearing(args: argparse.Namespace, cfg: SpindleConfig, speed: float) -> None:
    """``bearing`` with ``bearings.type: fdb``: the journals' and thrust bearing's coefficients at the speed
    (and, with ``--png``, against speed over the table)."""
    from ..io.plots import plot_fluid_bearing_coefficients

    fluid = model_of(cfg).fluid
    tables = fluid.coefficients(speed).as_tables()
    if args.png:
        grid = np.linspace(fluid.speed_grid_rad_s[0], fluid.speed_grid_rad_s[-1], 60)
        plot_fluid_bearing_coefficients(args.png, grid, [fluid.coefficients(w).as_tables() for w in grid],
                                        title=f"{cfg.name}: fluid-dynamic bearing coefficients")
    text = [f"{cfg.name}: fluid-dynamic bearings at {args.rpm:g} rpm (force on the hub -(K q + C q'))"]
    for name, row in tables.items():
        text.append(f"  {name}: " + ", ".join(f"{k} {v:.4g}" for k, v in row.items()))
    emit(args, {"config": cfg.name, "speed_rpm": args.rpm, "type": "fdb", **tables}, text)


def _predicted_peak_to_peak(orders, samples_per_revolution: int) -> dict[str, float]:
    """The RRO p-p, with and without 1x, of predicted orders as an angle-locked record shows them."""
    from ..analysis.runout import rro_peak_to_peak

    c = np.zeros(max(o.order for o in orders), dtype=complex)
    for o in orders:
        c[o.order - 1] = o.phasor_m
    full, without_1x = rro_peak_to_peak(c, samples_per_revolution)
    return {"rro_peak_to_peak_m": full, "rro_peak_to_peak_without_1x_m": without_1x}


def cmd_runout(args: argparse.Namespace) -> None:
    from ..solve.runout_prediction import predict_runout

    cfg = config_of(args)
    pred = predict_runout(model_of(cfg), units.rpm_to_rad_s(args.rpm))
    polar = lambda c: {"amplitude_m": float(abs(c)), "phase_deg": float(np.degrees(np.angle(c)))}  # noqa: E731
    rows = [{"sensor": sensor, "speed_rpm": args.rpm,
             **_predicted_peak_to_peak(pred.orders[sensor], cfg.sweep.samples_per_revolution),
             "orders": [{"order": o.order, "amplitude_m": o.amplitude_m, "phase_deg": o.phase_deg,
                         "sources": {name: polar(c) for name, c in o.sources_m.items()}} for o in pred.orders[sensor]],
             "nrro_lines": [{"name": ln.name, "frequency_hz": ln.frequency_hz, "amplitude_m": ln.amplitude_m}
                            for ln in pred.lines[sensor]],
             **({"flutter_nrro_rms_m": pred.flutter_rms_m[sensor],
                 "flutter_nrro_3sigma_m": 3.0 * pred.flutter_rms_m[sensor]} if pred.flutter_rms_m else {})}
            for sensor in pred.orders]
    text = [f"{cfg.name}: predicted steady-state runout at {args.rpm:g} rpm "
            f"(spin {units.rad_s_to_hz(pred.speed_rad_s):.3f} Hz); amplitudes zero-to-peak, phases of a cosine "
            f"from the index"]
    for row in rows:
        text.append(f"  {row['sensor']}: RRO p-p {row['rro_peak_to_peak_m']:.4e} m "
                    f"({row['rro_peak_to_peak_without_1x_m']:.4e} m without 1x); orders")
        text += [f"    {o['order']:3d}x  {o['amplitude_m']:.4e} m  {o['phase_deg']:8.2f} deg" for o in row["orders"]]
        if row["nrro_lines"]:
            text.append(f"  {row['sensor']}: NRRO lines")
            text += [f"    {ln['name']:<22} {ln['frequency_hz']:9.2f} Hz  {ln['amplitude_m']:.4e} m"
                     for ln in row["nrro_lines"]]
        if "flutter_nrro_rms_m" in row:
            text.append(f"  {row['sensor']}: disk flutter NRRO rms {row['flutter_nrro_rms_m']:.4e} m "
                        f"(3 sigma {row['flutter_nrro_3sigma_m']:.4e} m)")
    emit(args, {"config": cfg.name, "speed_rpm": args.rpm, "runout": rows}, text)
