"""Tests of hdd_spindle_sim.io.bag and io.msg_schema.

References: the rosbag2 MCAP layout in docs/ros_notes.md; two independent readers (rosbags' AnyReader and
mcap + mcap_ros2); RIHS01 hashes from the installed wheels' share/*/msg/*.json and from rosidl's
own generator (rosidl_adapter + rosidl_parser + rosidl_generator_type_description).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from hdd_spindle_sim.errors import BagError
from hdd_spindle_sim.io import msg_schema
from hdd_spindle_sim.io.bag import (
    QOS_DEFAULT,
    QOS_LATCHED,
    BagWarning,
    BagWriter,
    Compression,
    Qos,
    bag_summary,
    qos_yaml,
    read_bag,
)

pytest.importorskip("mcap")
pytest.importorskip("mcap_ros2")
from mcap_chunks import complete_chunk_messages  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
PYTHON = sys.executable
OUR_TYPES = ["LdvBlock", "ForceBlock", "SpindleState", "SpeedCommand", "ImpactCommand", "Frf",
             "BearingLines", "SweepStatus"]


def _header(t_ns: int, frame: str = "rig") -> dict:
    return {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, "frame_id": frame}


def sample_messages(i: int, t_ns: int) -> dict[str, tuple[str, dict]]:
    """One message of every type we record, keyed by topic."""
    n = 64
    h = _header(t_ns)
    return {
        "/clock": ("rosgraph_msgs/msg/Clock", {"clock": h["stamp"]}),
        "/ldv": ("hdd_spindle_sim/msg/LdvBlock", {
            "header": h, "first_sample_index": i * n, "sample_rate_hz": 51200.0, "disk_index": 1,
            "spot_radius_m": 0.04, "spot_angle_rad": 0.5,
            "displacement_m": list(np.sin(np.arange(n) + i) * 1e-6),
            "velocity_m_s": list(np.cos(np.arange(n) + i) * 1e-3), "noise_floor_m": 1e-9}),
        "/force": ("hdd_spindle_sim/msg/ForceBlock", {
            "header": h, "first_sample_index": i * n, "sample_rate_hz": 51200.0, "disk_index": 0,
            "point_radius_m": 0.045, "point_angle_rad": 1.0, "force_n": [float(i)] * n,
            "n_impacts_started": i % 2}),
        "/spindle/state": ("hdd_spindle_sim/msg/SpindleState", {
            "header": h, "speed_rad_s": 100.0 + i, "target_speed_rad_s": 200.0,
            "spin_angle_rad": 0.1 * i, "settled": bool(i % 2), "waviness_on": True}),
        "/spindle/speed_command": ("hdd_spindle_sim/msg/SpeedCommand", {
            "header": h, "target_speed_rad_s": 200.0, "ramp_rate_rad_s2": 50.0}),
        "/hammer/impact_command": ("hdd_spindle_sim/msg/ImpactCommand", {
            "header": h, "peak_force_n": 10.0, "duration_s": 2e-4, "impact_id": i}),
        "/frf": ("hdd_spindle_sim/msg/Frf", {
            "header": h, "speed_rad_s": 100.0, "step_index": i, "n_averages": 5, "estimator": "H1",
            "response_quantity": "displacement", "frequency_hz": [0.0, 1.0, 2.0],
            "response_real_m_per_n": [1e-6, 2e-6, 3e-6], "response_imag_m_per_n": [0.0, -1e-7, 0.0],
            "coherence": [1.0, 0.9, 0.8], "frequency_resolution_hz": 1.0}),
        "/bearing_lines": ("hdd_spindle_sim/msg/BearingLines", {
            "header": h, "speed_rad_s": 100.0, "names": ["ftf", "bpfo"],
            "frequency_hz": [6.1, 60.2], "direction": [1, -1], "n_lines": 2}),
        "/sweep/status": ("hdd_spindle_sim/msg/SweepStatus", {
            "header": h, "step_index": i, "n_steps": 10, "target_speed_rad_s": 200.0,
            "impacts_done": 1, "impacts_per_step": 5, "state": "impacting", "message": "ok Ω",
            "progress": i / 10}),
    }


N_ROUNDS = 20
LATCHED = {"/spindle/speed_command", "/hammer/impact_command", "/sweep/status"}


def _write_full_bag(path: Path, **kwargs) -> dict[str, list[dict]]:
    written: dict[str, list[dict]] = {}
    with BagWriter(path, custom_data={"seed": 42, "config": "paper_example1"}, **kwargs) as bag:
        for i in range(N_ROUNDS):
            t_ns = 10**9 + i * 10**7
            for topic, (type_name, msg) in sample_messages(i, t_ns).items():
                bag.add_topic(topic, type_name, qos=QOS_LATCHED if topic in LATCHED else QOS_DEFAULT)
                bag.write_message(topic, msg, log_time_ns=t_ns)
                written.setdefault(topic, []).append(msg)
    return written


@pytest.fixture(scope="module")
def full_bag(tmp_path_factory) -> tuple[Path, dict[str, list[dict]]]:
    path = tmp_path_factory.mktemp("bags") / "full"
    return path, _write_full_bag(path, chunk_size=4096)


# -- schema and hash ------------------------------------------------------------------------------
def test_schema_text_concatenates_dependencies():
    """rosbag2 layout: own text, then per dependency 80 '=' / 'MSG: pkg/Type' / text."""
    text = msg_schema.schema_text("hdd_spindle_sim/msg/LdvBlock")
    parts = text.split("=" * 80 + "\n")
    assert parts[0].startswith("# LdvBlock")
    assert parts[1].startswith("MSG: std_msgs/Header\n")
    assert parts[2] == "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"


@pytest.mark.parametrize("type_name", ["std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                                       "rosgraph_msgs/msg/Clock"])
def test_standard_type_hash_matches_installed_json(type_name):
    """Reference: the RIHS01 hash rosidl generated into the ROS wheels' share/*/msg/*.json."""
    installed = msg_schema.installed_type_hash(type_name)
    if installed is None:
        pytest.skip(f"no share/.../{type_name}.json installed (ROS wheels absent)")
    assert msg_schema.type_hash(type_name) == installed


