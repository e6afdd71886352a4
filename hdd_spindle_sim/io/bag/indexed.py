"""The records of a closed bag's wanted topics, read through its MCAP summary's indexes.

:func:`indexed_records` yields what :func:`~.records.bag_records` yields, in the same (file) order,
but reads only the chunks that hold a wanted channel (the summary's chunk indexes) and, in each, only
the wanted messages (the chunk's message indexes, the offsets of each channel's messages in the
decompressed chunk), with no parse of the other records. A main-job bag holds /ldv and /frf in every
chunk, so the chunks are still all decompressed; what is saved is the record-by-record parse of the
samples (the launcher's read of the 94 FRFs and modal fits: about 1.2 s -> 0.25 s on Example 2).

Only for a bag its writer closed: a file cut short after a checkpoint may still end in an older,
complete-looking summary that indexes only the data before it (only the linear read sees the rest).
None when a file has no summary with chunk and message indexes: then read it linearly.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from hdd_spindle_sim.errors import BagError

from .metadata import mcap_files

_RECORD = struct.Struct("<BQ")                      # opcode, length
_CHUNK = struct.Struct("<QQQII")                    # start, end, uncompressed size, crc, compression length
_MESSAGE = struct.Struct("<BQHIQQ")                 # opcode, length, channel id, sequence, log, publish time
_INDEX = struct.Struct("<BQHI")                     # opcode, length, channel id, records length
OP_CHUNK, OP_MESSAGE, OP_MESSAGE_INDEX = 0x06, 0x05, 0x07


def _summaries(files: list[Path]) -> list[Any] | None:
    """Each file's summary, or None if one has none, or a chunk without message indexes."""
    from mcap.reader import make_reader

    out = []
    for mcap_path in files:
        try:
            with open(mcap_path, "rb") as f:
                summary = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - mcap raises several kinds on a damaged summary
            return None
        if summary is None or summary.statistics is None:
            return None
        stats = summary.statistics
        if any(not ci.message_index_offsets for ci in summary.chunk_indexes) or \
                (stats.message_count and not summary.chunk_indexes) or stats.chunk_count != len(summary.chunk_indexes):
            return None   # a chunk without message indexes or without a chunk index, or messages outside chunks
        out.append(summary)
    return out


def _chunk_data(f: Any, ci: Any, mcap_path: Path) -> bytes:
    """The decompressed records of the chunk of chunk index ``ci``, its CRC checked."""
    f.seek(ci.chunk_start_offset)
    raw = f.read(ci.chunk_length)
    opcode, _ = _RECORD.unpack_from(raw, 0)
    _, _, size, crc, n_comp = _CHUNK.unpack_from(raw, _RECORD.size)
    p = _RECORD.size + _CHUNK.size
    compression = raw[p:p + n_comp].decode()
    (n_records,) = struct.unpack_from("<Q", raw, p + n_comp)
    data = raw[p + n_comp + 8:p + n_comp + 8 + n_records]
    if opcode != OP_CHUNK or len(data) != n_records:
        raise BagError(f"bag file={str(mcap_path)!r}: no chunk at offset {ci.chunk_start_offset} (bad chunk index)")
    if compression == "zstd":
        import zstandard

        data = zstandard.decompress(data, size)
    elif compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(data)
    elif compression:
        raise BagError(f"bag file={str(mcap_path)!r}: chunk compression {compression!r} unknown")
    if len(data) != size or (crc and zlib.crc32(data) != crc):
        raise BagError(f"bag file={str(mcap_path)!r}: chunk at offset {ci.chunk_start_offset} fails its CRC")
    return data


def _message_offsets(f: Any, ci: Any, channel_ids: Iterable[int]) -> list[int]:
    """The offsets (in the decompressed chunk) of the messages of ``channel_ids`` in chunk ``ci``."""
    offsets: list[int] = []
    for cid in channel_ids:
        f.seek(ci.message_index_offsets[cid])
        opcode, _, _, n_bytes = _INDEX.unpack(f.read(_INDEX.size))
        if opcode != OP_MESSAGE_INDEX:
            raise BagError(f"bag chunk at offset {ci.chunk_start_offset}: no message index of channel {cid}")
        body = f.read(n_bytes)
        offsets += struct.unpack_from(f"<{n_bytes // 8}Q", body)[1::2]   # (log time, offset) pairs
    return sorted(offsets)


def _file_records(mcap_path: Path, summary: Any, wanted: set[str] | None) -> Iterator[tuple[Path, Any, Any, Any]]:
    from mcap.records import Message

    ids = {cid for cid, ch in summary.channels.items() if wanted is None or ch.topic in wanted}
    with open(mcap_path, "rb") as f:
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            mine = [cid for cid in ci.message_index_offsets if cid in ids]
            if not mine:
                continue
            data = _chunk_data(f, ci, mcap_path)
            for offset in _message_offsets(f, ci, mine):
                opcode, length, cid, sequence, log_time, publish_time = _MESSAGE.unpack_from(data, offset)
                if opcode != OP_MESSAGE:
                    raise BagError(f"bag file={str(mcap_path)!r}: no message at chunk offset {offset}")
                start = offset + _RECORD.size + 22
                channel = summary.channels[cid]
                yield (mcap_path, summary.schemas.get(channel.schema_id), channel,
                       Message(channel_id=cid, sequence=sequence, log_time=log_time, publish_time=publish_time,
                               data=data[start:offset + _RECORD.size + length]))


def indexed_records(path: str | os.PathLike[str], topics: Iterable[str] | None, *,
                    missing_ok: bool = False) -> Iterator[tuple[Path, Any, Any, Any]] | None:
    """``(mcap_path, schema, channel, message_record)`` of the wanted topics of a closed bag, file
    after file, in file order, as :func:`~.records.bag_records` gives them (module docstring); None
    when a file has no usable summary. BagError (before any record) if none of ``topics`` has a
    channel, unless ``missing_ok``."""
    root = Path(path)
    files = mcap_files(root)
    summaries = _summaries(files)
    if summaries is None:
        return None
    wanted = None if topics is None else set(topics)
    if wanted and not missing_ok:
        present = {ch.topic for s in summaries for ch in s.channels.values()}
        if not wanted & present:
            raise BagError(f"bag path={str(root)!r}: none of topics={sorted(wanted)} present (has {sorted(present)})")

    def records() -> Iterator[tuple[Path, Any, Any, Any]]:
        for mcap_path, summary in zip(files, summaries):
            yield from _file_records(mcap_path, summary, wanted)

    return records()
