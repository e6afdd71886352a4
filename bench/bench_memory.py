"""Peak RSS of each rig node process against run length (is the memory flat?).

Runs the whole graph (run_rig) on paper_example1 at its default 16384 Hz with a sweep of a few steps
(0 to 11700 rpm) whose ``settle_time_s`` (<= 60 s) sets the length: long dwells at constant speed,
``n_steps * settle_time_s`` of simulated time. Each node writes its ``ru_maxrss`` at exit (logs/*.stats.json).
Prints one row per run and the growth per simulated hour by a least-squares line through the rows.
The rig runs ~8x real time: a simulated hour (``--lengths 60 600 3600``, the BENCHMARKS.md table)
takes about 8 minutes and a 1 GB bag in the temporary directory.

    tools/env.sh python bench/bench_memory.py [--lengths 10 30 60 120] [--rrd] [--nodes fork composed]

``--nodes``: the starters to run, one table each (``composed``: one process holds the four nodes, so
its peak RSS is one column, the process's).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from hdd_spindle_sim.rig.launcher import NODES, run_rig

ROOT = Path(__file__).resolve().parents[1]


def measure(sim_s: float, rrd: bool, start_nodes: str = "fork") -> dict:
    n_steps = max(2, int(np.ceil(sim_s / 50.0)))   # settle_time_s <= 60 s per step (config limit)
    settle = sim_s / n_steps
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = run_rig(ROOT / "config" / "paper_example1.yaml", tmp, progress=False, rrd=rrd,
                      overrides=["sweep.stop_speed_rpm=11700", f"sweep.step_speed_rpm={11700 / (n_steps - 1)}",
                                 f"sweep.settle_time_s={settle}", "sweep.record_length_s=0.1"],
                      start_nodes=start_nodes)
        wall = time.perf_counter() - t0
        rss = {n: json.loads((Path(tmp) / "logs" / f"{n}.stats.json").read_text())["max_rss_kb"] / 1024 for n in NODES}
        if start_nodes == "composed":   # every stats file holds the one process's peak so far
            rss = {"composed": max(rss.values())}
        bag_mb = sum(p.stat().st_size for p in (Path(tmp) / "bag").iterdir()) / 1e6
    return {"sim_s": run.report["stats"]["sim_time_s"], "wall_s": wall, "bag_mb": bag_mb, **rss}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lengths", type=float, nargs="+", default=[10, 30, 60, 120], help="sim seconds per run")
    parser.add_argument("--rrd", action="store_true", help="also write the Rerun .rrd (recorder memory)")
    parser.add_argument("--nodes", nargs="+", default=["fork"], choices=["fork", "exec", "composed"],
                        help="starters to measure (run_rig start_nodes), one table each")
    args = parser.parse_args()
    for start_nodes in args.nodes:
        table(start_nodes, [measure(s, args.rrd, start_nodes) for s in args.lengths])


def table(start_nodes: str, rows: list[dict]) -> None:
    procs = [k for k in rows[0] if k not in ("sim_s", "wall_s", "bag_mb")]
    print(f"\n== start_nodes={start_nodes}")
    head = f"{'sim [s]':>8} {'wall [s]':>8} {'bag [MB]':>8} " + " ".join(f"{n + ' [MB]':>16}" for n in procs)
    print(head)
    for r in rows:
        print(f"{r['sim_s']:8.1f} {r['wall_s']:8.1f} {r['bag_mb']:8.1f} " + " ".join(f"{r[n]:16.1f}" for n in procs))
    sim = np.array([r["sim_s"] for r in rows])
    print("growth per simulated hour (least-squares slope, extrapolated):")
    for n in procs:
        slope = np.polyfit(sim, [r[n] for r in rows], 1)[0] if len(rows) > 1 else float("nan")
        print(f"  {n:<12} {slope * 3600:8.1f} MB/h")

if __name__ == "__main__":
    main()