def test_our_type_hashes_match_rosidl_generator(tmp_path):
    """Reference: rosidl's own msg -> idl -> type description -> calculate_type_hash."""
    try:
        import rosidl_generator_type_description as gen
        from rosidl_adapter.msg import convert_msg_to_idl
        from rosidl_parser.definition import IdlLocator, Message
        from rosidl_parser.parser import parse_idl_file
    except ImportError as err:
        pytest.skip(f"rosidl generator wheels not importable: {err}")
    header_json = Path(sys.prefix) / "share" / "std_msgs" / "msg" / "Header.json"
    if not header_json.is_file():
        pytest.skip("std_msgs Header.json not installed")
    msg_dir = msg_schema.find_msg_file("hdd_spindle_sim/msg/LdvBlock").parent
    desc = json.loads(header_json.read_text())["type_description_msg"]
    lookup = {d["type_name"]: d for d in [desc["type_description"], *desc["referenced_type_descriptions"]]}
    for name in OUR_TYPES:
        idl = convert_msg_to_idl(msg_dir.parent, "hdd_spindle_sim", Path(msg_dir.name) / f"{name}.msg", tmp_path)
        for el in parse_idl_file(IdlLocator(tmp_path, Path(idl).relative_to(tmp_path))).content.elements:
            if isinstance(el, Message):
                d = gen.serialize_individual_type_description(el.structure.namespaced_type, el.structure.members)
                lookup[d["type_name"]] = d
    for name in OUR_TYPES:
        full = f"hdd_spindle_sim/msg/{name}"
        expected = gen.calculate_type_hash(gen.extract_full_type_description(full, lookup))
        assert msg_schema.type_hash(full) == expected, name


def test_our_type_hashes_match_the_colcon_install():
    """Reference: the .json type descriptions rosidl generated in the colcon build the tests run against
    (tools/setup.sh builds it; the generated message modules the node tests import come from it), found
    through the ament index as ROS finds them. A missing file fails: every type must have one."""
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory("hdd_spindle_sim")) / "msg"
    missing = [name for name in OUR_TYPES if not (share / f"{name}.json").is_file()]
    assert not missing, f"no type description in {share} for {missing}"
    for name in OUR_TYPES:
        hashes = json.loads((share / f"{name}.json").read_text())["type_hashes"]
        assert hashes[0]["type_name"] == f"hdd_spindle_sim/msg/{name}"
        assert msg_schema.type_hash(f"hdd_spindle_sim/msg/{name}") == hashes[0]["hash_string"]


