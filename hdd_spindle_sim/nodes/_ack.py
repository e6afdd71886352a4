"""Acknowledgements of consumed sample blocks: the simulator's pacing (see nodes/simulation.py).

A consumer reports the first LDV sample index it has not yet consumed (the minimum over the LDV and
force streams). It sends at most one acknowledgement per ``every_samples`` of progress, plus a
periodic one from a timer, so that pacing costs one small message per few blocks instead of two
per block.

A consumer that starts (or restarts) in the middle of a run has consumed nothing, and an
acknowledgement of 0 would hold the simulator forever: it would wait for a consumer that gets no
blocks because the simulator waits. If the first spindle state it hears is already past sample 0
(it joined a run in progress), it therefore acknowledges, until its first block, the sample the
latest spindle state stands at (:meth:`BlockAcknowledger.joined`): "I am with you from here". A
consumer present from the start hears the state of sample 0 first and acknowledges as usual, so
the simulator waits for its sample subscriptions to match.
"""

from __future__ import annotations

from std_msgs.msg import UInt64

from ._params import WALL
from ._qos import ACKS


class BlockAcknowledger:
    """Publish ``UInt64(min consumed end)`` on ``topic`` when it has advanced by ``every_samples``."""

    def __init__(self, node, topic: str, source_subscription, *, every_samples: int, streams=("ldv", "force"),
                 period_s: float = 0.1) -> None:
        self._pub = node.create_publisher(UInt64, topic, ACKS)
        self._source = source_subscription
        self._every = max(1, int(every_samples))
        self.ends = {name: 0 for name in streams}
        self._sent = -1
        self._got_block = False
        self._first_state: int | None = None
        node.create_timer(period_s, self.send, clock=WALL)

    def joined(self, sample_index: int) -> None:
        """A spindle state says the run is at ``sample_index``; used only by a consumer that joined late."""
        if self._first_state is None:
            self._first_state = int(sample_index)
        if self._first_state > 0 and not self._got_block and sample_index > min(self.ends.values()):
            self.ends = {name: int(sample_index) for name in self.ends}
            self.send()

    def consumed(self, stream: str, end: int) -> None:
        """Record that ``stream`` has been consumed up to sample ``end`` (exclusive)."""
        self._got_block = True
        self.ends[stream] = max(self.ends[stream], int(end))
        if min(self.ends.values()) - self._sent >= self._every:
            self.send()

    def send(self) -> None:
        if self._source.get_publisher_count() > 0:
            self._sent = min(self.ends.values())
            self._pub.publish(UInt64(data=self._sent))
