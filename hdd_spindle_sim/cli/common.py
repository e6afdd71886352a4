"""What the ``hdd-spindle-rig`` subcommands share: the program's name, the config of a command line (its
``--set`` overrides applied), the model, the bearing lines and the ``--json``-or-text output."""

from __future__ import annotations

import argparse
import json
import sys

from ..config import MAX_SPEEDS, SpindleConfig, load_config

PROG = "hdd-spindle-rig"
MAX_POINTS = MAX_SPEEDS   # speeds of --rpm START:STOP:STEP, lines of --n-freq: beyond this a run takes minutes


def config_of(args: argparse.Namespace) -> SpindleConfig:
    """The config of ``args.config`` with the command line's ``--set`` overrides."""
    return load_config(args.config, list(args.set or []))


def model_of(cfg: SpindleConfig, fixed_hub: bool = False):
    """The assembled spindle model of ``cfg`` (``fixed_hub``: the disks on a hub that does not move)."""
    from ..model.spindle import assemble_spindle

    model = assemble_spindle(cfg)
    return model.fixed_hub() if fixed_hub else model


def bearing_lines_fn(cfg: SpindleConfig):
    """speed [rad/s] -> the bearing waviness lines of ``cfg`` (eq. 22-28), for the plots."""
    from ..model.bearings import line_frequencies

    return lambda speed: line_frequencies(cfg, speed)


def emit(args: argparse.Namespace, payload: dict, text_lines: list[str]) -> None:
    """Print ``payload`` as JSON with ``--json``, else the text lines."""
    if args.json:
        json.dump(payload, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write("\n".join(text_lines) + "\n")
