"""Benchmark: the CPU of one executor wait (``spin_once``) of a node with the simulation node's
publishers and subscriptions, with rclpy's default QoS-event handlers (two per publisher and
subscription) and without them (the rig's nodes, nodes/_params.RigNode), side by side in one process.

The node has the simulation node's entities as the launcher runs it: 5 publishers of its own (the
node adds /parameter_events and the diagnostics add /diagnostics: 7), 5 subscriptions (commands,
/sweep/status, two acknowledgement topics), its parameter services and a 1 s timer. Nothing is
published, so every ``spin_once(0)`` is a wait that finds no work, the executor's fixed cost; the
CPU time of this thread per call is printed for each variant (best of ``--repeats`` rounds of
``--calls``, the two alternating), and their ratio.

Run: tools/env.sh python bench/bench_spin.py [--calls 500] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from hdd_spindle_sim.nodes._params import RigNode  # noqa: E402


def make(node_class, name: str):
    node = node_class(name)
    for topic in ("/ldv", "/hammer/force", "/spindle/state", "/bearing/lines", "/clock", "/diagnostics"):
        node.create_publisher(UInt64, f"/bench_spin{topic}", 1)
    for topic in ("/speed_command", "/impact_command", "/sweep/status", "/ack/a", "/ack/b"):
        node.create_subscription(UInt64, f"/bench_spin{topic}", lambda msg: None, 1)
    node.create_timer(1.0, lambda: None)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    return node, executor


def cpu_per_call(executor, calls: int) -> float:
    t = time.thread_time()
    for _ in range(calls):
        executor.spin_once(timeout_sec=0.0)
    return (time.thread_time() - t) / calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rclpy.init()
    variants = {"rclpy defaults": make(Node, "bench_spin_default"), "rig node": make(RigNode, "bench_spin_rig")}
    best = {name: float("inf") for name in variants}
    for _ in range(args.repeats):
        for name, (_, executor) in variants.items():
            cpu_per_call(executor, 20)   # warm
            best[name] = min(best[name], cpu_per_call(executor, args.calls))
    print(f"{'variant':<15} {'waitables':>9} {'cpu per spin_once [us]':>23}")
    for name, (node, _) in variants.items():
        print(f"{name:<15} {len(list(node.waitables)):9d} {best[name] * 1e6:23.0f}")
    print(f"ratio (defaults / rig node): {best['rclpy defaults'] / best['rig node']:.2f}; "
          f"load {' '.join(open('/proc/loadavg').read().split()[:3])}")
    rclpy.shutdown()


if __name__ == "__main__":
    main()