def test_unknown_type_is_bag_error():
    with pytest.raises(BagError, match=r"no \.msg file found"):
        msg_schema.schema_text("foo_msgs/msg/Bar")
    with pytest.raises(BagError, match="expected 'pkg/msg/Type'"):
        msg_schema.normalize_type_name("Bar")


# -- round trips ----------------------------------------------------------------------------------
def _assert_msg_equal(decoded, expected: dict, path: str = ""):
    for key, value in expected.items():
        got = getattr(decoded, key)
        if isinstance(value, dict):
            _assert_msg_equal(got, value, f"{path}.{key}")
        elif isinstance(value, list) and value and isinstance(value[0], float):
            assert_allclose(np.asarray(got, dtype=float), value, rtol=0, atol=0, err_msg=f"{path}.{key}")
        elif isinstance(value, list):
            assert list(got) == value, f"{path}.{key}"
        else:
            assert got == value, f"{path}.{key}"


def test_read_bag_round_trip(full_bag):
    """Every message decodes (mcap + mcap_ros2) to what was written; stamps are monotonic."""
    path, written = full_bag
    got: dict[str, list] = {}
    last_t = -1
    for topic, t_ns, msg in read_bag(path):
        assert t_ns >= last_t
        last_t = t_ns
        got.setdefault(topic, []).append(msg)
    assert set(got) == set(written)
    for topic, msgs in written.items():
        assert len(got[topic]) == len(msgs)
        for decoded, expected in zip(got[topic], msgs):
            _assert_msg_equal(decoded, expected, topic)


def test_read_bag_topic_filter_and_foreign_topics(full_bag):
    path, _ = full_bag
    assert {t for t, _, _ in read_bag(path, topics=["/frf"])} == {"/frf"}
    with pytest.raises(BagError, match=r"none of topics=\['/nope'\] present"):
        list(read_bag(path, topics=["/nope"]))


def test_rosbags_any_reader(full_bag):
    """Independent reader: rosbags AnyReader on the directory, types from our .msg text."""
    rosbags = pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability, QosReliability
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path, written = full_bag
    store = get_typestore(Stores.LATEST)
    types = {}
    for name in OUR_TYPES:
        full = f"hdd_spindle_sim/msg/{name}"
        types.update(get_types_from_msg(msg_schema.msg_text(full), full))
    store.register(types)
    counts: dict[str, int] = {}
    with AnyReader([path], default_typestore=store) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == set(written)
        for topic, conn in conns.items():
            qos = conn.ext.offered_qos_profiles
            assert len(qos) == 1 and qos[0].reliability == QosReliability.RELIABLE
            expected = QosDurability.TRANSIENT_LOCAL if topic in LATCHED else QosDurability.VOLATILE
            assert qos[0].durability == expected
            assert conn.digest == msg_schema.type_hash(conn.msgtype)
        last = -1
        for conn, t_ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            assert t_ns >= last
            last = t_ns
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/sweep/status":
                assert msg.message == "ok Ω"
    assert counts == {k: len(v) for k, v in written.items()}
    del rosbags


