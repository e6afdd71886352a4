"""Graph faults, injected for real: SIGKILL and SIGSTOP of the simulation process mid-sweep.

Reference: the sweep's contract (nodes/sweep.py): no spindle state for ``stall_timeout_s`` wall
seconds -> SweepStatus "failed" naming the step; run_rig's contract: RigError and a partial report
holding the steps done so far.
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from _faultrig import RigThread, node_pid, status, wait_status  # noqa: E402

from hdd_spindle_sim.errors import RigError  # noqa: E402

STALL_S = 3.0


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP])
def test_dead_or_stalled_simulation_fails_the_sweep_at_its_step(tmp_path, sig):
    """The sweep reports "failed" with step_index=K within stall_timeout_s (+0.5 s for polling);
    run_rig raises RigError; report.json/.md hold the steps before K (all, or all but K-1 whose FRF may be in flight)."""
    rig = RigThread(tmp_path, stall_timeout_s=STALL_S, stop_timeout_s=1.0)
    rig.start()
    st = wait_status(tmp_path, lambda s: s["step_index"] >= 2 and s["state"] == "settling")
    pid = node_pid(tmp_path, "simulation")
    os.kill(pid, sig)
    t_fault = time.monotonic()
    failed = wait_status(tmp_path, lambda s: s["state"] == "failed", timeout_s=STALL_S + 5)
    t_noticed = time.monotonic() - t_fault
    rig.join(60)
    k = failed["step_index"]
    assert k >= st["step_index"] and f"step_index={k}:" in failed["message"]   # the step in progress at the fault
    assert STALL_S - 0.2 <= t_noticed <= STALL_S + 0.5
    assert isinstance(rig.error, RigError) and f"sweep failed: step_index={k}" in str(rig.error)
    if sig == signal.SIGKILL:
        assert "node simulation exited with code -9" in str(rig.error)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["exit_status"] == "failed"
    steps = [s["step_index"] for s in report["steps"]]
    assert steps in (list(range(k)), list(range(k - 1)))   # step k-1's FRF may still be in flight
    assert f"step_index={k}" in (tmp_path / "report.md").read_text()
    print(f"\n{signal.Signals(sig).name}: sweep failed at step {k} after {t_noticed:.2f} s "
          f"(stall_timeout_s={STALL_S}); report has steps {list(range(k))}")
