"""Benchmark: the simulation node's own work, the rig simulator through a recorded main job, without ROS,
side by side with another source tree of the package (``--before-tree DIR``), alternating the two.

The speed and impact commands of a main job's bag (``--run DIR``, the output directory of
``hdd-spindle-rig run config/paper_example2.yaml``) are replayed through ``SpindleSimulator`` as the
simulation node runs them: each command acts at the sample of its stamp plus the command lead the
bag's ``/spindle/state`` carries, and each 8192-sample block is advanced up to every command that falls
inside it and on. Every block is compared with the bag's ``/ldv`` block bit for bit (``identical``),
so a tree that is faster by computing something else says so. Each run is one process of its own
(``python bench_simulator.py --replay``, the other tree first on PYTHONPATH), with one BLAS thread as
the rig runs; it reports the process's CPU seconds from before the simulator is built to the last
block (``cpu``; the node's ``busy_s.simulation`` is the part after the build), and the simulated
seconds per CPU second. Load averages are printed with every run.

Run: tools/env.sh python bench/bench_simulator.py --run DIR [--before-tree DIR] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NS = 1_000_000_000


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec / NS


def recorded_commands(bag: Path):
    """``(config, commands, ldv)``: the bag's config; its commands as the node queues them, sorted
    ``(sample index, kind, arrival, args)`` (kind 0 speed, 1 impact; an impact series one per hit);
    its ``/ldv`` blocks ``(first sample index, displacement, velocity)``."""
    import numpy as np

    from hdd_spindle_sim.io.bag import read_bag
    from hdd_spindle_sim.rig.replay import bag_config

    config = bag_config(bag)
    fs = config.vibrometer.sample_rate_hz
    raw, ldv, lead_s = [], [], None
    for topic, _, m in read_bag(bag, ["/spindle/speed_command", "/hammer/impact_command", "/ldv", "/spindle/state"]):
        if topic == "/ldv":
            ldv.append((m.first_sample_index, np.asarray(m.displacement_m), np.asarray(m.velocity_m_s)))
        elif topic == "/spindle/state":
            lead_s = m.command_lead_s
        else:
            raw.append((topic, m))
    lead = int(round((lead_s or 0.0) * fs))
    commands, arrival = [], 0
    for topic, m in raw:
        index = int(round(_stamp_s(m) * fs)) + lead
        if topic == "/spindle/speed_command":
            arrival += 1
            commands.append((index, 0, arrival, (m.target_speed_rad_s, m.ramp_rate_rad_s2 or None)))
            continue
        for i in range(max(1, m.n_impacts)):
            arrival += 1
            commands.append((index + int(round(i * m.period_s * fs)), 1, arrival, (m.peak_force_n or None, m.duration_s or None)))
    commands.sort(key=lambda c: c[:3])
    return config, commands, ldv


def replay(run_dir: Path) -> dict:
    """One replay in this process: CPU seconds, wall seconds, simulated seconds, identical to the bag."""
    from hdd_spindle_sim.threads import default_to_single_thread

    default_to_single_thread()   # before numpy loads OpenBLAS, as hdd-spindle-rig runs its nodes
    import numpy as np

    from hdd_spindle_sim.rig.simulator import SpindleSimulator, join_blocks

    config, commands, ldv = recorded_commands(run_dir / "bag")
    block_size = config.vibrometer.block_size
    c0, t0 = time.process_time(), time.perf_counter()
    sim = SpindleSimulator(config)
    blocks = []
    for _ in ldv:
        end, parts = sim.sample_index + block_size, []
        while True:   # as nodes/simulation.py SimulationNode.step: up to each command inside the block, then on
            while commands and commands[0][0] <= sim.sample_index:
                _, kind, _, args = commands.pop(0)
                (sim.command_speed if kind == 0 else sim.trigger_impact)(*args)
            stop = min([end] + [c[0] for c in commands if c[0] < end])
            parts.append(sim.advance(stop - sim.sample_index))
            if sim.sample_index == end:
                break
        blocks.append(join_blocks(parts))
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    identical = len(blocks) == len(ldv) and all(
        b.first_sample_index == first and np.array_equal(b.displacement_m, d) and np.array_equal(b.velocity_m_s, v)
        for b, (first, d, v) in zip(blocks, ldv))
    return {"cpu": cpu, "wall": wall, "sim_s": sim.time_s, "blocks": len(blocks), "identical": identical}


def run_once(tree: str | None, run_dir: str) -> dict:
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
    cmd = [sys.executable, str(Path(__file__).resolve()), "--replay", "--run", run_dir]
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"bench_simulator: {' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-500:]}")
    return json.loads(proc.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, metavar="DIR", help="a main job's output directory (its bag/)")
    parser.add_argument("--before-tree", metavar="DIR", help="directory holding the other hdd_spindle_sim")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--replay", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if not (Path(args.run) / "bag").is_dir():
        raise SystemExit(f"bench_simulator: --run={args.run!r}: no bag/ in it (a main job's output directory is needed)")
    if args.replay:
        print(json.dumps(replay(Path(args.run))))
        return
    variants = {"before": args.before_tree, "after": None} if args.before_tree else {"after": None}
    results: dict[str, list[dict]] = {name: [] for name in variants}
    print(f"{'variant':<7} {'cpu [s]':>7} {'wall [s]':>8} {'sim s / cpu s':>13} {'identical':>9}  load before / after")
    for _ in range(args.repeats):
        for name, tree in variants.items():
            load = load_average()
            r = run_once(tree, args.run)
            results[name].append(r)
            print(f"{name:<7} {r['cpu']:7.3f} {r['wall']:8.3f} {r['sim_s'] / r['cpu']:13.1f} {str(r['identical']):>9}  "
                  f"{load} / {load_average()}")
    print()
    med = {name: statistics.median(r["cpu"] for r in rs) for name, rs in results.items()}
    for name, rs in results.items():
        print(f"{name:<7} {rs[0]['blocks']} blocks, {rs[0]['sim_s']:.1f} s simulated: cpu median {med[name]:.3f} s, "
              f"min {min(r['cpu'] for r in rs):.3f} s, identical to the bag: {all(r['identical'] for r in rs)}")
    if "before" in med:
        print(f"before / after (cpu median): x{med['before'] / med['after']:.2f}")


if __name__ == "__main__":
    main()
