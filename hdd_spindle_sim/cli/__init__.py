"""``hdd-spindle-rig``: the spindle model, the analyses and the virtual rig from the command line.

Commands (each takes a config YAML and ``--set SECTION.KEY=VALUE`` overrides)::

    hdd-spindle-rig modes    CONFIG --rpm R [--fixed-hub] [--json] [--max-frequency-hz F]
    hdd-spindle-rig campbell CONFIG --rpm START:STOP:STEP [--json] [--png FILE]
    hdd-spindle-rig frf      CONFIG --rpm R [--json] [--png FILE] [--max-frequency-hz F] [--n-freq N]
    hdd-spindle-rig bearing  CONFIG --rpm R [--json] [--png FILE]   (fdb: the coefficients at R)
    hdd-spindle-rig runout   CONFIG --rpm R [--json]   (steady-state RRO orders and NRRO lines, from the model)
    hdd-spindle-rig run      CONFIG --out DIR        (the whole ROS 2 rig: sweep, bag, .rrd, plots, report)
    hdd-spindle-rig analyze  BAG --out DIR [--window W] [--record-length-s S] [--impacts-per-step N] ...
                                                     (offline replay of a bag through the same analysis)
    hdd-spindle-rig calibrate CONFIG --measured PATH --fit KEY[=LOW:HIGH][,KEY...] --out DIR [--json]
    hdd-spindle-rig study    STUDY.yaml --out DIR [--workers N | --scheduler ADDRESS] [--json]
                                                     (tolerance Monte Carlo, Sobol, grid, optimisation on Dask)
    hdd-spindle-rig play     BAG [--rate R] [--topics T ...] [--loop]   (a bag onto its ROS topics + /clock)
    hdd-spindle-rig view     BAG --out FILE.rrd [--detail-s S] [--envelope-s S] [--frames-per-impact N]
                                                     (the Rerun view of a rig bag, as the run writes rig.rrd)

``--json`` prints machine-readable results whose field names carry their units (``frequency_hz``,
``speed_rpm``, ``damping_ratio``). A user's mistake prints one line, ``hdd-spindle-rig: error: ...``,
and exits with status 2; no traceback.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Iterator, Sequence


def _wants_fork_starter(argv: Sequence[str]) -> bool:
    """Whether ``argv`` reads as ``run ...`` with the fork starter (no ``--nodes``, or ``--nodes fork``);
    only a guess ahead of the parser, which decides (a wrong guess costs a starter that is ended)."""
    if not argv or argv[0] != "run" or "-h" in argv or "--help" in argv:
        return False
    for i, word in enumerate(argv):
        if word == "--nodes":
            return argv[i + 1:i + 2] == ["fork"]
        if word.startswith("--nodes="):
            return word == "--nodes=fork"
    return True


@contextlib.contextmanager
def starter_ended_on_error(starter) -> Iterator[None]:
    """End the fork node ``starter`` (None: none) if the block raises, e.g. an import that fails before
    the run could take the starter over."""
    try:
        yield
    except BaseException:
        if starter is not None:
            starter.close()
        raise


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hdd-spindle-rig``; returns the exit status. For ``run`` the rig's fork starter is
    spawned before anything else is imported (its imports, the longest part of the rig's start-up,
    then run beside the CLI's own, rig/node_processes.NodeStarter.spawn); the subcommands, their
    parser and their errors are in :mod:`.commands`."""
    as_program, argv = argv is None, list(sys.argv[1:] if argv is None else argv)
    starter = None
    if _wants_fork_starter(argv):
        from ..rig.node_processes import NodeStarter

        starter = NodeStarter.spawn()
    with starter_ended_on_error(starter):
        from .commands import main as run_command
    return run_command(argv, early_starter=starter, as_program=as_program)
