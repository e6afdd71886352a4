"""recorder: every topic of the graph -> a rosbag2 MCAP bag (raw CDR bytes).

Raw subscriptions (``raw=True``) with the reliability and durability each topic is offered and keep-all
history (nodes/_qos.recording_qos: nothing is dropped before it is taken); log time = publish time = the
message's header stamp (sim time; /clock: its value), read from the CDR bytes as the few other fields
the recorder needs are (io/cdr_fields.py: no message is decoded); /diagnostics, which
every node stamps with the sim time it last saw, at the newest stamp recorded so far. The bag is
checkpointed every ``flush_interval_s`` (MCAP chunks of ``chunk_size_bytes``, ``compression`` lz4 by
default: about 0.6x zstd's write CPU on the rig's sample blocks for a file 7 % larger, BENCHMARKS.md) and split as rosbag2 splits (``max_bag_size_bytes``, ``max_bag_duration_s``; every file is
listed in the bag's metadata.yaml). SIGINT/SIGTERM: the recorder takes every message still waiting in its
subscriptions, then closes the bag properly before the process exits; the launcher stops it last, once
the publishing nodes have exited, so the bag holds every message they published (their stats files'
``published``). The Rerun .rrd is not laid out here while recording: the recorder is a paced consumer on the
rig's critical path, and laying out the Rerun view per block made it the slowest one (BENCHMARKS.md).
With ``rrd_path`` set, the recorder
starts :mod:`hdd_spindle_sim.rig.rerun_export` on the closed bag when it stops, in a background
process that outlives it (``RRD.tmp``, renamed when complete; an error in ``RRD.error.log``).
/diagnostics: the sample streams' gaps, duplicates and stalls, and the free disk at the bag (an error
below ``min_free_disk_bytes`` or a minute of recording at the current rate, a warning below ten times
that).
"""

from __future__ import annotations

import json
import os
import shutil
import time

# the bag writer imports mcap (with zstandard and lz4) as it opens the bag: here too, so that the node
# starter's one import serves the recorder it forks
import mcap.writer  # noqa: F401
import yaml

from ..analysis.block_counter import BlockCounter
from ..config import config_to_dict
from ..errors import ConfigError, SpindleSimError
from ..io.bag import BagWriter, Compression
from ..io.cdr_fields import header_time_ns, result_step_index, sample_block_fields, sweep_status_state
from ._main import NodeSpec
from ._malloc import fix_mmap_threshold
from ._params import WALL, BusyClock, RigNode, declare, declare_config, declare_stats_file
from ._ack import BlockAcknowledger
from ._backlog import backlog
from ._diagnostics import ERROR, WARN, Diagnostics, Health, StreamWatch
from ._qos import ACK_TOPICS, bag_qos, message_class, recorded_topics, recording_qos


MIN_FREE_DISK_BYTES = 100 << 20   # min_free_disk_bytes' default: below it the disk check is an error
WARN_FREE_FACTOR = 10   # below this many times min_free_disk_bytes free, a warning
MIRROR_PERIOD_S = 0.1   # frf_file: a small JSON rewrite at most this often, not one per /ldv block or step result
ENDING_STATES = ("analyzing", "done", "failed", "canceled")   # /sweep/status at the sweep's end: frf_file at once
DRAIN_LIMIT_S = 5.0     # at the end, the longest the recorder goes on taking what its subscriptions hold
SAMPLE_TOPICS = ("/ldv", "/hammer/force")
COMPRESSIONS = {"zstd": Compression.ZSTD, "lz4": Compression.LZ4, "none": Compression.NONE}
def disk_health(bag: BagWriter, min_free: int, last: tuple[float, int]) -> tuple[Health, tuple[float, int]]:
    """The disk at ``bag``: free bytes, bag size, write rate since ``last`` (monotonic time, size) and the
    recording time left; an error below ``min_free`` or a minute left, a warning below ten times that.
    Returns the health and the new (time, size) sample."""
    disk = Health("disk")
    try:
        free = shutil.disk_usage(bag.path).free
        size = sum(p.stat().st_size for p in bag.files if p.exists())
    except OSError as err:
        disk.worse(ERROR, f"bag path={str(bag.path)!r}: {err.strerror}")
        return disk, last
    now = time.monotonic()
    t0, size0 = last
    rate = (size - size0) / (now - t0) if now > t0 else 0.0
    left_s = free / rate if rate > 0 else float("inf")
    disk.values = {"free_disk_bytes": free, "bag_bytes": size, "bag_files": len(bag.files),
                   "write_rate_bytes_per_s": rate, "recording_left_s": left_s}
    if free < min_free or left_s < 60.0:
        disk.worse(ERROR, f"{free / 1e6:.0f} MB free at the bag ({left_s:.0f} s of recording left)")
    elif free < WARN_FREE_FACTOR * min_free or left_s < 600.0:
        disk.worse(WARN, f"{free / 1e6:.0f} MB free at the bag ({left_s:.0f} s of recording left)")
    else:
        disk.message = f"{free / 1e9:.1f} GB free at the bag"
    return disk, (now, size)


