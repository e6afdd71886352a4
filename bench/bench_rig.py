"""Benchmark: the full Example 1 sweep (118 steps) through the rig graph with recording on.

Prints the real-time factor and each component's busy time (as measured by the nodes themselves)
as a share of the wall time. Run: tools/env.sh python bench/bench_rig.py [--out DIR] [--set k=v ...]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from hdd_spindle_sim.rig.launcher import run_rig

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "config" / "paper_example1.yaml"))
    parser.add_argument("--out", default=None)
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="bench_rig_")
    result = run_rig(args.config, out, overrides=args.overrides, progress=True)
    stats = result.report["stats"]
    print(f"steps: {result.report['n_steps']} of {result.report['n_steps_planned']}  out: {out}")
    print(f"wall {stats['wall_s']:.2f} s, simulated {stats['sim_time_s']:.2f} s, "
          f"real-time factor {stats['real_time_factor']:.2f}")
    print(f"start-up (processes, imports, discovery) {stats['startup_wall_s']:.2f} s; sweep {stats['sweep_wall_s']:.2f} s "
          f"wall -> sweep real-time factor {stats['sweep_real_time_factor']:.2f}")
    total_cpu = sum(stats["process_cpu_s"].values())
    print(f"CPU of the four node processes: {total_cpu:.2f} s on {os.cpu_count()} cores "
          f"({total_cpu / stats['wall_s']:.2f} cores busy on average)")
    for name, cpu in stats["process_cpu_s"].items():
        print(f"  process {name:<11} {cpu:7.2f} s CPU")
    for name, share in stats["busy_share_of_cpu"].items():
        print(f"  {name:<11} own work {stats['busy_s'][name]:7.2f} s CPU = {100 * share:5.1f} % of all node CPU")


if __name__ == "__main__":
    main()
