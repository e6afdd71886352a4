"""nodes/_ack.py: what a consumer's acknowledgement timer sends, and what it no longer repeats.

Reference: the module docstring's rules, counted on the acknowledgement topic by a second node: one
acknowledgement once a simulator (a publisher of the sample topic) is matched, none again while
nothing changed until ``RESEND_S`` has passed, one for progress of less than two blocks, one at once
for two blocks, one when another publisher is matched. In-process, two nodes on one executor; the
times are the wall clock's, with margins of several timer periods.
"""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from hdd_spindle_sim.nodes._ack import RESEND_S, BlockAcknowledger  # noqa: E402
from hdd_spindle_sim.nodes._qos import ACKS  # noqa: E402

BLOCK = 100


def _spin(executor, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.005)


def _until(executor, condition, what: str, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, what
        executor.spin_once(timeout_sec=0.01)


def test_the_timer_sends_what_the_simulator_has_not_heard_and_repeats_only_every_resend_s(rclpy_context):
    consumer = rclpy.create_node("ack_consumer", context=rclpy_context)
    sim = rclpy.create_node("ack_sim", context=rclpy_context)
    source = consumer.create_subscription(UInt64, "/ack_test/blocks", lambda m: None, ACKS)
    acks = BlockAcknowledger(consumer, "/ack_test/ack", source, block_size=BLOCK, period_s=0.1)
    heard: list[tuple[float, int]] = []
    sim.create_subscription(UInt64, "/ack_test/ack", lambda m: heard.append((time.monotonic(), m.data)), ACKS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(consumer)
    executor.add_node(sim)
    try:
        _spin(executor, 0.3)
        assert heard == []                                   # no simulator yet: nobody to acknowledge to
        first_pub = sim.create_publisher(UInt64, "/ack_test/blocks", ACKS)
        _until(executor, lambda: heard, "no acknowledgement once a simulator was matched")
        assert [v for _, v in heard] == [0]                  # "nothing consumed yet"
        _spin(executor, 0.5 * RESEND_S)
        assert len(heard) == 1                               # unchanged: not repeated ten times a second
        _until(executor, lambda: len(heard) == 2, "no repeat within RESEND_S", timeout_s=RESEND_S + 5.0)
        assert heard[1][1] == 0 and heard[1][0] - heard[0][0] >= RESEND_S - 0.05   # the keep-alive
        acks.consumed("ldv", BLOCK)
        acks.consumed("force", BLOCK)                        # one block: below the two-block step
        assert len(heard) == 2
        _until(executor, lambda: len(heard) == 3, "progress below two blocks never sent", timeout_s=1.0)
        assert heard[2][1] == BLOCK
        acks.consumed("ldv", 3 * BLOCK)
        acks.consumed("force", 3 * BLOCK)                    # two blocks more: sent at once, not by the timer
        _spin(executor, 0.05)
        assert [v for _, v in heard[3:]] == [3 * BLOCK]
        second_pub = sim.create_publisher(UInt64, "/ack_test/blocks", ACKS)   # e.g. a restarted simulator
        n = len(heard)
        _until(executor, lambda: len(heard) > n, "a newly matched simulator did not hear where we stand",
               timeout_s=0.5 * RESEND_S)
        assert heard[n][1] == 3 * BLOCK
        del first_pub, second_pub
    finally:
        executor.shutdown()
        consumer.destroy_node()
        sim.destroy_node()


def test_an_acknowledgement_reader_matched_after_the_first_send_hears_it_within_a_few_periods(rclpy_context):
    """Discovery is not symmetric: the consumer may see the simulator's sample writer before the
    simulator's acknowledgement reader is matched, and the volatile topic drops what was published
    before. The timer resends when a reader appears, well before the ``RESEND_S`` keep-alive (which
    held the rig's start for about 1 s in half the runs)."""
    consumer = rclpy.create_node("ack_consumer_late", context=rclpy_context)
    sim = rclpy.create_node("ack_sim_late", context=rclpy_context)
    source = consumer.create_subscription(UInt64, "/ack_late/blocks", lambda m: None, ACKS)
    acks = BlockAcknowledger(consumer, "/ack_late/ack", source, block_size=BLOCK, period_s=0.1)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(consumer)
    executor.add_node(sim)
    heard: list[tuple[float, int]] = []
    try:
        blocks = sim.create_publisher(UInt64, "/ack_late/blocks", ACKS)   # the sample writer first ...
        _until(executor, lambda: source.get_publisher_count() == 1, "the sample writer was never matched")
        _spin(executor, 0.1)                                  # ... the first acknowledgement goes to nobody
        assert acks._sent == 0
        t_reader = time.monotonic()
        sim.create_subscription(UInt64, "/ack_late/ack", lambda m: heard.append((time.monotonic(), m.data)), ACKS)
        _until(executor, lambda: heard, "the late reader never heard an acknowledgement", timeout_s=RESEND_S + 5.0)
        assert heard[0][1] == 0
        assert heard[0][0] - t_reader < 0.5 * RESEND_S        # a few timer periods (0.1 s), not the keep-alive
        del blocks
    finally:
        executor.shutdown()
        consumer.destroy_node()
        sim.destroy_node()
