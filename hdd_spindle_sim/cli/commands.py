"""The ``hdd-spindle-rig`` subcommands: argument parsing, one-line errors, exit codes (the package's
``main`` starts the rig's node starter first for ``run``, then calls :func:`main` here)."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from pathlib import Path
from typing import Any, Sequence

from ..threads import default_to_single_thread

default_to_single_thread()   # before numpy loads OpenBLAS (hdd_spindle_sim.threads)

import numpy as np  # noqa: E402

from .. import units
from ..config import MAX_SPEEDS, SpindleConfig, load_config, parse_number, parse_rpm, parse_rpm_range
from ..config.frf_settings import SETTING_FIELDS, FrfSettingsWarning, deprecated_name
from ..errors import ConfigError, SpindleSimError
from ..io.atomic import check_output_dir, check_output_file

PROG = "hdd-spindle-rig"
MAX_POINTS = MAX_SPEEDS   # speeds of --rpm START:STOP:STEP, lines of --n-freq: beyond this a run takes minutes


def _config(args: argparse.Namespace) -> SpindleConfig:
    return load_config(args.config, list(args.set or []))


def _model(cfg: SpindleConfig, fixed_hub: bool = False):
    from ..model.spindle import assemble_spindle

    model = assemble_spindle(cfg)
    return model.fixed_hub() if fixed_hub else model


def _bearing_lines_fn(cfg: SpindleConfig):
    from ..model.bearings import line_frequencies

    return lambda speed: line_frequencies(cfg, speed)


def _emit(args: argparse.Namespace, payload: dict, text_lines: list[str]) -> None:
    if args.json:
        json.dump(payload, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write("\n".join(text_lines) + "\n")


def cmd_modes(args: argparse.Namespace) -> None:
    from ..solve.modal import modes

    cfg = _config(args)
    speed = units.rpm_to_rad_s(args.rpm)
    md = modes(_model(cfg, args.fixed_hub), speed, max_frequency_hz=args.max_frequency_hz)
    rows = [{"frequency_hz": float(f), "damping_ratio": float(z), "log_decrement": float(d), "label": lab,
             "family": fam, "group": grp, "direction": dr, "hub_energy_fraction": float(h)}
            for f, z, d, lab, fam, grp, dr, h in zip(md.frequency_hz, md.damping_ratio, md.log_decrement, md.labels,
                                                     md.family, md.group, md.direction, md.hub_energy_fraction)]
    text = [f"{cfg.name}: modes at {args.rpm:g} rpm{' (fixed hub)' if args.fixed_hub else ''}",
            f"{'frequency_hz':>13} {'damping_ratio':>13} {'log_decrement':>13}  label"]
    text += [f"{r['frequency_hz']:13.2f} {r['damping_ratio']:13.5f} {r['log_decrement']:13.5f}  {r['label']}"
             + ("  (unstable)" if r["damping_ratio"] < 0 else "") for r in rows]
    _emit(args, {"config": cfg.name, "speed_rpm": args.rpm, "fixed_hub": args.fixed_hub, "modes": rows}, text)


def cmd_campbell(args: argparse.Namespace) -> None:
    from ..io.plots import plot_campbell
    from ..solve.campbell import campbell

    cfg = _config(args)
    speeds_rpm = parse_rpm_range(args.rpm, "--rpm")
    result = campbell(_model(cfg), units.rpm_to_rad_s(speeds_rpm), max_frequency_hz=args.max_frequency_hz)
    if args.png:
        plot_campbell(args.png, result, bearing_lines_fn=_bearing_lines_fn(cfg), title=f"{cfg.name}: Campbell diagram",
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
    _emit(args, {"config": cfg.name, "speed_rpm": speeds_rpm.tolist(), "stability": stability, "points": rows}, text)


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

    cfg = _config(args)
    model = _model(cfg)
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
    _emit(args, payload, text)


def cmd_bearing(args: argparse.Namespace) -> None:
    from ..io.plots import plot_bearing_lines
    from ..model.bearings import defect_frequencies

    cfg = _config(args)
    speed = units.rpm_to_rad_s(args.rpm)
    if cfg.bearings.type == "fdb":
        _fluid_bearing(args, cfg, speed)
        return
    d = defect_frequencies(cfg.bearings, speed)
    lines = d.lines(("outer_backward", "outer_forward", "ball_backward", "ball_forward", "inner"),
                    cfg.waviness.n_harmonics)
    if args.png:
        plot_bearing_lines(args.png, np.linspace(0.0, max(speed, 1.0), 50), _bearing_lines_fn(cfg),
                           title=f"{cfg.name}: bearing defect frequencies")
    fields = {name: float(getattr(d, name)) for name in
              ("rotation_hz", "cage_hz", "outer_race_vs_cage_hz", "ball_spin_hz")}
    rows = [{"name": ln.name, "frequency_hz": ln.frequency_hz,
             "direction": {1: "forward", -1: "backward", 0: ""}[ln.direction]} for ln in lines]
    text = [f"{cfg.name}: bearing frequencies at {args.rpm:g} rpm (outer race rotating, inner fixed)"]
    text += [f"  {k:<24} {v:10.2f} Hz" for k, v in fields.items()]
    text += [f"  {r['name']:<24} {r['frequency_hz']:10.2f} Hz  {r['direction']}" for r in rows]
    _emit(args, {"config": cfg.name, "speed_rpm": args.rpm, **fields, "lines": rows}, text)


def _fluid_bearing(args: argparse.Namespace, cfg: SpindleConfig, speed: float) -> None:
    """``bearing`` with ``bearings.type: fdb``: the journals' and thrust bearing's coefficients at the speed
    (and, with ``--png``, against speed over the table)."""
    from ..io.plots import plot_fluid_bearing_coefficients

    fluid = _model(cfg).fluid
    tables = fluid.coefficients(speed).as_tables()
    if args.png:
        grid = np.linspace(fluid.speed_grid_rad_s[0], fluid.speed_grid_rad_s[-1], 60)
        plot_fluid_bearing_coefficients(args.png, grid, [fluid.coefficients(w).as_tables() for w in grid],
                                        title=f"{cfg.name}: fluid-dynamic bearing coefficients")
    text = [f"{cfg.name}: fluid-dynamic bearings at {args.rpm:g} rpm (force on the hub -(K q + C q'))"]
    for name, row in tables.items():
        text.append(f"  {name}: " + ", ".join(f"{k} {v:.4g}" for k, v in row.items()))
    _emit(args, {"config": cfg.name, "speed_rpm": args.rpm, "type": "fdb", **tables}, text)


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

    cfg = _config(args)
    pred = predict_runout(_model(cfg), units.rpm_to_rad_s(args.rpm))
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
    _emit(args, {"config": cfg.name, "speed_rpm": args.rpm, "runout": rows}, text)


def cmd_run(args: argparse.Namespace) -> int:
    from ..rig.node_processes import NodeStarter

    # the fork starter first (spawned by the package's main before these imports, else now): its imports
    # (rclpy, the nodes, the model) run beside the launcher's own and the config's checks, on the other
    # core; run_rig gives it the run, or ends it if the run is refused
    starter, args.early_starter = getattr(args, "early_starter", None), None
    if starter is None and args.nodes == "fork":
        starter = NodeStarter.spawn()
    try:
        from ..rig.launcher import run_rig
    except BaseException:
        if starter is not None:
            starter.close()
        raise
    result = run_rig(args.config, args.out, overrides=list(args.set or []), progress=not args.no_progress,
                     ros_domain_id=args.ros_domain_id, respawn=("analyzer",) if args.respawn_analyzer else (),
                     start_nodes=args.nodes, starter=starter)
    _print_run_summary(result.out_dir, result.report)
    return 0


def _print_run_summary(out_dir, report: dict) -> None:
    stats = report.get("stats", {})
    window = report.get("safe_window") or {}
    ranges = ", ".join(f"{a:.0f}-{b:.0f} rpm" for a, b in window.get("safe_ranges_rpm", [])) or "none"
    print(f"{report['config_name']}: {report['n_steps']} of {report['n_steps_planned']} steps, "
          f"{stats.get('sim_time_s', 0.0):.1f} s simulated in {stats.get('wall_s', 0.0):.1f} s "
          f"(real-time factor {stats.get('real_time_factor', 0.0):.1f}, sweep phase "
          f"{stats.get('sweep_real_time_factor', 0.0):.1f})")
    print(f"safe operating window (model, {window.get('margin', '')}): {ranges}")
    for row in (report.get("stability") or {}).get("unstable_steps", []):   # fluid-dynamic bearings
        print(f"unstable: step_index {row['step_index']} ({row['speed_rpm']:.0f} rpm, "
              f"{'run' if row['run'] else 'not run'}): {row['mode_label']} grows at {row['frequency_hz']:.1f} Hz")
    if report.get("message"):
        print(report["message"])
    for name in ("bag", "rig.rrd", "waterfall.png", "campbell.png", "modes.png", "report.md", "report.json"):
        if (Path(out_dir) / name).exists():   # modes.png: only with frf.modal_fit
            print(f"  {out_dir}/{name}")


def _topics(pairs: list[str] | None, extra: tuple[str, ...] = ()) -> dict[str, str] | None:
    from ..analysis.spinup import TOPICS

    if not pairs:
        return None
    topics = {}
    kinds = (*TOPICS, *extra)
    for text in pairs:
        kind, _, name = text.partition("=")
        if kind not in kinds or not name.startswith("/"):
            raise ConfigError(f"--topic {text!r}: must be KIND=/topic with KIND one of {', '.join(kinds)}")
        topics[kind] = name
    return topics


def _setting_options(p: argparse.ArgumentParser) -> None:
    """The ``analyze`` options of the FRF settings: one per field of FrfSettings (``--NAME``, a flag
    ``--no-NAME`` for a setting that is on by default), and one per deprecated alias."""
    for f in SETTING_FIELDS:
        m, dashed = f.metadata, f.name.replace("_", "-")
        text = m["description"] + (f" [{m['unit']}]" if m["unit"] else "") + "; default: the bag's"
        if isinstance(f.default, bool):
            text = ("do not " if f.default else "") + text
            p.add_argument(f"--no-{dashed}" if f.default else f"--{dashed}", dest=f.name, action="store_const",
                           const=not f.default, default=None, help=text)
            continue
        metavar = None if m["choices"] else ("S" if m["unit"] == "s" else "N" if isinstance(f.default, int) else "V")
        p.add_argument(f"--{dashed}", dest=f.name, choices=m["choices"], metavar=metavar, default=None, help=text)
        for alias in m["aliases"]:
            p.add_argument(f"--{alias.replace('_', '-')}", dest=alias, metavar=metavar, default=None,
                           help=f"deprecated: --{dashed}")


def _frf_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The FRF settings given as ``analyze`` options, in wire form (checked by FrfSettings)."""
    out: dict[str, Any] = {}
    for f in SETTING_FIELDS:
        option = "--" + f.name.replace("_", "-")
        for alias in f.metadata["aliases"]:
            text = getattr(args, alias)
            if text is None:
                continue
            warnings.warn(FrfSettingsWarning("option " + deprecated_name("--" + alias.replace("_", "-"), option)))
            if getattr(args, f.name) not in (None, text):
                raise ConfigError(f"--{alias.replace('_', '-')}={text!r}: a deprecated name of {option}="
                                  f"{getattr(args, f.name)!r}; give {option} only")
            setattr(args, f.name, text)
        value = getattr(args, f.name)
        if value is None:
            continue
        numeric = isinstance(value, str) and not f.metadata["choices"]
        out[f.name] = parse_number(value, option, whole=isinstance(f.default, int)) if numeric else value
    return out


