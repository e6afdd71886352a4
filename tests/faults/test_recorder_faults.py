"""Recorder faults, injected for real: SIGKILL / SIGINT / SIGTERM to the recorder process of a running
rig, an unwritable output directory, a full disk (a small tmpfs, and one filled up during the run).

References: the bag format's crash-safety contract (io/bag/writer.py: valid up to the last checkpoint, every
``flush_interval_s``); the independent reader ``rosbags`` (AnyReader, types from our .msg text);
``rerun rrd verify``; docs/design.md (one-line errors, nothing half-written).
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

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from _faultrig import CONFIG, RERUN, SWEEP, RigThread, closed_bag_summary, ldv_end_s, node_pid, typestore, wait_status  # noqa: E402

from hdd_spindle_sim.rig.replay import analyze_bag  # noqa: E402
from hdd_spindle_sim.errors import RigError  # noqa: E402
from hdd_spindle_sim.io.bag import BagWarning, bag_summary  # noqa: E402
from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.rig.launcher import bytes_needed, run_rig  # noqa: E402

# 41 steps, 18.3 s of sim time: with the simulator paced by the wall clock (real_time), long enough to kill the
# recorder or fill its disk several flush intervals into the sweep and well before its end
LONG = ["sweep.stop_speed_rpm=11700", "sweep.step_speed_rpm=292.5", "sweep.record_length_s=0.05"]


def _rosbags_count(bag: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=typestore()) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


@pytest.mark.parametrize("flush_interval_s", [0.25, 0.5])
def test_sigkill_of_the_recorder_costs_at_most_one_flush_interval(tmp_path, flush_interval_s):
    """SIGKILL mid-sweep: rosbags and analyze_bag read the bag up to the last checkpoint.

    Data lost = sim time the sweep had reached at the kill minus the end of the last LDV block in the
    bag; bounded by flush_interval_s of wall time (times the measured real-time factor) + 0.3 s.
    """
    # real_time: the 18.3 s sweep takes 18.3 s of wall time, so the kill at >= 3 s of sim time lands mid-sweep on
    # any machine (at full speed the sweep could end within the simulator's pacing window of the kill, and
    # the run then ended "ok" on a bag short of its last checkpoint's FRFs)
    rig = RigThread(tmp_path, LONG, stall_timeout_s=3.0, stop_timeout_s=3.0,
                    node_params={"recorder": {"flush_interval_s": flush_interval_s},
                                 "spindle_sim": {"real_time": True}})
    rig.start()
    # from the first status past sim time 0: the sweep's first status can come long before the simulator
    # starts (it waits for every consumer), and then seconds of sim time may pass in one flush interval
    first = wait_status(tmp_path, lambda s: s["sim_time_s"] > 0)
    t_first = time.monotonic()
    pid = node_pid(tmp_path, "recorder")
    prev = first
    while True:   # kill at a status transition after 1.5 flush intervals: its sim time is known
        st = wait_status(tmp_path, lambda s: (s["state"], s["step_index"]) != (prev["state"], prev["step_index"]))
        # late enough that checkpoints have been written and >= 3 s of sim time (48 blocks; the recorder may
        # trail the sweep by the 16-block pacing window) have passed,
        # however slowly a loaded machine started the graph
        late = time.monotonic() - t_first > 1.5 * flush_interval_s + 0.2 and st["sim_time_s"] >= 3.0
        assert st["step_index"] < st["n_steps"] - 3, f"the sweep neared its end before the kill: {st}"
        if late:
            break
        prev = st
    os.kill(pid, signal.SIGKILL)
    t_kill = time.monotonic()
    rig.join(60)
    assert isinstance(rig.error, RigError) and "node recorder exited with code -9" in str(rig.error)
    bag = tmp_path / "bag"
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagWarning)   # the last checkpoint left a complete file
        summary = bag_summary(bag)
    assert not summary.truncated
    counts = _rosbags_count(bag)
    assert counts["/ldv"] == summary.topics["/ldv"].message_count > 10
    rtf = st["sim_time_s"] / (t_kill - t_first)
    lost_s = st["sim_time_s"] - ldv_end_s(bag)
    print(f"\nflush_interval_s={flush_interval_s}: lost {lost_s:.3f} s of sim time "
          f"({lost_s / rtf:.3f} s wall at {rtf:.1f}x real time)")
    assert -0.2 <= lost_s <= (flush_interval_s + 0.3) * rtf
    frfs = analyze_bag(bag, tmp_path / "offline", plots=False)
    assert len(frfs) >= 1 and frfs[0].step_index == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["exit_status"] == "failed" and "recorder" in report["message"]


def test_a_recorder_stopped_in_the_last_step_fails_the_run_though_the_sweep_ends(tmp_path):
    """The simulator runs up to its pacing window past the recorder's last acknowledgement, so the
    sweep may reach "done" after the recorder stopped (SIGTERM: it closes the bag and exits 0): the
    run is still failed, and says why."""
    rig = RigThread(tmp_path, SWEEP, stall_timeout_s=3.0, stop_timeout_s=3.0,
                    node_params={"spindle_sim": {"real_time": True}})
    rig.start()
    n_steps = len(load_config(CONFIG, SWEEP).sweep.speeds_rad_s())
    wait_status(tmp_path, lambda s: s["step_index"] >= n_steps - 1)
    os.kill(node_pid(tmp_path, "recorder"), signal.SIGTERM)
    rig.join(60)
    assert isinstance(rig.error, RigError) and "node recorder exited with code 0" in str(rig.error)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["exit_status"] == "failed" and "recorder" in report["message"]


@pytest.mark.parametrize("flush_interval_s", [0.0, 1.0])
def test_the_bag_holds_every_message_the_nodes_published(tmp_path, flush_interval_s):
    """Every message published on a recorded topic is in the bag. Reference: the publishing nodes' own
    counts (``published`` in their stats files, counted as each ``publish`` returns), and the sweep's
    plan (a speed command and an impact series per step); the bag counted by rosbags' AnyReader.

    ``flush_interval_s=0`` fsyncs after every message: a recorder that slow, with the depth-1 history of
    the command topics on its side, recorded 1 of 9 impact commands and 2 of 9 speed commands."""
    from hdd_spindle_sim.nodes._qos import TOPICS

    report = run_rig(CONFIG, tmp_path, overrides=SWEEP, progress=False, rrd=False, stall_timeout_s=5.0,
                     node_params={"recorder": {"flush_interval_s": flush_interval_s}})
    assert report.ok, report.message
    published: dict[str, int] = {}
    for node in ("sweep", "simulation", "analyzer", "recorder"):
        stats = json.loads((tmp_path / "logs" / f"{node}.stats.json").read_text())
        for topic, n in stats["published"].items():
            published[topic] = published.get(topic, 0) + n
    n_steps = len(load_config(CONFIG, SWEEP).sweep.speeds_rad_s())
    assert published["/spindle/speed_command"] == published["/hammer/impact_command"] == n_steps
    assert published["/frf"] == n_steps and published["/ldv"] > 30
    recorded = _rosbags_count(tmp_path / "bag")
    assert {t: recorded.get(t, 0) for t in TOPICS} == {t: published.get(t, 0) for t in TOPICS}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_sigterm_to_the_recorder_close_bag_and_rrd(tmp_path, sig):
    """The recorder alone gets SIGINT/SIGTERM: the bag gets its summary, the .rrd verifies."""

    chunk = 65536   # small chunks (chunk_size_bytes): many per checkpoint interval
    # real_time: the ~6 s sweep takes ~6 s of wall time, so the signal at step 4 lands mid-sweep on any machine
    rig = RigThread(tmp_path, SWEEP, stall_timeout_s=3.0, stop_timeout_s=3.0,
                    node_params={"recorder": {"chunk_size_bytes": chunk}, "spindle_sim": {"real_time": True}})
    rig.start()
    wait_status(tmp_path, lambda s: s["step_index"] >= 4)
    os.kill(node_pid(tmp_path, "recorder"), sig)
    rig.join(60)
    assert isinstance(rig.error, RigError) and "node recorder exited with code 0" in str(rig.error)
    bag = tmp_path / "bag"
    summary = closed_bag_summary(bag)
    assert summary.topics["/ldv"].message_count >= 1
    from mcap.reader import make_reader

    with open(bag / "bag_0.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    # a chunk closes once it holds chunk_size_bytes (or at a checkpoint): none much bigger, most near it
    sizes = [c.uncompressed_size for c in chunks]
    assert max(sizes) < chunk + 40_000 and sum(sizes) / len(chunks) > chunk / 4 and len(chunks) >= 4, sizes
    assert _rosbags_count(bag)["/ldv"] == summary.topics["/ldv"].message_count
    if RERUN.exists():
        subprocess.run([str(RERUN), "rrd", "verify", str(tmp_path / "rig.rrd")], check=True, capture_output=True)


def _one_line(err: Exception) -> str:
    text = str(err)
    assert "\n" not in text and "Traceback" not in text
    return text


def test_out_dir_under_a_regular_file_is_refused_at_start(tmp_path):
    """As root chmod does not stop writes; a path below a regular file does (ENOTDIR). CLI: exit 2, one line."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(RigError, match=r"^out_dir='.*': not writable: .* is not a directory$"):
        run_rig(CONFIG, blocker / "out", overrides=SWEEP, progress=False)
    proc = subprocess.run([sys.executable, "-m", "hdd_spindle_sim", "run", str(CONFIG), "--out", str(blocker / "out"),
                           "--no-progress"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not writable" in proc.stderr, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def _mount_tmpfs(path: Path, options: str) -> None:
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if proc.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip()}): needs root / CAP_SYS_ADMIN")


