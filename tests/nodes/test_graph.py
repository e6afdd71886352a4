"""End-to-end tests of the rig graph: run_rig starts the four node processes on a short sweep.

References: the model's damped eigenfrequencies (solve.modal.modes, by mode label) for the modes the
live analyzer identifies in each step's FRF; independent bag
readers (rosbags AnyReader with our .msg text, and io.bag.read_bag); the offline replay
(rig.replay.analyze_bag) for the live /frf messages; `rerun rrd verify` for the .rrd.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.rig.replay import analyze_bag, live_frfs  # noqa: E402
from hdd_spindle_sim.errors import SpindleSimError  # noqa: E402
from hdd_spindle_sim.io.bag import BagWarning, read_bag  # noqa: E402
from hdd_spindle_sim.rig.launcher import run_rig  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "paper_example1.yaml"
# three steps (0, 5850, 11700 rpm) with the config's 0.5 s records (2 Hz lines): the modal fit then finds every
# visible mode (with 0.05 s records, 20 Hz lines, it misses most of them at 5850 rpm and is 0.3 % off)
SHORT = ["sweep.stop_speed_rpm=11700", "sweep.step_speed_rpm=5850"]
FREQUENCY_TOLERANCE = 1e-3   # identified against the model's damped frequency (measured offline: <= 1.7e-4)
RERUN = ROOT / ".venv" / "bin" / "rerun"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rig")
    return run_rig(CONFIG, out, overrides=SHORT, progress=False, timeout_s=90)


def test_every_identified_mode_is_at_the_models_damped_frequency_of_its_label(run):
    """Each step's /frf/modes (the live analyzer's modal fit of its FRF): every visible mode, (0,0) to
    (0,3) families at least, is identified, at the damped frequency ``Im(lambda) / 2 pi`` of the
    model's mode of the same label at the step's speed (solve.modal.modes, computed here) within
    0.1 %; the report's modal rows are those messages."""
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.replay import live_step_modes
    from hdd_spindle_sim.solve.modal import modes

    assert run.ok and [s["step_index"] for s in run.report["steps"]] == [0, 1, 2]
    model = assemble_spindle(load_config(CONFIG, SHORT))
    step_modes = live_step_modes(run.out_dir / "bag")
    assert [sm.step_index for sm in step_modes] == [0, 1, 2]
    rows = {(r["step_index"], r["mode_label"]): r for r in run.report["modal_identification"]["steps"]}
    for sm in step_modes:
        assert {lab.split(" ")[0] for lab in sm.labels} >= {"(0,0)", "(0,1)", "(0,2)", "(0,3)"}, sm.labels
        assert np.all(np.isfinite(sm.frequency_hz)), (sm.step_index, sm.labels, sm.frequency_hz)
        reference = modes(model, sm.speed_rad_s)
        for label, f_identified in zip(sm.labels, sm.frequency_hz):
            f_model = reference.frequency_hz[reference.find(label)]
            error = np.min(np.abs(f_identified / f_model - 1.0))
            assert error < FREQUENCY_TOLERANCE, (sm.step_index, label, f_identified, f_model)
            assert rows[sm.step_index, label]["frequency_hz"] == f_identified
    for name in ("report.json", "report.md", "waterfall.png", "campbell.png", "rig.rrd"):
        assert (run.out_dir / name).stat().st_size > 0
    assert not (run.out_dir / "logs" / "campbell.png").exists()   # drawn during the run, moved into place


def test_bag_reads_back_with_rosbags_and_read_bag(run):
    """AnyReader (types from our .msg text) decodes every message; stamps monotonic; LDV contiguous; QoS present."""
    from rosbags.highlevel import AnyReader
    from rosbags_types import typestore

    store = typestore()
    bag = run.out_dir / "bag"
    with AnyReader([bag], default_typestore=store) as reader:
        for conn in reader.connections:
            assert conn.ext.offered_qos_profiles, conn.topic
        n = 0
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
    assert n > 100
    last: dict[str, int] = {}
    next_index = None
    for topic, t_ns, msg in read_bag(bag):
        assert t_ns >= last.get(topic, 0), topic
        last[topic] = t_ns
        if topic == "/ldv":
            assert next_index is None or msg.first_sample_index == next_index
            next_index = msg.first_sample_index + len(msg.displacement_m)
    assert next_index and next_index > 0
    text = (bag / "metadata.yaml").read_text()
    assert text.count("offered_qos_profiles") >= 9 and "transient_local" in text


