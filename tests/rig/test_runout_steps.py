"""The runout sweep's step program (rig/runout_steps.py) and the streaming runout analysis
(analysis/runout_steps.py), without ROS.

References: the program's rules (its module docstring), worked out for a small sweep with the
kinematic rig of tests/rig/test_sweep_planner.py (a command stamped ``t`` acts at ``t + lead``, a
state every block); and, for the analysis, the same record resampled and analysed directly by
analysis/runout (whose numbers tests/analysis/test_runout.py holds to synthetic signals) -- the
streaming cut must give those numbers bit for bit, whatever the block boundaries.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hdd_spindle_sim.analysis.runout import analyze_runout, resample_on_angle
from hdd_spindle_sim.analysis.runout_steps import RunoutStepAnalyzer
from hdd_spindle_sim.config import SweepConfig, load_config
from hdd_spindle_sim.model.bearings import configured_lines
from hdd_spindle_sim.rig.runout_steps import RunoutSteps, record_s
from hdd_spindle_sim.rig.simulator import SpindleSimulator
from hdd_spindle_sim.rig.sweep_planner import SpeedSetpoint, StatusUpdate, SweepPlanner, planner_for

from test_sweep_planner import KinematicRig, _of, _run  # the same kinematic rig (tests/rig)

EXAMPLE2 = Path(__file__).resolve().parents[2] / "config" / "paper_example2.yaml"
# 100, 110, 120 rad/s (15.9-19.1 Hz): 4 revolutions record (4 + 1) / f + 2 ms = 0.316 s at 100 rad/s
SWEEP = SweepConfig(start_speed_rad_s=100.0, stop_speed_rad_s=120.0, step_speed_rad_s=10.0, ramp_rate_rad_s2=100.0,
                    settle_time_s=0.03, mode="runout", runout_revolutions=4)


@pytest.mark.parametrize("lead_s", [0.5, 0.0])
def test_each_step_records_its_revolutions_at_a_constant_speed(lead_s):
    """Per step: "recording" after settled + settle_time_s; the speed holds until the record's end
    t0 + (R + 1) / f_spin + 2 ms, and the next step's speed acts no earlier (sent ahead with a lead)."""
    planner = SweepPlanner(SWEEP, RunoutSteps(SWEEP))
    rig = KinematicRig(lead_s=lead_s)
    planner.request(SWEEP.speeds_rad_s(), 1)
    log = _run(planner, rig, n_states=80)
    assert planner.phase == "done"
    starts = {}
    for t, o in _of(log, StatusUpdate):
        if o.state == "recording":
            starts.setdefault(o.step_index, o.stamp_s)
    assert sorted(starts) == [0, 1, 2]
    acts = sorted((s.stamp_s + lead_s, s.target_speed_rad_s) for _, s in _of(log, SpeedSetpoint))
    for step, t0 in starts.items():
        speed = SWEEP.speeds_rad_s()[step]
        end = t0 + record_s(SWEEP, speed)
        assert record_s(SWEEP, speed) == pytest.approx(5 / (speed / (2 * np.pi)) + 2e-3)
        # the step's own speed acted before t0 (settled), the next one acts at or after the end
        assert [a for a, v in acts if v == speed][0] <= t0
        later = [a for a, v in acts if v != speed and a > t0]
        if step < 2:
            assert min(later) >= end - 1e-12
    # no hammer in a runout sweep
    assert not [o for _, o in log if type(o).__name__ == "ImpactSeries"]


def test_the_config_chooses_the_program():
    cfg = load_config(EXAMPLE2, ["variant=runout"])
    assert isinstance(planner_for(cfg).program, RunoutSteps)
    assert not isinstance(planner_for(load_config(EXAMPLE2)).program, RunoutSteps)


def _blocks(cfg, n_blocks, block):
    sim = SpindleSimulator(cfg)
    return [sim.advance(block) for _ in range(n_blocks)]


def _msgs(parts):
    for p in parts:
        yield "ldv", SimpleNamespace(first_sample_index=p.first_sample_index, displacement_m=p.displacement_m)
        yield "probe", SimpleNamespace(first_sample_index=p.first_sample_index, x_m=p.probe_m[:, 0],
                                       y_m=p.probe_m[:, 1], rotor_angle_rad=p.rotor_angle_rad)


def _status(t_s, step, state, speed):
    ns = int(round(t_s * 1e9))
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=ns // 10**9, nanosec=ns % 10**9)),
                           step_index=step, state=state, target_speed_rad_s=speed)


