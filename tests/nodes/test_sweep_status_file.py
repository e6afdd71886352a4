"""nodes/sweep.py's ``status_file``: the newest /sweep/status, written at most every
``STATUS_FILE_PERIOD_S`` of wall time, at once for a status that ends the sweep, and a status still
due written by the node's wall-clock timer (and when the node ends).

Reference: the statuses handed to the node, each with its own step index and state, against the JSON
the file holds after each; the wall clock is the test's (``time.monotonic`` of the module replaced), so
no timing is measured.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from hdd_spindle_sim.nodes import sweep as sweep_module  # noqa: E402
from hdd_spindle_sim.rig.sweep_planner import StatusUpdate  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "config" / "paper_example1.yaml"


def status(state: str, step_index: int, t_s: float) -> StatusUpdate:
    return StatusUpdate(stamp_s=t_s, state=state, message="", step_index=step_index, n_steps=5,
                        target_speed_rad_s=700.0, speed_rad_s=700.0, impacts_done=0, impacts_per_step=3,
                        progress=step_index / 5, heartbeat=False)


def test_status_file_holds_the_newest_status_within_its_period(rclpy_context, tmp_path, monkeypatch):
    path = tmp_path / "status.json"
    node = sweep_module.SweepNode(context=rclpy_context, cli_args=[
        "--ros-args", "-p", f"config_file:={CONFIG}", "-p", "autostart:=false", "-p", f"status_file:={path}"])
    now = [1000.0]
    monkeypatch.setattr(sweep_module.time, "monotonic", lambda: now[0])
    read = lambda: json.loads(path.read_text())   # noqa: E731
    try:
        node.mirror_status(status("ramping", 0, 0.0))
        assert read()["state"] == "ramping"                       # the first one at once
        now[0] += 0.5 * sweep_module.STATUS_FILE_PERIOD_S
        node.mirror_status(status("impacting", 0, 0.5))
        node.mirror_status(status("ramping", 1, 1.0))
        assert (read()["state"], read()["step_index"]) == ("ramping", 0)   # within the period: not yet
        now[0] += 0.6 * sweep_module.STATUS_FILE_PERIOD_S
        node.on_tick()                                             # the timer writes the newest one due
        assert (read()["state"], read()["step_index"], read()["sim_time_s"]) == ("ramping", 1, 1.0)
        node.mirror_status(status("impacting", 1, 1.5))
        node.mirror_status(status("done", 1, 2.0))                 # ends the sweep: at once
        assert (read()["state"], read()["sim_time_s"]) == ("done", 2.0)
        node.mirror_status(status("idle", 1, 2.5))
        assert read()["state"] == "idle"
        now[0] += 10.0
        node.mirror_status(status("ramping", 0, 3.0))              # a new sweep, a period after the last write
        assert read()["state"] == "ramping"
        node.mirror_status(status("impacting", 0, 3.5))
        sweep_module._write_stats(node)                            # the node ends: nothing left unwritten
        assert (read()["state"], read()["sim_time_s"]) == ("impacting", 3.5)
    finally:
        node.destroy_node()