class FrfFile:
    """``frf_file``: the step indices whose result (``result_step_indices``: the /frf, or in a runout sweep the
    /runout, listed once per step whatever the number of sensors) and whose /frf/modes
    (``modes_step_indices``) are in the bag, and ``ldv_end_s``, the sim time up to which /ldv is in the bag
    (the launcher stops the recorder only once both are there). Written whole, then renamed."""

    def __init__(self, path: str, logger) -> None:
        self.path, self._logger = path, logger
        self.steps: dict[str, list[int]] = {}
        self.ldv_end_s = 0.0
        self._written_end_s, self._t_written, self._steps_due = 0.0, 0.0, False
        self.prompt = False   # the sweep is at its end (ENDING_STATES): every change written at once

    def note_status(self, state: str) -> None:
        """A /sweep/status of ``state`` was recorded: in one of :data:`ENDING_STATES` the launcher waits on
        this file to stop the run, so from then on each change is written at once (few come: the sweep
        answers no state then), not within ``MIRROR_PERIOD_S``; a running state ends that."""
        self.prompt = state in ENDING_STATES
        if self.prompt:
            self.write_if_behind()

    def note_frf(self, topic: str, step_index: int) -> None:
        """Add a recorded /frf, /runout or /frf/modes; written at most every ``MIRROR_PERIOD_S`` (the
        recorder's timer writes what is still due, :meth:`write_if_behind`: the launcher polls the file
        as often), not twice per step."""
        steps = self.steps.setdefault("modes" if topic == "/frf/modes" else "result", [])
        if int(step_index) not in steps:
            steps.append(int(step_index))
            self._steps_due = True
        if self.prompt or time.monotonic() - self._t_written >= MIRROR_PERIOD_S:
            self.write()

    def note_ldv_end(self, end_s: float) -> None:
        """/ldv is recorded up to sim time ``end_s``; written at most every ``MIRROR_PERIOD_S``. Counted
        from the first block, not only once a step has an /frf: a sweep whose only step result comes
        after its last /ldv block (a one-step runout sweep: /runout follows the record) would otherwise
        list ``ldv_end_s`` 0 and hold the launcher for the whole wait of ``wait_for_recorded_frf``."""
        self.ldv_end_s = max(self.ldv_end_s, end_s)
        due = self.prompt and self.ldv_end_s > self._written_end_s
        if due or time.monotonic() - self._t_written >= MIRROR_PERIOD_S:
            self.write()

    def write_if_behind(self) -> None:
        """Write the file if a step or ``ldv_end_s`` has moved since it was last written."""
        if self._steps_due or self.ldv_end_s > self._written_end_s:
            self.write()

    def write(self) -> None:
        """Write the file (an error is logged: the bag goes on)."""
        tmp = f"{self.path}.tmp"
        self._written_end_s, self._t_written, self._steps_due = self.ldv_end_s, time.monotonic(), False
        try:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(json.dumps({"result_step_indices": self.steps.get("result", []),
                                    "modes_step_indices": self.steps.get("modes", []),
                                    "ldv_end_s": self.ldv_end_s}))
            os.replace(tmp, self.path)
        except OSError as err:
            self._logger.error(f"frf_file={self.path!r}: cannot write: {err.strerror}")


