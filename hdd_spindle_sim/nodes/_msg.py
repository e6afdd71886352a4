"""Small helpers shared by the nodes for filling and reading messages (kept light to import)."""

from __future__ import annotations

import array

import numpy as np

NS = 1_000_000_000


def stamp(msg, t_s: float):
    """Set ``msg.header`` to sim time ``t_s`` [s] in frame ``rig``; return ``msg``."""
    ns = int(round(t_s * NS))
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // NS, ns % NS
    msg.header.frame_id = "rig"
    return msg


def stamp_s(msg) -> float:
    """``msg.header.stamp`` in seconds."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec / NS


def float_array(x: np.ndarray) -> array.array:
    """A float64 ndarray as the ``array.array('d')`` rclpy copies without a per-element check."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    return out
