"""A ROS-free stand-in for the rig graph: the sweep + simulator loop written to a bag with BagWriter.

It publishes what the nodes publish (the same topics, fields and sim-time stamps), so the analysis and
the replay can be tested without ROS. Reference for the tests that use it: SpindleSimulator itself.
"""

from __future__ import annotations

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.rig.simulator import SpindleSimulator, join_blocks


def short_config(records_s: float = 0.05, speeds_rpm=(0.0, 11700.0), step_rpm: float = 5850.0, **more):
    overrides = [f"sweep.start_speed_rpm={speeds_rpm[0]}", f"sweep.stop_speed_rpm={speeds_rpm[1]}",
                 f"sweep.step_speed_rpm={step_rpm}", f"sweep.record_length_s={records_s}"]
    overrides += [f"{k.replace('__', '.')}={v}" for k, v in more.items()]
    return load_config("config/paper_example1.yaml", overrides)


def _stamp(t_s: float) -> dict:
    ns = int(round(t_s * 1e9))
    return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": "rig"}


def offline_messages(config, *, next_speed_after_s: float | None = None):
    """Yield ``(topic, t_s, message dict)`` of a whole sweep, in publication order.

    With ``next_speed_after_s`` each step's last impact is followed, that long after it, by the next
    step's speed command, acting inside the block as the simulation node acts on a command at its stamp
    (the rig's series mode stamps the next speed to act one hit period after the last impact); the block
    is simulated up to the command and on, and its state (stamped at its end) shows the new ramp."""
    sim = SpindleSimulator(config)
    sw = config.sweep
    speeds = sw.speeds_rad_s()
    ahead: tuple[int, float] | None = None      # (sample index, speed) of a speed command due inside a block
    for step, speed in enumerate(speeds):
        yield "/sweep/status", sim.time_s, {"header": _stamp(sim.time_s), "step_index": step,
                                            "n_steps": len(speeds), "state": "ramping"}
        if ahead is None:
            sim.command_speed(speed)
        phase, t_mark, impacts = "ramp", None, 0
        while True:
            end = sim.sample_index + config.vibrometer.block_size
            if ahead is not None and ahead[0] < end:
                first = sim.advance(ahead[0] - sim.sample_index)
                sim.command_speed(ahead[1])
                block = join_blocks([first, sim.advance(end - sim.sample_index)])
                ahead = None
            else:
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
                                        "target_speed_rad_s": sim.target_speed_rad_s, "settled": sim.settled}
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
                if impacts == sw.impacts_per_step and next_speed_after_s is not None and step + 1 < len(speeds):
                    ahead = (sim.sample_index + int(round(next_speed_after_s * sim.sample_rate_hz)), speeds[step + 1])
    yield "/sweep/status", sim.time_s, {"header": _stamp(sim.time_s), "step_index": len(speeds) - 1,
                                        "n_steps": len(speeds), "state": "done"}


TYPES = {"/ldv": "LdvBlock", "/hammer/force": "ForceBlock", "/spindle/state": "SpindleState",
         "/sweep/status": "SweepStatus"}


class _Obj:
    """A message dict read by attribute, as the analysis reads decoded messages."""

    def __init__(self, d):
        for k, v in d.items():
            setattr(self, k, _Obj(v) if isinstance(v, dict) else v)


def _frf_message(step, top_disk: int, config=None) -> dict:
    """The /frf message the live analyzer publishes for ``step`` (nodes/analyzer.py, publish_frf); with
    ``config`` (the analyzer's) also the rejected records and the window's time constant."""
    est = step.estimate
    f, h = est.frequency_hz, est.H[0, 0]
    msg = {"header": _stamp(step.trigger_time_s), "speed_rad_s": step.speed_rad_s, "step_index": step.step_index,
           "frequency_hz": f.tolist(), "n_averages": est.n_averages, "response_real_m_per_n": h.real.tolist(),
           "input_disk_index": top_disk, "response_imag_m_per_n": h.imag.tolist(), "output_disk_index": top_disk,
           "coherence": est.coherence[0, 0].tolist(), "estimator": est.estimator,
           "response_quantity": est.frf_quantity, "frequency_resolution_hz": float(f[1] - f[0])}
    if config is not None:
        msg.update(n_records=step.n_records, n_rejected=step.n_rejected, rejection_reasons="\n".join(step.reasons),
                   exponential_tau_s=est.exponential_tau_s or 0.0)
    return msg


