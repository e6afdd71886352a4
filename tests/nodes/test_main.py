"""run_node (nodes/_main.py): a node busy in rclpy's C++ when SIGINT comes ends cleanly.

Reference: the failure it guards against, reproduced outside this package: with Python's default
SIGINT handler (a process started from a foreground shell), rclpy chains SIGINT to it, and the
KeyboardInterrupt raised inside a message's ``__init__`` during ``deserialize_message`` comes out
as pybind11's "TypeError: Unable to convert function return value" (8 of 8 tries before the fix;
the recorder exited 1 on SIGINT in CI). Real processes, real signals.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

CHILD = textwrap.dedent("""
    import signal
    signal.signal(signal.SIGINT, signal.default_int_handler)   # as under a foreground shell
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message, serialize_message
    from hdd_spindle_sim.msg import LdvBlock
    from hdd_spindle_sim.nodes._main import run_node

    def spin(node):
        raw = serialize_message(LdvBlock(displacement_m=[0.0] * 1024))
        print("spinning", flush=True)
        while rclpy.ok():
            deserialize_message(raw, LdvBlock)

    run_node("deserializer", lambda: Node("deserializer"), spin=spin)
    print("clean exit", flush=True)
""")


@pytest.mark.parametrize("attempt", range(3))
def test_sigint_while_deserializing_ends_the_node_cleanly(attempt):
    proc = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    assert proc.stdout.readline().strip() == "spinning"
    time.sleep(0.2 + 0.1 * attempt)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "clean exit" in out and "Traceback" not in out, out


WINDOW_CHILD = textwrap.dedent("""
    import os, signal
    import rclpy
    from rclpy.node import Node
    from hdd_spindle_sim.nodes import _main

    real_init = rclpy.init

    def init_after_a_sigint(args=None):   # SIGINT after run_node's handler swap, before rclpy's handler
        os.kill(os.getpid(), signal.SIGINT)
        real_init(args=args)

    _main.rclpy.init = init_after_a_sigint
    _main.run_node("early", lambda: Node("early"))
    print("clean exit", flush=True)
""")


def test_a_sigint_before_rclpy_takes_it_over_is_not_lost():
    """A SIGINT that comes after run_node put in its do-nothing handler and before rclpy.init put in
    rclpy's is held and then taken by rclpy: the node ends cleanly (0) instead of spinning on forever
    (before: the signal was lost; rclpy.spin never returned, this test timed out). The signal is sent
    by the process to itself at that point, so the window is hit every time."""
    proc = subprocess.run([sys.executable, "-c", WINDOW_CHILD], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "clean exit" in proc.stdout and "Traceback" not in proc.stderr, proc


BUILD_CHILD = textwrap.dedent("""
    import os, signal, time
    import rclpy
    from rclpy.action import ActionServer
    from rclpy.node import Node
    from hdd_spindle_sim.action import Sweep
    from hdd_spindle_sim.nodes import _main

    def make_node():   # a SIGINT while the node is built: rclpy shuts its context down before the next entity
        node = Node("building")
        os.kill(os.getpid(), signal.SIGINT)
        deadline = time.monotonic() + 10
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        print("context shut down" if not rclpy.ok() else "context still valid", flush=True)
        ActionServer(node, Sweep, "/late", execute_callback=lambda goal: None)   # rcl: ValueError
        return node

    _main.run_node("building", make_node)
    print("clean exit", flush=True)
""")


def test_a_sigint_while_the_node_is_built_ends_it_cleanly():
    """A SIGINT that comes while make_node runs: rclpy shuts the context down, and rcl refuses the node's
    next entity on it (here an action server, as the sweep node's: a ValueError). The node ends cleanly
    (0, no traceback), as a stop; before, the refusal came out as a traceback and status 1 (2 in 80 stops
    sent 0.25-0.9 s after a forked node started). The signal is sent by the process to itself mid-build,
    so the window is hit every time."""
    proc = subprocess.run([sys.executable, "-c", BUILD_CHILD], capture_output=True, text=True, timeout=60)
    assert "context shut down" in proc.stdout, proc
    assert proc.returncode == 0 and "clean exit" in proc.stdout and "Traceback" not in proc.stderr, proc


HUNG_TEARDOWN_CHILD = textwrap.dedent("""
    import time
    from rclpy.node import Node
    from hdd_spindle_sim.nodes import _main

    _main.TEARDOWN_LIMIT_S = 1.0

    class HangsInTeardown(Node):
        def destroy_node(self):
            print("tearing down", flush=True)
            time.sleep(60)   # as the rare hang in rclpy's teardown did

    def spin(node):   # returns at once, as a spin ended by a signal would
        pass

    _main.run_node("hung", lambda: HangsInTeardown("hung"), spin=spin,
                   finish=lambda node: print("finished", flush=True))
    print("not reached", flush=True)
""")


def test_a_teardown_that_hangs_ends_the_node_with_its_stacks_dumped():
    """The teardown watchdog: a node whose destroy_node never returns exits with status 1 about
    TEARDOWN_LIMIT_S (here 1 s) after its finish ran, with the stacks of its threads in its stderr,
    instead of hanging until it is killed (a 60 s sleep here; the subprocess timeout is 30 s)."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", HUNG_TEARDOWN_CHILD], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 1, proc
    assert "finished" in proc.stdout and "tearing down" in proc.stdout and "not reached" not in proc.stdout, proc
    assert "Timeout (0:00:01)!" in proc.stderr and "in destroy_node" in proc.stderr, proc.stderr
    assert time.monotonic() - t0 < 25.0
