"""Benchmark: the full Example 1 sweep (118 steps) through the rig graph with recording on.

Prints the real-time factor and each component's busy time (as measured by the nodes themselves)
as a share of the wall time. Run: tools/env.sh python bench/bench_rig.py [--out DIR] [--set k=v ...]
"""

from __future__ import annotations

import argparse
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
    for name, share in stats["busy_share_of_wall"].items():
        print(f"  {name:<11} busy {stats['busy_s'][name]:7.2f} s  = {100 * share:5.1f} % of wall")


if __name__ == "__main__":
    main()
