"""/diagnostics under faults we make ourselves, against the installed node executables.

References: what the test injects. A test publisher sends LDV and force blocks with one gap of one
block and one duplicate block: the recorder and the analyzer report exactly those counts at level
WARN, then a stall once no block comes. A simulator that waits for an acknowledgement nobody sends
reports that it is stalled and on whom it waits. A recorder told to want more free disk than any disk
has reports an ERROR with the free space ``shutil.disk_usage`` gives.
"""

from __future__ import annotations

import shutil
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from _standalone import EXE, Graph, Listener  # noqa: E402

from hdd_spindle_sim.rig.domain import lease_domain  # noqa: E402

pytestmark = pytest.mark.skipif(not (EXE / "recorder").exists(), reason="no colcon install tree (tools/setup.sh)")
BLOCK = 1024   # config/paper_example2.yaml vibrometer.block_size


def _latest(arrays, name):
    found = [s for a in arrays for s in a.status if s.name == name]
    return found[-1] if found else None


def _wait_status(arrays, name, predicate, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        s = _latest(list(arrays), name)
        if s is not None and predicate(s):
            return s
        time.sleep(0.1)
    raise TimeoutError(f"{name}: last {_latest(list(arrays), name)}")


def _level(status) -> int:
    """DiagnosticStatus.level (a ``byte`` field: rclpy gives bytes) as 0 OK, 1 WARN, 2 ERROR."""
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def test_gaps_duplicates_stalls_and_disk_are_reported(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray

    from hdd_spindle_sim.msg import ForceBlock, LdvBlock
    from hdd_spindle_sim.nodes._qos import DIAGNOSTICS, SAMPLES

    with lease_domain() as lease:
        graph = Graph(tmp_path, lease.domain_id)
        listener = Listener(lease.domain_id)
        arrays = listener.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
        try:
            graph.start("recorder", min_free_disk_bytes=1 << 62, rrd_path="")
            graph.start("analyzer")
            graph.start("spindle_sim", wait_for_command=False, ack_topics=["/nobody/ack"])
            with listener.lock:
                pubs = {"ldv": listener.node.create_publisher(LdvBlock, "/ldv", SAMPLES),
                        "force": listener.node.create_publisher(ForceBlock, "/hammer/force", SAMPLES)}
            deadline = time.monotonic() + 60
            while min(p.get_subscription_count() for p in pubs.values()) < 2:
                assert time.monotonic() < deadline, "recorder and analyzer never subscribed"
                time.sleep(0.1)
            for first in (0, BLOCK, 3 * BLOCK, 3 * BLOCK, 4 * BLOCK):   # a gap (one block missing), a duplicate
                t = first / 16384.0
                ldv, force = LdvBlock(), ForceBlock()
                for m in (ldv, force):
                    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
                    m.first_sample_index, m.sample_rate_hz = first, 16384.0
                ldv.displacement_m = np.zeros(BLOCK).tolist()
                ldv.n_samples = BLOCK
                force.force_n = np.zeros(BLOCK).tolist()
                with listener.lock:
                    pubs["ldv"].publish(ldv)
                    pubs["force"].publish(force)
            # the recorder counts the hole as a gap at once; the analysis, which joins blocks that arrive out
            # of order, holds the two blocks behind it (a gap once MAX_PENDING_BLOCKS wait)
            for node in ("recorder", "analyzer"):
                # a stall may be reported before the later blocks have arrived (a loaded machine): wait for
                # the one that follows the last block, when both streams have all five blocks counted
                s = _wait_status(arrays, f"{node}: streams", lambda s: "stalled" in s.message and all(
                    _values(s).get(f"{kind}_n_blocks") == "5" for kind in ("ldv", "force")))
                v = _values(s)
                assert _level(s) == 1, (node, s.level, s.message)
                for kind, topic in (("ldv", "/ldv"), ("force", "/hammer/force")):
                    assert v[f"{kind}_n_duplicate_blocks"] == "1", (node, v)
                    assert f"{topic}: 1 duplicate blocks" in s.message, s.message
                    if node == "recorder":
                        assert (v[f"{kind}_n_gaps"], v[f"{kind}_n_missing_samples"]) == ("1", str(BLOCK)), v
                        assert f"{topic}: 1 gaps ({BLOCK} samples missing)" in s.message, s.message
                    else:
                        assert (v[f"{kind}_n_gaps"], v[f"{kind}_n_held_blocks"]) == ("0", "2"), v
                        assert f"{topic}: 2 blocks wait behind missing samples from {2 * BLOCK}" in s.message
            disk = _wait_status(arrays, "recorder: disk", lambda s: _level(s) == 2)
            free = shutil.disk_usage(tmp_path).free
            assert abs(float(_values(disk)["free_disk_bytes"]) - free) < 50e6
            assert f"{float(_values(disk)['free_disk_bytes']) / 1e6:.0f} MB free at the bag" in disk.message
            sim = _wait_status(arrays, "spindle_sim: pacing", lambda s: "stalled" in s.message)
            assert _level(sim) == 1 and "waiting for /nobody/ack (no acknowledgement yet)" in sim.message, sim.message
            assert _values(sim)["slowest_consumer"] == "/nobody/ack"
        finally:
            listener.close()
            codes = graph.stop()
    assert set(codes.values()) == {0}, codes