@pytest.mark.parametrize("block", [8192, 1000])
def test_the_streaming_cut_equals_the_direct_analysis(block):
    """A record from t0 = 0.25 s at the start speed: the R revolutions from the first index after t0,
    resampled on the rotor angle and analysed directly, equal the streaming analysis exactly."""
    cfg = load_config(EXAMPLE2, ["variant=runout", "sweep.runout_revolutions=8"])
    speed = cfg.sweep.start_speed_rad_s
    parts = _blocks(cfg, int(np.ceil(0.5 * 16384 / block)), block)
    analyzer = RunoutStepAnalyzer(cfg)
    got = analyzer.feed("status", _status(0.25, 0, "recording", speed))
    for kind, msg in _msgs(parts):
        got += analyzer.feed(kind, msg)
    assert len(got) == 1 and got[0].step_index == 0
    start = 4096
    stop = start + analyzer.record_samples(speed)
    phi = np.unwrap(np.concatenate([p.rotor_angle_rad for p in parts])[start:stop])
    t = (start + np.arange(stop - start)) / 16384.0
    signals = [np.concatenate([p.displacement_m for p in parts]), np.concatenate([p.probe_m[:, 0] for p in parts]),
               np.concatenate([p.probe_m[:, 1] for p in parts])]
    lines = [(ln.name, ln.frequency_hz) for ln in configured_lines(cfg, speed)]
    for result, x in zip(got[0].results, signals):
        locked, times = resample_on_angle(phi, x[start:stop], 256, t)
        want = analyze_runout(locked[:8], speed / (2 * np.pi), sensor=result.sensor, lines=lines, times_s=times[:8],
                              speed_rpm=result.speed_rpm)
        assert result.revolutions == 8
        assert result.to_dict() == want.to_dict()
        assert np.array_equal(result.rro_m, want.rro_m)


@pytest.mark.parametrize("waviness", ["true", "false"])
def test_the_report_of_two_steps(tmp_path, waviness):
    """report.json's runout: one dict per step and sensor, in step order, with the issue's names plus
    speed_rpm and sensor; the report's table and the four PNGs are written (also without lines)."""
    from hdd_spindle_sim.rig.runout_report import (_measured_table, runout_section, runout_settings_section,
                                                   write_runout_plots)

    cfg = load_config(EXAMPLE2, ["variant=runout", "sweep.runout_revolutions=4", f"waviness.enabled={waviness}"])
    speed = cfg.sweep.start_speed_rad_s
    parts = _blocks(cfg, 1, 8192)
    analyzer = RunoutStepAnalyzer(cfg)
    steps = analyzer.feed("status", _status(0.05, 0, "recording", speed))
    steps += analyzer.feed("status", _status(0.25, 1, "recording", speed))
    for kind, msg in _msgs(parts):
        steps += analyzer.feed(kind, msg)
    assert [s.step_index for s in steps] == [0, 1]
    rows = runout_section(steps[::-1])
    assert [(r["sensor"], r["speed_rpm"]) for r in rows][:3] == [(s, 6400.0) for s in
                                                                 ("ldv_axial", "probe_x", "probe_y")]
    for row in rows:
        assert set(row) == {"sensor", "speed_rpm", "rro_peak_to_peak_m", "rro_peak_to_peak_without_1x_m",
                            "nrro_3sigma_m", "nrro_peak_to_peak_m", "orders", "nrro_lines"}
        names = [ln["name"] for ln in row["nrro_lines"]]
        lines = list(cfg.waviness.lines) if waviness == "true" else []
        assert names == lines + ["unexplained"] * 5   # the configured lines, then the largest unexplained peaks
        assert all(set(ln) == {"name", "frequency_hz", "amplitude_m"} for ln in row["nrro_lines"])
    assert runout_settings_section(cfg) == {"revolutions": 4, "samples_per_revolution": 256}
    md = _measured_table(rows, runout_settings_section(cfg))
    assert len(md) == 6 + len(rows) + 1   # heading, text, table head, a row each, blank
    assert "4 whole revolutions at 256 angles per revolution" in md[2]
    _check_csv(tmp_path / "runout.csv", rows)
    paths = write_runout_plots(tmp_path, cfg, steps)
    assert [p.name for p in paths] == ["runout_nrro_spectrum.png", "runout_vs_speed.png", "runout_1x_bode.png",
                                       "runout_polar.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def _check_csv(path, rows):
    """The CSV export reads back as the rows: every scalar, order and line, bit for bit."""
    import csv

    from hdd_spindle_sim.io.export import write_runout_csv

    write_runout_csv(path, rows)
    with open(path, newline="") as fh:
        got = list(csv.DictReader(fh))
    assert len(got) == len(rows)
    for line, row in zip(got, rows):
        assert line["sensor"] == row["sensor"]
        for key in ("speed_rpm", "rro_peak_to_peak_m", "rro_peak_to_peak_without_1x_m", "nrro_3sigma_m",
                    "nrro_peak_to_peak_m"):
            assert float(line[key]) == row[key]
        for o in row["orders"]:
            assert float(line[f"order_{o['order']}_amplitude_m"]) == o["amplitude_m"]
            assert float(line[f"order_{o['order']}_phase_deg"]) == o["phase_deg"]
        k = 0
        for ln in row["nrro_lines"]:
            name = ln["name"]
            if name == "unexplained":   # numbered in the row's order
                k += 1
                name = f"unexplained_{k}"
            assert float(line[f"{name}_frequency_hz"]) == ln["frequency_hz"]
            assert line[f"{name}_amplitude_m"] == ("" if ln["amplitude_m"] is None else repr(ln["amplitude_m"]))
        assert k == 5
