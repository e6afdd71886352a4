"""rosbag2-compatible MCAP bags, written and read without ROS.

A bag is a directory ``<dir>/`` holding ``<name>_0.mcap`` (profile ``ros2``; schemas
``pkg/msg/Type`` in ``ros2msg`` encoding; channels in ``cdr`` with the rosbag2 channel metadata
``offered_qos_profiles`` and ``topic_type_hash``; zstd-compressed chunks) and a rosbag2
``metadata.yaml`` (version 9). Split as rosbag2 splits (by size or duration), it holds
``<name>_0.mcap``, ``<name>_1.mcap`` ..., each a complete MCAP file with every schema and channel,
all listed in ``metadata.yaml`` (``relative_file_paths`` and ``files`` with each file's start,
duration and message count).

Crash safety
------------
:class:`BagWriter` keeps the file valid at every checkpoint: every ``flush_interval_s`` it closes
the open chunk, writes the new chunks followed by a provisional ``DataEnd`` + summary (schemas,
channels, statistics, chunk indexes, built from the writer's own bookkeeping) + ``Footer`` + magic
in one ``pwrite``, ``fsync``s, and replaces ``metadata.yaml`` atomically with the counts so far.
The next checkpoint overwrites that provisional trailer; :meth:`BagWriter.close` writes mcap's own
summary. A writer killed at any moment therefore leaves a bag that ``rosbags`` (which needs the
chunk indexes when log times are out of order, as the recorder's are) and the ``mcap`` readers
open, holding everything up to the last checkpoint. :func:`read_bag` also
salvages a file cut at an arbitrary byte (it stops at the first unreadable record and warns).
"""

from __future__ import annotations

import enum
import os
import shutil
import struct
import time
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from hdd_spindle_sim.errors import BagError
from hdd_spindle_sim.io import msg_schema

_SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)   # C emitter if PyYAML was built with libyaml
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)   # and its parser

MCAP_MAGIC = b"\x89MCAP0\r\n"
METADATA_FILE = "metadata.yaml"
ROSBAG2_VERSION = 9
# rosbag2 (Jazzy and later) writes an infinite QoS duration as RMW_DURATION_INFINITE split so.
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


class Compression(enum.Enum):
    """Chunk compression of the MCAP file."""

    NONE = ""
    ZSTD = "zstd"
    LZ4 = "lz4"


class BagWarning(UserWarning):
    """A bag was read only in part (truncated or corrupt tail); the message says how much."""


@dataclass(frozen=True)
class Qos:
    """The offered QoS profile recorded for a topic (rosbag2 ``offered_qos_profiles`` entry)."""

    reliability: Literal["reliable", "best_effort"] = "reliable"
    durability: Literal["volatile", "transient_local"] = "volatile"
    history: Literal["keep_last", "keep_all"] = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise BagError(f"qos.reliability={self.reliability!r}: must be 'reliable' or 'best_effort'")
        if self.durability not in ("volatile", "transient_local"):
            raise BagError(f"qos.durability={self.durability!r}: must be 'volatile' or 'transient_local'")
        if self.history not in ("keep_last", "keep_all"):
            raise BagError(f"qos.history={self.history!r}: must be 'keep_last' or 'keep_all'")
        if not isinstance(self.depth, int) or self.depth < 0:
            raise BagError(f"qos.depth={self.depth!r}: must be an int >= 0")

    def as_dict(self) -> dict[str, Any]:
        """Return the rosbag2 (metadata version 9) dictionary of this profile."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": dict(_INFINITE),
            "lifespan": dict(_INFINITE),
            "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False,
        }


#: Sample blocks, FRFs, status: reliable, volatile, depth 10.
QOS_DEFAULT = Qos()
#: Commands and latched state: reliable, transient_local, depth 1 (docs/ros_notes.md).
QOS_LATCHED = Qos(durability="transient_local", depth=1)


def qos_yaml(profiles: Iterable[Qos]) -> str:
    """Dump QoS profiles as the YAML rosbag2 stores in the channel's ``offered_qos_profiles``."""
    return yaml.safe_dump([p.as_dict() for p in profiles], sort_keys=False, default_flow_style=False)


_OP_CHUNK, _OP_MESSAGE_INDEX = 0x06, 0x07   # MCAP record opcodes (MCAP specification, "Records")


