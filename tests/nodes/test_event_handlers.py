"""The rig's nodes give their publishers and subscriptions no QoS-event handlers (nodes/_params.RigNode):
rclpy's default gives each two, and every executor wait adds and checks each of them in Python.

Reference: a plain rclpy node with the same publisher and subscription, which has rclpy's default handlers.
"""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from std_msgs.msg import UInt64  # noqa: E402


def test_a_rig_node_waits_on_no_event_handlers(sim_and_client):
    node, client, _ = sim_and_client
    plain_before = len(list(client.waitables))
    client.create_publisher(UInt64, "/event_handlers_pub", 1)
    client.create_subscription(UInt64, "/event_handlers_sub", lambda m: None, 1)
    assert len(list(client.waitables)) - plain_before == 4   # rclpy's default: 2 per publisher and subscription
    assert len(list(node.publishers)) >= 6 and len(list(node.subscriptions)) >= 3
    assert list(node.waitables) == []