def cmd_analyze(args: argparse.Namespace) -> int:
    from ..rig.replay import analyze_bag
    from ..analysis.waterfall import build_waterfall
    from ..io.export import write_frf_csv, write_waterfall_uff

    frfs = analyze_bag(args.bag, args.out, topics=_topics(args.topic), settings=_frf_settings(args),
                       runout_uff=args.uff, runout_csv=args.csv)
    out = Path(args.out)
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    if "runout" in report:   # a runout sweep: no FRFs
        print(f"{args.bag}: runout of {report['n_steps']} steps ({len(report['runout'])} step-sensor results); "
              f"report in {out}")
        if args.csv:
            from ..io.export import write_runout_csv

            print(f"  CSV (one line per step and sensor): {write_runout_csv(out / 'runout.csv', report['runout'])}")
            from ..rig.replay import RUNOUT_SPECTRA_CSV

            print(f"  CSV NRRO spectra (one file per step): {out / RUNOUT_SPECTRA_CSV}")
        if args.uff:
            from ..rig.replay import RUNOUT_UFF

            print(f"  UFF 58 (NRRO spectrum and RRO orders per step and sensor): {out / RUNOUT_UFF}")
    else:
        print(f"{args.bag}: {len(frfs)} step FRFs; waterfall, Campbell and report in {out}")
    if report["exit_status"] != "ok":
        warnings.warn(f"report status {report['exit_status']!r}: {report['message']}")
    if frfs and args.uff:
        path = write_waterfall_uff(out / "frfs.uff", build_waterfall(frfs))
        print(f"  UFF 58 (FRF and coherence per step): {path}")
    if frfs and args.csv:
        for step in frfs:
            est = step.estimate
            write_frf_csv(out / "csv" / f"step_{step.step_index:04d}_{units.rad_s_to_rpm(step.speed_rad_s):.0f}rpm.csv",
                          est.frequency_hz, est.H[0, 0], coherence=est.coherence[0, 0], frf_quantity=est.frf_quantity)
        print(f"  CSV (one file per step): {out / 'csv'}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from ..rig.rerun_export import bag_to_rrd

    options = {k: v for k, v in (("detail_s", args.detail_s), ("envelope_s", args.envelope_s),
                                 ("frames_per_impact", args.frames_per_impact)) if v is not None}
    bar = None

    def progress(fraction: float) -> None:   # the bar appears once the bag reads (no bar before an error)
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=100, unit="%", desc="rig.rrd", mininterval=0.1 if sys.stderr.isatty() else 10.0)
        bar.n = round(100 * fraction)
        bar.update(0)

    try:
        try:   # rclpy's decoder where ROS is installed (12x faster), else the schema-driven one
            from ..nodes._bag_decode import ros_messages as decoder
        except ImportError:
            decoder = None
        path = bag_to_rrd(args.bag, args.rrd_out, progress=progress if args.progress else None, decoder=decoder,
                          **options)
    finally:
        if bar is not None:
            bar.close()
    print(f"{args.bag}: Rerun view in {path} (open it with: rerun {path})")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from ..calibrate.calibration import calibrate_command

    return calibrate_command(_config(args), args.measured, args.fit, args.out, topics=_topics(args.topic, ("frf",)),
                             residuals=args.residuals, n_starts=args.starts, json_output=args.json)


