"""io/cdr_fields.py: the leading fields read from a message's CDR bytes are the ones it was built with.

Reference: rclpy's own serialization (``serialize_message``) of messages built with known values, with
frame_ids of every length from 0 to 8 characters (each shifts the fields after the header through
every alignment), and with sample arrays of several lengths, 0 included.
"""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from rclpy.serialization import serialize_message  # noqa: E402

import numpy as np  # noqa: E402

from hdd_spindle_sim.io.cdr_fields import (CdrFields, header_time_ns, result_step_index,  # noqa: E402
                                           sample_block, sample_block_fields, sweep_status_state)
from hdd_spindle_sim.msg import ForceBlock, Frf, LdvBlock, Runout, StepModes, SweepStatus  # noqa: E402

FRAME_IDS = ["x" * n for n in range(9)]


def _header(msg, frame_id: str, sec: int = 12, nanosec: int = 345_678_901):
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("n", [0, 1, 3, 8192])
def test_sample_blocks(frame_id, n):
    ldv = _header(LdvBlock(), frame_id)
    ldv.first_sample_index, ldv.sample_rate_hz, ldv.disk_index = 2**40 + 7, 16384.0, 2
    displacement = np.random.default_rng(n).standard_normal(n) * 1e-9
    ldv.displacement_m, ldv.velocity_m_s = displacement.tolist(), [2e-9] * (n + 5)
    force = _header(ForceBlock(), frame_id)
    force.first_sample_index, force.sample_rate_hz, force.disk_index = 8192 * 5, 20480.5, 1
    force.force_n = np.linspace(-1.0, 1.0, n).tolist()
    assert sample_block_fields(serialize_message(ldv)) == (2**40 + 7, 16384.0, n)
    assert sample_block_fields(serialize_message(force)) == (8192 * 5, 20480.5, n)
    first, rate, samples = sample_block(serialize_message(ldv))
    assert (first, rate) == (2**40 + 7, 16384.0) and np.array_equal(samples, displacement)   # bit for bit
    first, rate, samples = sample_block(serialize_message(force))
    assert (first, rate) == (8192 * 5, 20480.5) and np.array_equal(samples, np.linspace(-1.0, 1.0, n))


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("state", ["", "impacting", "analyzing", "done"])
def test_sweep_status_state(frame_id, state):
    status = _header(SweepStatus(), frame_id)
    status.step_index, status.n_steps, status.target_speed_rad_s, status.state = 3, 94, 700.5, state
    status.message = "after the state"
    assert sweep_status_state(serialize_message(status)) == state


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("kind", [Frf, StepModes, Runout])
def test_result_step_index(frame_id, kind):
    msg = _header(kind(), frame_id)
    msg.speed_rad_s, msg.step_index = 812.3, 93
    assert result_step_index(serialize_message(msg)) == 93


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_header_stamp_and_a_negative_one(frame_id):
    msg = _header(SweepStatus(), frame_id, sec=194, nanosec=500_000_000)
    assert header_time_ns(serialize_message(msg)) == 194_500_000_000
    assert CdrFields(serialize_message(msg)).header() == 194_500_000_000
    assert header_time_ns(serialize_message(_header(SweepStatus(), frame_id, sec=-3, nanosec=0))) == 0