def settings_message(config):
    """The /frf/settings message the live analyzer of ``config`` publishes once (nodes/analyzer.py)."""
    from types import SimpleNamespace

    from hdd_spindle_sim.config import FrfSettings
    from hdd_spindle_sim.io.msg_codec import encode_frf_settings

    msg = SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace()))
    return encode_frf_settings(FrfSettings.of_config(config), msg, 0.0)


def old_frf_message(step, top_disk: int, config) -> dict:
    """The /frf of a bag from before /frf/settings (schema: tests/io/old_msg/Frf.msg): the analyzer of
    ``config`` put its FRF settings on every one."""
    return {**_frf_message(step, top_disk, config), "window": config.frf.window,
            "exponential_end_value": config.frf.exponential_end_value,
            "force_window_s": config.frf.force_window_s or 0.0, "hv_noise_ratio_m2_per_n2": config.frf.hv_noise_ratio,
            "record_length_s": config.sweep.record_length_s, "pre_trigger_s": config.sweep.pre_trigger_s,
            "impacts_per_step": config.sweep.impacts_per_step}


def write_offline_bag(path, config, *, recorded_config=None, with_frf: bool = False, latched: bool = False,
                      analyzer_config=None, frf_steps=None, settings_on_frf: bool = False, **writer_kwargs):
    """Write the offline sweep of ``config`` to a bag with BagWriter; return the in-memory analyzer's FRFs.

    ``recorded_config`` is the config stored in the bag's custom_data (default ``config``), so a test
    can keep the simulated spindle's values out of the bag; ``with_frf`` also writes one ``/frf`` per
    step as the live analyzer publishes it; ``latched`` gives state and status the latched QoS.
    ``analyzer_config``: the live analyzer's config (its FRF settings; default ``config``), whose settings
    the bag then holds on /frf/settings (with ``with_frf``); ``frf_steps``: only these steps get a /frf;
    ``settings_on_frf``: the settings on every /frf instead, as in a bag from before /frf/settings
    (:func:`old_frf_message`; the caller points the schema at the old Frf.msg).
    """
    import yaml

    from hdd_spindle_sim.analysis.spinup import TOPICS, SpinupAnalyzer
    from hdd_spindle_sim.config import config_to_dict
    from hdd_spindle_sim.io.bag import QOS_LATCHED, BagWriter

    recorded = config if recorded_config is None else recorded_config
    kinds = {t: k for k, t in TOPICS.items()}
    analyzer = SpinupAnalyzer.from_config(analyzer_config or config)
    frfs = []
    top = config.stack.n_disks - 1

    def frf_message(step):
        return (old_frf_message if settings_on_frf else _frf_message)(step, top, analyzer_config)

    def wanted(steps):
        return [s for s in steps if frf_steps is None or s.step_index in frf_steps] if with_frf else []

    with BagWriter(path, custom_data={"config_name": recorded.name, "seed": recorded.seed,
                                      "config_text": yaml.safe_dump(config_to_dict(recorded))}, **writer_kwargs) as bag:
        for topic, type_name in TYPES.items():
            qos = {"qos": QOS_LATCHED} if latched and topic in ("/spindle/state", "/sweep/status") else {}
            bag.add_topic(topic, f"hdd_spindle_sim/msg/{type_name}", **qos)
        if with_frf:
            bag.add_topic("/frf", "hdd_spindle_sim/msg/Frf")
            if analyzer_config is not None and not settings_on_frf:
                bag.add_topic("/frf/settings", "hdd_spindle_sim/msg/FrfSettings", qos=QOS_LATCHED)
                bag.write_message("/frf/settings", settings_message(analyzer_config), log_time_ns=0)
        for topic, t_s, msg in offline_messages(config):
            bag.write_message(topic, msg, log_time_ns=int(round(t_s * 1e9)))
            new = analyzer.feed(kinds[topic], _Obj(msg))
            for step in wanted(new):
                bag.write_message("/frf", frf_message(step), log_time_ns=int(round(t_s * 1e9)))
            frfs += new
        last = analyzer.finish()
        for step in wanted(last):
            bag.write_message("/frf", frf_message(step), log_time_ns=int(round(t_s * 1e9)) + 1)
    return frfs + last