@pytest.fixture
def mounts():
    made: list[Path] = []
    yield lambda path, options: (_mount_tmpfs(path, options), made.append(path))
    for path in made:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


@pytest.mark.parametrize("options,expect", [
    ("ro,size=20m", "not writable: Read-only file system"),   # EROFS stops root too
    ("size=300k", "MB free, the run needs about"),             # cannot hold the bag of even the short sweep
])
def test_read_only_or_small_out_dir_is_refused_at_start(tmp_path, mounts, options, expect):
    """A read-only or a 300 kB tmpfs as the output: refused before any node starts, one line, nothing written."""
    where = tmp_path / "mnt"
    mounts(where, options)
    with pytest.raises(RigError) as err:
        run_rig(CONFIG, where / "out", overrides=SWEEP, progress=False)
    assert expect in _one_line(err.value)
    assert list(where.iterdir()) == []


@pytest.mark.parametrize("start_nodes", ["fork", "composed"])
def test_disk_filling_up_mid_run_stops_the_recorder_with_one_line(tmp_path, mounts, start_nodes):
    """The disk fills up during the sweep (a filler file takes the free space): the recorder stops at
    its next checkpoint with one line, run_rig fails naming it, the bag stays valid to its last
    checkpoint and no report is left half-written. Composed, the recorder's error ends it alone
    (nodes/_composed.py), as its process would end."""
    disk = tmp_path / "disk"
    # room for the start-up check of the whole sweep and 2 MB more, so the filler ends the run mid-sweep
    mounts(disk, f"size={(bytes_needed(load_config(CONFIG, LONG)) >> 10) + 2048}k")
    out = disk / "out"
    # real_time: the disk fills at step 8 of 41 with ~14 s of the sweep's wall time left (at full speed
    # the sweep could end before the recorder's next checkpoint)
    rig = RigThread(out, LONG, stall_timeout_s=3.0, stop_timeout_s=3.0, start_nodes=start_nodes,
                    node_params={"recorder": {"flush_interval_s": 0.25}, "spindle_sim": {"real_time": True}})
    rig.start()
    wait_status(out, lambda s: s["step_index"] >= 8)
    with open(disk / "filler", "wb", buffering=0) as f:   # fill every free block (unbuffered: no flush at close)
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    rig.join(90)
    text = _one_line(rig.error)
    assert isinstance(rig.error, RigError) and " exited with code " in text
    # normally "node recorder exited with code 2 (recorder: error: bag ...: No space left on device ...)"; under
    # load another node's log write may hit the full disk first, the launcher then names the full out_dir
    assert "No space left on device" in text, text
    assert not (out / "rig.rrd").exists()   # rerun could not finish it: removed, not left half-written
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagWarning)
        summary = bag_summary(out / "bag")
    assert not summary.truncated and summary.topics["/ldv"].message_count > 0
    assert not (out / "bag" / ".metadata.yaml.tmp").exists()
    for name in ("report.json",):
        if (out / name).exists():
            json.loads((out / name).read_text())