def cmd_study(args: argparse.Namespace) -> int:
    from ..study.run import run_study

    result = run_study(args.study, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress)
    _emit(args, result.summary, [f"{args.study}: {result.summary['n_samples']} samples "
                                 f"({result.n_computed} computed now) in {result.out_dir}"]
          + [f"  {p}" for p in result.files])
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    from ..nodes.player import play

    play(args.bag, rate=args.rate, topics=args.topics, loop=args.loop, topic_pairs=args.topic,
         clock_hz=args.clock_hz, ack_topics=args.ack_topic)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Virtual HDD spindle test rig (Yang & Chen 2002).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def with_config(name: str, help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("config", metavar="CONFIG", help="config YAML (e.g. config/paper_example1.yaml)")
        p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a config value")
        return p

    def model_command(name: str, help_text: str, func, *, rpm_metavar: str = "RPM", max_frequency_hz: str | None,
                      png: bool = True) -> argparse.ArgumentParser:
        p = with_config(name, help_text)
        p.add_argument("--rpm", type=str, required=True, metavar=rpm_metavar)
        if max_frequency_hz is not None:
            p.add_argument("--max-frequency-hz", type=str, default=max_frequency_hz)
        p.add_argument("--json", action="store_true", help="machine-readable output (units in the field names)")
        if png:
            p.add_argument("--png", metavar="FILE", help="also write a PNG plot")
        p.set_defaults(func=func)
        return p

    p = model_command("modes", "complex modes at one speed, labelled", cmd_modes, max_frequency_hz="10000",
                      png=False)
    p.add_argument("--fixed-hub", action="store_true", help="disks clamped on a hub that does not move")
    model_command("campbell", "Campbell diagram over a speed range", cmd_campbell, rpm_metavar="START:STOP:STEP",
                  max_frequency_hz="2500")
    p = model_command("frf", "analytic FRF hammer -> vibrometer (top disk rim) at one speed", cmd_frf,
                      max_frequency_hz="2500")
    p.add_argument("--n-freq", type=str, default="2500")
    model_command("bearing", "bearing defect frequencies at one speed (eq. 22-28); with bearings.type fdb the "
                  "journals' and thrust bearing's coefficients", cmd_bearing, max_frequency_hz=None)
    model_command("runout", "predicted steady-state runout at one speed: RRO orders and NRRO lines per sensor",
                  cmd_runout, max_frequency_hz=None, png=False)

    p = with_config("run", "run the whole ROS 2 rig on a config: sweep, bag, .rrd, plots, report")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--respawn-analyzer", action="store_true",
                   help="restart the analyzer if it dies (up to 3 times); it rejoins the run in progress")
    p.add_argument("--ros-domain-id", type=str, default=None, metavar="ID",
                   help="ROS_DOMAIN_ID of the nodes, to watch the run with ROS tools (default: a free one)")
    p.add_argument("--nodes", default=None, metavar="HOW",
                   help="how the nodes run: fork (default: a process each, forked from one that did the imports), "
                        "exec (a python -m process each, as ros2 run) or composed (all in one process, one executor)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("analyze", help="replay a bag offline through the analysis",
                       description="replay a bag offline through the analysis")
    p.add_argument("bag", metavar="BAG")
    p.add_argument("--out", required=True, metavar="DIR")
    _setting_options(p)
    p.add_argument("--topic", action="append", metavar="KIND=/NAME",
                   help="topic names of a bag from another rig, KIND in force, ldv, state, status")
    p.add_argument("--uff", action="store_true",
                   help="also export the FRFs (a runout sweep: the NRRO spectra and RRO orders) as Universal File Format 58")
    p.add_argument("--csv", action="store_true",
                   help="also export each step's FRF as CSV (a runout sweep: runout.csv and each step's NRRO spectra)")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("view", help="build the Rerun view (.rrd) of a rig bag",
                       description="build the Rerun view (.rrd) of a rig bag, as a run writes its rig.rrd")
    p.add_argument("bag", metavar="BAG")
    p.add_argument("--out", required=True, metavar="FILE.rrd", dest="rrd_out")
    p.add_argument("--detail-s", metavar="S", default=None,
                   help="LDV kept at the full rate after each impact [s] (default: the FRF record, at most 0.2)")
    p.add_argument("--envelope-s", metavar="S", default=None, help="bin of the min/max envelope elsewhere [s] "
                   "(default 0.002)")
    p.add_argument("--frames-per-impact", metavar="N", default=None, help="3D frames of the disk stack per "
                   "impact (default 8; 0 = none)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=cmd_view)

    p = with_config("calibrate", "fit config keys to measured FRFs (bag, UFF 58 or CSV), with standard errors")
    p.add_argument("--measured", required=True, metavar="PATH", help="bag with /frf, UFF 58 file or CSV file/directory")
    p.add_argument("--fit", required=True, metavar="KEY[=LOW:HIGH][,KEY...]", help="config keys to fit (as --set)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--topic", action="append", metavar="KIND=/NAME", help="bag topic names, KIND in frf, force, ...")
    p.add_argument("--residuals", default="poles,frf", help="poles and/or frf (default: both)")
    p.add_argument("--starts", default="4", metavar="N", help="multi-start: points screened (default 4)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("study", help="design study on Dask: Monte Carlo, Sobol, grid or optimisation",
                       description="design study on Dask: Monte Carlo, Sobol, grid or optimisation")
    p.add_argument("study", metavar="STUDY.yaml")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--workers", type=str, default=None, metavar="N", help="local worker processes (default: cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="attach to a Dask scheduler tcp://host:8786")
    p.add_argument("--json", action="store_true", help="print summary.json")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("play", help="play a bag onto its ROS topics as ros2 bag play does, publishing /clock",
                       description="play a bag onto its ROS topics as ros2 bag play does, publishing /clock")
    p.add_argument("bag", metavar="BAG")
    p.add_argument("--rate", default="1.0", help="playback rate (2 = twice as fast as recorded)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these bag topics")
    p.add_argument("--loop", action="store_true", help="start over at the end of the bag")
    p.add_argument("--topic", action="append", metavar="KIND=/NAME",
                   help="play the bag's /NAME onto the rig topic of KIND (force, ldv, state, status), as in analyze")
    p.add_argument("--clock-hz", default="100", help="/clock publications per second (0: the bag's own /clock)")
    p.add_argument("--ack-topic", action="append", metavar="TOPIC",
                   help="wait for a consumer's LDV acknowledgements, e.g. /analyzer/ldv_ack (no block is lost)")
    p.set_defaults(func=cmd_play)
    return parser


def _normalise(args: argparse.Namespace) -> None:
    """Turn the string options into checked numbers (one-line errors naming the option)."""
    if getattr(args, "rpm", None) is not None and args.command != "campbell":
        args.rpm = parse_rpm(args.rpm, "--rpm")
    if getattr(args, "max_frequency_hz", None) is not None:
        args.max_frequency_hz = parse_number(args.max_frequency_hz, "--max-frequency-hz", gt=0)
    if getattr(args, "n_freq", None) is not None:
        args.n_freq = parse_number(args.n_freq, "--n-freq", whole=True, gt=0, le=MAX_POINTS)
    if getattr(args, "workers", None) is not None:
        args.workers = parse_number(args.workers, "--workers", whole=True, gt=0)
    if getattr(args, "rate", None) is not None:
        args.rate = parse_number(args.rate, "--rate", gt=0)
    if getattr(args, "clock_hz", None) is not None:
        args.clock_hz = parse_number(args.clock_hz, "--clock-hz", ge=0)
    if getattr(args, "ros_domain_id", None) is not None:
        args.ros_domain_id = parse_number(args.ros_domain_id, "--ros-domain-id", whole=True, ge=0, le=232,
                                          allowed="a whole number in 0..232")
    if args.command == "run":
        from ..rig.node_processes import DEFAULT_STARTER, STARTERS

        args.nodes = DEFAULT_STARTER if args.nodes is None else args.nodes
        if args.nodes not in STARTERS:
            raise ConfigError(f"--nodes={args.nodes!r}: must be one of {', '.join(STARTERS)}")
    for name in ("detail_s", "envelope_s"):
        if getattr(args, name, None) is not None:
            setattr(args, name, parse_number(getattr(args, name), f"--{name.replace('_', '-')}", gt=0))
    if getattr(args, "frames_per_impact", None) is not None:
        args.frames_per_impact = parse_number(args.frames_per_impact, "--frames-per-impact", whole=True, ge=0,
                                              le=1000, allowed="a whole number in 0..1000")
    if getattr(args, "rrd_out", None):
        check_output_file(args.rrd_out, "--out")
    if getattr(args, "png", None):   # refuse a bad output path before computing anything
        check_output_file(args.png, "--png")
    if getattr(args, "out", None):
        check_output_dir(args.out, "--out")


def main(argv: Sequence[str] | None = None, *, early_starter=None, as_program: bool | None = None) -> int:
    """Run the command line ``argv``; returns the exit status. ``early_starter``: a fork node starter the
    caller spawned for a ``run`` (the package's main), given to it or, if the command is no run with
    the fork starter, ended. ``as_program`` (default: ``argv`` is None): this is the program itself,
    which a run ends without the interpreter's teardown."""
    as_program = argv is None if as_program is None else as_program
    args = None
    try:
        args = build_parser().parse_args(argv)
        args.early_starter = None
        if args.command == "run" and args.nodes in (None, "fork"):
            args.early_starter, early_starter = early_starter, None   # cmd_run takes it from there
        return _dispatch(args, as_program)
    finally:   # not this command line's, refused before cmd_run took it, or argparse's exit: ended
        for starter in (early_starter, getattr(args, "early_starter", None)):
            if starter is not None:
                starter.close()


def _dispatch(args: argparse.Namespace, as_program: bool) -> int:
    def one_line_warning(message, category, filename, lineno, file=None, line=None):
        print(f"{PROG}: warning: {message}", file=sys.stderr)

    try:
        _normalise(args)
        with warnings.catch_warnings():
            warnings.showwarning = one_line_warning   # e.g. a salvaged, truncated bag: one line, no source
            status = args.func(args)
    except SpindleSimError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:   # an output the early checks could not foresee (disk full, removed directory)
        where = f"{exc.filename!r}: " if exc.filename else ""
        print(f"{PROG}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    if as_program and args.func is cmd_run:   # the program itself, its run written and its processes ended
        _exit_without_teardown(int(status or 0))
    return int(status or 0)


def _exit_without_teardown(code: int) -> None:
    """End the ``run`` program now: its outputs are written and closed, its node processes and export
    waited for, no thread is left. The interpreter's teardown (the model, scipy, matplotlib) took another
    0.3 s at the end of every main job."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
