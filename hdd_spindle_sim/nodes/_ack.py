"""Acknowledgements of consumed sample blocks: the simulator's pacing (see nodes/simulation.py).

A consumer reports the first LDV sample index it has not yet consumed (the minimum over the LDV and
force streams). It sends at most one acknowledgement per two blocks of progress, plus one from a
timer (``period_s``) when there is something the simulator has not heard: progress of less than two
blocks, a simulator (a publisher of the sample topic) matched since the last acknowledgement, or a
reader of the acknowledgement topic matched since, and in any case every ``RESEND_S``, so that a
simulator restarted between two looks at the publisher count still hears where this consumer
stands. So pacing costs one small message per few blocks instead of two per block, and an idle
consumer does not wake the simulator ten times a second with what it already knows. Until its first
acknowledgement has gone out to a reader the timer looks every ``FIRST_PERIOD_S``: the simulator
computes nothing before every consumer has acknowledged once, so the first one is on the rig's
start-up path.

Discovery is not symmetric: this consumer's subscription can match the simulator's sample writer
before the simulator's acknowledgement reader matches this consumer's acknowledgement writer. The
topic is volatile, so an acknowledgement published in between reaches nobody; without the reader
count it was repeated only by the ``RESEND_S`` keep-alive, and the simulator waited for it (about
1 s at the start of about half of the Example 2 runs).

A consumer that starts (or restarts) in the middle of a run has consumed nothing, and an
acknowledgement of 0 would hold the simulator forever: it would wait for a consumer that gets no
blocks because the simulator waits. The simulator is never more than ``PACING_WINDOW_BLOCKS``
blocks past the last acknowledgement of a consumer it waits for, so a spindle state further than
that (plus one block in flight) past what this consumer has acknowledged means the simulator runs
on somebody else's acknowledgements: this consumer joined a run in progress (a restarted
analyzer; its predecessor's acknowledgements stand). Until its first block it then acknowledges
the sample that state stands at (:meth:`BlockAcknowledger.joined`): "I am with you from here". A
consumer present from the start never sees such a state, and the simulator waits for it as usual.
The first state heard cannot decide it: a late joiner's transient-local history starts with the
run's first state while the run is younger than that history's depth.

Following the states lets the simulator run on while the joiner has no block yet; its reader may be
matched by the simulator's writer a little later than it matched the writer, and blocks published
in between are not delivered live. So the joining acknowledgement goes at most ``SAMPLE_DEPTH``
blocks past the first state heard, and the sample topics are transient_local with that depth: when
the writer matches, the joiner gets the newest ``SAMPLE_DEPTH`` blocks, which reach past its
acknowledgement, and pacing resumes from them. (The states' own history is deeper,
``STATE_DEPTH``, so that the analysis can tag the oldest of those blocks; the first state heard is
then older and the joining acknowledgement more cautious: the simulator may wait for the first
block, never run past what the sample history holds.)
"""

from __future__ import annotations

import time

from std_msgs.msg import UInt64

from ..rig.pacing import PACING_WINDOW_BLOCKS
from ._params import WALL
from ._qos import ACKS, SAMPLE_DEPTH


RESEND_S = 1.0          # the timer repeats an unchanged acknowledgement at least this often
FIRST_PERIOD_S = 0.01   # the timer's period until the first acknowledgement has gone out


class BlockAcknowledger:
    """Publish ``UInt64(min consumed end)`` on ``topic`` when it has advanced by two blocks (module docstring)."""

    def __init__(self, node, topic: str, source_subscription, *, block_size: int, streams=("ldv", "force"),
                 period_s: float = 0.1) -> None:
        self._pub = node.create_publisher(UInt64, topic, ACKS)
        self._source = source_subscription
        self._every = 2 * int(block_size)   # one acknowledgement per two blocks
        self._window = (PACING_WINDOW_BLOCKS + 1) * int(block_size)
        self.ends = {name: 0 for name in streams}
        self._sent = -1
        self._got_block = False
        self._history = SAMPLE_DEPTH * int(block_size)
        self._join_start: int | None = None
        self._period_ns = int(period_s * 1e9)
        self._publishers_at_send, self._readers_at_send, self._t_sent = 0, 0, -RESEND_S
        self._timer = node.create_timer(min(period_s, FIRST_PERIOD_S), self.on_timer, clock=WALL)

    def joined(self, sample_index: int) -> None:
        """A spindle state says the run is at ``sample_index``; acted on only by a consumer that joined late."""
        sample_index = int(sample_index)
        if self._got_block:
            return
        if self._join_start is None and sample_index > max(self._sent, 0) + self._window:
            self._join_start = sample_index   # once: later states are measured against the join, not blocks
        if self._join_start is not None:
            target = min(sample_index, self._join_start + self._history)
            if target > min(self.ends.values()):
                self.ends = {name: target for name in self.ends}
                self.send()

    def consumed(self, stream: str, end: int) -> None:
        """Record that ``stream`` has been consumed up to sample ``end`` (exclusive)."""
        self._got_block = True
        self.ends[stream] = max(self.ends[stream], int(end))
        if min(self.ends.values()) - self._sent >= self._every:
            self.send()

    def on_timer(self) -> None:
        """Send what the simulator has not heard (module docstring): progress since the last
        acknowledgement, a publisher or an acknowledgement reader matched since, or ``RESEND_S`` passed."""
        publishers = self._source.get_publisher_count()
        if publishers and (min(self.ends.values()) != self._sent or publishers != self._publishers_at_send
                           or self._pub.get_subscription_count() != self._readers_at_send
                           or time.monotonic() - self._t_sent >= RESEND_S):
            self.send(publishers)

    def send(self, publishers: int | None = None) -> None:
        publishers = self._source.get_publisher_count() if publishers is None else publishers
        if publishers > 0:
            readers = self._pub.get_subscription_count()
            first = self._readers_at_send == 0 and readers > 0
            self._sent, self._publishers_at_send, self._t_sent = min(self.ends.values()), publishers, time.monotonic()
            self._readers_at_send = readers
            self._pub.publish(UInt64(data=self._sent))
            if first:   # the start-up's acknowledgement is out to a reader: from now on the timer's own period
                self._timer.timer_period_ns = self._period_ns