class RecorderNode(RigNode):
    def __init__(self) -> None:
        super().__init__("recorder")
        self.config = declare_config(self)
        bag_path = declare(self, "bag_path", "", "rosbag2 directory to write", read_only=True)
        self.flush_interval_s = declare(self, "flush_interval_s", 1.0, "bag checkpoint interval [s]",
                                        low=0.0, high=60.0, read_only=True)
        self.chunk_size_bytes = declare(self, "chunk_size_bytes", 1 << 20, "MCAP chunk size [bytes] (a chunk "
                                        "is also closed at each checkpoint)", low=4096, high=1 << 30, read_only=True)
        compression = declare(self, "compression", "lz4", "MCAP chunk compression: zstd, lz4 or none",
                              read_only=True)
        max_size = declare(self, "max_bag_size_bytes", 0, "start a new bag file once the current one has "
                           "this size (rosbag2 --max-bag-size; 0 = no split)", low=0, high=1 << 62, read_only=True)
        max_duration = declare(self, "max_bag_duration_s", 0.0, "start a new bag file for a message more than "
                               "this past the current file's first one (sim time; rosbag2 --max-bag-duration; "
                               "0 = no split)", low=0.0, high=1e9, read_only=True)
        self.min_free = declare(self, "min_free_disk_bytes", MIN_FREE_DISK_BYTES, "free disk at the bag below which "
                                "/diagnostics reports an error (a warning below 10 times that)", low=0, high=1 << 62,
                                read_only=True)
        self.stats_file = declare_stats_file(self)
        self.frf_file = declare(self, "frf_file", "", "JSON file listing the step_index of every /frf and "
                                "/frf/modes written to the bag (for a launcher without ROS; '' = none)",
                                read_only=True)
        self.rrd_path = declare(self, "rrd_path", "", "Rerun .rrd built from the bag when the recorder stops, "
                                "in a background process ('' = none)", read_only=True)
        if self.rrd_path and not self.rrd_path.endswith(".rrd"):
            raise ConfigError(f"rrd_path={self.rrd_path!r}: must end in .rrd (or be '' for none)")
        self.frf = FrfFile(self.frf_file, self.get_logger()) if self.frf_file else None
        if self.frf is not None:   # ldv_end_s advances with every block: mirrored at most every MIRROR_PERIOD_S
            self.create_timer(MIRROR_PERIOD_S, self.frf.write_if_behind, clock=WALL)
        if not bag_path:
            raise ConfigError("bag_path='': must name the bag directory to write")
        if compression not in COMPRESSIONS:
            raise ConfigError(f"compression={compression!r}: must be one of {', '.join(COMPRESSIONS)}")
        cfg = self.config
        self.bag = BagWriter(bag_path, overwrite=True, flush_interval_s=self.flush_interval_s,
                             chunk_size=self.chunk_size_bytes, compression=COMPRESSIONS[compression],
                             max_bag_size_bytes=max_size, max_bag_duration_s=max_duration, custom_data={
            "config_name": cfg.name, "seed": cfg.seed, "config_text": yaml.safe_dump(config_to_dict(cfg))})
        self.busy = BusyClock()
        topics = recorded_topics(cfg)
        self.types = {topic: message_class(type_name) for topic, (type_name, _) in topics.items()}
        self.subs = {}
        self.bag.add_topics([(topic, type_name, bag_qos(qos)) for topic, (type_name, qos) in topics.items()])
        for topic, (type_name, qos) in topics.items():
            self.subs[topic] = self.create_subscription(self.types[topic], topic,
                                                        lambda raw, t=topic: self.on_topic(t, raw),
                                                        recording_qos(qos), raw=True)
        block = cfg.vibrometer.block_size
        self.acks = BlockAcknowledger(self, ACK_TOPICS["recorder"], self.subs["/ldv"], block_size=block,
                                      streams=SAMPLE_TOPICS)
        self.create_timer(max(self.flush_interval_s, 0.05), self.flush, clock=WALL)
        self.checks = {topic: BlockCounter() for topic in SAMPLE_TOPICS}
        self.closed = False
        self.watch, self.t_last_ns, self._disk_sample = StreamWatch(), 0, (time.monotonic(), 0)
        self.diagnostics = Diagnostics(self, self.health, lambda: self.t_last_ns / 1e9)

    def health(self) -> list[Health]:
        """/diagnostics: the streams as recorded, and the disk the bag is written to."""
        disk, self._disk_sample = disk_health(self.bag, self.min_free, self._disk_sample)
        return [self.watch.health("streams", self.stream_stats()["stream_faults"]), disk]

    def flush(self) -> None:
        with self.busy("recording"):
            self.bag.flush()

    def on_topic(self, topic: str, raw: bytes) -> None:
        """A message of ``topic`` and those queued behind it (nodes/_backlog.py): topics stay in step in
        the bag's file order."""
        self.on_raw(topic, raw)
        for more in backlog(self.subs[topic]):
            self.on_raw(topic, more)

    def on_raw(self, topic: str, raw: bytes) -> None:
        t_ns = header_time_ns(raw)
        self.t_last_ns = max(self.t_last_ns, t_ns)
        if topic == "/diagnostics":   # several nodes stamp it, each with its own latest sim time
            t_ns = self.t_last_ns     # logged at the newest sim time seen: log times stay in order
        with self.busy("recording"):
            self.bag.write(topic, raw, log_time_ns=t_ns)
        if topic == "/spindle/state" and not self.closed:
            self.acks.joined(round(t_ns * self.config.vibrometer.sample_rate_hz / 1e9))
        # the few fields needed, read from the bytes (io/cdr_fields.py): no message decoded
        if topic in ("/frf", "/frf/modes", "/runout") and self.frf is not None:
            self.frf.note_frf(topic, result_step_index(raw))
        if topic == "/sweep/status" and self.frf is not None:
            self.frf.note_status(sweep_status_state(raw))
        if topic in SAMPLE_TOPICS:
            first, rate_hz, n = sample_block_fields(raw)
            if not self.closed:   # no acknowledgements while closing (rclpy may be shut down)
                self.acks.consumed(topic, first + n)
            if topic == "/ldv" and self.frf is not None:
                self.frf.note_ldv_end((first + n) / rate_hz)
            self.watch.block()
            self.count_block(topic, first, n)

    def count_block(self, topic: str, first: int, n: int) -> None:
        """Count the block with the analyzer's counter (reordering tolerated); log each duplicate and gap."""
        c = self.checks[topic]
        n_gaps = c.n_gaps
        if c.add(first, n) is None:
            fault = "duplicate"
        else:
            c.ready()
            while c.overfull:
                c.close_gap()
                c.ready()
            fault = "gap" if c.n_gaps > n_gaps else ""
        if fault:
            self.get_logger().warning(f"{topic}: {fault} at first_sample_index={first} ({c.n_gaps} gaps, "
                                      f"{c.n_missing_samples} samples missing, {c.n_duplicate_blocks} duplicates "
                                      f"so far)")

    def stream_stats(self) -> dict:
        """``stream_faults``: gaps/duplicates per sample topic (``ldv_n_gaps``, ``force_n_duplicate_blocks`` ...)."""
        out = {}
        for topic, prefix in (("/ldv", "ldv"), ("/hammer/force", "force")):
            self.checks[topic].close_gaps()   # the end of the stream: a hole still open is a gap
            out.update({f"{prefix}_{k}": v for k, v in self.checks[topic].counts().items()})
        return {"stream_faults": out}

    def close(self) -> None:
        """Record what is still waiting in the subscriptions, then finish the bag (idempotent): its summary
        and metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        try:
            self.drain()
            self.bag.close()
        except SpindleSimError as err:   # e.g. a full disk: the bag stays valid up to its last checkpoint
            self.get_logger().error(f"bag: {err}")
        if self.frf is not None:   # what the drain recorded
            self.frf.write_if_behind()

    def drain(self) -> None:
        """Record every message waiting in the subscriptions, until a pass over them finds none or
        ``DRAIN_LIMIT_S`` have passed (a publisher still running); rclpy's take works after a signal shut it down."""
        more, deadline = True, time.monotonic() + DRAIN_LIMIT_S
        while more and time.monotonic() < deadline:
            more = False
            for topic, sub in self.subs.items():
                for raw in backlog(sub):
                    more = True
                    self.on_raw(topic, raw)


def _finish(node: RecorderNode) -> None:
    node.close()
    try:
        node.busy.write(node.stats_file, **node.stream_stats(), published=node.published_counts)
    except OSError:
        pass
    if node.rrd_path and node.bag.files:
        from ..rig.rerun_export import start_export

        try:
            proc = start_export(node.bag.path, node.rrd_path, error_log=f"{node.rrd_path}.error.log", detach=True)
        except OSError as err:
            node.get_logger().error(f"rrd_path={node.rrd_path!r}: cannot start the Rerun export: {err.strerror}")
        else:
            node.get_logger().info(f"building the Rerun view of {node.bag.path} in {node.rrd_path} (background "
                                   f"process {proc.pid}; an error goes to {node.rrd_path}.error.log)")


# bad parameter, unwritable bag path, full disk: one line, exit 2 (the bag closed first)
SPEC = NodeSpec("recorder", RecorderNode, errors=(SpindleSimError,), on_error=RecorderNode.close, finish=_finish)


def main(args=None) -> None:
    fix_mmap_threshold()   # the recorder's own process only (a composed process is not its alone)
    SPEC.run(args)


if __name__ == "__main__":
    main()
