"""Commands act at their stamps, inside a block: with ``command_lead_blocks`` > 0 a speed or impact command
stamped ``t`` takes effect at sample ``round(t * fs) + lead``, an impact series one period apart, and the
simulator computes no block that ends past the newest /sweep/status stamp plus the lead
(nodes/simulation.py).

Reference: SpindleSimulator driven directly (no ROS), with the commands applied by hand at the samples
their stamps name and advanced in the same pieces; the published force and displacement must equal it
bit for bit. In-process, with a test node standing in for the sweep.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from hdd_spindle_sim.msg import ForceBlock, ImpactCommand, LdvBlock, SpeedCommand, SweepStatus  # noqa: E402

def _spin_until(executor, condition, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        executor.spin_once(timeout_sec=0.01)


def test_commands_act_at_the_sample_their_stamp_names(timed_sim_and_client):
    from hdd_spindle_sim.nodes._msg import stamp
    from hdd_spindle_sim.nodes._qos import LATCHED, SAMPLES, STATE
    from hdd_spindle_sim.rig.simulator import SpindleSimulator

    node, client, executor = timed_sim_and_client
    fs, block = node.sim.sample_rate_hz, node.sim.config.vibrometer.block_size
    lead = node.lead_blocks * block
    got: dict[str, dict[int, np.ndarray]] = {"force": {}, "ldv": {}}
    client.create_subscription(ForceBlock, "/hammer/force", lambda m: got["force"].__setitem__(
        m.first_sample_index, np.array(m.force_n)), SAMPLES)
    client.create_subscription(LdvBlock, "/ldv", lambda m: got["ldv"].__setitem__(
        m.first_sample_index, np.array(m.displacement_m)), SAMPLES)
    speed_pub = client.create_publisher(SpeedCommand, "/spindle/speed_command", LATCHED)
    impact_pub = client.create_publisher(ImpactCommand, "/hammer/impact_command", LATCHED)
    status_pub = client.create_publisher(SweepStatus, "/sweep/status", STATE)

    assert not node.ready()   # no /sweep/status yet: held
    speed_pub.publish(stamp(SpeedCommand(target_speed_rad_s=300.0, ramp_rate_rad_s2=1e4), 0.0))
    # a series of three stamped ahead of the status that releases it: 0.05 s = 819.2 samples apart
    impact_pub.publish(stamp(ImpactCommand(peak_force_n=0.1, duration_s=2.5e-4, impact_id=1, n_impacts=3,
                                           period_s=0.05), 0.01))
    status_pub.publish(stamp(SweepStatus(state="impacting"), 0.0))
    _spin_until(executor, lambda: node._status_index == 0 and len(node._commands) == 4)
    n_blocks = 0
    while node.ready():   # blocks ending at or before status + lead: exactly the lead's
        node.step()
        n_blocks += 1
    assert node.lead_blocks == 2 and n_blocks == node.lead_blocks
    t_release = 6 * block / fs
    status_pub.publish(stamp(SweepStatus(state="impacting"), t_release))
    _spin_until(executor, lambda: node._status_index == 6 * block)
    while node.ready():
        node.step()
    assert node.sim.sample_index == 8 * block and node.n_late_commands == 0
    _spin_until(executor, lambda: len(got["force"]) == 8 and len(got["ldv"]) == 8)

    first = int(round(0.01 * fs)) + lead
    impacts = [first + int(round(i * 0.05 * fs)) for i in range(3)]
    ref = SpindleSimulator(node.sim.config)
    cuts = sorted(set(range(0, 8 * block + 1, block)) | {lead} | set(impacts))
    pieces = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        if a == lead:
            ref.command_speed(300.0, 1e4)
        if a in impacts:
            ref.trigger_impact(0.1, 2.5e-4)
        pieces.append(ref.advance(b - a))
    force = np.concatenate([p.force_n for p in pieces])
    disp = np.concatenate([p.displacement_m for p in pieces])
    assert np.array_equal(np.concatenate([got["force"][k] for k in sorted(got["force"])]), force)
    assert np.array_equal(np.concatenate([got["ldv"][k] for k in sorted(got["ldv"])]), disp)
    # and the pulses start where the stamps say: the gauge's first non-zero sample of each impact
    starts = [i for i in np.flatnonzero(force != 0.0) if i == 0 or force[i - 1] == 0.0]
    assert starts == impacts