class _Summary:
    """The summary section of the file so far, from our own bookkeeping (no writer internals).

    Schemas and channels are recorded as they are registered; chunk indexes come from reading the
    Chunk and MessageIndex records of the bytes that go to the file at each checkpoint (record
    layout of the MCAP specification). :meth:`trailer` gives DataEnd + summary (schemas, channels,
    statistics, chunk indexes) + Footer + magic, as ``mcap.writer.Writer.finish()`` would write
    them, so indexed readers (rosbags' AnyReader, which refuses an unindexed file whose messages are
    not in log-time order, as the recorder's are) read a checkpointed or killed writer's file.
    """

    def __init__(self) -> None:
        from mcap.records import Schema, Channel   # lazy: optional dependency

        self._schema_cls, self._channel_cls = Schema, Channel
        self.schemas: list[Any] = []
        self.channels: list[Any] = []
        self.chunk_indexes: list[Any] = []
        self._scanned = 0   # file offset up to which the records have been read

    def add_schema(self, schema_id: int, name: str, encoding: str, data: bytes) -> None:
        self.schemas.append(self._schema_cls(id=schema_id, name=name, encoding=encoding, data=data))

    def add_channel(self, channel_id: int, topic: str, message_encoding: str, schema_id: int,
                    metadata: dict[str, str]) -> None:
        self.channels.append(self._channel_cls(id=channel_id, topic=topic, message_encoding=message_encoding,
                                               schema_id=schema_id, metadata=dict(metadata)))

    def scan(self, data: bytes, offset: int) -> None:
        """Index the Chunk/MessageIndex records of ``data``, the complete records written at ``offset``."""
        from mcap.records import ChunkIndex

        view = memoryview(data)
        pos = max(len(MCAP_MAGIC) if offset == 0 else 0, self._scanned - offset)   # a failed checkpoint's
        # bytes come again with the next one: index them once
        while pos + 9 <= len(view):
            opcode, length = struct.unpack_from("<BQ", view, pos)
            body = pos + 9
            if opcode == _OP_CHUNK:
                start, end, uncompressed_size, _crc, n = struct.unpack_from("<QQQIL", view, body)
                compression = bytes(view[body + 32:body + 32 + n]).decode()
                (compressed_size,) = struct.unpack_from("<Q", view, body + 32 + n)
                self.chunk_indexes.append(ChunkIndex(
                    message_start_time=start, message_end_time=end, chunk_start_offset=offset + pos,
                    chunk_length=9 + length, message_index_offsets={}, message_index_length=0,
                    compression=compression, compressed_size=compressed_size, uncompressed_size=uncompressed_size))
            elif opcode == _OP_MESSAGE_INDEX and self.chunk_indexes:
                (channel_id,) = struct.unpack_from("<H", view, body)
                index = self.chunk_indexes[-1]
                index.message_index_offsets[channel_id] = offset + pos
                index.message_index_length += 9 + length
            pos = body + length
        self._scanned = offset + pos

    def trailer(self, data_end_offset: int, message_counts: dict[int, int], start_ns: int | None,
                end_ns: int | None) -> bytes:
        """DataEnd + summary + Footer (CRCs 0 = not computed, no summary offsets: both optional) + magic."""
        from mcap.data_stream import RecordBuilder
        from mcap.records import DataEnd, Footer, Statistics

        builder = RecordBuilder()
        DataEnd(0).write(builder)
        summary_start = data_end_offset + builder.count
        for record in (*self.schemas, *self.channels):
            record.write(builder)
        Statistics(message_count=sum(message_counts.values()), schema_count=len(self.schemas),
                   channel_count=len(self.channels), attachment_count=0, metadata_count=0,
                   chunk_count=len(self.chunk_indexes), message_start_time=start_ns or 0,
                   message_end_time=end_ns or 0,
                   channel_message_counts={k: v for k, v in message_counts.items() if v}).write(builder)
        for index in self.chunk_indexes:
            index.write(builder)
        Footer(summary_start=summary_start, summary_offset_start=0, summary_crc=0).write(builder)
        return builder.end() + MCAP_MAGIC


def _cdr_encoder(type_name: str) -> Any:
    """mcap-ros2-support's dynamic CDR encoder of ``type_name`` (``dict or object -> bytes``).

    It lives in a private module, ``mcap_ros2._dynamic`` (mcap-ros2-support 0.6, pinned in setup.py
    and tools/setup.sh; tests/test_packaging.py fails on another version and tests/io/test_bag.py
    compares its bytes with rclpy's). A version without it fails here, loudly, not with wrong bytes.
    """
    try:
        from mcap_ros2._dynamic import serialize_dynamic  # lazy: optional dependency
    except ImportError as err:
        raise ImportError(f"mcap-ros2-support: no mcap_ros2._dynamic.serialize_dynamic ({err}); hdd_spindle_sim "
                          f"needs mcap-ros2-support 0.6 (setup.py)") from None
    return serialize_dynamic(type_name, msg_schema.schema_text(type_name))[type_name]


