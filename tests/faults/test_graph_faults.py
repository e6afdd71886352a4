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

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from _faultrig import MIN_BLOCKS, RigThread, node_pid, wait_status  # noqa: E402

from hdd_spindle_sim.errors import RigError  # noqa: E402

STALL_S = 3.0


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP])
def test_dead_or_stalled_simulation_fails_the_sweep_at_its_step(tmp_path, sig):
    """The sweep reports "failed" with step_index=K within stall_timeout_s (+0.5 s for polling);
    run_rig raises RigError; report.json/.md hold the steps before K (all, or all but K-1 whose FRF may be in
    flight, or K's too if its FRF was out before the sweep left it)."""
    # real_time: the sweep lasts its ~6 s of sim time in wall time, so the fault lands mid-sweep on any machine
    rig = RigThread(tmp_path, stall_timeout_s=STALL_S, stop_timeout_s=1.0, node_params={"spindle_sim": {"real_time": True}})
    rig.start()
    # mid-step: "settling" lasts no longer than its state's callback (the impacts are sent, or were sent
    # ahead, at once), so a status.json poll may see "impacting" only
    st = wait_status(tmp_path, lambda s: s["step_index"] >= 2 and s["state"] in ("settling", "impacting"))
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
    # step k-1's FRF may still be in flight; step k's may be out already: the analyzer can finish it from the
    # blocks of its record before the sweep, which leaves the step on the same blocks, has moved on
    assert steps in (list(range(k - 1)), list(range(k)), list(range(k + 1))), (steps, k)
    assert f"step_index={k}" in (tmp_path / "report.md").read_text()
    print(f"\n{signal.Signals(sig).name}: sweep failed at step {k} after {t_noticed:.2f} s "
          f"(stall_timeout_s={STALL_S}); report has steps {list(range(k))}")


@pytest.mark.parametrize("start_nodes", ["fork", "composed"])
def test_sigkill_of_the_launcher_stops_every_node_and_leaves_a_closed_bag(tmp_path, start_nodes):
    """The launcher (here a ``python -c run_rig(...)`` process) is SIGKILLed mid-sweep. Its nodes run in
    sessions of their own, so nothing kills them: each must notice (nodes/_main.py watch_launcher, 0.5 s
    period; composed, nodes/_composed.py: the end of its stdin) and stop as on SIGINT. Reference: no node process left after 5 s, the recorder's bag has
    its MCAP summary (a clean close, not a checkpoint), the run's domain id is free again."""
    import subprocess
    import sys

    from _faultrig import CONFIG, SWEEP, closed_bag_summary
    from hdd_spindle_sim.rig.domain import lease_domain

    # real_time: the 4.2 s sweep takes 4.2 s of wall time, so it is still going at the kill at step 2 (~1 s)
    # on any machine (at 60-70x a sweep of 30 s of sim time lasts 0.5 s)
    code = ("import sys; from hdd_spindle_sim.rig.launcher import run_rig; "
            "run_rig(sys.argv[1], sys.argv[2], overrides=sys.argv[4:], progress=False, ros_domain_id=101, "
            "start_nodes=sys.argv[3], node_params={'spindle_sim': {'real_time': True}})")
    launcher = subprocess.Popen([sys.executable, "-c", code, str(CONFIG), str(tmp_path), start_nodes, *SWEEP])
    try:
        wait_status(tmp_path, lambda s: s["step_index"] >= 2 or launcher.poll() is not None)
        assert launcher.poll() is None, f"the launcher exited with {launcher.returncode} before the kill"
        pids = {name: node_pid(tmp_path, name) for name in ("simulation", "sweep", "analyzer", "recorder")}
    finally:
        launcher.kill()
        launcher.wait()
    t_kill = time.monotonic()
    alive = set(pids)
    while alive and time.monotonic() - t_kill < 5.0:
        alive = {name for name in alive if os.path.exists(f"/proc/{pids[name]}")
                 and open(f"/proc/{pids[name]}/stat").read().split()[2] != "Z"}
        time.sleep(0.05)
    assert not alive, f"still running 5 s after the launcher died: {sorted(alive)}"
    print(f"\nlauncher SIGKILLed: all nodes gone after {time.monotonic() - t_kill:.2f} s")
    summary = closed_bag_summary(tmp_path / "bag")
    assert summary.topics["/ldv"].message_count > 10
    for name in ("recorder", "sweep"):
        assert "the launcher (pid" in (tmp_path / "logs" / f"{name}.log").read_text()
    with lease_domain(101) as lease:   # the nodes held it; they are gone
        assert lease.domain_id == 101


def test_a_killed_analyzer_is_restarted_and_rejoins_the_run(tmp_path):
    """run_rig(respawn=("analyzer",)): SIGKILL of the analyzer at step 3. The new process joins the run in
    progress: its first spindle state is past sample 0, so it acknowledges from there (nodes/_ack.py) and
    the simulator, paced by it, goes on. Reference: the run ends "ok" with the restart and its exit code
    in the stats; the recorder never stopped, so the bag is complete (no gap), and every FRF the new
    analyzer published equals the one an offline replay of that bag computes (the same analysis on the
    same samples), from the step in progress at the kill to the last step."""
    from hdd_spindle_sim.rig.replay import analyze_bag

    rig = RigThread(tmp_path, node_params={"spindle_sim": {"real_time": True}}, respawn=("analyzer",))
    rig.start()
    killed_at = wait_status(tmp_path, lambda s: s["step_index"] >= 3)["step_index"]
    os.kill(node_pid(tmp_path, "analyzer"), signal.SIGKILL)
    rig.join(120)
    assert rig.error is None, str(rig.error)
    report = rig.result.report
    assert report["exit_status"] == "ok" and report["stats"]["restarts"] == {"analyzer": [-9]}
    faults = report["stats"]["stream_faults_recorder"]
    assert faults["ldv_n_gaps"] == faults["ldv_n_duplicate_blocks"] == 0 and faults["ldv_n_blocks"] > MIN_BLOCKS
    live = {f.step_index: f for f in rig.result.frfs}
    assert len(live) == len(rig.result.frfs) == len(report["steps"])   # one FRF per step, also when re-published
    n_steps = report["n_steps_planned"]
    # the steps in progress at the kill, and all later ones: the new process analyzed them from the
    # blocks' history (the tags' history reaches further back, nodes/_qos.py STATE_DEPTH)
    after = [k for k in live if k >= killed_at]
    assert sorted(after) == list(range(killed_at, n_steps)), sorted(live)
    offline = {f.step_index: f for f in analyze_bag(tmp_path / "bag", tmp_path / "offline", plots=False)}
    for k in after:
        assert np.allclose(live[k].estimate.H, offline[k].estimate.H, rtol=1e-9, atol=0), k
    assert "restart 1 of 3" in (tmp_path / "logs" / "analyzer.log").read_text()
    print(f"\nanalyzer SIGKILLed at step {killed_at}; restarted; steps {after[0]}..{after[-1]} analyzed by the "
          f"new process; live FRFs in the report: {sorted(live)}")
