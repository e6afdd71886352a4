"""The offline subcommands on recorded data: ``analyze`` (a bag through the rig's analysis, with the FRF
settings as options), ``calibrate`` (config keys fitted to measured FRFs) and ``study`` (design studies on
Dask)."""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path
from typing import Any

from .. import units
from ..config import parse_number
from ..config.frf_settings import SETTING_FIELDS, FrfSettingsWarning, deprecated_name
from ..errors import ConfigError
from .common import config_of, emit


def topic_names(pairs: list[str] | None, extra: tuple[str, ...] = ()) -> dict[str, str] | None:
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


def setting_options(p: argparse.ArgumentParser) -> None:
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

    frfs = analyze_bag(args.bag, args.out, topics=topic_names(args.topic), settings=_frf_settings(args),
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


def cmd_calibrate(args: argparse.Namespace) -> int:
    from ..calibrate.calibration import calibrate_command

    return calibrate_command(config_of(args), args.measured, args.fit, args.out, topics=topic_names(args.topic, ("frf",)),
                             residuals=args.residuals, n_starts=args.starts, json_output=args.json)


def cmd_study(args: argparse.Namespace) -> int:
    from ..study.run import run_study

    result = run_study(args.study, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress)
    emit(args, result.summary, [f"{args.study}: {result.summary['n_samples']} samples "
                                 f"({result.n_computed} computed now) in {result.out_dir}"]
          + [f"  {p}" for p in result.files])
    return 0
