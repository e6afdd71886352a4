"""A node's Python allocations traced over its run (a debugging aid for memory growth).

With ``HDD_SPINDLE_SIM_TRACEMALLOC=DIR`` in its environment (the launcher passes its own on to the
nodes), a node starts :mod:`tracemalloc` before it is built and dumps two snapshots into ``DIR``:
``NAME.built.tracemalloc`` once it is built and ``NAME.end.tracemalloc`` as it ends (before its
statistics file). What a run's nodes hold at its end beyond what they held at its start::

    import tracemalloc
    end = tracemalloc.Snapshot.load("DIR/spindle_sim.end.tracemalloc")
    built = tracemalloc.Snapshot.load("DIR/spindle_sim.built.tracemalloc")
    for stat in end.compare_to(built, "traceback")[:10]: print(stat, *stat.traceback.format())

Two runs of different lengths tell what grows with the run from what is warm-up. Only what Python
and numpy allocate through Python's allocators is traced (not rcl's, nor Fast DDS's, buffers);
tracing costs CPU (a few times slower), so it is off unless asked for and never in a timed run.
"""

from __future__ import annotations

import os
import tracemalloc

VARIABLE = "HDD_SPINDLE_SIM_TRACEMALLOC"
FRAMES = 12   # frames kept per allocation: enough to reach the node's own code from numpy and rclpy


def trace_dir() -> str:
    """The directory to dump snapshots into ('' when tracing is off)."""
    return os.environ.get(VARIABLE, "")


def start() -> None:
    """Start tracing (when asked for and not yet tracing)."""
    if trace_dir() and not tracemalloc.is_tracing():
        tracemalloc.start(FRAMES)


def dump(name: str, tag: str) -> None:
    """Dump a snapshot of the traced allocations as ``DIR/NAME.TAG.tracemalloc`` (when tracing)."""
    directory = trace_dir()
    if directory and tracemalloc.is_tracing():
        os.makedirs(directory, exist_ok=True)
        tracemalloc.take_snapshot().dump(os.path.join(directory, f"{name}.{tag}.tracemalloc"))