def test_channel_metadata_and_schemas(full_bag):
    """The MCAP itself: profile ros2, ros2msg schemas, cdr channels with QoS YAML and type hash."""
    from mcap.reader import make_reader

    path, _ = full_bag
    with open(path / "full_0.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "ros2msg"
        _assert_schema_is_the_generated_interface(schema.name, schema.data.decode())
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"] == msg_schema.type_hash(schema.name)
        (qos,) = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert qos["reliability"] == "reliable"
        assert qos["durability"] == ("transient_local" if channel.topic in LATCHED else "volatile")
        assert qos["depth"] == (1 if channel.topic in LATCHED else 10)


def _assert_schema_is_the_generated_interface(type_name: str, text: str) -> None:
    """The stored schema text, parsed by rosbags (rosbag2's concatenated layout), defines the type and
    each of its nested types with the fields, in order, of the Python classes rosidl generated from
    the same interfaces (the colcon build, or the installed ROS packages for the standard types)."""
    import importlib

    from rosbags.typesys import get_types_from_msg

    pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
    parsed = get_types_from_msg(text, type_name)
    assert type_name in parsed
    for name, (_, fields) in parsed.items():
        pkg, _, cls_name = name.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.msg"), cls_name)
        assert [f[0] for f in fields] == list(cls.get_fields_and_field_types()), name


def test_metadata_yaml_consistent(full_bag):
    path, written = full_bag
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["full_0.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {k: len(v) for k, v in written.items()}
    assert info["message_count"] == sum(counts.values())
    assert info["starting_time"]["nanoseconds_since_epoch"] == 10**9
    assert info["duration"]["nanoseconds"] == (N_ROUNDS - 1) * 10**7
    assert info["custom_data"] == {"seed": "42", "config": "paper_example1"}
    summary = bag_summary(path)
    assert summary.message_count == info["message_count"] and not summary.truncated
    assert summary.topics["/ldv"].type_name == "hdd_spindle_sim/msg/LdvBlock"
    assert summary.custom_data["seed"] == "42"


@pytest.mark.parametrize("compression", [Compression.NONE, Compression.ZSTD])
def test_raw_cdr_write(tmp_path, compression):
    """write() stores given CDR bytes verbatim (the recorder's raw-subscription path)."""
    from hdd_spindle_sim.io._mcap_ros2_private import cdr_encoder

    encode = cdr_encoder("rosgraph_msgs/msg/Clock", msg_schema.schema_text("rosgraph_msgs/msg/Clock"))
    data = encode({"clock": {"sec": 3, "nanosec": 7}})
    with BagWriter(tmp_path / "raw", compression=compression) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        bag.write("/clock", data, log_time_ns=3 * 10**9 + 7)
    ((topic, t_ns, msg),) = list(read_bag(tmp_path / "raw"))
    assert (topic, t_ns, msg.clock.sec, msg.clock.nanosec) == ("/clock", 3 * 10**9 + 7, 3, 7)


RCLPY_SCRIPT = textwrap.dedent(
    """
    import importlib, json, sys
    out = {}
    try:
        import rclpy.serialization as ser
    except Exception as err:
        print(json.dumps({"skip": f"rclpy not importable: {err}"})); sys.exit(0)
    cases = json.loads(sys.stdin.read())
    for type_name, msg in cases.items():
        pkg, _, name = type_name.split("/")
        try:
            cls = getattr(importlib.import_module(pkg + ".msg"), name)
        except Exception as err:
            out[type_name] = {"skip": f"{type_name} not importable: {type(err).__name__}"}
            continue
        def build(c, d):
            m = c()
            for k, v in d.items():
                if isinstance(v, dict):
                    setattr(m, k, build(type(getattr(m, k)), v))
                else:
                    setattr(m, k, v)
            return m
        out[type_name] = {"hex": ser.serialize_message(build(cls, msg)).hex()}
    print(json.dumps(out))
    """
)


def test_rclpy_serialization_matches_dynamic_serializer(tmp_path):
    """Reference: rclpy.serialization.serialize_message (Fast-DDS CDR), run in a subprocess.

    Our generated messages are taken from the colcon install/ tree when it exists. Every type is
    compared: a failing subprocess or a type rclpy cannot import fails the test (it skips only where
    rclpy itself is not installed). "Ours" is the encoder BagWriter.write_message uses; both byte
    strings are decoded by mcap_ros2's public DecoderFactory.
    """
    pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    from hdd_spindle_sim.io._mcap_ros2_private import cdr_encoder

    cases = {type_name: msg for _, (type_name, msg) in sample_messages(3, 1_234_567_890).items()}
    env = dict(os.environ)
    site = REPO / "install" / "hdd_spindle_sim" / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    env["PYTHONPATH"] = os.pathsep.join(p for p in [str(site) if site.is_dir() else "", env.get("PYTHONPATH", "")] if p)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(p for p in [str(REPO / "install" / "hdd_spindle_sim"), sys.prefix] if p)
    proc = subprocess.run([PYTHON, "-c", RCLPY_SCRIPT], input=json.dumps(cases), capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip(), proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "skip" not in result, result
    for type_name, msg in cases.items():
        assert "skip" not in result[type_name], result[type_name]
        text = msg_schema.schema_text(type_name)
        ours = cdr_encoder(type_name, text)(msg)
        theirs = bytes.fromhex(result[type_name]["hex"])
        # Fast-CDR leaves alignment padding uninitialized, so compare sizes and decoded values.
        assert len(ours) == len(theirs), type_name
        decode = DecoderFactory().decoder_for("cdr", Schema(id=1, name=type_name, encoding="ros2msg",
                                                            data=text.encode()))
        _assert_msg_equal(decode(theirs), msg, type_name)
        _assert_msg_equal(decode(ours), msg, type_name)
    assert "rosgraph_msgs/msg/Clock" in cases and "hdd_spindle_sim/msg/LdvBlock" in cases


def test_a_checkpoint_indexes_out_of_order_log_times_like_mcaps_own_summary(tmp_path):
    """A recorder writes log times out of order (topics from several processes). rosbags' AnyReader
    opens such a file only through its summary's chunk indexes, so every checkpoint must end in a
    real summary, and it is built from BagWriter's own bookkeeping, not the mcap Writer's private
    attributes. References: rosbags' AnyReader on a copy taken at a checkpoint (what a killed writer
    leaves), and the summary mcap's own Writer.finish() writes for the same records."""
    import shutil

    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from hdd_spindle_sim.io import bag as bag_module

    sources = list(Path(bag_module.__file__).parent.glob("*.py"))
    assert len(sources) > 1 and not [p for p in sources if "_Writer__" in p.read_text()]   # no name-mangled mcap internals
    live, copy = tmp_path / "live", tmp_path / "copy"
    bag = BagWriter(live, chunk_size=2048, flush_interval_s=3600.0)
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    bag.add_topic("/late", "builtin_interfaces/msg/Time", qos=QOS_LATCHED)
    for k in range(300):
        bag.write_message("/clock", {"clock": {"sec": k, "nanosec": 1}}, log_time_ns=k * 10**7)
        if k % 3 == 2:   # arrives 0.5 s (50 records) late
            t_ns = max(k - 50, 0) * 10**7 + 5
            bag.write_message("/late", {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, log_time_ns=t_ns)
        if k == 150:
            bag.flush()   # a checkpoint in the middle: its chunks must be indexed once, not twice
    bag.flush()
    shutil.copytree(live, copy)
    bag.close()

    with AnyReader([copy], default_typestore=get_typestore(Stores.LATEST)) as reader:
        times = [t for _, t, _ in reader.messages()]
    assert len(times) == 400 and times == sorted(times)
    assert times != [t for _, t, _ in read_bag(copy)]   # the file order is not the log-time order

    def summary(path):
        with open(path, "rb") as f:
            return make_reader(f).get_summary()

    ours, theirs = summary(copy / "live_0.mcap"), summary(live / "live_0.mcap")
    assert len(ours.chunk_indexes) > 4
    assert ours.chunk_indexes == theirs.chunk_indexes
    assert ours.statistics == theirs.statistics
    assert ours.schemas == theirs.schemas and ours.channels == theirs.channels


# -- errors ---------------------------------------------------------------------------------------
def test_writer_errors(tmp_path):
    (tmp_path / "occupied").mkdir()
    (tmp_path / "occupied" / "x.txt").write_text("x")
    with pytest.raises(BagError, match="directory exists and is not empty"):
        BagWriter(tmp_path / "occupied")
    with pytest.raises(BagError, match="not a bag directory, refusing"):
        BagWriter(tmp_path / "occupied", overwrite=True)
    (tmp_path / "afile").write_text("x")
    with pytest.raises(BagError, match="cannot create directory"):
        BagWriter(tmp_path / "afile" / "bag")
    with pytest.raises(BagError, match="exists and is not a directory"):
        BagWriter(tmp_path / "afile")
    with pytest.raises(BagError, match="flush_interval_s"):
        BagWriter(tmp_path / "b", flush_interval_s=-1)
    bag = BagWriter(tmp_path / "ok")
    with pytest.raises(BagError, match="not added"):
        bag.write("/x", b"", log_time_ns=0)
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    with pytest.raises(BagError, match="already added as rosgraph_msgs/msg/Clock"):
        bag.add_topic("/clock", "std_msgs/msg/Header")
    bag.close()
    bag.close()  # idempotent
    with pytest.raises(BagError, match="writer is closed"):
        bag.write("/clock", b"", log_time_ns=0)
    BagWriter(tmp_path / "ok", overwrite=True).close()  # replacing a bag is allowed


def test_reader_errors(tmp_path):
    with pytest.raises(BagError, match="does not exist"):
        list(read_bag(tmp_path / "missing"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a bag"):
        list(read_bag(tmp_path / "empty"))
    (tmp_path / "junk.mcap").write_bytes(b"hello world, not mcap")
    with pytest.raises(BagError, match="not an MCAP file"):
        list(read_bag(tmp_path / "junk.mcap"))


# -- damage ---------------------------------------------------------------------------------------
def test_truncated_file_salvages_prefix(tmp_path):
    """Cut the .mcap at several offsets: read_bag yields a prefix of the full bag, at least every message
    of the chunks that end before the cut (complete_chunk_messages), and warns."""
    path = tmp_path / "cut"
    _write_full_bag(path, chunk_size=2048, flush_interval_s=3600)
    mcap_file = path / "cut_0.mcap"
    full = [(t, ts) for t, ts, _ in read_bag(path)]
    data = mcap_file.read_bytes()
    intact = tmp_path / "intact.mcap"
    intact.write_bytes(data)
    for fraction in (0.05, 0.3, 0.5, 0.77, 0.95, 0.999):
        cut = int(len(data) * fraction)
        at_least = complete_chunk_messages(intact, cut)
        assert at_least >= (0 if fraction < 0.1 else 1), fraction
        mcap_file.write_bytes(data[:cut])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            got = [(t, ts) for t, ts, _ in read_bag(path)]
        assert got == full[: len(got)], fraction
        assert len(got) >= at_least, (fraction, len(got), at_least)
        if len(got) < len(full):
            assert any(issubclass(w.category, BagWarning) and "truncated or corrupt" in str(w.message)
                       for w in caught), fraction
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BagWarning)
            # a cut in the summary section (after DataEnd) loses no message and is not "truncated"
            assert bag_summary(path).truncated or len(got) == len(full)
    mcap_file.write_bytes(data[: len(data) // 2] + b"\xff" * 1000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagWarning)
        got = [(t, ts) for t, ts, _ in read_bag(path)]
    assert got == full[: len(got)] and len(got) >= complete_chunk_messages(intact, len(data) // 2) > 0


KILL_WRITER = textwrap.dedent(
    """
    import sys, time
    from hdd_spindle_sim.io.bag import BagWriter
    bag = BagWriter(sys.argv[1], flush_interval_s=0.2, chunk_size=1 << 20)
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    bag.add_topic("/ldv", "hdd_spindle_sim/msg/LdvBlock")
    block = [1e-6] * 512
    i = 0
    t0 = time.monotonic()
    while True:
        t_ns = i * 10_000_000
        bag.write_message("/clock", {"clock": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}}, log_time_ns=t_ns)
        bag.write_message("/ldv", {"first_sample_index": i * 512, "displacement_m": block,
                                   "velocity_m_s": block, "sample_rate_hz": 51200.0}, log_time_ns=t_ns)
        i += 1
        print(i, time.monotonic() - t0, flush=True)
        time.sleep(0.002)
    """
)


def test_sigkill_loses_at_most_one_flush_interval(tmp_path):
    """Kill a continuously writing process; both readers open the bag; loss is reported."""
    path = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([PYTHON, "-c", KILL_WRITER, str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    lines = []
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if float(line.split()[1]) > 2.1:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    rest = proc.stdout.read()
    lines += rest.splitlines()
    assert lines, proc.stderr.read()
    n_written = int(lines[-1].split()[0])  # rounds whose write_message calls returned
    rate_per_s = n_written / float(lines[-1].split()[1])

    summary = bag_summary(path)  # the file ends with a checkpoint trailer: no damage expected
    assert not summary.truncated
    n_rounds = summary.topics["/ldv"].message_count
    lost = n_written - n_rounds
    lost_s = lost / rate_per_s
    print(f"kill test: {n_written} rounds written, {n_rounds} recovered, {lost} lost "
          f"(~{lost_s:.3f} s of data at {rate_per_s:.0f} rounds/s)")
    assert 0 <= lost and lost_s <= 0.2 + 0.15  # one flush interval plus scheduling slack
    ldv = [m for t, _, m in read_bag(path, topics=["/ldv"])]
    assert [m.first_sample_index for m in ldv] == [512 * k for k in range(len(ldv))]

    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] <= summary.message_count

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.LATEST)
    store.register(get_types_from_msg(msg_schema.msg_text("hdd_spindle_sim/msg/LdvBlock"),
                                      "hdd_spindle_sim/msg/LdvBlock"))
    with AnyReader([path], default_typestore=store) as reader:
        n_rosbags = sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype))
    assert n_rosbags == summary.message_count

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path / "killed_0.mcap", "rb") as f:
        n_mcap = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert n_mcap == summary.message_count


def test_add_topics_writes_the_metadata_of_one_by_one_once(tmp_path, monkeypatch):
    """add_topics registers the topics as add_topic does one by one (same channels and metadata.yaml),
    with one metadata write (each is fsynced) in place of one per topic; a bad topic mid-list is an
    error that keeps the topics before it, as one by one."""
    from hdd_spindle_sim.io.bag import writer as writer_module

    topics = [("/clock", "rosgraph_msgs/msg/Clock", QOS_DEFAULT), ("/late", "builtin_interfaces/msg/Time", QOS_LATCHED),
              ("/clock", "rosgraph_msgs/msg/Clock", QOS_DEFAULT)]   # again, same type: a no-op
    writes = []
    real = writer_module.write_metadata
    monkeypatch.setattr(writer_module, "write_metadata", lambda path, info: (writes.append(path), real(path, info)))
    one = BagWriter(tmp_path / "one")
    for topic, type_name, qos in topics:
        one.add_topic(topic, type_name, qos=qos)
    n_one = len(writes)
    many = BagWriter(tmp_path / "many")
    n_open = len(writes) - n_one
    many.add_topics(topics)
    assert n_one == n_open + 2 and len(writes) - n_one - n_open == 1   # two topics: two writes, against one
    assert many.topics == one.topics == {"/clock": "rosgraph_msgs/msg/Clock", "/late": "builtin_interfaces/msg/Time"}
    meta = [yaml.safe_load((tmp_path / name / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            for name in ("one", "many")]
    assert meta[0]["topics_with_message_count"] == meta[1]["topics_with_message_count"]
    with pytest.raises(BagError, match="must be an absolute name"):
        many.add_topics([("/a", "std_msgs/msg/UInt64", QOS_DEFAULT), ("b", "std_msgs/msg/UInt64", QOS_DEFAULT)])
    assert "/a" in many.topics
    listed = yaml.safe_load((tmp_path / "many" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert "/a" in [t["topic_metadata"]["name"] for t in listed["topics_with_message_count"]]
    one.close()
    many.close()


@pytest.mark.parametrize("qos", [QOS_DEFAULT, QOS_LATCHED, Qos(reliability="best_effort", history="keep_all", depth=0),
                                 Qos(depth=12345)])
def test_qos_yaml_is_pyyaml_safe_dump_text(qos):
    """qos_yaml (libyaml's emitter where PyYAML has it, one dump per tuple of profiles) writes the
    very text of PyYAML's pure-Python ``safe_dump`` of the profiles, alone and in a list, and again from
    its cache; the default profile is rosbag2's layout (Jazzy's metadata, durations written out)."""
    for profiles in ([qos], [qos, QOS_DEFAULT]):
        expected = yaml.safe_dump([p.as_dict() for p in profiles], sort_keys=False, default_flow_style=False)
        assert qos_yaml(profiles) == expected
        assert qos_yaml(tuple(profiles)) == expected
    infinite = "    sec: 9223372036\n    nsec: 854775807\n"
    assert qos_yaml([QOS_DEFAULT]) == ("- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n"
                                       f"  deadline:\n{infinite}  lifespan:\n{infinite}  liveliness: automatic\n"
                                       f"  liveliness_lease_duration:\n{infinite}  avoid_ros_namespace_conventions: false\n")
