"""The installed node executables started one by one with config/params_example2.yaml, as ``ros2 run``
starts them (no launcher): the sweep finishes, the idle graph afterwards records at the real-time
rate, /diagnostics reports each node's health, and the bag plays back into a fresh analyzer.

References: the wall clock (an idle rig paces itself to it, so sim time and data may grow at most at
the real-time rate); the bag's own data rate during the sweep; ``shutil.disk_usage`` for the
recorder's free disk; the offline analysis (``analyze_bag``) for the FRFs of a played bag; the
counts of a topic-renamed copy of the bag.
"""

from __future__ import annotations

import shutil
import time
import warnings

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from _standalone import EXE, PARAMS, SHORT, Graph, Listener, bag_bytes  # noqa: E402

from hdd_spindle_sim.io.bag import BagWarning, BagWriter, bag_summary, read_bag, read_bag_raw  # noqa: E402
from hdd_spindle_sim.rig.domain import lease_domain  # noqa: E402
from hdd_spindle_sim.rig.replay import analyze_bag  # noqa: E402

IDLE_S = 6.0
PLAYED = ["/ldv", "/hammer/force", "/spindle/state", "/sweep/status"]
RENAMED = {"/ldv": "/rig2/vibrometer", "/hammer/force": "/rig2/hammer", "/spindle/state": "/rig2/spindle",
           "/sweep/status": "/rig2/sweep"}
KINDS = {"/ldv": "ldv", "/hammer/force": "force", "/spindle/state": "state", "/sweep/status": "status"}

pytestmark = pytest.mark.skipif(not (EXE / "recorder").exists(), reason="no colcon install tree (tools/setup.sh)")


def _wait_bag_holds_done(bag, timeout_s: float) -> None:
    """Wait until the recorder has checkpointed the sweep's 'done' /sweep/status to the bag on disk."""
    from hdd_spindle_sim.errors import SpindleSimError

    deadline = time.monotonic() + timeout_s
    while True:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BagWarning)   # the bag is still being written
            try:
                if any(m.state == "done" for _, _, m in read_bag(bag, ["/sweep/status"])):
                    return
            except (SpindleSimError, OSError):
                pass   # between a checkpoint's writes
        assert time.monotonic() < deadline, f"no 'done' /sweep/status in {bag} after {timeout_s} s"
        time.sleep(0.1)


