"""The ``hdd-spindle-rig`` command line: its parser, the checks of its options, one-line errors and exit
codes (the package's ``main`` starts the rig's node starter first for ``run``, then calls :func:`main`
here). The subcommands are in :mod:`.model_commands`, :mod:`.rig_commands` and :mod:`.offline_commands`."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from typing import Sequence

from ..threads import default_to_single_thread

default_to_single_thread()   # before numpy loads OpenBLAS (hdd_spindle_sim.threads)

from ..config import parse_number, parse_rpm  # noqa: E402
from ..errors import ConfigError, SpindleSimError  # noqa: E402
from ..io.atomic import check_output_dir, check_output_file  # noqa: E402
from .common import MAX_POINTS, PROG  # noqa: E402
from .model_commands import cmd_bearing, cmd_campbell, cmd_frf, cmd_modes, cmd_runout  # noqa: E402
from .offline_commands import cmd_analyze, cmd_calibrate, cmd_study, setting_options  # noqa: E402
from .rig_commands import cmd_play, cmd_run, cmd_view  # noqa: E402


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
    setting_options(p)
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
