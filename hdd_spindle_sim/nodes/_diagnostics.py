"""/diagnostics: each node's health as diagnostic_msgs/DiagnosticArray, once a wall second.

As ``diagnostic_updater`` does it (the ROS diagnostics convention, so rqt_robot_monitor, Foxglove's
diagnostics panels and ``ros2 topic echo /diagnostics`` read it): one DiagnosticStatus per checked
part, named ``<node>: <part>``, ``hardware_id`` ``hdd_spindle_rig``, a level (OK, WARN, ERROR),
a one-line message and the measured values as key/value strings with their units in the keys. The
header is stamped with the node's sim time (the recorder logs it by that stamp).

The checks shared by the consumers (gaps and duplicates of the sample streams, stalls) are here;
each node adds its own (the recorder's free disk, the simulator's pacing lag, the sweep's state).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ._msg import stamp
from ._params import WALL
from ._qos import DIAGNOSTICS

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
HARDWARE_ID = "hdd_spindle_rig"
PERIOD_S = 1.0
STALL_S = 2.0   # wall seconds without a sample block before a consumer reports a stall


@dataclass
class Health:
    """One part's health: level, one-line message, values (key with its unit -> value)."""

    part: str
    level: int = OK
    message: str = "ok"
    values: dict[str, object] = field(default_factory=dict)

    def worse(self, level: int, message: str) -> None:
        """Raise the level to ``level`` (if higher) with ``message``; a second problem is appended."""
        if level > self.level:
            self.level, self.message = level, message
        elif level == self.level and level > OK:
            self.message += f"; {message}"


def _text(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


class Diagnostics:
    """Publish ``checks()`` (a list of :class:`Health`) on /diagnostics every ``PERIOD_S`` wall seconds."""

    def __init__(self, node, checks: Callable[[], list[Health]], sim_time_s: Callable[[], float],
                 period_s: float = PERIOD_S) -> None:
        self._node, self._checks, self._sim_time_s = node, checks, sim_time_s
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
        node.create_timer(period_s, self.publish, clock=WALL)

    def publish(self) -> None:
        name = self._node.get_name()
        status = [DiagnosticStatus(level=h.level, name=f"{name}: {h.part}", message=h.message,
                                   hardware_id=HARDWARE_ID,
                                   values=[KeyValue(key=k, value=_text(v)) for k, v in h.values.items()])
                  for h in self._checks()]
        msg = DiagnosticArray(status=status)
        stamp(msg, self._sim_time_s())
        self._pub.publish(msg)


class StreamWatch:
    """Gaps, duplicates and stalls of the sample streams one consumer receives (wall time of the last block)."""

    def __init__(self) -> None:
        self.t_last_wall: float | None = None

    def block(self) -> None:
        self.t_last_wall = time.monotonic()

    def health(self, part: str, faults: dict[str, int]) -> Health:
        """``faults``: ``{ldv,force}_{n_gaps,n_missing_samples,n_duplicate_blocks,n_blocks}`` counts so far."""
        h = Health(part, values=dict(faults))
        for kind, topic in (("ldv", "/ldv"), ("force", "/hammer/force")):
            gaps, dups = faults.get(f"{kind}_n_gaps", 0), faults.get(f"{kind}_n_duplicate_blocks", 0)
            if gaps:
                h.worse(WARN, f"{topic}: {gaps} gaps ({faults.get(f'{kind}_n_missing_samples', 0)} samples missing)")
            if dups:
                h.worse(WARN, f"{topic}: {dups} duplicate blocks")
        if self.t_last_wall is None:
            h.values["last_block_age_s"] = "none yet"
        else:
            age = time.monotonic() - self.t_last_wall
            h.values["last_block_age_s"] = age
            if age > STALL_S:
                h.worse(WARN, f"stalled: no sample block for {age:.1f} s")
        return h


class PacingWatch:
    """The simulator's pacing: real-time factor, lag behind the wall clock, and what holds it.

    ``lag`` is how far sim time trails the wall clock while the wall clock paces the simulator (a
    machine too slow for real time); a simulator that has not advanced for ``STALL_S`` wall seconds,
    though not waiting for its first command, names the consumer whose acknowledgement it waits for.
    """

    LAG_WARN_S = 0.5

    def __init__(self) -> None:
        self._sample = (time.monotonic(), 0.0)
        self._t_advanced_wall = time.monotonic()
        self._last_sim_s = 0.0

    def health(self, *, sim_time_s: float, wall_paced: bool, wall_origin: float, waiting: bool,
               acks: dict[str, int | None], sample_index: int, block_size: int, status_hold: bool = False) -> Health:
        """``status_hold``: the simulator waits for a /sweep/status (deterministic runs, nodes/simulation.py)."""
        now = time.monotonic()
        t0, sim0 = self._sample
        rtf = (sim_time_s - sim0) / (now - t0) if now > t0 else 0.0
        self._sample = (now, sim_time_s)
        if sim_time_s > self._last_sim_s:
            self._last_sim_s, self._t_advanced_wall = sim_time_s, now
        h = Health("pacing", message="paced by the wall clock" if wall_paced else "paced by its consumers")
        h.values = {"sim_time_s": sim_time_s, "real_time_factor": rtf,
                    "pacing": "waiting for a command" if waiting else ("wall clock" if wall_paced else "consumers")}
        if acks:
            slowest = min(acks, key=lambda t: -1 if acks[t] is None else acks[t])
            h.values["slowest_consumer"] = slowest
            h.values["blocks_ahead_of_slowest"] = (sample_index - (acks[slowest] or 0)) / max(block_size, 1)
        if wall_paced and not waiting:
            lag = (now - wall_origin) - sim_time_s
            h.values["wall_lag_s"] = lag
            if lag > self.LAG_WARN_S:
                h.worse(WARN, f"behind the wall clock by {lag:.2f} s (cannot keep real time)")
        stalled = now - self._t_advanced_wall
        h.values["stalled_s"] = stalled if not waiting else 0.0
        if not waiting and stalled > STALL_S:
            holder = ""
            if status_hold:
                holder = ": waiting for /sweep/status"
            elif acks:
                slowest = h.values["slowest_consumer"]
                holder = f": waiting for {slowest}" + (" (no acknowledgement yet)" if acks[slowest] is None else "")
            h.worse(WARN, f"stalled for {stalled:.1f} s{holder}")
        return h
