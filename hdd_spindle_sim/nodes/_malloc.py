"""glibc's malloc in the recorder's process: large buffers from mmap, so that freed ones go back to the system.

glibc serves an allocation of at least ``M_MMAP_THRESHOLD`` bytes (128 KiB by default) with a mapping
of its own, unmapped when freed. But once such a buffer is freed it raises the threshold to that
buffer's size (up to 32 MiB), and from then on buffers of that size come from the heap, whose freed
space it keeps (only the heap's top is given back, beyond twice the threshold). The recorder's buffers
(MCAP chunks of ``chunk_size_bytes``, their compressed bytes) then left about 15 MB of free heap after
a simulated hour (BENCHMARKS.md, memory against run length). Setting the threshold with ``mallopt``
keeps it at the default and turns the adjustment off. A C library other than glibc: nothing is done.
"""

from __future__ import annotations

import ctypes

M_MMAP_THRESHOLD = -3              # mallopt's parameter number (glibc malloc.h)
MMAP_THRESHOLD_BYTES = 128 * 1024  # glibc's default, kept fixed


def fix_mmap_threshold(nbytes: int = MMAP_THRESHOLD_BYTES) -> bool:
    """Serve every allocation of ``nbytes`` or more by mmap from now on in this process (True if set)."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return mallopt(M_MMAP_THRESHOLD, int(nbytes)) == 1
