"""Peaks of a sampled curve by their prominence (and distance), as ``scipy.signal.find_peaks(x,
prominence=p, distance=d)`` finds them.

The same indices as scipy's (tests/analysis/test_peak_finding.py compares them on the rig's FRFs, on
noise, on plateaus and on NaN), without importing ``scipy.signal``: that import costs 1.9 s of CPU
(it imports ``scipy.stats``), and the main job paid it twice while the rig ran (the report's and the
``.rrd`` view's FRF peaks), on a 2-core machine the rig keeps busy.

A peak is a sample, or the middle sample (rounded down) of a run of equal samples, whose neighbours
on both sides are lower; the first and last samples are never peaks. Its prominence is its height
above the higher of the two lowest points between it and the nearest higher sample (or the end, or
a NaN) on either side. With a minimum distance of ``d`` samples, the peaks are taken from the highest
down, and each drops the peaks closer than ``d`` samples that are still in; the prominences of those
left are measured on the whole curve (scipy's order: distance before prominence).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["local_maxima", "peaks_and_prominences", "prominences", "prominent_peaks", "spaced_peaks"]


def local_maxima(x: npt.ArrayLike) -> np.ndarray:
    """Indices of the peaks of ``x`` (1-D): a sample or the middle of a plateau, higher than both neighbours."""
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 3:
        return np.zeros(0, dtype=np.intp)
    # runs of equal samples (NaN never equals itself: a run of its own)
    starts = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))
    ends = np.concatenate([starts[1:] - 1, [n - 1]])
    inner = (starts >= 1) & (ends <= n - 2)
    s, e = starts[inner], ends[inner]
    v = x[s]
    peak = (x[s - 1] < v) & (x[e + 1] < v)
    return ((s[peak] + e[peak]) // 2).astype(np.intp)


class _RangeTable:
    """Range maxima and minima of a 1-D array in O(1) per query (a sparse table, O(n log n) to build)."""

    def __init__(self, x: np.ndarray) -> None:
        levels = max(1, int(np.log2(x.size)) + 1)
        self.high = np.full((levels, x.size), -np.inf)
        self.low = np.full((levels, x.size), np.inf)
        self.high[0], self.low[0] = x, x
        for k in range(1, levels):   # row k: over x[i .. i + 2^k - 1]
            span = 1 << (k - 1)
            self.high[k, :-span] = np.maximum(self.high[k - 1, :-span], self.high[k - 1, span:])
            self.low[k, :-span] = np.minimum(self.low[k - 1, :-span], self.low[k - 1, span:])

    @staticmethod
    def _rows(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.floor(np.log2(b - a + 1)).astype(np.intp)
        return k, b - (1 << k) + 1

    def max(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``max(x[a..b])`` element by element (inclusive, ``a <= b``)."""
        k, c = self._rows(a, b)
        return np.maximum(self.high[k, a], self.high[k, c])

    def min(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``min(x[a..b])`` element by element (inclusive, ``a <= b``)."""
        k, c = self._rows(a, b)
        return np.minimum(self.low[k, a], self.low[k, c])


def _reach(table: _RangeTable, peaks: np.ndarray, h: np.ndarray, n: int, step: int) -> np.ndarray:
    """How many samples past each peak, towards ``step``, stay ``<= h`` (the search of its prominence),
    by bisection on the range maximum."""
    room = (peaks if step < 0 else n - 1 - peaks).astype(np.intp)
    lo, hi = np.zeros(peaks.size, dtype=np.intp), room.copy()   # reach in [lo, hi]
    while np.any(lo < hi):
        mid = (lo + hi + 1) // 2
        a, b = (peaks - mid, peaks - 1) if step < 0 else (peaks + 1, peaks + mid)
        ok = lo < hi
        fine = np.zeros(peaks.size, dtype=bool)
        fine[ok] = table.max(a[ok], b[ok]) <= h[ok]
        lo = np.where(ok & fine, mid, lo)
        hi = np.where(ok & ~fine, mid - 1, hi)
    return lo


def prominences(x: npt.ArrayLike, peaks: npt.ArrayLike) -> np.ndarray:
    """The prominence of each of ``peaks`` (indices into ``x``), scipy's definition with no window."""
    x = np.asarray(x, dtype=float)
    peaks = np.asarray(peaks, dtype=np.intp)
    if peaks.size == 0:
        return np.zeros(0)
    h = x[peaks]
    # a NaN ends a search as a higher sample does; the ranges searched never hold one
    table = _RangeTable(np.where(np.isnan(x), np.inf, x))
    left = _reach(table, peaks, h, x.size, -1)
    right = _reach(table, peaks, h, x.size, 1)
    return h - np.maximum(table.min(peaks - left, peaks), table.min(peaks, peaks + right))


def spaced_peaks(x: npt.ArrayLike, peaks: np.ndarray, distance: int) -> np.ndarray:
    """The ``peaks`` of ``x`` (sorted indices) left when, from the highest down, each peak still in
    drops those closer than ``distance`` samples (``find_peaks``' ``distance``; ties in height in
    ``np.argsort``'s order, as scipy)."""
    if distance < 1:
        raise ValueError(f"distance={distance!r}: must be at least 1 sample")
    x = np.asarray(x, dtype=float)
    keep = np.ones(peaks.size, dtype=bool)
    for j in np.argsort(x[peaks])[::-1]:
        if keep[j]:
            near = (peaks > peaks[j] - distance) & (peaks < peaks[j] + distance)
            keep[near] = False
            keep[j] = True
    return peaks[keep]


def peaks_and_prominences(x: npt.ArrayLike, min_prominence: float, *,
                          distance: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the peaks of ``x`` whose prominence is at least ``min_prominence``, of those at least
    ``distance`` samples apart if given, and their prominences (``idx, props =
    scipy.signal.find_peaks(x, prominence=min_prominence, distance=distance)``; ``props["prominences"]``)."""
    peaks = local_maxima(x)
    if distance is not None:
        peaks = spaced_peaks(x, peaks, distance)
    prom = prominences(x, peaks)
    keep = prom >= min_prominence
    return peaks[keep], prom[keep]


def prominent_peaks(x: npt.ArrayLike, min_prominence: float, *, distance: int | None = None) -> np.ndarray:
    """The indices of :func:`peaks_and_prominences` (``scipy.signal.find_peaks(x, prominence=min_prominence,
    distance=distance)[0]``)."""
    return peaks_and_prominences(x, min_prominence, distance=distance)[0]
