"""Gaps and duplicates of a block stream, counted by ``first_sample_index`` alone (no samples kept).

A stream of sample blocks (``LdvBlock``, ``ForceBlock``) numbers each block by the index of its first
sample. Blocks may arrive a little out of order (different DDS writers, a restarted publisher), so a
block past a hole waits: the hole is declared a gap only when more than ``max_pending`` later
blocks wait behind it, or at :meth:`BlockCounter.close_gaps` (end of stream). A block whose samples
are all there already is a duplicate; one that overlaps the end keeps only its new samples (and
counts as a duplicate).

The analyzer's sample stream (:class:`~hdd_spindle_sim.analysis.spinup.SpinupAnalyzer`) and the
recorder count with this one class, so both report the same numbers for the same stream.
"""

from __future__ import annotations

MAX_PENDING_BLOCKS = 4   # blocks waiting behind a hole before it is declared a gap


class BlockCounter:
    """Count blocks, duplicate blocks, gaps and missing samples of one stream.

    :meth:`add` returns where the block's new samples start (``None``: a duplicate, nothing new);
    :meth:`ready` then yields, in stream order, the blocks that continue the contiguous part, and
    :meth:`close_gaps` the gaps it declares, so a caller that keeps the samples joins them in step
    with the counts.
    """

    def __init__(self, max_pending: int = MAX_PENDING_BLOCKS) -> None:
        self.max_pending = max_pending
        self.end: int | None = None          # index after the contiguous part
        self.pending: dict[int, int] = {}    # first index -> number of new samples, waiting behind a hole
        self.n_blocks = self.n_duplicate_blocks = self.n_gaps = self.n_missing_samples = 0

    def add(self, first: int, n: int) -> int | None:
        """Count one block of ``n`` samples from ``first``; return the index its new samples start at
        (``first``, or the current end for an overlapping block), or None for a duplicate."""
        self.n_blocks += 1
        if self.end is None:
            self.end = first + n
            return first
        if first + n <= self.end or first in self.pending:
            self.n_duplicate_blocks += 1
            return None
        start = first
        if first < self.end:   # overlaps the end: only the samples past it are new
            self.n_duplicate_blocks += 1
            start = self.end
        self.pending[start] = first + n - start
        return start

    def ready(self) -> list[int]:
        """Pop the pending blocks that continue the contiguous part; return their start indices."""
        starts = []
        while self.end in self.pending:
            starts.append(self.end)
            self.end += self.pending.pop(self.end)
        return starts

    @property
    def overfull(self) -> bool:
        """True when more than ``max_pending`` blocks wait behind a hole (time to :meth:`close_gaps`)."""
        return len(self.pending) > self.max_pending

    def close_gap(self) -> tuple[int, int]:
        """Declare the first hole a gap; return ``(start, n_missing)``; the end moves past it."""
        nxt = min(self.pending)
        gap = (self.end, nxt - self.end)
        self.n_gaps += 1
        self.n_missing_samples += gap[1]
        self.end = nxt
        return gap

    def close_gaps(self) -> None:
        """Declare every hole before the pending blocks a gap and join them (end of stream)."""
        while self.pending:
            self.close_gap()
            self.ready()

    def counts(self) -> dict[str, int]:
        return {"n_blocks": self.n_blocks, "n_duplicate_blocks": self.n_duplicate_blocks, "n_gaps": self.n_gaps,
                "n_missing_samples": self.n_missing_samples}
