"""The recorder's malloc setting (nodes/_malloc.py), in a process of its own. Reference: glibc's own count
of the bytes it has mapped for large allocations (``mallinfo2().hblkhd``): by glibc's rule a buffer
allocated after a larger one was freed comes from the heap, unless the threshold was fixed."""

from __future__ import annotations

import subprocess
import sys

import pytest

PROBE = """
import ctypes, sys
from hdd_spindle_sim.nodes._malloc import fix_mmap_threshold
class Info(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                 "fsmblks", "uordblks", "fordblks", "keepcost")]
libc = ctypes.CDLL(None)
if not hasattr(libc, "mallinfo2"):
    print("no-glibc"); sys.exit(0)
libc.mallinfo2.restype = Info
libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
if sys.argv[1] == "fixed":
    assert fix_mmap_threshold()
libc.free(libc.malloc(4 << 20))    # a 4 MiB buffer freed: glibc raises its threshold to 4 MiB
before = libc.mallinfo2().hblkhd
buffer = libc.malloc(1 << 20)      # then a 1 MiB one
print(libc.mallinfo2().hblkhd - before)
libc.free(buffer)
"""


@pytest.mark.parametrize("mode, mapped", [("default", False), ("fixed", True)])
def test_a_large_buffer_after_a_larger_one_is_mapped_only_with_the_threshold_fixed(mode, mapped):
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True).stdout
    if out.strip() == "no-glibc":
        pytest.skip("not glibc: fix_mmap_threshold does nothing")
    assert (int(out) >= 1 << 20) is mapped