def test_the_sweep_plans_each_step_ahead_and_every_hit_lands_on_a_settled_spindle(run):
    """plan_ahead (nodes/sweep.py): the impacts of every step after the first come one block after the
    spindle is due to reach its speed, not a settled state plus the command lead later. Reference: the
    bag alone. Every hit (a rising edge of /hammer/force) starts where /spindle/state shows the
    spindle settled at the target of the step the analysis tags it with (the last /sweep/status
    stamped at or before it), and each step's first status comes after the previous step's last
    record and before its first hit."""
    from hdd_spindle_sim.config import load_config

    cfg = load_config(CONFIG, SHORT)
    sw, fs = cfg.sweep, cfg.vibrometer.sample_rate_hz
    block_s = cfg.vibrometer.block_size / fs
    force, states, status = {}, [], []
    for topic, t_ns, msg in read_bag(run.out_dir / "bag"):
        if topic == "/hammer/force":
            force[msg.first_sample_index] = np.asarray(msg.force_n)
        elif topic == "/spindle/state":
            states.append((t_ns / 1e9, msg.settled, msg.target_speed_rad_s))
        elif topic == "/sweep/status" and msg.state not in ("idle", "done"):
            status.append((t_ns / 1e9, msg.step_index))
    f = np.concatenate([force[k] for k in sorted(force)])
    above = f > 0.3 * cfg.hammer.peak_force_n
    hits = np.flatnonzero(above[1:] & ~above[:-1]) / fs
    assert len(hits) == sw.impacts_per_step * len(sw.speeds_rad_s())
    status.sort()
    steps = {}
    for t in hits:
        step = [k for ts, k in status if ts <= t][-1]
        steps.setdefault(step, []).append(t)
        t_state, settled, target = next(st for st in sorted(states) if st[0] >= t)
        assert settled and target == sw.speeds_rad_s()[step], (t, step, t_state)
    speeds = sw.speeds_rad_s()
    assert sorted(steps) == list(range(len(speeds)))
    for k in range(1, len(speeds)):
        first_status = min(ts for ts, j in status if j == k)
        assert steps[k - 1][-1] + sw.record_length_s - sw.pre_trigger_s <= first_status < steps[k][0]
        # the ramp starts one hit period after the last hit; the first hit is the ramp, the settling
        # and one block later (a contact starts within a sample of its commanded instant)
        due = steps[k - 1][-1] + sw.hit_period_s + abs(speeds[k] - speeds[k - 1]) / sw.ramp_rate_rad_s2
        assert steps[k][0] - (due + sw.settle_time_s + block_s) == pytest.approx(0.0, abs=2.0 / fs), k


def test_offline_replay_equals_live_frfs(run, tmp_path):
    """analyze_bag on the recorded bag reproduces the live /frf messages (to 1e-12 relative)."""
    live = live_frfs(run.out_dir / "bag")
    offline = analyze_bag(run.out_dir / "bag", tmp_path)
    assert [m.step_index for m in live] == [f.step_index for f in offline]
    for msg, frf in zip(live, offline):
        h = np.asarray(msg.response_real_m_per_n) + 1j * np.asarray(msg.response_imag_m_per_n)
        np.testing.assert_allclose(h, frf.estimate.H[0, 0], rtol=1e-12, atol=0)


