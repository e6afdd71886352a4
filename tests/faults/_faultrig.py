"""Helpers for the fault tests: a rig run in a thread, its node processes found by pid, status polling.

The nodes of one run are the processes whose command line holds that run's ``params.yaml`` (each
run has its own out dir): a node forked by the launcher's node starter has the starter's command line
and its own name as ``/proc/PID/comm``; a node started as ``python -m hdd_spindle_sim.nodes.<node>``
has its module on its command line; composed nodes (``start_nodes="composed"``) are all the one
``hdd_spindle_sim.nodes._composed`` process. So a test can send a real signal to exactly one real node.
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

from rosbags_types import typestore  # noqa: F401  (re-exported for the fault tests)

from hdd_spindle_sim.rig.launcher import run_rig

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "paper_example1.yaml"
RERUN = ROOT / ".venv" / "bin" / "rerun"
# a sweep of 0..11700 rpm in 9 steps, 50 ms records: ~5 s of sim time, 1-2 s of wall time
SWEEP = ["sweep.stop_speed_rpm=11700", "sweep.step_speed_rpm=1462.5", "sweep.record_length_s=0.05"]
# a floor on the blocks of a whole SWEEP run (9 steps of three 0.05 s records, about 0.28 s of sim
# time each with the sweep planning ahead: 43-44 blocks of 1024 samples), so a run that ended early fails
MIN_BLOCKS = 35


class RigThread(threading.Thread):
    """``run_rig(CONFIG, out, ...)`` in a thread; ``result`` or ``error`` when it ends."""

    def __init__(self, out: Path, overrides=SWEEP, **kwargs) -> None:
        super().__init__(daemon=True)
        self.out, self.overrides, self.kwargs = Path(out), list(overrides), kwargs
        self.result = self.error = None

    def run(self) -> None:
        try:
            self.result = run_rig(CONFIG, self.out, overrides=self.overrides, progress=False, **self.kwargs)
        except Exception as err:  # noqa: BLE001 - the test inspects it
            self.error = err


def node_pid(out: Path, node: str, timeout_s: float = 30.0) -> int:
    """Pid of node ``node`` (``hdd_spindle_sim.nodes.<node>``) started for ``out``: a forked node by its
    stdout, ``out/logs/<node>.log`` (its command line is its starter's, which the run reached by its
    stdin); a node process or the composed process by its params.yaml on the command line."""
    params = str(Path(out) / "params.yaml")
    log = str(Path(out) / "logs" / f"{node}.log")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                comm = Path(f"/proc/{pid}/comm").read_text().strip()
                stdout = os.readlink(f"/proc/{pid}/fd/1")
            except OSError:
                continue
            composed = b"hdd_spindle_sim.nodes._composed" in argv
            if (comm == node and stdout == log) or (params.encode() in argv and (
                    f"hdd_spindle_sim.nodes.{node}".encode() in argv or composed)):
                return int(pid)
        time.sleep(0.05)
    raise TimeoutError(f"no {node} process for {out}")


def run_domain_id(out: Path, timeout_s: float = 5.0) -> str:
    """The ROS_DOMAIN_ID the launcher leased for the run in ``out`` (its ``logs/ros_domain_id``; a forked
    node's /proc environ is its starter's, spawned before the lease)."""
    from hdd_spindle_sim.rig.domain import DOMAIN_FILE

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            return str(int((Path(out) / "logs" / DOMAIN_FILE).read_text()))
        except (OSError, ValueError):
            time.sleep(0.05)
    raise TimeoutError(f"no logs/{DOMAIN_FILE} in {out}")


# a sweep of 21 steps with the simulator paced by the wall clock (real_time): ~12 s of wall time however
# fast the machine, so a test node can join it (a new participant took 1.7 s to be matched here)
WALL_PACED = ["sweep.stop_speed_rpm=11700", "sweep.step_speed_rpm=585", "sweep.record_length_s=0.05"]


def join_running_rig(out: Path, monkeypatch, at_step: int):
    """Start a WALL_PACED rig in ``out``; once it reaches ``at_step``, an rclpy context in its domain.

    Returns ``(rig, context)``; the caller shuts the context down and joins the rig."""
    import rclpy

    rig = RigThread(out, WALL_PACED, node_params={"spindle_sim": {"real_time": True}})
    rig.start()
    wait_status(out, lambda st: st.get("step_index", 0) >= at_step, timeout_s=90)
    monkeypatch.setenv("ROS_DOMAIN_ID", run_domain_id(out))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(context=context)
    return rig, context


def status(out: Path) -> dict:
    try:
        return json.loads((Path(out) / "logs" / "status.json").read_text())
    except (OSError, ValueError):
        return {}


def wait_status(out: Path, predicate, timeout_s: float = 60.0, poll_s: float = 0.005) -> dict:
    """Poll status.json until ``predicate(status)``; return that status."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        st = status(out)
        if st and predicate(st):
            return st
        time.sleep(poll_s)
    raise TimeoutError(f"status never matched; last {status(out)}")


def closed_bag_summary(bag: Path):
    """``bag_summary`` of a bag that was closed properly: no salvage warning, an MCAP summary section
    whose statistics agree with it (a checkpoint alone would also read, but by salvage)."""
    import warnings

    from mcap.reader import make_reader

    from hdd_spindle_sim.io.bag import BagWarning, bag_summary

    with warnings.catch_warnings():
        warnings.simplefilter("error", BagWarning)
        summary = bag_summary(bag)
    with open(Path(bag) / "bag_0.mcap", "rb") as f:
        mcap_summary = make_reader(f).get_summary()
    assert mcap_summary is not None and mcap_summary.statistics.message_count == summary.message_count
    return summary


def ldv_end_s(bag: Path) -> float:
    """Sim time [s] one past the last LDV sample in ``bag`` (salvaging read)."""
    import warnings

    from hdd_spindle_sim.io.bag import BagWarning, read_bag

    end = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagWarning)
        for _, _, msg in read_bag(bag, ["/ldv"]):
            end = max(end, (msg.first_sample_index + len(msg.displacement_m)) / msg.sample_rate_hz)
    return end
