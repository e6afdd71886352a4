"""Benchmark: the rig's start-up, and the whole ``hdd-spindle-rig run`` command, side by side with another
source tree of the package (``--before-tree DIR``: a checkout's ``hdd_spindle_sim`` with its generated
``msg``/``srv``/``action`` modules, put first on PYTHONPATH), alternating the two, ``--repeats`` times.

Each run is the CLI's whole command on the config (default: Example 2) in a process of its own, timed
from outside (``command``), with the report's own figures: the launcher's clock from the start of its
supervise phase to the sweep's first status (``start-up``) and to the end (``wall_s``, the real-time
factor's denominator), the time the fork starter ran before that clock started
(``starter_head_start_s``: its imports, beside the CLI's own; in the command's time, not in
``wall_s``) and how long the CLI's process had run when the clock started (``process_age_at_start_s``;
either is reported only by a tree that has it). Load averages are printed with every run.
Run: tools/env.sh python bench/bench_startup.py --before-tree DIR [--repeats 3] [--config FILE] [--set k=v ...]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def run_once(tree: str | None, config: str, overrides: list[str]) -> dict:
    out = tempfile.mkdtemp(prefix="bench_startup_")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if tree:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
    cmd = [sys.executable, "-m", "hdd_spindle_sim", "run", config, "--out", out, "--no-progress",
           *[a for o in overrides for a in ("--set", o)]]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    command_s = time.monotonic() - t0
    if proc.returncode != 0:
        raise SystemExit(f"bench_startup: {' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-500:]}")
    stats = json.loads((Path(out) / "report.json").read_text())["stats"]
    return {"command": command_s, "startup": stats["startup_wall_s"], "wall": stats["wall_s"],
            "rtf": stats["real_time_factor"], "head_start": stats.get("starter_head_start_s"),
            "cli": stats.get("process_age_at_start_s"), "out": out}


def _shown(value: float | None) -> str:
    return "   -  " if value is None else f"{value:6.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before-tree", required=True, metavar="DIR", help="directory holding the other hdd_spindle_sim")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--config", default=str(ROOT / "config" / "paper_example2.yaml"))
    parser.add_argument("--set", action="append", default=[], dest="overrides", help="config override")
    args = parser.parse_args()
    variants = {"before": args.before_tree, "after": None}
    results: dict[str, list[dict]] = {name: [] for name in variants}
    print(f"{'variant':<7} {'command':>7} {'cli':>6} {'head':>6} {'start-up':>8} {'wall_s':>6} {'RTF':>6}  load before / after  out")
    for _ in range(args.repeats):
        for name, tree in variants.items():
            load = load_average()
            r = run_once(tree, args.config, args.overrides)
            results[name].append(r)
            print(f"{name:<7} {r['command']:7.2f} {_shown(r['cli'])} {_shown(r['head_start'])} {r['startup']:8.2f} "
                  f"{r['wall']:6.2f} {r['rtf']:6.1f}  {load} / {load_average()}  {r['out']}")
    med = {name: {k: statistics.median(r[k] for r in rs) for k in ("command", "startup", "wall", "rtf")}
           for name, rs in results.items()}
    print()
    for name, m in med.items():
        print(f"{name:<7} median: command {m['command']:.2f} s, start-up {m['startup']:.2f} s, wall_s {m['wall']:.2f} s, "
              f"real-time factor {m['rtf']:.1f}")
    b, a = med["before"], med["after"]
    print(f"before / after: command x{b['command'] / a['command']:.2f}, start-up x{b['startup'] / a['startup']:.2f}, "
          f"real-time factor x{a['rtf'] / b['rtf']:.2f}")


if __name__ == "__main__":
    main()