@pytest.mark.skipif(not RERUN.exists(), reason="rerun CLI not in .venv/bin")
def test_the_nodes_get_the_discovery_profile_unless_the_user_chose_one(run, tmp_path):
    """The run leaves fastdds_profile.xml: Fast DDS's participant profile with 40 initial announcements
    0.1 s apart, a shared-memory segment for twice the pacing window of the run's blocks and a 0.1 s
    heartbeat (rig/fastdds.py); the launcher points the nodes at it, but never over a user's own
    profile or another RMW."""
    import xml.etree.ElementTree as ET

    from hdd_spindle_sim.rig.fastdds import SEGMENT_BLOCKS, use_profile
    from hdd_spindle_sim.rig.pacing import PACING_WINDOW_BLOCKS

    ns = {"d": "http://www.eprosima.com"}
    root = ET.parse(run.out_dir / "fastdds_profile.xml").getroot()
    announce = root.find("d:profiles/d:participant/d:rtps/d:builtin/d:discovery_config/d:initialAnnouncements", ns)
    assert root.find("d:profiles/d:participant", ns).get("is_default_profile") == "true"
    assert int(announce.find("d:count", ns).text) == 40
    assert int(announce.find("d:period/d:nanosec", ns).text) == 100_000_000
    shm = root.find("d:profiles/d:transport_descriptors/d:transport_descriptor[d:type='SHM']", ns)
    users = [e.text for e in root.findall("d:profiles/d:participant/d:rtps/d:userTransports/d:transport_id", ns)]
    assert shm.find("d:transport_id", ns).text in users
    assert SEGMENT_BLOCKS == 2 * PACING_WINDOW_BLOCKS
    # /ldv displacement + velocity and /hammer/force, float64, of the run's blocks
    block_bytes = 3 * 8 * load_config(CONFIG, SHORT).vibrometer.block_size
    assert SEGMENT_BLOCKS * block_bytes <= int(shm.find("d:segment_size", ns).text) <= 1.1 * SEGMENT_BLOCKS * block_bytes
    beat = root.find("d:profiles/d:data_writer/d:times/d:heartbeat_period", ns)
    assert root.find("d:profiles/d:data_writer", ns).get("is_default_profile") == "true"
    assert (int(beat.find("d:sec", ns).text), int(beat.find("d:nanosec", ns).text)) == (0, 100_000_000)
    env: dict[str, str] = {}
    use_profile(env, tmp_path / "fastdds_profile.xml")
    assert env == {"FASTDDS_DEFAULT_PROFILES_FILE": str((tmp_path / "fastdds_profile.xml").resolve())}
    for mine in ({"FASTDDS_DEFAULT_PROFILES_FILE": "/my/profile.xml"}, {"FASTRTPS_DEFAULT_PROFILES_FILE": "/x.xml"},
                 {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}):
        env = dict(mine)
        use_profile(env, tmp_path / "fastdds_profile.xml")
        assert env == mine


def test_rrd_verifies(run):
    subprocess.run([str(RERUN), "rrd", "verify", str(run.out_dir / "rig.rrd")], check=True, capture_output=True)


@pytest.mark.parametrize("sig,start_nodes", [(signal.SIGINT, "fork"), (signal.SIGTERM, "fork"),
                                             (signal.SIGINT, "composed")])
def test_interrupted_run_leaves_readable_bag_and_rrd(tmp_path, sig, start_nodes):
    """A run stopped by SIGINT / SIGTERM mid-sweep still leaves a readable bag and a verifiable .rrd
    (the nodes in processes of their own, or composed in one). The simulator runs at real time: the 52 s
    sweep lasts under a second at 60-70x, and could end before the first checkpoint."""
    code = (f"from hdd_spindle_sim.rig.launcher import run_rig\n"
            f"run_rig({str(CONFIG)!r}, {str(tmp_path)!r}, progress=False, overrides=['sweep.record_length_s=0.05'], "
            f"start_nodes={start_nodes!r}, node_params={{'spindle_sim': {{'real_time': True}}}})\n")
    proc = subprocess.Popen([sys.executable, "-c", code], env=os.environ.copy())
    deadline = time.monotonic() + 60
    status = tmp_path / "logs" / "status.json"
    # interrupt mid-sweep once data flows: the first impact has been fired (a loaded machine may take
    # seconds) and the recorder has checkpointed /ldv blocks to the bag
    while True:
        assert time.monotonic() < deadline and proc.poll() is None, "no impact and no /ldv in the bag in 60 s"
        try:
            st = json.loads(status.read_text())
        except (OSError, ValueError):
            st = {}
        if st.get("state") in ("impacting", "done") or st.get("step_index", 0) >= 1:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", BagWarning)   # the bag is still being written
                try:
                    if any(True for _ in read_bag(tmp_path / "bag", ["/ldv"])):
                        break
                except (SpindleSimError, OSError):
                    pass   # not created yet, or between a checkpoint's writes
        time.sleep(0.1)
    proc.send_signal(sig)
    assert proc.wait(60) != 0
    n = sum(1 for _ in read_bag(tmp_path / "bag", ["/ldv"]))
    assert n > 0
    if RERUN.exists():
        subprocess.run([str(RERUN), "rrd", "verify", str(tmp_path / "rig.rrd")], check=True, capture_output=True)
