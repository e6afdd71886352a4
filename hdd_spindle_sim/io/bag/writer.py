"""BagWriter: a rosbag2-compatible MCAP bag directory, written without ROS and valid at every checkpoint.

Every ``flush_interval_s`` the writer closes the open chunk, writes the new chunks followed by a
provisional DataEnd + summary + Footer in one ``pwrite`` and ``fsync``s (:mod:`.checkpoint`), and
replaces ``metadata.yaml`` atomically with the counts so far (:mod:`.metadata`). :meth:`BagWriter.close`
writes mcap's own summary. A writer killed at any moment therefore leaves a bag that ``rosbags`` and
the ``mcap`` readers open, holding everything up to the last checkpoint. Split as rosbag2 splits (by
size or duration), each file is a complete MCAP file with every schema and channel.
"""

from __future__ import annotations

import os
import shutil
import struct
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdd_spindle_sim.errors import BagError
from hdd_spindle_sim.io import msg_schema

from .checkpoint import CheckpointStream, SummaryBuilder
from .layout import METADATA_FILE, ROSBAG2_VERSION, Compression
from .metadata import BagFile, write_metadata
from .qos import QOS_DEFAULT, Qos, qos_yaml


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
        self._files: list[BagFile] = []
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

        bag_file = BagFile(self.path / f"{self.name}_{len(self._files)}.mcap")
        try:
            self._fd = os.open(bag_file.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as err:
            self._closed = True
            raise BagError(f"bag path={str(self.path)!r}: cannot create {bag_file.path.name}: {err.strerror}") from None
        self._files.append(bag_file)
        self._stream = CheckpointStream(self._fd)
        self._summary = SummaryBuilder()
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
        self.add_topics([(topic, type_name, qos)])

    def add_topics(self, topics: Iterable[tuple[str, str, Qos]]) -> None:
        """Register each ``(topic, type_name, qos)`` as :meth:`add_topic` does, and write metadata.yaml
        once for all of them (each write is fsynced: a recorder's dozen topics took 0.1-0.2 s one by one)."""
        self._check_open()
        added = False
        try:
            for topic, type_name, qos in topics:
                full = msg_schema.normalize_type_name(type_name)
                if topic in self._topics:
                    if self._topics[topic].type_name != full:
                        raise BagError(f"topic={topic!r}: already added as {self._topics[topic].type_name}, "
                                       f"not {full}")
                    continue
                if not topic.startswith("/"):
                    raise BagError(f"topic={topic!r}: must be an absolute name starting with '/'")
                self._topics[topic] = _Topic(topic, full, qos, self._register(topic, full, qos))
                added = True
        finally:   # the topics added before an error are in the metadata, as one by one
            if added:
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
            from hdd_spindle_sim.io._mcap_ros2_private import cdr_encoder   # lazy: optional dependency

            entry.encoder = cdr_encoder(entry.type_name, msg_schema.schema_text(entry.type_name))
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
        offset, pending = self._stream.pending()
        with pending:   # released before the stream is written to again
            self._summary.scan(pending, offset)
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
        """The ``rosbag2_bagfile_information`` of the bag so far."""
        start = self._start_ns or 0
        duration = (self._end_ns - self._start_ns) if self._start_ns is not None else 0
        return {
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

    def _write_metadata(self) -> None:
        write_metadata(self.path, self._metadata())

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

