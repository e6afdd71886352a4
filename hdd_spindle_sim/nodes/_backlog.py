"""A subscription's backlog, taken in one callback.

rclpy's executors take one message per ready subscription per wait. A topic that gets more messages
than the others falls behind them whenever its node is busy: /sweep/status carries a status per spindle
state plus one per phase change (1.5 per block on Example 2), so a busy analyzer took half a status
per block less than it got. Measured on the main job: the analyzer's /sweep/status up to 9.5 s of sim
time behind its /ldv, and the analysis, which tags a record only once the status covers it, held 24 s
of samples (joining every new block onto them). The recorder wrote such topics out of time order. A
callback that takes the backlog of its own subscription keeps every topic in step.
"""

from __future__ import annotations

from typing import Any, Iterator

from rclpy.exceptions import InvalidHandle


def backlog(subscription: Any) -> Iterator[Any]:
    """The messages waiting in ``subscription`` now, oldest first, taken as rclpy's executor takes
    them (raw bytes for a raw subscription)."""
    while True:
        try:
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        except InvalidHandle:   # destroyed meanwhile (shutdown)
            return
        if taken is None:
            return
        yield taken[0]
