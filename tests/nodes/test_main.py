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
