"""Split, zstd-compressed bags (BagWriter max_bag_size_bytes / max_bag_duration_s).

References: rosbag2's split rule (``SequentialWriter::should_split_bagfile``: a message goes into a
new file when the current one has reached the size limit, or when its time stamp lies more than
the duration limit past the current file's first message) and rosbag2's metadata.yaml layout
(``relative_file_paths`` and ``files`` with start, duration and message count per file). Each file
is checked with readers independent of our reader: ``mcap``'s indexed reader (per file: summary,
chunk compression, messages) and rosbags' AnyReader (the whole bag from metadata.yaml).
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from hdd_spindle_sim.errors import BagError
from hdd_spindle_sim.io.bag import (QOS_LATCHED, BagWarning, BagWriter, Compression, bag_summary, indexed_bag_summary,
                                    read_bag, read_bag_raw)
from hdd_spindle_sim.io.bag.indexed import indexed_records

pytest.importorskip("mcap")
pytest.importorskip("mcap_ros2")

LDV = "hdd_spindle_sim/msg/LdvBlock"
CMD = "hdd_spindle_sim/msg/SpeedCommand"
N_BLOCK = 256


def _ldv(i: int, t_ns: int, rng) -> dict:
    return {"header": {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, "frame_id": "rig"},
            "first_sample_index": i * N_BLOCK, "sample_rate_hz": 16384.0, "disk_index": 2,
            "displacement_m": list(np.round(rng.normal(0.0, 1e-6, N_BLOCK), 9)), "n_samples": N_BLOCK,
            "velocity_m_s": [], "noise_floor_m": 1e-11}


def _write(path: Path, n: int, dt_ns: int, **kwargs) -> list[tuple[str, int, dict]]:
    """n LDV blocks dt_ns apart, a speed command every 50 blocks; returns what was written, in order."""
    rng = np.random.default_rng(7)
    written = []
    with BagWriter(path, custom_data={"seed": 7}, **kwargs) as bag:
        bag.add_topic("/ldv", LDV)
        bag.add_topic("/spindle/speed_command", CMD, qos=QOS_LATCHED)
        for i in range(n):
            t_ns = i * dt_ns
            if i % 50 == 0:
                cmd = {"header": {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, "frame_id": "rig"},
                       "target_speed_rad_s": 10.0 * i, "ramp_rate_rad_s2": 500.0}
                bag.write_message("/spindle/speed_command", cmd, log_time_ns=t_ns)
                written.append(("/spindle/speed_command", t_ns, cmd))
            msg = _ldv(i, t_ns, rng)
            bag.write_message("/ldv", msg, log_time_ns=t_ns)
            written.append(("/ldv", t_ns, msg))
    return written


def _file_contents(path: Path):
    """(summary, [(topic, log_time_ns)]) of one .mcap file, read by mcap's indexed reader."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(channel.topic, message.log_time) for _, channel, message in reader.iter_messages()]
    return summary, messages


def _check_files_as_rosbag2(bag: Path, written) -> list:
    """metadata.yaml lists every file in order with its start, duration and count; each file is a
    complete zstd-chunked MCAP with both channels; together they hold exactly what was written."""
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    names = [f"{bag.name}_{i}.mcap" for i in range(len(info["files"]))]
    assert info["relative_file_paths"] == names == [e["path"] for e in info["files"]]
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(names)
    assert info["compression_format"] == "" and info["storage_identifier"] == "mcap"
    all_messages = []
    for entry in info["files"]:
        summary, messages = _file_contents(bag / entry["path"])
        assert {c.topic for c in summary.channels.values()} == {"/ldv", "/spindle/speed_command"}
        assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {"zstd"}
        times = [t for _, t in messages]
        assert entry["message_count"] == len(messages) == summary.statistics.message_count
        assert entry["starting_time"]["nanoseconds_since_epoch"] == min(times)
        assert entry["duration"]["nanoseconds"] == max(times) - min(times)
        all_messages += messages
    assert all_messages == [(topic, t) for topic, t, _ in written]
    assert info["message_count"] == len(written)
    assert info["duration"]["nanoseconds"] == written[-1][1] - written[0][1]
    return info["files"]


def _check_rosbags_reads_all(bag: Path, written) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags_types import typestore

    with AnyReader([bag], default_typestore=typestore()) as reader:
        got = [(conn.topic, t, reader.deserialize(raw, conn.msgtype)) for conn, t, raw in reader.messages()]
    assert [(topic, t) for topic, t, _ in got] == [(topic, t) for topic, t, _ in written]
    for (topic, _, msg), (_, _, ref) in zip(got, written):
        if topic == "/ldv":
            np.testing.assert_array_equal(msg.displacement_m, ref["displacement_m"])


