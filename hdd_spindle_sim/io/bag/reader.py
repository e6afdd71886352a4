"""Reading a bag's messages without ROS: decoded (:func:`read_bag`) or as recorded (:func:`read_bag_raw`).

Both read the files linearly, in the order metadata.yaml lists them, salvaging a damaged file up to
its first unreadable record (:mod:`.records`); of a bag its writer closed (``closed=True``), only the
wanted messages, through the files' indexes (:mod:`.indexed`), in the same order.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdd_spindle_sim.errors import BagError

from .qos import Qos, offered_qos
from .indexed import indexed_records
from .records import bag_records


def _records(path: str | os.PathLike[str], topics: Iterable[str] | None, *, missing_ok: bool = False,
             closed: bool = False) -> Iterator[tuple[Path, Any, Any, Any]]:
    """The wanted records: through the indexes of a ``closed`` bag where its files have them, else linearly."""
    topics = None if topics is None else list(topics)
    fast = indexed_records(path, topics, missing_ok=missing_ok) if closed else None
    return fast if fast is not None else bag_records(path, topics, missing_ok=missing_ok)


def read_bag(
    path: str | os.PathLike[str], topics: Iterable[str] | None = None, *, missing_ok: bool = False,
    closed: bool = False,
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
    closed : bool
        The bag's writer closed it: read only the wanted messages, through the files' chunk and
        message indexes (:mod:`.indexed`; the same messages in the same order). A file without them
        is read linearly. Not for a bag cut short: it may end in an older checkpoint's summary.

    Notes
    -----
    The file is read linearly (no index needed), so a bag whose writer was killed, or a file cut
    at any byte, yields every message up to the first unreadable record; then a
    :class:`~.layout.BagWarning` tells how many messages were read. Messages are decoded by
    mcap_ros2's dynamic CDR decoder from the schema stored in the file.
    """
    from hdd_spindle_sim.io._mcap_ros2_private import decoder_factory  # lazy: optional dependency

    factory = decoder_factory()
    decoders: dict[tuple[Path, int], Any] = {}   # channel ids are per file (a split bag registers them anew)
    for mcap_path, schema, channel, message in _records(path, topics, missing_ok=missing_ok, closed=closed):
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



def read_bag_raw(path: str | os.PathLike[str], topics: Iterable[str] | None = None, *,
                 closed: bool = False) -> Iterator[RawMessage]:
    """Iterate over the bag's messages undecoded (:class:`RawMessage`), in file order, as
    :func:`read_bag` reads them (salvaging, split bags, ``closed``): what a player republishes."""
    qos: dict[tuple[Path, int], Qos | None] = {}
    for mcap_path, schema, channel, message in _records(path, topics, closed=closed):
        key = (mcap_path, channel.id)
        if key not in qos:
            if schema is None or channel.message_encoding != "cdr":
                raise BagError(f"topic={channel.topic!r}: no ros2msg schema / not cdr, cannot play")
            qos[key] = offered_qos(channel.metadata)
        yield RawMessage(channel.topic, schema.name, message.log_time, message.data, qos[key])