class _CheckpointStream:
    """A write-only stream for ``mcap.writer.Writer`` that reaches the disk only at checkpoints.

    Bytes written since the last checkpoint stay in memory; :meth:`checkpoint` writes them and a
    trailer in one ``pwrite`` at the end of the committed data, truncates, and ``fsync``s.
    """

    def __init__(self, fd: int):
        self._fd = fd
        self._committed = 0  # bytes of real data on disk (the trailer is not counted)
        self._pending = bytearray()
        self._last_trailer = b""

    def write(self, data: bytes) -> int:
        self._pending += data
        return len(data)

    def tell(self) -> int:
        return self._committed + len(self._pending)

    def flush(self) -> None:  # the mcap writer calls this; durability comes from checkpoint()
        pass

    @property
    def n_pending(self) -> int:
        return len(self._pending)

    def pending(self) -> tuple[int, bytes]:
        """The file offset of the bytes not yet on disk, and those bytes."""
        return self._committed, bytes(self._pending)

    def checkpoint(self, trailer: bytes = b"") -> None:
        """Write the pending bytes + ``trailer`` and fsync; on failure (full disk) restore the last checkpoint.

        The file is then cut back to the committed data and the (small) trailer is written again, so it
        stays a valid MCAP file up to the last checkpoint; the OSError is re-raised.
        """
        data = bytes(self._pending) + trailer
        try:
            self._pwrite_all(data, self._committed)
            os.ftruncate(self._fd, self._committed + len(data))
            os.fsync(self._fd)
        except OSError:
            try:
                os.ftruncate(self._fd, self._committed)
                self._pwrite_all(self._last_trailer if self._committed else b"", self._committed)
                os.fsync(self._fd)
            except OSError:
                pass
            raise
        self._committed += len(self._pending)
        self._pending.clear()
        self._last_trailer = trailer

    def _pwrite_all(self, data: bytes, offset: int) -> None:
        view = memoryview(data)
        while view:
            n = os.pwrite(self._fd, view, offset)
            view, offset = view[n:], offset + n


