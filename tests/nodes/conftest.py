"""Fixtures of the in-process node tests: a simulator node and a client node on one executor."""

from __future__ import annotations

from pathlib import Path

import pytest

CONFIG = Path(__file__).resolve().parents[2] / "config" / "paper_example1.yaml"


LEAD_BLOCKS = 2   # the launcher's command_lead_blocks


def _sim_and_client(rclpy_context, *params: str):
    """``(simulator node on Example 1 with the ROS ``params``, client node, executor spinning both)``."""
    rclpy = pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
    from rclpy.executors import SingleThreadedExecutor

    from hdd_spindle_sim.nodes.simulation import SimulationNode

    args = ["--ros-args", "-p", f"config_file:={CONFIG}"]
    for param in params:
        args += ["-p", param]
    node = SimulationNode(context=rclpy_context, cli_args=args)
    client = rclpy.create_node("client", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    executor.add_node(client)
    yield node, client, executor
    executor.shutdown()
    node.destroy_node()
    client.destroy_node()


@pytest.fixture
def sim_and_client(rclpy_context):
    """Yield ``(simulator node on Example 1, client node, executor spinning both)``."""
    yield from _sim_and_client(rclpy_context)


@pytest.fixture
def timed_sim_and_client(rclpy_context):
    """The same with commands timed by their stamps (``command_lead_blocks`` = LEAD_BLOCKS, as the
    launcher runs it) and no wall-clock pacing."""
    yield from _sim_and_client(rclpy_context, f"command_lead_blocks:={LEAD_BLOCKS}", "idle_real_time:=false")
