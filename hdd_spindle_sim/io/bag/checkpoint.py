"""Checkpoints of an MCAP file being written: the file stays a valid, indexed MCAP file at each one.

:class:`CheckpointStream` is the write-only stream ``mcap.writer.Writer`` writes to: its bytes reach
the disk only at a checkpoint, in one ``pwrite`` followed by a provisional trailer and ``fsync``.
:class:`SummaryBuilder` builds that trailer (DataEnd + summary + Footer + magic, as
``mcap.writer.Writer.finish()`` would write it) from the writer's own bookkeeping and from the Chunk
and MessageIndex records it reads in the bytes going out, so no private writer attribute is used.
The next checkpoint overwrites the trailer. Indexed readers (rosbags' AnyReader, which refuses an
unindexed file whose messages are not in log-time order, as the recorder's are) therefore open a
checkpointed or killed writer's file, holding everything up to its last checkpoint.
"""

from __future__ import annotations

import os
import struct
from typing import Any

from .layout import MCAP_MAGIC

_OP_CHUNK, _OP_MESSAGE_INDEX = 0x06, 0x07   # MCAP record opcodes (MCAP specification, "Records")


class SummaryBuilder:
    """The summary section of the file so far, from our own bookkeeping (no writer internals).

    Schemas and channels are recorded as they are registered; chunk indexes come from reading the
    Chunk and MessageIndex records of the bytes that go to the file at each checkpoint (record
    layout of the MCAP specification).
    """

    def __init__(self) -> None:
        from mcap.records import Channel, Schema   # lazy: optional dependency

        self._schema_cls, self._channel_cls = Schema, Channel
        self.schemas: list[Any] = []
        self.channels: list[Any] = []
        self.chunk_indexes: list[Any] = []
        self._scanned = 0   # file offset up to which the records have been read

    def add_schema(self, schema_id: int, name: str, encoding: str, data: bytes) -> None:
        """Record a schema registered with the writer."""
        self.schemas.append(self._schema_cls(id=schema_id, name=name, encoding=encoding, data=data))

    def add_channel(self, channel_id: int, topic: str, message_encoding: str, schema_id: int,
                    metadata: dict[str, str]) -> None:
        """Record a channel registered with the writer."""
        self.channels.append(self._channel_cls(id=channel_id, topic=topic, message_encoding=message_encoding,
                                               schema_id=schema_id, metadata=dict(metadata)))

    def scan(self, data: bytes | memoryview, offset: int) -> None:
        """Index the Chunk/MessageIndex records of ``data``, the complete records written at ``offset``."""
        with memoryview(data) as view:   # released on return, so the buffer under ``data`` can grow again
            self._scan(view, offset)

    def _scan(self, view: memoryview, offset: int) -> None:
        from mcap.records import ChunkIndex

        # a failed checkpoint's bytes come again with the next one: index them once
        pos = max(len(MCAP_MAGIC) if offset == 0 else 0, self._scanned - offset)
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


class CheckpointStream:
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
        """Keep ``data`` in memory until the next checkpoint."""
        self._pending += data
        return len(data)

    def tell(self) -> int:
        """The file offset the next byte written goes to (trailer not counted)."""
        return self._committed + len(self._pending)

    def flush(self) -> None:
        """Do nothing: the mcap writer calls this; durability comes from :meth:`checkpoint`."""

    @property
    def n_pending(self) -> int:
        """Bytes written since the last checkpoint."""
        return len(self._pending)

    def pending(self) -> tuple[int, memoryview]:
        """The file offset of the bytes not yet on disk, and a read-only view of them (not a copy: a
        checkpoint's megabytes are scanned in place; release the view before the next write)."""
        return self._committed, memoryview(self._pending).toreadonly()

    def checkpoint(self, trailer: bytes = b"") -> None:
        """Write the pending bytes + ``trailer`` and fsync; on failure (full disk) restore the last checkpoint.

        The file is then cut back to the committed data and the (small) trailer is written again, so it
        stays a valid MCAP file up to the last checkpoint; the OSError is re-raised.
        """
        n_data = len(self._pending)
        self._pending += trailer   # one pwrite of data and trailer from the buffer itself, not from a copy
        try:
            self._pwrite_all(self._pending, self._committed)
            os.ftruncate(self._fd, self._committed + len(self._pending))
            os.fsync(self._fd)
        except OSError:
            try:
                os.ftruncate(self._fd, self._committed)
                self._pwrite_all(self._last_trailer if self._committed else b"", self._committed)
                os.fsync(self._fd)
            except OSError:
                pass
            del self._pending[n_data:]   # the trailer is not data: the next checkpoint writes these bytes again
            raise
        self._committed += n_data
        self._pending.clear()
        self._last_trailer = trailer

    def _pwrite_all(self, data: bytes | bytearray, offset: int) -> None:
        with memoryview(data) as whole:   # released on return: the buffer can grow again
            done = 0
            while done < len(whole):
                with whole[done:] as rest:
                    done += os.pwrite(self._fd, rest, offset + done)
