"""The one gap/duplicate counter of block streams (analysis/block_counter.py), used by the recorder
and by the analyzer's sample stream.

Reference: set arithmetic on the sample indices actually delivered (an oracle that knows nothing of
blocks arriving late): gaps are the maximal runs of indices never delivered, missing samples their
count, duplicates the blocks re-sent. Streams are generated with drops, re-sends and reordering by
up to MAX_PENDING_BLOCKS blocks, which the counter must tolerate (a late block is not a gap).
"""

from __future__ import annotations

import numpy as np
import pytest

from hdd_spindle_sim.analysis.block_counter import MAX_PENDING_BLOCKS, BlockCounter
from hdd_spindle_sim.analysis.spinup import _Stream

N = 64   # samples per block


def _stream(seed: int, n_blocks: int = 200):
    """Blocks (first index, size) with drops, re-sends and bounded reordering; and the oracle's counts."""
    rng = np.random.default_rng(seed)
    sent = [k * N for k in range(n_blocks) if k in (0, n_blocks - 1) or rng.random() > 0.05]   # 5 % dropped
    order = list(sent)
    for i in range(1, len(order) - 2):   # swap neighbours: a block at most one place late
        if rng.random() < 0.1:
            order[i], order[i + 1] = order[i + 1], order[i]
    blocks, n_resent = [], 0
    for first in order:
        blocks.append(first)
        if rng.random() < 0.05:   # re-sent a little later (a second publisher, a retransmission)
            blocks.insert(len(blocks) - int(rng.integers(0, 3)), first)
            n_resent += 1
    delivered = np.zeros(n_blocks * N, bool)
    for first in blocks:
        delivered[first:first + N] = True
    missing = ~delivered
    n_gaps = int(np.sum(missing[1:] & ~missing[:-1]) + missing[0])
    return blocks, {"n_blocks": len(blocks), "n_duplicate_blocks": n_resent, "n_gaps": n_gaps,
                    "n_missing_samples": int(missing.sum())}


@pytest.mark.parametrize("seed", range(20))
def test_counts_equal_the_index_set_oracle_and_the_analyzer_stream(seed):
    blocks, expected = _stream(seed)
    counter, stream = BlockCounter(), _Stream()
    for first in blocks:
        if counter.add(first, N) is not None:
            counter.ready()
            while counter.overfull:
                counter.close_gap()
                counter.ready()
        stream.add(first, np.full(N, float(first)))
    counter.close_gaps()
    stream.close_gaps()
    assert counter.counts() == expected
    assert stream.faults() == expected


def test_a_block_later_than_the_tolerance_is_a_gap_and_then_a_duplicate():
    """A hole that more than MAX_PENDING_BLOCKS later blocks wait behind is declared a gap; the late
    block, arriving after that, is then a duplicate of the NaN-filled span (counted once each)."""
    counter = BlockCounter()
    order = [0] + [k * N for k in range(2, 3 + MAX_PENDING_BLOCKS)] + [N]
    for first in order:
        if counter.add(first, N) is not None:
            counter.ready()
            while counter.overfull:
                counter.close_gap()
                counter.ready()
    assert counter.counts() == {"n_blocks": len(order), "n_duplicate_blocks": 1, "n_gaps": 1,
                                "n_missing_samples": N}


def test_an_overlapping_block_keeps_only_its_new_samples():
    counter = BlockCounter()
    assert counter.add(0, N) == 0
    assert counter.add(N // 2, N) == N   # half new
    assert counter.ready() == [N] and counter.end == N + N // 2
    assert counter.add(N // 2, N) is None
    assert counter.counts() == {"n_blocks": 3, "n_duplicate_blocks": 2, "n_gaps": 0, "n_missing_samples": 0}
