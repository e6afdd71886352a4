"""A ROS-free stand-in for the rig graph: the sweep + simulator loop written to a bag with BagWriter.

It publishes what the nodes publish (the same topics, fields and sim-time stamps), so the analysis and
the replay can be tested without ROS. Reference for the tests that use it: SpindleSimulator itself.
"""

from __future__ import annotations

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.rig.simulator import SpindleSimulator


def short_config(records_s: float = 0.05, speeds_rpm=(0.0, 11700.0), step_rpm: float = 5850.0, **more):
    overrides = [f"sweep.start_speed_rpm={speeds_rpm[0]}", f"sweep.stop_speed_rpm={speeds_rpm[1]}",
                 f"sweep.step_speed_rpm={step_rpm}", f"sweep.record_length_s={records_s}"]
    overrides += [f"{k.replace('__', '.')}={v}" for k, v in more.items()]
    return load_config("config/paper_example1.yaml", overrides)


def _stamp(t_s: float) -> dict:
    ns = int(round(t_s * 1e9))
    return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": "rig"}


def offline_messages(config):
    """Yield ``(topic, t_s, message dict)`` of a whole sweep, in publication order."""
    sim = SpindleSimulator(config)
    sw = config.sweep
    speeds = sw.speeds_rad_s()
    for step, speed in enumerate(speeds):
        yield "/sweep/status", sim.time_s, {"header": _stamp(sim.time_s), "step_index": step,
                                            "n_steps": len(speeds), "state": "ramping"}
        sim.command_speed(speed)
        phase, t_mark, impacts = "ramp", None, 0
        while True:
            block = sim.advance()
            t0 = block.t0_s
            yield "/ldv", t0, {"header": _stamp(t0), "first_sample_index": block.first_sample_index,
                               "sample_rate_hz": block.sample_rate_hz, "displacement_m": block.displacement_m.tolist(),
                               "n_samples": block.n_samples, "velocity_m_s": block.velocity_m_s.tolist()}
            yield "/hammer/force", t0, {"header": _stamp(t0), "first_sample_index": block.first_sample_index,
                                        "sample_rate_hz": block.sample_rate_hz, "force_n": block.force_n.tolist(),
                                        "n_impacts_started": block.n_impacts_started}
            t = sim.time_s
            yield "/spindle/state", t, {"header": _stamp(t), "speed_rad_s": sim.speed_rad_s,
                                        "target_speed_rad_s": speed, "settled": sim.settled}
            if phase == "ramp" and sim.settled:
                phase, t_mark = "settle", t
            if phase == "settle" and t >= t_mark + sw.settle_time_s or phase == "wait" and t >= t_mark:
                if impacts == sw.impacts_per_step:
                    break
                yield "/sweep/status", t, {"header": _stamp(t), "step_index": step, "n_steps": len(speeds),
                                           "state": "impacting"}
                sim.trigger_impact()
                impacts += 1
                phase, t_mark = "wait", t + sw.record_length_s + 0.01
    yield "/sweep/status", sim.time_s, {"header": _stamp(sim.time_s), "step_index": len(speeds) - 1,
                                        "n_steps": len(speeds), "state": "done"}
