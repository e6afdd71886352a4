"""Determinism of the rig graph and gap/duplicate detection on a real bag.

References: two runs of one config and seed must record bit-identical LDV/force samples and FRFs (the
simulator applies commands at a block fixed by their stamp, nodes/simulation.py), one with its nodes in
processes of their own and one with them composed in one process (nodes/_composed.py: one executor
serving the nodes in turn, so the pacing is all that orders them); the seed is in the
bag's custom_data and the report. The two runs go at the same time on this host: each holds a ROS
domain id of its own (rig/domain.py), so neither hears the other (a shared domain mixes their
sample streams, seen as duplicate blocks, and their commands). A real bag rewritten with LDV blocks dropped and force blocks
duplicated must be reported by analyze_bag with the exact counts injected, and the steps the
damage does not touch must keep their FRFs bit for bit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from _faultrig import MIN_BLOCKS, SWEEP, RigThread  # noqa: E402

from hdd_spindle_sim.rig.replay import analyze_bag  # noqa: E402
from hdd_spindle_sim.io.bag import BagWarning, BagWriter, Qos, bag_summary, read_bag  # noqa: E402


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two runs of one config and seed, concurrently: forked node processes, and the nodes composed."""
    rigs = [RigThread(tmp_path_factory.mktemp(f"det{i}"), SWEEP, timeout_s=120, start_nodes=how)
            for i, how in enumerate(("fork", "composed"))]
    for rig in rigs:
        rig.start()
    for rig in rigs:
        rig.join(180)
    assert all(rig.error is None for rig in rigs), [str(rig.error) for rig in rigs]
    return [rig.result for rig in rigs]


def test_concurrent_runs_on_one_host_get_their_own_domain_and_hear_only_themselves(two_runs):
    ids = [r.report["stats"]["ros_domain_id"] for r in two_runs]
    assert ids[0] != ids[1] and all(1 <= d <= 101 for d in ids)
    # what ROS tools that join a running run read: the same id, in the run's logs/ros_domain_id
    assert [int((r.out_dir / "logs" / "ros_domain_id").read_text()) for r in two_runs] == ids
    for r in two_runs:
        for consumer in ("analyzer", "recorder"):
            faults = r.report["stats"][f"stream_faults_{consumer}"]
            assert faults["ldv_n_duplicate_blocks"] == faults["ldv_n_gaps"] == 0, (consumer, faults)
            assert faults["force_n_duplicate_blocks"] == faults["force_n_gaps"] == 0, (consumer, faults)
            assert faults["ldv_n_blocks"] > MIN_BLOCKS


def _recorded(bag):
    """LDV/force samples up to the sweep's "done" status, and the /frf responses."""
    done = None
    ldv, force, frf = {}, {}, {}
    for topic, t_ns, msg in read_bag(bag):
        if topic == "/sweep/status" and msg.state == "done" and done is None:
            done = t_ns
        elif topic == "/ldv":
            ldv[msg.first_sample_index] = (t_ns, np.asarray(msg.displacement_m), np.asarray(msg.velocity_m_s))
        elif topic == "/hammer/force":
            force[msg.first_sample_index] = (t_ns, np.asarray(msg.force_n))
        elif topic == "/frf":
            frf[msg.step_index] = np.asarray(msg.response_real_m_per_n) + 1j * np.asarray(msg.response_imag_m_per_n)
    ldv = {k: v for k, v in ldv.items() if v[0] <= done}
    force = {k: v for k, v in force.items() if v[0] <= done}
    return done, ldv, force, frf


def test_same_config_and_seed_give_bit_identical_samples_and_frfs(two_runs):
    a, b = (_recorded(r.out_dir / "bag") for r in two_runs)
    assert a[0] == b[0]                                   # "done" at the same sim instant
    assert sorted(a[1]) == sorted(b[1]) and len(a[1]) > MIN_BLOCKS
    for k in a[1]:
        assert np.array_equal(a[1][k][1], b[1][k][1]) and np.array_equal(a[1][k][2], b[1][k][2]), k
    assert sorted(a[2]) == sorted(b[2])
    assert all(np.array_equal(a[2][k][1], b[2][k][1]) for k in a[2])
    assert sorted(a[3]) == sorted(b[3]) == list(range(9))
    assert all(np.array_equal(a[3][k], b[3][k]) for k in a[3])
    for run in two_runs:
        assert run.report["stats"]["n_late_commands"] == 0
        assert run.report["seed"] == run.report["stats"]["seed"] == 1
        assert bag_summary(run.out_dir / "bag").custom_data["seed"] == "1"


def _rewrite(src, dst, drop_ldv=(), dup_force=()):
    """Copy bag ``src`` to ``dst`` message by message (raw CDR), dropping/duplicating the listed blocks."""
    from mcap.stream_reader import StreamReader
    from mcap.records import Channel, Message

    summary = bag_summary(src)
    meta = json.loads(json.dumps(summary.custom_data))
    channels, n = {}, {"/ldv": 0, "/hammer/force": 0}
    with BagWriter(dst, custom_data=meta) as out, open(src / "bag_0.mcap", "rb") as f:
        for record in StreamReader(f).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
                out.add_topic(record.topic, summary.topics[record.topic].type_name, qos=Qos())
            elif isinstance(record, Message):
                topic = channels[record.channel_id]
                i = n.get(topic)
                if i is not None:
                    n[topic] += 1
                if topic == "/ldv" and i in drop_ldv:
                    continue
                out.write(topic, record.data, log_time_ns=record.log_time)
                if topic == "/hammer/force" and i in dup_force:
                    out.write(topic, record.data, log_time_ns=record.log_time)


def test_dropped_and_duplicated_blocks_are_counted_by_analyze_bag(two_runs, tmp_path):
    """Drop LDV blocks 30 and 31 (one gap of 2048 samples), duplicate force blocks 5 and 40."""
    run = two_runs[0]
    src = run.out_dir / "bag"
    clean = analyze_bag(src, plots=False)
    _rewrite(src, tmp_path / "bag", drop_ldv=(30, 31), dup_force=(5, 40))
    with pytest.warns(BagWarning, match=r"/ldv 1 gaps \(2048 samples missing\), 0 duplicate blocks; "
                                         r"/hammer/force 0 gaps \(0 samples missing\), 2 duplicate blocks"):
        damaged = analyze_bag(tmp_path / "bag", tmp_path / "out", plots=False)
    faults = json.loads((tmp_path / "out" / "report.json").read_text())["stats"]["stream_faults"]
    assert (faults["ldv_n_gaps"], faults["ldv_n_missing_samples"], faults["force_n_duplicate_blocks"]) == (1, 2048, 2)
    block = 1024
    gap = (30 * block, 32 * block)
    for frf in clean:   # the steps whose records do not touch the gap keep their FRF bit for bit
        start = int(round(frf.trigger_time_s * 16384.0))
        if start + 2 * 16384 < gap[0] or start - 16384 > gap[1]:
            same = [d for d in damaged if d.step_index == frf.step_index]
            assert same and np.array_equal(same[0].estimate.H, frf.estimate.H), frf.step_index
    assert len(damaged) >= len(clean) - 1
    # the live consumers saw a clean stream
    assert run.report["stats"]["stream_faults_analyzer"]["ldv_n_gaps"] == 0
    assert run.report["stats"]["stream_faults_recorder"]["force_n_duplicate_blocks"] == 0