@pytest.fixture(scope="module")
def standalone(tmp_path_factory):
    """Start recorder, analyzer, sweep, spindle_sim; wait for 'sweep done'; stay idle IDLE_S; stop."""
    from diagnostic_msgs.msg import DiagnosticArray

    from hdd_spindle_sim.nodes._qos import DIAGNOSTICS

    cwd = tmp_path_factory.mktemp("standalone")
    with lease_domain() as lease:
        graph = Graph(cwd, lease.domain_id)
        listener = Listener(lease.domain_id)
        diagnostics = listener.subscribe(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
        try:
            graph.start("recorder", max_bag_duration_s=2.0)   # a split bag (rosbag2 style)
            for node in ("analyzer", "sweep", "spindle_sim"):
                graph.start(node)
            graph.wait_log("sweep", "sweep done", timeout_s=240)
            t_done = time.monotonic()
            bag = cwd / "rig_example2" / "bag"
            _wait_bag_holds_done(bag, timeout_s=60)   # a recorder checkpoint past the end of the sweep
            size0, t0 = bag_bytes(bag), time.monotonic()
            n_diag0 = len(diagnostics)
            time.sleep(IDLE_S)
            size1, t1 = bag_bytes(bag), time.monotonic()
            idle_diagnostics = list(diagnostics[n_diag0:])
            free_disk = shutil.disk_usage(bag).free
            t_stop = time.monotonic()
            codes = graph.stop()
            rrd = cwd / "rig_example2" / "rig.rrd"   # the params file's rrd_path: built after the recorder stops
            deadline = time.monotonic() + 180.0
            while not rrd.exists() and time.monotonic() < deadline and not rrd.with_suffix(".rrd.error.log").exists():
                time.sleep(0.5)
        finally:
            listener.close()
            graph.stop()
    return {"cwd": cwd, "bag": bag, "graph": graph, "codes": codes, "idle_growth": size1 - size0,
            "idle_wall_s": t1 - t0, "wall_done_to_stop_s": t_stop - t_done, "diagnostics": idle_diagnostics,
            "free_disk": free_disk, "rrd": rrd}


def test_recorder_split_the_bag_by_sim_time(standalone):
    """max_bag_duration_s=2: metadata.yaml lists the files in order, covering the run, and each file
    holds at most 2 s of log time after its first message (rosbag2's split rule). Log time is the
    header stamp, so a file may also hold a message stamped earlier than its first one: an /frf is
    stamped at its step's first trigger and published when the step's records are complete. The
    metadata's duration (latest minus earliest log time) counts those as well."""
    import yaml
    from mcap.reader import make_reader

    info = yaml.safe_load((standalone["bag"] / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = info["files"]
    assert len(files) >= 3 and info["relative_file_paths"] == [f"bag_{i}.mcap" for i in range(len(files))]
    for entry in files:
        with open(standalone["bag"] / entry["path"], "rb") as f:
            times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
        assert max(times) - times[0] <= 2_000_000_000, entry["path"]
        assert entry["duration"]["nanoseconds"] == max(times) - min(times), entry["path"]
    assert sum(f["message_count"] for f in files) == info["message_count"] == bag_summary(standalone["bag"]).message_count


def test_recorder_builds_the_rerun_view_of_its_bag_when_it_stops(standalone):
    """rrd_path (set in config/params_example2.yaml): after the recorder stopped, its background export
    wrote the .rrd (complete: no .tmp left, no error log), `rerun rrd verify` accepts it, and its force
    series holds the bag's force samples (the reference: the bag, read back by io.bag)."""
    from rrd_read import read, series, verify

    rrd = standalone["rrd"]
    assert rrd.is_file() and not rrd.with_suffix(".rrd.tmp").exists(), sorted(rrd.parent.iterdir())
    assert not rrd.with_suffix(".rrd.error.log").exists()
    assert "building the Rerun view of" in standalone["graph"].log("recorder")
    assert verify(rrd).returncode == 0
    force = np.concatenate([m.force_n for _, _, m in read_bag(standalone["bag"], ["/hammer/force"])])
    _, values = series(read(rrd)["/force/force_n"])
    assert len(values) > 0 and np.max(values) == pytest.approx(np.max(force), rel=1e-12)


def test_sweep_finishes_and_every_node_logs_in_rpm_and_hz(standalone):
    """Exit code 0 for every node; the sweep logs each of its 3 steps in rpm and Hz, the analyzer each FRF
    in rpm; no node log mentions rad/s."""
    from hdd_spindle_sim.rig.replay import bag_config

    graph = standalone["graph"]
    assert set(standalone["codes"].values()) == {0}, standalone["codes"]
    sweep = graph.log("sweep")
    n = bag_config(standalone["bag"]).sweep.impacts_per_step
    for i, rpm in enumerate((6400, 6415, 6430)):
        assert f"step {i + 1}/3 (step_index {i}, {rpm} rpm = {rpm / 60:.2f} Hz): ramping" in sweep, sweep
        assert f"step {i + 1}/3 (step_index {i}, {rpm} rpm = {rpm / 60:.2f} Hz): {n} impacts recorded" in sweep
    analyzer = graph.log("analyzer")
    for i, rpm in enumerate((6400, 6415, 6430)):
        assert f"FRF step_index {i}: {rpm} rpm" in analyzer, analyzer
    for node in ("recorder", "analyzer", "sweep", "spindle_sim"):
        assert "rad/s" not in graph.log(node), node


def test_disk_index_is_the_top_disk_as_documented(standalone):
    """One convention: every LdvBlock, ForceBlock and Frf of the run names disk n_disks - 1, the disk the
    model places highest on the spin axis (largest z), which the .msg comments call the top disk."""
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.replay import bag_config

    config = bag_config(standalone["bag"])
    top = int(np.argmax(assemble_spindle(config).disk_z_m))
    assert top == config.stack.n_disks - 1 == 2
    seen = set()
    for topic, _, msg in read_bag(standalone["bag"], ["/ldv", "/hammer/force", "/frf"]):
        seen |= {(topic, msg.input_disk_index), (topic, msg.output_disk_index)} if topic == "/frf" \
            else {(topic, msg.disk_index)}
    assert seen == {("/ldv", top), ("/hammer/force", top), ("/frf", top)}
    for name in ("LdvBlock", "ForceBlock"):
        text = (EXE.parents[1] / "share" / "hdd_spindle_sim" / "msg" / f"{name}.msg").read_text()
        assert "0 = the\n# lowest disk, n_disks - 1 = the top disk" in text, name


def test_idle_graph_records_at_most_at_the_real_time_rate(standalone):
    """After the sweep, an idle rig paces itself to the wall clock: over the idle stretch the bag grows by
    at most 1.5 x (its bytes per sim second) x (wall seconds) + one MCAP chunk, and the sim time
    recorded after 'sweep done' is at most 1.2 x the wall time that passed (+ 0.5 s). (Upper bounds only:
    a machine too loaded for real time records less, and says so on /diagnostics.)"""
    bag = standalone["bag"]
    summary = bag_summary(bag)
    rate = bag_bytes(bag) / ((summary.end_time_ns - summary.start_time_ns) / 1e9)   # bytes per sim second
    allowed = 1.5 * rate * standalone["idle_wall_s"] + (1 << 20)
    assert standalone["idle_growth"] <= allowed, (standalone["idle_growth"], allowed, rate)
    done_ns = next(t for _, t, m in read_bag(bag, ["/sweep/status"]) if m.state == "done")
    idle_sim_s = (summary.end_time_ns - done_ns) / 1e9
    assert idle_sim_s <= 1.2 * standalone["wall_done_to_stop_s"] + 0.5, (idle_sim_s, standalone["wall_done_to_stop_s"])
    assert idle_sim_s > 0.0   # and the idle rig did keep recording


def test_diagnostics_report_each_nodes_health(standalone):
    """/diagnostics (DiagnosticArray, once a second per node) names every node's checks; the idle graph
    is healthy (OK, no gap, no duplicate), its disk check as healthy as the disk (a CI run with 633 MB
    free got the warning, rightly); the recorder's free disk is the disk's (within 50 MB)."""
    latest = {}
    for array in standalone["diagnostics"]:
        for status in array.status:
            latest[status.name] = status
    names = {"recorder: streams", "recorder: disk", "analyzer: streams", "sweep: sweep", "spindle_sim: pacing"}
    assert names <= set(latest), sorted(latest)
    # the recorder's disk check warns below WARN_FREE_FACTOR times min_free_disk_bytes (at its default) free:
    # on a machine that short of disk it must say so, near that line it may say either
    from hdd_spindle_sim.nodes.recorder import MIN_FREE_DISK_BYTES, WARN_FREE_FACTOR

    warn_below = WARN_FREE_FACTOR * MIN_FREE_DISK_BYTES
    for name in names:
        s = latest[name]
        if name == "recorder: disk" and standalone["free_disk"] < warn_below + 50e6:
            if standalone["free_disk"] < warn_below - 50e6:
                assert s.level in (b"\x01", b"\x02") and "MB free at the bag" in s.message, (name, s.level, s.message)
            continue
        # OK, or a warning about the machine's load only (a block late by > 2 s, no real time possible)
        load_only = all(p.startswith(("stalled", "behind the wall clock")) for p in s.message.split("; "))
        assert s.hardware_id == "hdd_spindle_rig" and (s.level in (0, b"\x00") or (s.level == b"\x01" and load_only)), \
            (name, s.level, s.message)
    values = {name: {kv.key: kv.value for kv in latest[name].values} for name in names}
    for name in ("recorder: streams", "analyzer: streams"):
        v = values[name]
        assert v["ldv_n_gaps"] == v["ldv_n_duplicate_blocks"] == v["force_n_gaps"] == "0", v
    assert abs(float(values["recorder: disk"]["free_disk_bytes"]) - standalone["free_disk"]) < 50e6
    assert values["sweep: sweep"]["state"] == "done" and values["sweep: sweep"]["n_steps"] == "3"
    assert values["spindle_sim: pacing"]["pacing"] == "wall clock"   # idle: paced by the wall clock
    # the lag of sim time behind the wall clock (PacingWatch): a block is computed only once the wall clock
    # has reached its start, so sim time leads by at most one block; without a "behind the wall clock by
    # X s" warning the lag is at most LAG_WARN_S, with one X is the lag
    from hdd_spindle_sim.nodes._diagnostics import PacingWatch
    from hdd_spindle_sim.rig.replay import bag_config

    vib = bag_config(standalone["bag"]).vibrometer
    lag = float(values["spindle_sim: pacing"]["wall_lag_s"])
    assert lag >= -vib.block_size / vib.sample_rate_hz - 1e-6, lag
    behind = [p for p in latest["spindle_sim: pacing"].message.split("; ") if p.startswith("behind the wall clock by ")]
    if behind:
        assert float(behind[0].removeprefix("behind the wall clock by ").split(" s")[0]) == pytest.approx(lag, abs=0.006)
    else:
        assert lag <= PacingWatch.LAG_WARN_S, (lag, latest["spindle_sim: pacing"].message)


def _frfs_of_fresh_analyzer(tmp_path, bag, *play_args):
    """Play ``bag`` (hdd-spindle-rig play) into a fresh analyzer node; the /frf messages it publishes."""
    from hdd_spindle_sim.msg import Frf
    from hdd_spindle_sim.nodes._qos import RESULTS
    from rosgraph_msgs.msg import Clock
    from hdd_spindle_sim.nodes._qos import EVENTS

    with lease_domain() as lease:
        graph = Graph(tmp_path, lease.domain_id)
        listener = Listener(lease.domain_id)
        frfs = listener.subscribe(Frf, "/frf", RESULTS)
        clock = listener.subscribe(Clock, "/clock", EVENTS)
        try:
            graph.start("analyzer")
            played = graph.run("hdd-spindle-rig", "play", str(bag), "--rate", "4", "--ack-topic",
                               "/analyzer/ldv_ack", *play_args, timeout_s=240)
            assert played.returncode == 0, (played.stdout, played.stderr)
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and len(frfs) < 3:
                time.sleep(0.1)
        finally:
            listener.close()
            codes = graph.stop()
    assert codes == {"analyzer": 0}, (codes, graph.log("analyzer"))
    return list(frfs), [c.clock.sec * 10**9 + c.clock.nanosec for c in clock]


def _assert_same_frfs(live, offline):
    assert [m.step_index for m in live] == [f.step_index for f in offline] == [0, 1, 2]
    for msg, frf in zip(live, offline):
        h = np.asarray(msg.response_real_m_per_n) + 1j * np.asarray(msg.response_imag_m_per_n)
        np.testing.assert_allclose(h, frf.estimate.H[0, 0], rtol=1e-12, atol=0)
        np.testing.assert_allclose(msg.coherence, frf.estimate.coherence[0, 0], rtol=1e-12, atol=0)


def test_played_bag_gives_the_offline_frfs(standalone, tmp_path):
    """`play` of the recorded bag (its sample, state and status topics) into a fresh analyzer node: the
    /frf it publishes equal `analyze`'s FRFs of the same bag (1e-12); /clock runs over the bag's time."""
    bag = standalone["bag"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagWarning)
        offline = analyze_bag(bag)
    live, clock_ns = _frfs_of_fresh_analyzer(tmp_path, bag, "--topics", *PLAYED)
    _assert_same_frfs(live, offline)
    summary = bag_summary(bag)
    assert len(clock_ns) > 10 and clock_ns == sorted(clock_ns)
    assert summary.start_time_ns <= clock_ns[0] and clock_ns[-1] <= summary.end_time_ns


def test_other_rigs_topic_names_play_through_the_topic_mapping(standalone, tmp_path):
    """A copy of the bag with another rig's topic names: `analyze --topic KIND=/NAME` and `play --topic
    KIND=/NAME` (into a fresh analyzer) both give the FRFs of the original bag."""
    src = standalone["bag"]
    dst = tmp_path / "rig2_bag"
    meta = bag_summary(src).custom_data
    with BagWriter(dst, custom_data=meta) as out:
        for raw in read_bag_raw(src, PLAYED):
            topic = RENAMED[raw.topic]
            out.add_topic(topic, raw.type_name, qos=raw.qos)
            out.write(topic, raw.data, log_time_ns=raw.log_time_ns)
    pairs = [f"{KINDS[t]}={n}" for t, n in RENAMED.items()]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagWarning)
        reference = analyze_bag(src)
        renamed = analyze_bag(dst, topics={KINDS[t]: n for t, n in RENAMED.items()})
    assert [f.step_index for f in renamed] == [f.step_index for f in reference] == [0, 1, 2]
    for a, b in zip(reference, renamed):
        np.testing.assert_array_equal(a.estimate.H, b.estimate.H)
    args = [a for p in pairs for a in ("--topic", p)]
    live, _ = _frfs_of_fresh_analyzer(tmp_path, dst, *args)
    _assert_same_frfs(live, reference)


@pytest.mark.parametrize("args, expect", [
    (["/nonexistent/bag"], "bag path='/nonexistent/bag': does not exist"),
    (["BAG", "--rate", "0"], "--rate='0': must be > 0"),
    (["BAG", "--topics", "/nope"], "topics=['/nope']: not in the bag"),
    (["BAG", "--topic", "ldv=/nope"], "topic_map: ['/nope'] not in the bag"),
])
def test_bad_play_input_is_one_line_exit_2(standalone, tmp_path, args, expect):
    """A missing bag, a bad rate, unknown topics: exit 2, one line naming the field, no traceback."""
    import subprocess

    args = [str(standalone["bag"]) if a == "BAG" else a for a in args]
    proc = subprocess.run(["hdd-spindle-rig", "play", *args], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("hdd-spindle-rig: error: ") and expect in lines[0], proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("node, args, expect", [
    ("spindle_sim", ["-p", "use_sim_time:=3"], "spindle_sim: error: use_sim_time=3: must be a bool"),
    ("sweep", ["-p", "start_type_description_service:=[1, 2]"],
     "sweep: error: start_type_description_service=[1, 2]: must be a bool"),
    ("spindle_sim", ["-p", "max_blocks_ahead:=0"], "spindle_sim: error: max_blocks_ahead=0: must be an integer in "
     "[1, 10000]"),
    ("spindle_sim", ["-p", "command_lead_blocks:=[]"], "spindle_sim: error: command_lead_blocks=[]: must be an "
     "integer in [0, 1000]"),   # an empty array has no type: rclpy left it unset (a TypeError before)
    ("analyzer", ["-r", "__node:=bad_name!"], "analyzer: error: --ros-args: Couldn't parse remap rule: "
     "'-r __node:=bad_name!'. Error: Expected lexeme type (1) not found, search ended at index 16"),
])
def test_rclpy_refusing_a_ros_arg_is_one_line_exit_2(tmp_path, node, args, expect):
    """A start-up value refused while the node is built (of one of rclpy's own parameters, or of ours):
    one line naming the field, the value and what is allowed, exit 2, no traceback and no second
    "refused:" log line (the parameter fuzz of bench/fuzz_inputs.py found rclpy's as tracebacks)."""
    import subprocess

    proc = subprocess.run([str(EXE / node), "--ros-args", "-p", f"config_file:={PARAMS.parent / 'paper_example1.yaml'}",
                           *args], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    # not ours: Fast DDS' shared-memory notice, and rcl's own "[rcl]: Failed to parse global arguments",
    # logged by the C library before Python sees the error
    lines = [ln for ln in (proc.stdout + proc.stderr).splitlines() if ln.strip() and "open_and_lock_file" not in ln
             and not ln.startswith("[RTPS_") and "[rcl]: Failed to parse global arguments" not in ln]
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert lines == [expect], lines
    assert list(tmp_path.iterdir()) == []
