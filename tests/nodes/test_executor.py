"""nodes/_executor.py: the rig's executor serves what rclpy's SingleThreadedExecutor serves.

References: the messages published (their data field 0..N-1) against those received; rclpy's own
executor on the same entities (the parameter service, a client's future, an ``async`` callback, a
task, a ``TimerInfo`` timer), which the rig's executor hands to rclpy's path; the executor's counters
of which path served what. In-process: the nodes of one test share one rclpy context, over DDS as
between processes (rclpy has no intra-process delivery).
"""

# no ``from __future__ import annotations`` here: rclpy finds a timer callback that takes a TimerInfo by
# the annotation's value, which a postponed annotation (a string) never equals, in rclpy as here

import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from rcl_interfaces.srv import GetParameters  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rclpy.timer import TimerInfo  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from hdd_spindle_sim.nodes._executor import RigExecutor, spin  # noqa: E402

N = 50
RELIABLE = QoSProfile(depth=N, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def spin_until(executor, done, timeout_s: float = 10.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout_s
    while not done():
        assert time.monotonic() < deadline, f"not within {timeout_s} s: {what}"
        executor.spin_once(timeout_sec=0.05)


@pytest.fixture
def nodes(rclpy_context):
    sender = rclpy.create_node("sender", context=rclpy_context)
    receiver = rclpy.create_node("receiver", context=rclpy_context)
    executor = RigExecutor(context=rclpy_context)
    executor.add_node(receiver)
    yield sender, receiver, executor
    executor.shutdown()
    sender.destroy_node()
    receiver.destroy_node()


def _matched(pub, n: int = 1) -> None:
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < n:
        assert time.monotonic() < deadline, "the subscription never matched"
        time.sleep(0.01)


@pytest.mark.parametrize("raw", [False, True])
def test_every_message_arrives_once_in_order_by_the_short_path(nodes, raw):
    sender, receiver, executor = nodes
    got: list[int] = []
    receiver.create_subscription(
        UInt64, "/executor_test", lambda m: got.append(deserialize_message(m, UInt64).data if raw else m.data),
        RELIABLE, raw=raw)
    pub = sender.create_publisher(UInt64, "/executor_test", RELIABLE)
    _matched(pub)
    for i in range(N):
        pub.publish(UInt64(data=i))
        if i % 7 == 0:   # some arrive while others are queued
            executor.spin_once(timeout_sec=0.0)
    spin_until(executor, lambda: len(got) >= N, what=f"{N} messages")
    executor.spin_once(timeout_sec=0.1)
    assert got == list(range(N))
    assert executor.n_short == N and executor.n_long == 0


def test_one_spin_serves_every_ready_subscription(nodes):
    """rclpy serves one callback per spin_once; this executor every one a wait found ready."""
    sender, receiver, executor = nodes
    got = {"a": [], "b": []}
    for name in got:
        receiver.create_subscription(UInt64, f"/executor_{name}", lambda m, n=name: got[n].append(m.data), RELIABLE)
    pubs = [sender.create_publisher(UInt64, f"/executor_{name}", RELIABLE) for name in got]
    for pub in pubs:
        _matched(pub)
        pub.publish(UInt64(data=7))
        assert pub.wait_for_all_acked(Duration(seconds=10.0))
    executor.spin_once(timeout_sec=1.0)
    assert got == {"a": [7], "b": [7]}


def test_a_latched_message_published_before_the_subscriber_exists_arrives(nodes):
    """The late joiner's transient-local delivery (what rclpy's EventsExecutor lost)."""
    sender, receiver, executor = nodes
    pub = sender.create_publisher(UInt64, "/executor_latched", LATCHED)
    pub.publish(UInt64(data=42))
    got: list[int] = []
    receiver.create_subscription(UInt64, "/executor_latched", lambda m: got.append(m.data), LATCHED)
    spin_until(executor, lambda: got, what="the latched message")
    assert got == [42]


def test_timers_fire_and_one_taking_timer_info_goes_rclpys_way(nodes):
    _, receiver, executor = nodes
    plain: list[float] = []
    with_info: list[TimerInfo] = []

    def info_callback(info: TimerInfo) -> None:
        with_info.append(info)

    receiver.create_timer(0.01, lambda: plain.append(time.monotonic()))
    receiver.create_timer(0.01, info_callback)
    spin_until(executor, lambda: len(plain) >= 3 and len(with_info) >= 3, what="three calls of each timer")
    assert all(isinstance(info, TimerInfo) for info in with_info)
    assert executor.n_short >= 3 and executor.n_long >= 3


def test_a_parameter_service_and_a_client_future_are_served(nodes):
    sender, receiver, executor = nodes
    receiver.declare_parameter("answer", 42)
    executor.add_node(sender)
    client = sender.create_client(GetParameters, "/receiver/get_parameters")
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(GetParameters.Request(names=["answer"]))
    spin_until(executor, future.done, what="the parameter service's answer")
    assert future.result().values[0].integer_value == 42
    assert executor.n_long >= 2   # the request and the response: rclpy's path


def test_an_async_callback_and_a_task_run(nodes):
    sender, receiver, executor = nodes
    got: list[int] = []

    async def on_message(msg) -> None:
        got.append(msg.data)

    receiver.create_subscription(UInt64, "/executor_async", on_message, RELIABLE)
    pub = sender.create_publisher(UInt64, "/executor_async", RELIABLE)
    _matched(pub)
    pub.publish(UInt64(data=3))
    ran: list[str] = []

    async def job() -> str:
        ran.append("job")
        return "done"

    task = executor.create_task(job)
    spin_until(executor, lambda: got and task.done(), what="the async callback and the task")
    assert got == [3] and ran == ["job"] and task.result() == "done"
    assert executor.n_short == 0


def test_a_callback_may_destroy_a_subscription_ready_in_the_same_wait(nodes):
    sender, receiver, executor = nodes
    got: list[str] = []
    subs = {}

    def first(msg) -> None:
        got.append("first")
        receiver.destroy_subscription(subs["second"])

    subs["first"] = receiver.create_subscription(UInt64, "/executor_first", first, RELIABLE)
    subs["second"] = receiver.create_subscription(UInt64, "/executor_second", lambda m: got.append("second"),
                                                  RELIABLE)
    pubs = [sender.create_publisher(UInt64, topic, RELIABLE) for topic in ("/executor_first", "/executor_second")]
    for pub in pubs:
        _matched(pub)
        pub.publish(UInt64(data=1))
        assert pub.wait_for_all_acked(Duration(seconds=10.0))
    executor.spin_once(timeout_sec=1.0)
    executor.spin_once(timeout_sec=0.0)   # the wait set without the destroyed one
    assert got[0] == "first" and got.count("first") == 1 and len(got) <= 2


def test_spin_ends_when_a_callback_shuts_rclpy_down(rclpy_context):
    node = rclpy.create_node("stopper", context=rclpy_context)
    calls: list[int] = []

    def stop() -> None:
        calls.append(1)
        rclpy.try_shutdown(context=rclpy_context)

    node.create_timer(0.01, stop)
    spin(node)
    assert calls == [1] and not rclpy_context.ok()
