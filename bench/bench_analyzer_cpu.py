"""Benchmark: the analyzer node's per-run work offline (no ROS), side by side with another source tree.

Run: ``tools/env.sh python bench/bench_analyzer_cpu.py BAG [--before-tree DIR] [--repeats 3]``.

``BAG`` is the bag of a main-job run (``<out>/bag`` of ``tools/rig-example``). Its ``/ldv``,
``/hammer/force``, ``/spindle/state`` and ``/sweep/status`` are fed, in file order, to the very
:class:`~hdd_spindle_sim.analysis.spinup.SpinupAnalyzer` the analyzer node runs (the sample fields
as the ``array.array('d')`` rclpy hands a callback), and each step's FRF goes through
:func:`~hdd_spindle_sim.analysis.step_modes.identify_step_modes` and the /frf and /frf/modes
encoding (the rclpy message classes when importable), as ``nodes/analyzer.py`` does. Three figures,
in CPU seconds of the bench's thread (``time.thread_time``: a wait for a core on the shared machine
is not counted), the node's ``busy_s`` categories: ``analysis`` (the feed), ``modal_fit`` and
``encode``.

With ``--before-tree DIR`` (a checkout holding another ``hdd_spindle_sim``, put first on PYTHONPATH)
each repeat runs the before tree and this one (or ``--after-tree DIR``), one process each, alternating; the ratios of the
medians are printed, and the two trees' /frf and /frf/modes payloads are compared bit for bit.
"""

from __future__ import annotations

import argparse
import array
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("analysis", "modal_fit", "encode")


def _as_rclpy(msg):
    """A decoded bag message with its float64[] fields as rclpy delivers them (array.array('d'))."""
    for name in ("force_n", "displacement_m"):
        if hasattr(msg, name):
            setattr(msg, name, array.array("d", np.asarray(getattr(msg, name), dtype=np.float64).tobytes()))
    return msg


def _payload(msg) -> tuple:
    """The fields of an encoded message, for a bit-for-bit comparison across trees."""
    names = getattr(msg, "__slots__", None) or sorted(vars(msg))
    out = []
    for n in names:
        v = getattr(msg, n)
        if n.lstrip("_") == "header":
            v = (v.stamp.sec, v.stamp.nanosec)
        elif isinstance(v, array.array):
            v = v.tobytes()
        elif isinstance(v, (list, tuple)):
            v = tuple(v)
        out.append((n, v))
    return tuple(out)


def worker(bag: str, out_file: str) -> None:
    """One timed pass over ``bag`` in this process; results pickled to ``out_file``."""
    from hdd_spindle_sim.analysis.spinup import TOPICS, SpinupAnalyzer
    from hdd_spindle_sim.analysis.step_modes import identify_step_modes
    from hdd_spindle_sim.config import FrfSettings
    from hdd_spindle_sim.io.bag import read_bag
    from hdd_spindle_sim.io.msg_codec import encode_frf, encode_step_modes
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.replay import bag_config, recorded_frf_settings

    try:
        from hdd_spindle_sim.msg import Frf, StepModes
    except ImportError:   # no generated messages: plain objects take the fields
        class Frf:
            def __init__(self):
                from types import SimpleNamespace
                self.header = SimpleNamespace(stamp=SimpleNamespace(sec=0, nanosec=0))
        StepModes = Frf
    config = bag_config(bag)
    config = FrfSettings.from_wire({}, base=recorded_frf_settings(bag, config)).applied_to(config)
    kind_of = {topic: kind for kind, topic in TOPICS.items()}
    msgs = [(kind_of[t], _as_rclpy(m)) for t, _, m in read_bag(bag, list(kind_of))]
    model = assemble_spindle(config)
    analysis = SpinupAnalyzer.from_config(config)
    busy = dict.fromkeys(KEYS, 0.0)
    payloads = []
    clock = time.thread_time
    for kind, msg in msgs:
        t0 = clock()
        frfs = analysis.feed(kind, msg)
        busy["analysis"] += clock() - t0
        for step in frfs:
            t0 = clock()
            sm = identify_step_modes(model, step.step_index, step.speed_rad_s, step.estimate,
                                     visible_threshold=config.frf.visible_mode_threshold)
            t1 = clock()
            m_modes = encode_step_modes(sm, StepModes(), step.trigger_time_s)
            m_frf = encode_frf(step, Frf(), disk_index=config.stack.n_disks - 1)
            busy["modal_fit"] += t1 - t0
            busy["encode"] += clock() - t1
            payloads.append((_payload(m_frf), _payload(m_modes)))
    with open(out_file, "wb") as f:
        pickle.dump({"busy": busy, "payloads": payloads}, f)


def run_tree(tree: str | None, bag: str) -> dict:
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
    with tempfile.NamedTemporaryFile(suffix=".pkl", delete=False) as tmp:
        out = tmp.name
    cmd = [sys.executable, str(Path(__file__).resolve()), bag, "--worker", out]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"bench_analyzer_cpu: {' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-800:]}")
    with open(out, "rb") as f:
        got = pickle.load(f)
    os.unlink(out)
    return got


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", help="a main-job run's bag directory")
    parser.add_argument("--before-tree", metavar="DIR", help="directory holding the other hdd_spindle_sim")
    parser.add_argument("--after-tree", metavar="DIR", help="directory holding the 'after' hdd_spindle_sim "
                        "(default: this tree)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.bag, args.worker)
        return
    variants = {"before": args.before_tree, "after": args.after_tree} if args.before_tree else {"now": None}
    results: dict[str, list[dict]] = {name: [] for name in variants}
    print(f"{'variant':<7} " + " ".join(f"{k + ' [s]':>14}" for k in (*KEYS, "total")) + "   load before / after")
    for _ in range(args.repeats):
        for name, tree in variants.items():
            load = load_average()
            got = run_tree(tree, args.bag)
            results[name].append(got)
            b = got["busy"]
            print(f"{name:<7} " + " ".join(f"{b[k]:14.3f}" for k in KEYS) + f" {sum(b.values()):14.3f}"
                  f"   {load} / {load_average()}")
    med = {name: {k: statistics.median(r["busy"][k] for r in rs) for k in KEYS} for name, rs in results.items()}
    print()
    for name, m in med.items():
        print(f"{name:<7} median: " + ", ".join(f"{k} {m[k]:.3f} s" for k in KEYS) + f", total {sum(m.values()):.3f} s")
    if args.before_tree:
        b, a = med["before"], med["after"]
        print("ratio before / after: " + ", ".join(f"{k} {b[k] / a[k]:.2f}x" for k in KEYS)
              + f", total {sum(b.values()) / sum(a.values()):.2f}x")
        pb, pa = results["before"][0]["payloads"], results["after"][0]["payloads"]
        same = len(pb) == len(pa) and all(x == y for x, y in zip(pb, pa))
        print(f"/frf and /frf/modes payloads of the two trees: {'IDENTICAL' if same else 'DIFFER'} ({len(pa)} steps)")


if __name__ == "__main__":
    main()
