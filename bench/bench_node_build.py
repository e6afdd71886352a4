"""Benchmark: the node starter's part of the rig's start-up in CPU seconds, side by side with another tree.

The start-up's wall time (``bench/bench_startup.py``) swings with the load of a shared machine by more
than the changes it should resolve; this times the CPU of the same steps, each alone in a fresh process.
Per run, in a process of its own started in a tree's environment (``TREE/tools/env.sh python``), as the
node starter (nodes/_forkserver.py) does them:

- ``imports``: the process's CPU from its start to the node modules imported and their type support
  loaded (the starter's imports; with NumPy's unused submodules deferred first where the tree has
  ``nodes/_lazy_numpy``);
- ``preload``: loading the run's config (and reducing its disk, where the tree has ``preload_disks``);
- ``build NAME``: one node's constructor (``SPEC.make_node()`` after ``rclpy.init``), in a child forked
  from there, one node at a time (alone: on the rig the four build at once on two cores).

The run's params.yaml is the launcher's (rig/launcher.py). The trees alternate, ``--repeats`` times;
medians and ratios at the end. Run (from this tree, set up; the other tree set up too):
  tools/env.sh python bench/bench_node_build.py --before-tree DIR [--repeats 5] [--config FILE]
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
NODES = ("recorder", "analyzer", "sweep", "simulation")


def child(params: str) -> None:
    """The measured steps in this process (module docstring); prints one JSON line."""
    try:
        from hdd_spindle_sim.nodes._lazy_numpy import defer_unused_numpy_submodules
        defer_unused_numpy_submodules()
    except ImportError:
        pass
    import importlib

    from hdd_spindle_sim.nodes import _forkserver, _params

    mains = {name: importlib.import_module(f"hdd_spindle_sim.nodes.{name}") for name in NODES}
    _forkserver.load_type_support()
    out = {"imports": time.process_time()}
    node_args = ["--ros-args", "--params-file", params]
    t = time.process_time()
    _forkserver.preload_run_config(node_args)
    if hasattr(_params, "preload_disks"):
        _params.preload_disks()
    out["preload"] = time.process_time() - t
    import rclpy

    for name in NODES:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(read)
            rclpy.init(args=[name, *node_args])
            t = time.process_time()
            mains[name].SPEC.make_node()
            os.write(write, repr(time.process_time() - t).encode())
            os._exit(0)
        os.close(write)
        out[f"build {name}"] = float(os.read(read, 100))
        os.close(read)
        os.waitpid(pid, 0)
    out["build, four nodes"] = sum(out[f"build {name}"] for name in NODES)
    print(json.dumps(out))


def run_once(tree: Path, params: Path) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run([str(tree / "tools" / "env.sh"), "python", str(Path(__file__).resolve()), "--child",
                           str(params)], cwd=tree, env=env, capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise SystemExit(f"bench_node_build: the run in {tree} failed ({proc.returncode}): {proc.stderr[-800:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before-tree", metavar="DIR", help="the other tree (set up)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--config", default=str(ROOT / "config" / "paper_example2.yaml"))
    parser.add_argument("--child", metavar="PARAMS", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child)
        return
    if not args.before_tree:
        parser.error("--before-tree DIR is required")
    from hdd_spindle_sim.rig.launcher import _params as launcher_params

    out = Path(tempfile.mkdtemp(prefix="bench_node_build_"))
    (out / "logs").mkdir()
    params = launcher_params(str(Path(args.config).resolve()), [], out, 10.0)
    variants = {"before": Path(args.before_tree).resolve(), "after": ROOT}
    results: dict[str, list[dict]] = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, tree in variants.items():
            load = Path("/proc/loadavg").read_text().split()[0]
            r = run_once(tree, params)
            results[name].append(r)
            print(f"{name:<6} load {load:>5}  " + "  ".join(f"{k} {1000 * v:4.0f}" for k, v in r.items()) + "  [ms CPU]")
    print()
    keys = list(results["after"][0])
    med = {name: {k: statistics.median(r[k] for r in rs) for k in keys} for name, rs in results.items()}
    for key in keys:
        b, a = med["before"][key], med["after"][key]
        print(f"{key:<18} median before {1000 * b:5.0f} ms  after {1000 * a:5.0f} ms  x{b / a:.2f}")


if __name__ == "__main__":
    main()