def test_size_split(tmp_path):
    """max_bag_size_bytes=64 KiB, 16 KiB chunks: every file but the last has reached 64 KiB of data and
    holds at most one chunk more; rosbags, mcap and read_bag read the whole bag back in order."""
    bag = tmp_path / "sized"
    limit, chunk = 64 * 1024, 16 * 1024
    written = _write(bag, 400, 10**7, chunk_size=chunk, max_bag_size_bytes=limit)
    files = _check_files_as_rosbag2(bag, written)
    assert len(files) >= 5
    for entry in files[:-1]:
        # the data section (magic, header, schemas, channels, chunks, message indexes, DataEnd)
        data_bytes = _summary_start(bag / entry["path"])
        assert limit <= data_bytes <= limit + chunk + 4096, (entry["path"], data_bytes)
    _check_rosbags_reads_all(bag, written)
    got = [(topic, t, list(m.displacement_m) if topic == "/ldv" else m.target_speed_rad_s)
           for topic, t, m in read_bag(bag)]
    assert got == [(topic, t, m["displacement_m"] if topic == "/ldv" else m["target_speed_rad_s"])
                   for topic, t, m in written]


def test_indexed_summary_of_a_closed_split_bag_equals_the_linear_read(tmp_path):
    """The summary from the files' Statistics records (the .rrd export of a closed bag) is the one
    the linear read of every record finds: topics, types, counts, time range; a file cut short has
    no readable summary and gives None (then the linear read, which salvages its prefix)."""
    bag = tmp_path / "sized"
    written = _write(bag, 400, 10**7, chunk_size=16 * 1024, max_bag_size_bytes=64 * 1024)
    fast, full = indexed_bag_summary(bag), bag_summary(bag)
    assert len(list(bag.glob("*.mcap"))) >= 5
    assert fast == full and fast.message_count == len(written) == 408
    last = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rpartition("_")[2]))[-1]
    last.write_bytes(last.read_bytes()[:-100])
    assert indexed_bag_summary(bag) is None


def _as_read(messages) -> list:
    return [(topic, t, list(m.displacement_m) if topic == "/ldv" else m.target_speed_rad_s)
            for topic, t, m in messages]


@pytest.mark.parametrize("compression", [Compression.ZSTD, Compression.LZ4, Compression.NONE])
def test_indexed_read_of_a_closed_bag_equals_the_linear_read(tmp_path, compression):
    """read_bag / read_bag_raw of a closed bag through its indexes (closed=True) give what the linear
    read of every record gives, message for message in file order, for one topic, the other, both and
    all: a split bag of 16 KiB chunks whose log times run backwards every 7th block (as a recorder's
    callbacks may stamp them), so file order is not time order."""
    bag = tmp_path / "closed"
    rng = np.random.default_rng(3)
    with BagWriter(bag, chunk_size=16 * 1024, max_bag_size_bytes=64 * 1024, compression=compression) as w:
        w.add_topic("/ldv", LDV)
        w.add_topic("/spindle/speed_command", CMD, qos=QOS_LATCHED)
        for i in range(300):
            t_ns = (i - 3 * (i % 7 == 6)) * 10**7
            w.write_message("/ldv", _ldv(i, t_ns, rng), log_time_ns=t_ns)
            if i % 40 == 0:
                w.write_message("/spindle/speed_command", {"target_speed_rad_s": float(i)}, log_time_ns=t_ns + 1)
    assert len(list(bag.glob("*.mcap"))) >= 3
    linear = list(read_bag(bag))
    times = [t for _, t, _ in linear]
    assert len(linear) == 308 and times != sorted(times)
    for topics in (["/ldv"], ["/spindle/speed_command"], ["/ldv", "/spindle/speed_command"], None):
        fast = indexed_records(bag, topics)
        assert fast is not None   # the writer's summaries index every chunk
        assert _as_read(read_bag(bag, topics, closed=True)) == _as_read(read_bag(bag, topics))
        assert list(read_bag_raw(bag, topics, closed=True)) == list(read_bag_raw(bag, topics))
    with pytest.raises(BagError, match="none of topics"):
        list(read_bag(bag, ["/nope"], closed=True))
    assert list(read_bag(bag, ["/nope"], closed=True, missing_ok=True)) == []


