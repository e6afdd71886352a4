"""The recorder's chunk compression side by side: lz4, zstd and none on the messages of a run's bag.

Run: ``python bench/bench_bag_compression.py BAG [--repeat 3]`` (BAG: a rig run's ``bag/`` directory,
e.g. the main job's ``rig_example2/bag``).

Every message of BAG is written again, CDR bytes untouched, through the recorder's
:class:`~hdd_spindle_sim.io.bag.BagWriter` (1 MiB chunks, as the recorder's ``chunk_size_bytes``
default; no checkpoint in between, so that the fsyncs of the file system do not enter) once per
compression, and then read back whole with mcap's reader (what the post-run's Rerun export and
Foxglove do with it). Printed per compression: the CPU of the writes (best of ``--repeat``), the file
size, the CPU of the read-back, and the ratios to zstd (the recorder's default before lz4). The
messages are held in memory first: only the writer's work is timed, as in the recorder, whose
subscriptions hand it the bytes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hdd_spindle_sim.io.bag import QOS_DEFAULT, BagWriter, Compression  # noqa: E402
from hdd_spindle_sim.io.bag.metadata import mcap_files  # noqa: E402


def read_messages(bag: Path) -> tuple[list[tuple[str, str]], list[tuple[str, bytes, int, int]]]:
    """The topics (name, type) and the messages (topic, CDR bytes, log time, publish time) of ``bag``."""
    from mcap.reader import make_reader

    topics, messages = {}, []
    for path in mcap_files(bag):
        with open(path, "rb") as f:
            for schema, channel, msg in make_reader(f).iter_messages(log_time_order=False):
                topics.setdefault(channel.topic, schema.name)
                messages.append((channel.topic, bytes(msg.data), msg.log_time, msg.publish_time))
    return list(topics.items()), messages


def write_cpu_s(out: Path, compression: Compression, topics, messages) -> float:
    """CPU [s] of writing ``messages`` to a new bag at ``out`` with ``compression`` (and closing it)."""
    t = time.process_time()
    with BagWriter(out, compression=compression, flush_interval_s=3600.0, overwrite=True) as bag:
        bag.add_topics([(name, type_name, QOS_DEFAULT) for name, type_name in topics])
        for topic, data, log_time, publish_time in messages:
            bag.write(topic, data, log_time_ns=log_time, publish_time_ns=publish_time)
    return time.process_time() - t


def read_cpu_s(out: Path) -> tuple[float, int]:
    """CPU [s] of reading every message of the bag at ``out`` back with mcap's reader, and how many."""
    from mcap.reader import make_reader

    t, n = time.process_time(), 0
    for path in mcap_files(out):
        with open(path, "rb") as f:
            n += sum(1 for _ in make_reader(f).iter_messages(log_time_order=False))
    return time.process_time() - t, n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="a rig run's bag directory")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    topics, messages = read_messages(args.bag)
    raw = sum(len(m[1]) for m in messages)
    print(f"{args.bag}: {len(messages)} messages, {raw / 1e6:.1f} MB of CDR; load {open('/proc/loadavg').read().split()[0]}")
    rows = {}
    with tempfile.TemporaryDirectory(prefix="bench_bag_compression_") as tmp:
        for compression in (Compression.ZSTD, Compression.LZ4, Compression.NONE):
            out = Path(tmp) / compression.name.lower()
            write = min(write_cpu_s(out, compression, topics, messages) for _ in range(args.repeat))
            size = sum(p.stat().st_size for p in mcap_files(out))
            read, n = read_cpu_s(out)
            assert n == len(messages), (compression, n)
            rows[compression] = (write, size, read)
            print(f"{compression.name.lower():5s} write {write:6.3f} s CPU  file {size / 1e6:6.1f} MB  read back {read:6.3f} s CPU")
    zw, zs, zr = rows[Compression.ZSTD]
    for compression in (Compression.LZ4, Compression.NONE):
        w, s, r = rows[compression]
        print(f"{compression.name.lower()} / zstd: write CPU x{w / zw:.2f}, file x{s / zs:.2f}, read-back CPU x{r / zr:.2f}")


if __name__ == "__main__":
    main()
