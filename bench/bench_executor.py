"""Benchmark: the CPU per message of a node served by rclpy's ``SingleThreadedExecutor`` and by the rig's
``RigExecutor`` (nodes/_executor.py), side by side in one run.

A publisher process sends the stream the analyzer takes per LDV block: an ``LdvBlock`` and a
``ForceBlock`` of ``--block-size`` samples, a ``SpindleState`` and a ``SweepStatus``, one block every
``--period-ms``, to a receiving node in this process that has the analyzer's entities (a rig node,
so its parameter services; four subscriptions, a publisher of acknowledgements, the diagnostics'
1 s timer). The callbacks only count. Per round and executor a fresh publisher and node; the two
executors alternate for ``--rounds`` rounds. Printed per executor: the receiving process's CPU
(``time.process_time``: its Python thread and the middleware's) per message from the first message
to the last, the median over the rounds, and the ratio; the load average.

Run: tools/env.sh python bench/bench_executor.py [--blocks 300] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from hdd_spindle_sim.msg import ForceBlock, LdvBlock, SpindleState, SweepStatus  # noqa: E402
from hdd_spindle_sim.nodes._executor import RigExecutor  # noqa: E402
from hdd_spindle_sim.nodes._params import WALL, RigNode  # noqa: E402

TOPICS = {"/bench_executor/ldv": LdvBlock, "/bench_executor/force": ForceBlock,
          "/bench_executor/state": SpindleState, "/bench_executor/status": SweepStatus}
QOS = QoSProfile(depth=64, reliability=ReliabilityPolicy.RELIABLE)
END = "/bench_executor/end"


def publish(blocks: int, block_size: int, period_s: float) -> None:
    """The publisher process: waits for the receiver, sends ``blocks`` rounds of the four messages, then the end."""
    rclpy.init()
    node = rclpy.create_node("bench_executor_pub")
    pubs = {topic: node.create_publisher(kind, topic, QOS) for topic, kind in TOPICS.items()}
    end = node.create_publisher(UInt64, END, QOS)
    while any(p.get_subscription_count() < 1 for p in (*pubs.values(), end)):
        time.sleep(0.01)
    time.sleep(0.3)
    samples = [0.0] * block_size
    ldv, force = LdvBlock(), ForceBlock()
    ldv.displacement_m, ldv.velocity_m_s, force.force_n = samples, samples, samples
    msgs = {"/bench_executor/ldv": ldv, "/bench_executor/force": force,
            "/bench_executor/state": SpindleState(), "/bench_executor/status": SweepStatus(state="impacting")}
    due = time.monotonic()
    for _ in range(blocks):
        for topic, msg in msgs.items():
            pubs[topic].publish(msg)
        due += period_s
        time.sleep(max(0.0, due - time.monotonic()))
    time.sleep(0.2)
    end.publish(UInt64(data=1))
    time.sleep(1.0)
    rclpy.shutdown()


def receive(executor_class, blocks: int, block_size: int, period_s: float) -> float:
    """CPU [s] per message of a receiving node on ``executor_class``, from its first message to the end."""
    node = RigNode("bench_executor_sub")
    count, first, ended = [0], [None], [False]

    def on_message(msg) -> None:
        if first[0] is None:
            first[0] = time.process_time()
        count[0] += 1

    for topic, kind in TOPICS.items():
        node.create_subscription(kind, topic, on_message, QOS)
    node.create_subscription(UInt64, END, lambda msg: ended.__setitem__(0, True), QOS)
    node.create_publisher(UInt64, "/bench_executor/ack", QOS)
    node.create_timer(1.0, lambda: None, clock=WALL)
    executor = executor_class()
    executor.add_node(node)
    publisher = subprocess.Popen([sys.executable, __file__, "--publisher", str(blocks), str(block_size),
                                  str(period_s)])
    try:
        while not ended[0]:
            executor.spin_once(timeout_sec=0.1)
        cpu = time.process_time() - first[0]
    finally:
        publisher.wait(timeout=30)
        executor.shutdown()
        node.destroy_node()
    if count[0] != blocks * len(TOPICS):
        raise SystemExit(f"{executor_class.__name__}: {count[0]} messages received of {blocks * len(TOPICS)}")
    return cpu / count[0]


def main() -> None:
    if len(sys.argv) == 5 and sys.argv[1] == "--publisher":
        publish(int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=300)
    parser.add_argument("--block-size", type=int, default=8192)
    parser.add_argument("--period-ms", type=float, default=5.0)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    rclpy.init()
    variants = {"SingleThreadedExecutor": SingleThreadedExecutor, "RigExecutor": RigExecutor}
    results: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, executor_class in variants.items():
            results[name].append(receive(executor_class, args.blocks, args.block_size, args.period_ms / 1e3))
    print(f"{'executor':<24} {'CPU per message [us], each round':>34} {'median':>8}")
    for name, values in results.items():
        print(f"{name:<24} {' '.join(f'{v * 1e6:7.0f}' for v in values):>34} {statistics.median(values) * 1e6:8.0f}")
    ratio = statistics.median(results["SingleThreadedExecutor"]) / statistics.median(results["RigExecutor"])
    print(f"ratio (SingleThreadedExecutor / RigExecutor): {ratio:.2f}; {args.blocks} blocks of "
          f"{args.block_size} samples, {len(TOPICS)} messages each; load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rclpy.shutdown()


if __name__ == "__main__":
    main()
