"""The leading fields of a serialized ROS 2 message, read from its CDR bytes without decoding the rest.

A recorder writes each message's bytes as they came and needs only a few numbers from some of them:
a sample block's first index, rate and length, a sweep status's state, a result's step; an analyzer
needs a sample block's samples, which it reads in place (:func:`sample_block`). Decoding the
whole message for that (rclpy's ``deserialize_message``) builds every field, the sample arrays
included: 0.25-0.4 ms for an 8192-sample ``LdvBlock``, against a few microseconds here.

:class:`CdrFields` reads fields in their definition's order from the start, as the CDR (XCDR1) encoding
lays them out (ROS 2's ``cdr`` serialization format): a 4-byte encapsulation header whose second byte
gives the byte order, then each primitive aligned to its size counted from the end of that header,
a string as its uint32 length (the terminating NUL included) and its bytes, a sequence as its uint32
length and its elements. The readers below name the leading fields of the rig's messages
(msg_defs/msg/); tests/io/test_cdr_fields.py checks them against rclpy's decoding.
"""

from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION_BYTES = 4


class CdrFields:
    """A cursor over the CDR bytes ``cdr`` of one message, at its first field."""

    def __init__(self, cdr: bytes | memoryview) -> None:
        self.cdr = cdr
        self.order = "<" if cdr[1] == 1 else ">"   # CDR_LE / CDR_BE
        self.pos = ENCAPSULATION_BYTES

    def align(self, size: int) -> None:
        self.pos += -(self.pos - ENCAPSULATION_BYTES) % size

    def _primitive(self, code: str, size: int):
        self.align(size)
        (value,) = struct.unpack_from(self.order + code, self.cdr, self.pos)
        self.pos += size
        return value

    def uint8(self) -> int:
        return self._primitive("B", 1)

    def int32(self) -> int:
        return self._primitive("i", 4)

    def uint32(self) -> int:
        return self._primitive("I", 4)

    def uint64(self) -> int:
        return self._primitive("Q", 8)

    def float64(self) -> float:
        return self._primitive("d", 8)

    def string(self) -> str:
        n = self.uint32()
        text = bytes(self.cdr[self.pos:self.pos + max(n - 1, 0)]).decode("utf-8")
        self.pos += n
        return text

    def stamp_ns(self) -> int:
        """A ``builtin_interfaces/Time`` [ns]."""
        sec, nanosec = self.int32(), self.uint32()
        return sec * 1_000_000_000 + nanosec

    def header(self) -> int:
        """A ``std_msgs/Header``: its stamp [ns] (the frame_id is skipped)."""
        t_ns = self.stamp_ns()
        n = self.uint32()   # the frame_id's length (not ``self.pos += self.uint32()``: that reads pos first)
        self.pos += n
        return t_ns


def header_time_ns(cdr: bytes) -> int:
    """``header.stamp`` (or ``Clock.clock``) of a message whose first field is a Time [ns], never negative."""
    return max(0, CdrFields(cdr).stamp_ns())


def _sample_block_head(cdr: bytes) -> tuple[CdrFields, int, float, int]:
    """An ``LdvBlock`` or ``ForceBlock`` up to its samples' length (both: header, first_sample_index,
    sample_rate_hz, two float64, disk_index, then the samples' sequence: ``displacement_m``, ``force_n``)."""
    r = CdrFields(cdr)
    r.header()
    first, rate = r.uint64(), r.float64()
    r.float64(), r.float64(), r.uint8()
    return r, first, rate, r.uint32()


def sample_block_fields(cdr: bytes) -> tuple[int, float, int]:
    """``(first_sample_index, sample_rate_hz, number of samples)`` of an ``LdvBlock`` or ``ForceBlock``."""
    return _sample_block_head(cdr)[1:]


def sample_block(cdr: bytes) -> tuple[int, float, np.ndarray]:
    """``(first_sample_index, sample_rate_hz, samples)`` of an ``LdvBlock`` (``displacement_m``) or a
    ``ForceBlock`` (``force_n``); the samples a read-only float64 view of ``cdr``, not a copy."""
    r, first, rate, n = _sample_block_head(cdr)
    if n == 0:
        return first, rate, np.empty(0)
    r.align(8)
    return first, rate, np.frombuffer(cdr, dtype=np.dtype(np.float64).newbyteorder(r.order), count=n, offset=r.pos)


def sweep_status_state(cdr: bytes) -> str:
    """``state`` of a ``SweepStatus`` (header, step_index, n_steps, target_speed_rad_s, impacts_done,
    impacts_per_step, state)."""
    r = CdrFields(cdr)
    r.header()
    r.uint32(), r.uint32(), r.float64(), r.uint32(), r.uint32()
    return r.string()


def result_step_index(cdr: bytes) -> int:
    """``step_index`` of a step's result: ``Frf``, ``StepModes`` or ``Runout`` (header, speed_rad_s,
    step_index)."""
    r = CdrFields(cdr)
    r.header()
    r.float64()
    return r.uint32()