def test_indexed_read_falls_back_to_the_linear_read_of_a_cut_file(tmp_path):
    """A file cut short has no readable summary: indexed_records gives None and read_bag(closed=True)
    salvages what the linear read salvages, with its warning."""
    bag = tmp_path / "cut"
    written = _write(bag, 120, 10**7, chunk_size=8192)
    path = next(bag.glob("*.mcap"))
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert indexed_records(bag, ["/ldv"]) is None
    with pytest.warns(BagWarning):
        fast = _as_read(read_bag(bag, ["/ldv"], closed=True))
    with pytest.warns(BagWarning):
        linear = _as_read(read_bag(bag, ["/ldv"]))
    assert fast == linear and 0 < len(fast) < sum(1 for topic, _, _ in written if topic == "/ldv")


def _summary_start(path: Path) -> int:
    """``summary_start`` of the MCAP footer (the footer is the 20 bytes of fields before the closing magic)."""
    import struct

    data = path.read_bytes()
    opcode, length, summary_start, _, _ = struct.unpack("<BQQQI", data[-8 - 29:-8])
    assert opcode == 0x02 and length == 20
    return summary_start


def test_duration_split_follows_rosbag2_rule(tmp_path):
    """Blocks every 10 ms for 1.2 s, max_bag_duration_s=0.25: by rosbag2's rule (strictly more than the
    limit past the file's first message) files start at 0, 0.26, 0.52, 0.78, 1.04 s."""
    bag = tmp_path / "timed"
    written = _write(bag, 120, 10**7, chunk_size=8192, max_bag_duration_s=0.25)
    files = _check_files_as_rosbag2(bag, written)
    starts = [e["starting_time"]["nanoseconds_since_epoch"] for e in files]
    assert starts == [0, 260_000_000, 520_000_000, 780_000_000, 1_040_000_000]
    assert max(e["duration"]["nanoseconds"] for e in files) == 250_000_000
    _check_rosbags_reads_all(bag, written)


def test_killed_split_bag_is_salvaged(tmp_path):
    """A writer that dies after a checkpoint, in its third file, leaves a bag whose every file reads:
    read_bag returns all messages up to that checkpoint (no warning: the checkpoint is indexed)."""
    bag = tmp_path / "killed"
    rng = np.random.default_rng(1)
    writer = BagWriter(bag, chunk_size=8192, max_bag_duration_s=0.1, flush_interval_s=3600.0)
    writer.add_topic("/ldv", LDV)
    times = []
    for i in range(25):   # 10 ms apart: files of 11 blocks, the third one open
        writer.write_message("/ldv", _ldv(i, i * 10**7, rng), log_time_ns=i * 10**7)
        times.append(i * 10**7)
    writer.flush()
    copy = tmp_path / "copy" / "killed"
    shutil.copytree(bag, copy)   # what a SIGKILL right now would leave
    writer.close()
    assert [p.name for p in writer.files] == ["killed_0.mcap", "killed_1.mcap", "killed_2.mcap"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagWarning)
        assert [t for _, t, _ in read_bag(copy)] == times
    info = yaml.safe_load((copy / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert [e["message_count"] for e in info["files"]] == [11, 11, 3]


@pytest.mark.parametrize("kwargs, field", [({"max_bag_size_bytes": -1}, "max_bag_size_bytes=-1"),
                                           ({"max_bag_size_bytes": 1.5}, "max_bag_size_bytes=1.5"),
                                           ({"max_bag_duration_s": float("nan")}, "max_bag_duration_s=nan"),
                                           ({"max_bag_duration_s": -2.0}, "max_bag_duration_s=-2.0")])
def test_bad_split_limits_are_refused(tmp_path, kwargs, field):
    """A bad limit is one line naming the field, the value and what is allowed; nothing is created."""
    with pytest.raises(BagError, match="must be") as err:
        BagWriter(tmp_path / "bad", **kwargs)
    assert str(err.value).startswith(field) and "\n" not in str(err.value)
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("type_name", ["diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/msg/DiagnosticStatus",
                                       "diagnostic_msgs/msg/KeyValue"])
def test_diagnostics_type_hash_matches_installed_json(type_name):
    """/diagnostics is recorded: its schema's RIHS01 hash equals the one rosidl generated into the
    diagnostic_msgs wheel's share/diagnostic_msgs/msg/*.json (the constants are not hashed)."""
    from hdd_spindle_sim.io import msg_schema

    installed = msg_schema.installed_type_hash(type_name)
    if installed is None:
        pytest.skip(f"no share/.../{type_name}.json installed (ROS wheels absent)")
    assert msg_schema.type_hash(type_name) == installed