@dataclass
class _BagFile:
    """One file of a (split) bag: its path and what it holds, for metadata.yaml ``files``."""

    path: Path
    start_ns: int | None = None
    end_ns: int | None = None
    message_count: int = 0
    channel_counts: dict[int, int] = field(default_factory=dict)   # for the file's summary statistics

    def add(self, channel_id: int, log_time_ns: int) -> None:
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)
        self.message_count += 1
        self.channel_counts[channel_id] = self.channel_counts.get(channel_id, 0) + 1

    def as_dict(self) -> dict[str, Any]:
        start = self.start_ns or 0
        duration = (self.end_ns - self.start_ns) if self.start_ns is not None else 0
        return {"path": self.path.name, "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration}, "message_count": self.message_count}


@dataclass
class _Topic:
    name: str
    type_name: str
    qos: Qos
    channel_id: int
    encoder: Any = None
    message_count: int = 0
    sequence: int = 0


class BagWriter:
    """Write a rosbag2-compatible MCAP bag directory without ROS.

    Parameters
    ----------
    path : str or Path
        The bag directory to create; its name also names the files ``<name>_0.mcap``,
        ``<name>_1.mcap`` ...
    chunk_size : int
        Uncompressed chunk size [bytes] past which a chunk is closed.
    compression : Compression
        Chunk compression (each chunk compressed on its own, as rosbag2's MCAP storage does with
        its ``zstd_fast`` / ``zstd_small`` presets; metadata.yaml ``compression_format`` stays
        empty, as rosbag2 writes it for storage-level compression).
    max_bag_size_bytes : int
        Split the bag as rosbag2's ``--max-bag-size`` does: a message that finds the current
        file at this size or larger goes into a new file (0 = no split). The size counts the
        chunks already closed, so a file can grow past it by up to one chunk.
    max_bag_duration_s : float
        Split as rosbag2's ``--max-bag-duration``: a message stamped more than this past the first
        message of the current file goes into a new file (log time; sim time in the rig; 0 = no split).
    flush_interval_s : float
        Wall-clock interval [s] between checkpoints (chunk closed, file fsynced, metadata.yaml
        updated). A killed writer loses at most the data of the last interval. 0 checkpoints
        after every message.
    overwrite : bool
        Replace an existing bag directory (only one that holds a bag: metadata.yaml or .mcap).
    custom_data : mapping of str to str
        Run metadata (seed, config name, ...) stored in metadata.yaml ``custom_data``.
    ros_distro : str
        Value of metadata.yaml ``ros_distro``.

    Examples
    --------
    >>> with BagWriter("/tmp/run1", overwrite=True) as bag:  # doctest: +SKIP
    ...     bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    ...     bag.write_message("/clock", {"clock": {"sec": 1, "nanosec": 0}}, log_time_ns=10**9)
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = 1024 * 1024,
        compression: Compression = Compression.ZSTD,
        flush_interval_s: float = 1.0,
        overwrite: bool = False,
        custom_data: Mapping[str, Any] | None = None,
        ros_distro: str = "kilted",
        max_bag_size_bytes: int = 0,
        max_bag_duration_s: float = 0.0,
    ):
        if not isinstance(compression, Compression):
            raise BagError(f"compression={compression!r}: must be a Compression member")
        if chunk_size <= 0:
            raise BagError(f"chunk_size={chunk_size!r}: must be > 0 bytes")
        if not flush_interval_s >= 0:
            raise BagError(f"flush_interval_s={flush_interval_s!r}: must be >= 0 s")
        if not (isinstance(max_bag_size_bytes, int) and max_bag_size_bytes >= 0):
            raise BagError(f"max_bag_size_bytes={max_bag_size_bytes!r}: must be a whole number of bytes >= 0 (0 = no split)")
        if not 0 <= max_bag_duration_s < float("inf"):
            raise BagError(f"max_bag_duration_s={max_bag_duration_s!r}: must be a finite number of seconds >= 0 (0 = no split)")

        self.path = Path(path)
        self.name = self.path.name
        self._max_size = int(max_bag_size_bytes)
        self._max_duration_ns = int(round(max_bag_duration_s * 1e9))
        self._files: list[_BagFile] = []
        self._chunk_size = chunk_size
        self._flush_interval_s = float(flush_interval_s)
        self._custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._ros_distro = ros_distro
        self._compression = compression
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._n_messages = 0
        self._closed = False
        self._fd: int | None = None

        self._prepare_directory(overwrite)
        self._open_file()
        self._last_checkpoint = time.monotonic()

    @property
    def mcap_path(self) -> Path:
        """The file being written (the last one of a split bag)."""
        return self._files[-1].path

    @property
    def files(self) -> list[Path]:
        """Every file of the bag so far, in order."""
        return [f.path for f in self._files]

    # -- opening ---------------------------------------------------------------------------------
    def _open_file(self) -> None:
        """Start ``<name>_<i>.mcap`` (the next file) with every topic added so far, checkpointed."""
        from mcap.writer import CompressionType, Writer  # lazy: optional dependency

        bag_file = _BagFile(self.path / f"{self.name}_{len(self._files)}.mcap")
        try:
            self._fd = os.open(bag_file.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as err:
            self._closed = True
            raise BagError(f"bag path={str(self.path)!r}: cannot create {bag_file.path.name}: {err.strerror}") from None
        self._files.append(bag_file)
        self._stream = _CheckpointStream(self._fd)
        self._summary = _Summary()
        mcap_compression = {
            Compression.NONE: CompressionType.NONE,
            Compression.ZSTD: CompressionType.ZSTD,
            Compression.LZ4: CompressionType.LZ4,
        }[self._compression]
        try:
            self._writer = Writer(self._stream, chunk_size=self._chunk_size, compression=mcap_compression)
        except Exception as err:  # UnsupportedCompressionError
            self._abort()
            raise BagError(f"compression={self._compression.name}: {err}") from None
        self._writer.start(profile="ros2", library="hdd_spindle_sim")
        self._schema_ids = {}
        for entry in self._topics.values():
            entry.channel_id = self._register(entry.name, entry.type_name, entry.qos)
        self._checkpoint()

    def _split_due(self, log_time_ns: int) -> bool:
        """rosbag2's split rule (``SequentialWriter::should_split_bagfile``) for the next message."""
        current = self._files[-1]
        if not current.message_count:
            return False
        if self._max_size and self._stream.tell() >= self._max_size:
            return True
        return bool(self._max_duration_ns) and log_time_ns - current.start_ns > self._max_duration_ns

    def _split(self) -> None:
        """Finish the current file (summary, footer) and go on in the next one."""
        try:
            self._finish_file()
        except BagError:
            self._abort()
            raise
        self._open_file()

    def _prepare_directory(self, overwrite: bool) -> None:
        path = self.path
        if path.exists() and not path.is_dir():
            raise BagError(f"bag path={str(path)!r}: exists and is not a directory")
        if path.is_dir() and any(path.iterdir()):
            looks_like_bag = (path / METADATA_FILE).exists() or any(path.glob("*.mcap"))
            if not overwrite:
                raise BagError(f"bag path={str(path)!r}: directory exists and is not empty (use overwrite=True)")
            if not looks_like_bag:
                raise BagError(f"bag path={str(path)!r}: not a bag directory, refusing to overwrite it")
            try:
                shutil.rmtree(path)
            except OSError as err:
                raise BagError(f"bag path={str(path)!r}: cannot remove old bag: {err.strerror}") from None
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BagError(f"bag path={str(path)!r}: cannot create directory: {err.strerror}") from None
        if not os.access(path, os.W_OK | os.X_OK):
            raise BagError(f"bag path={str(path)!r}: directory is not writable")

    def _abort(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self._closed = True

    # -- topics ----------------------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str, *, qos: Qos = QOS_DEFAULT) -> None:
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``) with its offered QoS.

        Adding a topic again with the same type is a no-op; with another type it is an error.
        """
        self._check_open()
        full = msg_schema.normalize_type_name(type_name)
        if topic in self._topics:
            if self._topics[topic].type_name != full:
                raise BagError(f"topic={topic!r}: already added as {self._topics[topic].type_name}, not {full}")
            return
        if not topic.startswith("/"):
            raise BagError(f"topic={topic!r}: must be an absolute name starting with '/'")
        self._topics[topic] = _Topic(topic, full, qos, self._register(topic, full, qos))
        self._write_metadata()

    def _register(self, topic: str, full: str, qos: Qos) -> int:
        """Register the schema (once per file) and the channel of ``topic`` in the current file."""
        if full not in self._schema_ids:
            data = msg_schema.schema_text(full).encode("utf-8")
            self._schema_ids[full] = self._writer.register_schema(name=full, encoding="ros2msg", data=data)
            self._summary.add_schema(self._schema_ids[full], full, "ros2msg", data)
        metadata = {"offered_qos_profiles": qos_yaml([qos])}
        type_hash = msg_schema.type_hash(full)
        if type_hash:
            metadata["topic_type_hash"] = type_hash
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schema_ids[full], metadata=metadata
        )
        self._summary.add_channel(channel_id, topic, "cdr", self._schema_ids[full], metadata)
        return channel_id

    @property
    def topics(self) -> dict[str, str]:
        """Map each added topic to its type name."""
        return {t.name: t.type_name for t in self._topics.values()}

    # -- writing ---------------------------------------------------------------------------------
    def write(
        self, topic: str, cdr_bytes: bytes, *, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Write one CDR-serialized message (e.g. the bytes of a raw ROS subscription).

        ``log_time_ns`` and ``publish_time_ns`` are nanoseconds since the epoch of the clock in
        use (sim time: since the simulation start); publish time defaults to log time.
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f"topic={topic!r}: not added (call add_topic first)")
        log_time_ns = int(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        if log_time_ns < 0 or publish_time_ns < 0:
            raise BagError(f"log_time_ns={log_time_ns}: must be >= 0")
        if self._split_due(log_time_ns):
            self._split()
        self._writer.add_message(
            channel_id=entry.channel_id,
            log_time=log_time_ns,
            data=bytes(cdr_bytes),
            publish_time=publish_time_ns,
            sequence=entry.sequence,
        )
        entry.sequence += 1
        entry.message_count += 1
        self._n_messages += 1
        self._files[-1].add(entry.channel_id, log_time_ns)
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
        self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
        self._maybe_checkpoint()

    def write_message(
        self, topic: str, message: Any, *, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Serialize ``message`` (a dict, or any object with the fields as attributes) and write it.

        Serialization uses mcap_ros2's dynamic CDR serializer on the topic's schema, so no ROS is
        needed; missing fields take their zero values.
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f"topic={topic!r}: not added (call add_topic first)")
        if entry.encoder is None:
            entry.encoder = _cdr_encoder(entry.type_name)
        try:
            data = entry.encoder(message)
        except (TypeError, ValueError, AttributeError, OverflowError, struct.error) as err:
            raise BagError(f"topic={topic!r}: cannot serialize message as {entry.type_name}: {err}") from None
        self.write(topic, data, log_time_ns=log_time_ns, publish_time_ns=publish_time_ns)

    def flush(self) -> None:
        """Checkpoint now: close the open chunk, fsync the file, update metadata.yaml."""
        self._check_open()
        self._checkpoint()

    def _maybe_checkpoint(self) -> None:
        now = time.monotonic()
        if (
            now - self._last_checkpoint >= self._flush_interval_s
            or self._stream.n_pending > 4 * self._chunk_size
        ):
            self._checkpoint()
            self._last_checkpoint = now

    def _checkpoint(self) -> None:
        self._writer.flush()  # closes the open chunk and its message indexes: only complete records pending
        self._summary.scan(*reversed(self._stream.pending()))
        current = self._files[-1]   # each file of a split bag has its own summary
        trailer = self._summary.trailer(self._stream.tell(), current.channel_counts, current.start_ns, current.end_ns)
        try:
            self._stream.checkpoint(trailer)
        except OSError as err:
            raise BagError(f"bag path={str(self.path)!r}: cannot write {self.mcap_path.name}: {err.strerror} "
                           f"(kept up to the last checkpoint)") from None
        self._write_metadata()

    # -- metadata --------------------------------------------------------------------------------
    def _metadata(self) -> dict[str, Any]:
        start = self._start_ns or 0
        duration = (self._end_ns - self._start_ns) if self._start_ns is not None else 0
        return {
            "rosbag2_bagfile_information": {
                "version": ROSBAG2_VERSION,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": self._n_messages,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": t.name,
                            "type": t.type_name,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": [t.qos.as_dict()],
                            "type_description_hash": msg_schema.type_hash(t.type_name),
                        },
                        "message_count": t.message_count,
                    }
                    for t in self._topics.values()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [f.path.name for f in self._files],
                "files": [f.as_dict() for f in self._files],
                "custom_data": dict(self._custom_data) or None,
                "ros_distro": self._ros_distro,
            }
        }

    def _write_metadata(self) -> None:
        target = self.path / METADATA_FILE
        tmp = self.path / f".{METADATA_FILE}.tmp"
        # libyaml's emitter where PyYAML has it: the pure-Python one took 74 ms per checkpoint on the
        # main job's metadata (the config text in custom_data): a quarter of the recorder's py-spy samples
        text = yaml.dump(self._metadata(), Dumper=_SAFE_DUMPER, sort_keys=False, default_flow_style=False)
        try:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except OSError as err:
            try:
                tmp.unlink(missing_ok=True)   # no half-written metadata left beside the old one
            except OSError:
                pass
            raise BagError(f"bag path={str(self.path)!r}: cannot write {METADATA_FILE}: {err.strerror}") from None

    # -- closing ---------------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag path={str(self.path)!r}: writer is closed")

    def close(self) -> None:
        """Finish the file (summary, footer), fsync it and write the final metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._finish_file()
            self._write_metadata()
        finally:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None

    def _finish_file(self) -> None:
        """Write the current file's summary and footer, fsync and close it."""
        try:
            self._writer.finish()
            try:
                self._stream.checkpoint()
            except OSError as err:
                raise BagError(f"bag path={str(self.path)!r}: cannot finish {self.mcap_path.name}: {err.strerror} "
                               f"(kept up to the last checkpoint)") from None
        finally:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        fd = getattr(self, "_fd", None)
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass


# ------------------------------------------------------------------------------------------------
# Reading
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag: its type and how many messages were readable."""

    type_name: str
    message_count: int


@dataclass(frozen=True)
class BagSummary:
    """What :func:`bag_summary` found: topics, message count, log-time range [ns], damage.

    ``truncated`` is True when the data section ended early (messages may be lost); damage past
    the DataEnd record (summary, footer) loses nothing and leaves it False.
    """

    path: Path
    topics: dict[str, TopicSummary]
    message_count: int
    start_time_ns: int | None
    end_time_ns: int | None
    truncated: bool
    custom_data: dict[str, str] = field(default_factory=dict)


def _mcap_files(path: Path) -> list[Path]:
    if not path.exists():
        raise BagError(f"bag path={str(path)!r}: does not exist")
    if path.is_file():
        return [path]
    meta = path / METADATA_FILE
    files: list[Path] = []
    if meta.is_file():
        try:
            info = yaml.load(meta.read_text(encoding="utf-8"), Loader=_SAFE_LOADER)["rosbag2_bagfile_information"]
            files = [path / Path(p).name for p in info["relative_file_paths"]]
        except (yaml.YAMLError, KeyError, TypeError) as err:
            raise BagError(f"bag path={str(path)!r}: unreadable {METADATA_FILE}: {type(err).__name__}") from None
        if info.get("storage_identifier") != "mcap":
            raise BagError(f"bag path={str(path)!r}: storage_identifier={info.get('storage_identifier')!r}: only 'mcap' is supported")
        missing = [p.name for p in files if not p.is_file()]
        if missing:
            raise BagError(f"bag path={str(path)!r}: files listed in {METADATA_FILE} are missing: {missing}")
    else:
        files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"bag path={str(path)!r}: not a bag (no {METADATA_FILE} and no .mcap file)")
    return files


def bag_custom_data(path: str | os.PathLike[str]) -> dict[str, str]:
    """The run metadata of a bag (metadata.yaml ``custom_data``; empty for a lone .mcap file),
    without reading its messages. Raises BagError if ``path`` is not a bag."""
    root = Path(path)
    _mcap_files(root)
    return _custom_data(root)


def _custom_data(path: Path) -> dict[str, str]:
    meta = path / METADATA_FILE
    if not path.is_dir() or not meta.is_file():
        return {}
    try:
        info = yaml.load(meta.read_text(encoding="utf-8"), Loader=_SAFE_LOADER)["rosbag2_bagfile_information"]
        return dict(info.get("custom_data") or {})
    except (yaml.YAMLError, KeyError, TypeError, ValueError):
        return {}


def _iter_records(
    mcap_path: Path, state: dict[str, Any]
) -> Iterator[tuple[Any, Any, Any]]:
    """Yield ``(schema, channel, message_record)`` read linearly; stop at the first bad record.

    ``state`` receives ``truncated`` (bool), ``n_read`` and ``offset`` (bytes consumed).
    """
    from mcap.exceptions import InvalidMagic  # lazy: optional dependency
    from mcap.records import Channel, DataEnd, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    state.setdefault("truncated", False)
    state.setdefault("n_read", 0)
    with open(mcap_path, "rb") as f:
        head = f.read(8)
        if head != MCAP_MAGIC:
            raise BagError(f"bag file={str(mcap_path)!r}: not an MCAP file (bad magic)")
        f.seek(0)
        reader = StreamReader(f, validate_crcs=True, record_size_limit=1 << 32)
        records = reader.records
        seen_data_end = False
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except InvalidMagic:
                if not seen_data_end:
                    state["truncated"] = True
                break
            except Exception as err:  # any damage: McapError, zstd, struct.error, ...
                if not seen_data_end:
                    state["truncated"] = True
                    state["error"] = f"{type(err).__name__}"
                state["offset"] = f.tell()
                break
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    continue
                state["n_read"] += 1
                yield schemas.get(channel.schema_id), channel, record
            elif isinstance(record, DataEnd):
                seen_data_end = True
        state.setdefault("offset", f.tell())


def _warn_truncated(mcap_path: Path, state: dict[str, Any]) -> None:
    if state.get("truncated"):
        warnings.warn(
            BagWarning(
                f"bag file={str(mcap_path)!r}: truncated or corrupt after {state['n_read']} messages "
                f"(~byte {state.get('offset', '?')}); the rest was skipped"
            ),
            stacklevel=3,
        )


def _bag_records(path: str | os.PathLike[str], topics: Iterable[str] | None, *,
                 missing_ok: bool = False) -> Iterator[tuple[Path, Any, Any, Any]]:
    """Yield ``(mcap_path, schema, channel, message_record)`` of the wanted topics, file after file.

    One linear pass: the check that a wanted topic exists is made from the channels the pass met
    (and, when none had a message, the files' summary sections), not by a summary pass first.
    """
    root = Path(path)
    files = _mcap_files(root)
    wanted = None if topics is None else set(topics)
    seen: set[str] = set()
    for mcap_path in files:
        state: dict[str, Any] = {}
        for schema, channel, message in _iter_records(mcap_path, state):
            seen.add(channel.topic)
            if wanted is None or channel.topic in wanted:
                yield mcap_path, schema, channel, message
        _warn_truncated(mcap_path, state)
    if wanted and not wanted & seen and not missing_ok:
        present: dict[str, list[Any]] = {t: [] for t in seen}
        for mcap_path in files:
            _add_empty_channels(mcap_path, present)
        if not wanted & set(present):
            raise BagError(
                f"bag path={str(root)!r}: none of topics={sorted(wanted)} present (has {sorted(present)})"
            )


_CDR_ARRAYS = {"float64_array": "f8", "float32_array": "f4", "int64_array": "i8", "uint64_array": "u8",
               "int32_array": "i4", "uint32_array": "u4", "int16_array": "i2", "uint16_array": "u2"}


def _fast_cdr_arrays() -> None:
    """Read mcap_ros2's numeric CDR arrays in one ``numpy.frombuffer`` instead of one ``struct``
    call per element (a 4097-line Frf message: ~30x faster), returning the same Python lists.

    mcap_ros2 (pinned to 0.6.*, whose private CDR code io/bag.py uses already) aligns before each
    element; in an array only the first alignment can move the offset.
    """
    import numpy as np
    from mcap_ros2._cdr import CdrReader

    if getattr(CdrReader, "_hdd_spindle_sim_fast", False):
        return

    def make(code: str):
        size = int(code[1])

        def read_array(self, length: int) -> list:
            if length <= 0:
                return []
            if size > 1:
                self._align(size)
            dtype = np.dtype(code).newbyteorder("<" if self.little_endian else ">")
            values = np.frombuffer(self.data, dtype=dtype, count=length, offset=self.offset).tolist()
            self.offset += size * length
            return values
        return read_array

    from mcap_ros2 import _dynamic

    for name, code in _CDR_ARRAYS.items():
        setattr(CdrReader, name, make(code))
    # the message decoder calls them through a table bound when mcap_ros2._dynamic was imported
    for key, parser in _dynamic.ARRAY_PARSERS.items():
        if getattr(parser, "__name__", "") in _CDR_ARRAYS:
            _dynamic.ARRAY_PARSERS[key] = getattr(CdrReader, parser.__name__)
    CdrReader._hdd_spindle_sim_fast = True


def read_bag(
    path: str | os.PathLike[str], topics: Iterable[str] | None = None, *, missing_ok: bool = False
) -> Iterator[tuple[str, int, Any]]:
    """Iterate over ``(topic, log_time_ns, message)`` in file order, decoded without ROS.

    Parameters
    ----------
    path : str or Path
        A bag directory (metadata.yaml and/or .mcap files; a split bag's files in the order
        metadata.yaml lists them) or one .mcap file.
    topics : iterable of str, optional
        Only these topics. If none of them is in the bag, raise BagError (after the pass), unless
        ``missing_ok``.

    Notes
    -----
    The file is read linearly (no index needed), so a bag whose writer was killed, or a file cut
    at any byte, yields every message up to the first unreadable record; then a
    :class:`BagWarning` tells how many messages were read. Messages are decoded by
    mcap_ros2's dynamic CDR decoder from the schema stored in the file.
    """
    from mcap_ros2.decoder import DecoderFactory  # lazy: optional dependency

    _fast_cdr_arrays()
    factory = DecoderFactory()
    decoders: dict[tuple[Path, int], Any] = {}   # channel ids are per file (a split bag registers them anew)
    for mcap_path, schema, channel, message in _bag_records(path, topics, missing_ok=missing_ok):
        decoder = decoders.get((mcap_path, channel.id))
        if decoder is None:
            if schema is None or channel.message_encoding != "cdr":
                raise BagError(f"topic={channel.topic!r}: no ros2msg schema / not cdr, cannot decode")
            decoder = factory.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise BagError(f"topic={channel.topic!r}: no decoder for schema {schema.name!r} ({schema.encoding})")
            decoders[(mcap_path, channel.id)] = decoder
        try:
            decoded = decoder(message.data)
        except Exception as err:  # the CDR reader raises assorted errors on bad bytes
            raise BagError(
                f"topic={channel.topic!r} log_time_ns={message.log_time}: cannot decode {schema.name}: {type(err).__name__}"
            ) from None
        yield channel.topic, message.log_time, decoded


@dataclass(frozen=True)
class RawMessage:
    """One message of a bag as recorded: CDR bytes, type, log time [ns] and the offered QoS."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes
    qos: Qos | None   # from the channel's ``offered_qos_profiles`` (None where absent or unreadable)


def _offered_qos(channel: Any) -> Qos | None:
    """The first ``offered_qos_profiles`` entry of a rosbag2 channel, or None."""
    try:
        profiles = yaml.load(channel.metadata.get("offered_qos_profiles", ""), Loader=_SAFE_LOADER) or []
        p = profiles[0]
        return Qos(reliability=p["reliability"], durability=p["durability"], history=p["history"],
                   depth=int(p["depth"]))
    except (yaml.YAMLError, AttributeError, IndexError, KeyError, TypeError, ValueError, BagError):
        return None


def read_bag_raw(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Iterate over the bag's messages undecoded (:class:`RawMessage`), in file order, as
    :func:`read_bag` reads them (salvaging, split bags): what a player republishes."""
    qos: dict[tuple[Path, int], Qos | None] = {}
    for mcap_path, schema, channel, message in _bag_records(path, topics):
        key = (mcap_path, channel.id)
        if key not in qos:
            if schema is None or channel.message_encoding != "cdr":
                raise BagError(f"topic={channel.topic!r}: no ros2msg schema / not cdr, cannot play")
            qos[key] = _offered_qos(channel)
        yield RawMessage(channel.topic, schema.name, message.log_time, message.data, qos[key])


def bag_summary(path: str | os.PathLike[str]) -> BagSummary:
    """Summarize a bag: topics with type and readable message count, log-time range [ns].

    Reads every record linearly (no decoding), so the counts are what :func:`read_bag` yields,
    also for a truncated bag (``truncated=True``, with a :class:`BagWarning`).
    """
    root = Path(path)
    topics: dict[str, list[Any]] = {}
    start = end = None
    n = 0
    truncated = False
    for mcap_path in _mcap_files(root):
        state: dict[str, Any] = {}
        for schema, channel, message in _iter_records(mcap_path, state):
            entry = topics.setdefault(channel.topic, [schema.name if schema else "", 0])
            entry[1] += 1
            n += 1
            start = message.log_time if start is None else min(start, message.log_time)
            end = message.log_time if end is None else max(end, message.log_time)
        truncated |= bool(state.get("truncated"))
        _warn_truncated(mcap_path, state)
        _add_empty_channels(mcap_path, topics)
    return BagSummary(
        path=root,
        topics={k: TopicSummary(v[0], v[1]) for k, v in topics.items()},
        message_count=n,
        start_time_ns=start,
        end_time_ns=end,
        truncated=truncated,
        custom_data=_custom_data(root),
    )


def indexed_bag_summary(path: str | os.PathLike[str]) -> BagSummary | None:
    """:func:`bag_summary` of a complete bag from each file's summary section (its Statistics record),
    without reading the data; None when a file has no readable summary with statistics (then read
    it with :func:`bag_summary`). For a bag its writer has closed: a file cut short after a checkpoint
    may still end in an older summary, which only the linear read detects."""
    from mcap.reader import make_reader

    root = Path(path)
    topics: dict[str, list[Any]] = {}
    start = end = None
    n = 0
    for mcap_path in _mcap_files(root):
        try:
            with open(mcap_path, "rb") as f:
                summary = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - mcap raises several kinds on a damaged summary
            return None
        stats = summary.statistics if summary is not None else None
        if stats is None:
            return None
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            entry = topics.setdefault(channel.topic, [schema.name if schema else "", 0])
            entry[1] += stats.channel_message_counts.get(channel_id, 0)
        if stats.message_count:
            n += stats.message_count
            start = stats.message_start_time if start is None else min(start, stats.message_start_time)
            end = stats.message_end_time if end is None else max(end, stats.message_end_time)
    return BagSummary(path=root, topics={k: TopicSummary(v[0], v[1]) for k, v in topics.items()}, message_count=n,
                      start_time_ns=start, end_time_ns=end, truncated=False, custom_data=_custom_data(root))


def _add_empty_channels(mcap_path: Path, topics: dict[str, list[Any]]) -> None:
    """Add topics that have a channel in the summary section but no message."""
    try:
        from mcap.reader import make_reader

        with open(mcap_path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:
        return
    if summary is None:
        return
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        topics.setdefault(channel.topic, [schema.name if schema else "", 0])
