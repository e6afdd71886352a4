"""The runout test through the whole ROS 2 rig: Example 2's variant ``runout`` over two steps.

References, independent of the rig: the steady-state runout from the model's receptances
(solve/runout_prediction, held to the rigid rotor's closed forms in tests/solve/test_runout_prediction.py)
-- each step's 1x within 0.2 % of the 1x and its 2x as the prescribed geometry, each waviness line
within 1 % (the simulator's first-order hold of the waviness: 0.2-0.7 % low), also as the report's
prediction-beside-measured section gives it; and the live analysis itself for the replay (``analyze
BAG`` must give the same runout bit for bit), for its UFF 58 export (read back by pyuff) and for the
Rerun view (read back by rerun-sdk's reader).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.runout_prediction import predict_runout
from hdd_spindle_sim.units import rpm_to_rad_s

EXAMPLE2 = Path(__file__).resolve().parents[2] / "config" / "paper_example2.yaml"
TWO_STEPS = ["variant=runout", "sweep.start_speed_rpm=7200", "sweep.stop_speed_rpm=7215"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
    from hdd_spindle_sim.rig.launcher import run_rig

    out = tmp_path_factory.mktemp("runout") / "out"
    run_rig(EXAMPLE2, out, overrides=TWO_STEPS, progress=False, timeout_s=240, stall_timeout_s=5.0, rrd=False)
    return out, json.loads((out / "report.json").read_text())


# the names, plus speed_rpm and sensor: exactly these in each runout row
ROW_KEYS = {"sensor", "speed_rpm", "rro_peak_to_peak_m", "rro_peak_to_peak_without_1x_m", "nrro_3sigma_m",
            "nrro_peak_to_peak_m", "orders", "nrro_lines"}


def test_every_step_and_sensor_against_the_prediction(run):
    _, report = run
    assert report["exit_status"] == "ok" and report["n_steps"] == 2
    assert report["runout_settings"] == {"revolutions": 32, "samples_per_revolution": 256}
    rows = report["runout"]
    assert [(r["speed_rpm"], r["sensor"]) for r in rows] == [
        (rpm, s) for rpm in (7200.0, 7215.0) for s in ("ldv_axial", "probe_x", "probe_y")]
    model = assemble_spindle(load_config(EXAMPLE2, TWO_STEPS))
    for rpm in (7200.0, 7215.0):
        pred = predict_runout(model, rpm_to_rad_s(rpm))
        for row in (r for r in rows if r["speed_rpm"] == rpm):
            sensor, got = row["sensor"], {o["order"]: o for o in row["orders"]}
            one = pred.orders[sensor][0].phasor_m
            for want in pred.orders[sensor]:
                c = got[want.order]["amplitude_m"] * np.exp(1j * np.radians(got[want.order]["phase_deg"]))
                assert abs(c - want.phasor_m) < 2e-3 * abs(one), (rpm, sensor, want.order)
            assert set(row) == ROW_KEYS
            for line, want in zip(row["nrro_lines"], pred.lines[sensor]):
                assert line["name"] == want.name
                assert line["amplitude_m"] == pytest.approx(want.amplitude_m, rel=0.01), (rpm, sensor, line["name"])


def test_the_report_shows_the_prediction_beside_the_measured(run):
    """report.json runout_predicted: per step and sensor, the 1x and each line of predict_runout (computed
    here) beside the measured (the runout rows), their relative difference; the lines within the 1 % the
    rig is held to, the 1x within 0.2 % and 0.2 deg."""
    _, report = run
    rows, predicted = report["runout"], report["runout_predicted"]
    assert [(p["speed_rpm"], p["sensor"]) for p in predicted] == [(r["speed_rpm"], r["sensor"]) for r in rows]
    model = assemble_spindle(load_config(EXAMPLE2, TWO_STEPS))
    n_lines = 0
    for row, p in zip(rows, predicted):
        want = predict_runout(model, rpm_to_rad_s(row["speed_rpm"]), flutter=False)
        one, measured = p["order_1"], row["orders"][0]
        assert one["predicted_amplitude_m"] == want.orders[row["sensor"]][0].amplitude_m
        assert one["predicted_phase_deg"] == want.orders[row["sensor"]][0].phase_deg
        assert (one["measured_amplitude_m"], one["measured_phase_deg"]) == (measured["amplitude_m"], measured["phase_deg"])
        assert one["amplitude_relative_difference"] == pytest.approx(
            measured["amplitude_m"] / one["predicted_amplitude_m"] - 1, rel=1e-9, abs=1e-15)
        assert abs(one["amplitude_relative_difference"]) < 2e-3 and abs(one["phase_difference_deg"]) < 0.2
        got = {ln["name"]: ln["amplitude_m"] for ln in row["nrro_lines"] if ln["name"] != "unexplained"}
        assert [ln["name"] for ln in p["nrro_lines"]] == [ln.name for ln in want.lines[row["sensor"]]] == list(got)
        for ln, w in zip(p["nrro_lines"], want.lines[row["sensor"]]):
            assert (ln["predicted_amplitude_m"], ln["measured_amplitude_m"]) == (w.amplitude_m, got[w.name])
            assert ln["relative_difference"] == pytest.approx(got[w.name] / w.amplitude_m - 1, rel=1e-9, abs=1e-15)
            assert abs(ln["relative_difference"]) < 0.01, (row["speed_rpm"], row["sensor"], w.name)
            n_lines += 1
    assert n_lines == 2 * 3 * 4
    md = (run[0] / "report.md").read_text()
    assert "### Predicted beside measured" in md and md.count("| 7215 | probe_y |") == 2


def test_the_offline_analysis_repeats_the_live_runout(run, tmp_path):
    from hdd_spindle_sim.io.bag import bag_summary
    from hdd_spindle_sim.rig.replay import analyze_bag

    out, report = run
    topics = bag_summary(out / "bag").topics
    assert topics["/probe/radial"].message_count > 0 and topics["/runout"].message_count == 6
    analyze_bag(out / "bag", tmp_path / "replay", plots=False, runout_uff=True, runout_csv=True)
    replay = json.loads((tmp_path / "replay" / "report.json").read_text())
    assert replay["runout"] == report["runout"] and replay["runout_predicted"] == report["runout_predicted"]
    # the UFF 58 export (pyuff reads it back) holds the live /runout's NRRO spectra and RRO orders
    from hdd_spindle_sim.io.export import read_uff_functions
    from hdd_spindle_sim.rig.replay import RUNOUT_UFF, live_runout

    sets = read_uff_functions(tmp_path / "replay" / RUNOUT_UFF)
    live = [r for step in live_runout(out / "bag") for r in step.results]
    assert len(sets) == 2 * len(live) == 12
    for r, nrro, rro in zip(live, sets[::2], sets[1::2]):
        assert len(r.nrro_spectrum_m) == 32 * 256 // 2 + 1
        np.testing.assert_allclose(nrro.values, r.nrro_spectrum_m, rtol=1e-10, atol=1e-25)
        np.testing.assert_allclose(nrro.frequency_hz, r.nrro_spectrum_frequency_hz, rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(rro.values, [o.amplitude_m * np.exp(1j * np.radians(o.phase_deg)) for o in r.orders],
                                   rtol=1e-10)
    # the CSV of each step's NRRO spectra: the live /runout's, bit for bit
    from hdd_spindle_sim.rig.replay import RUNOUT_SPECTRA_CSV, nrro_spectrum_csv_name

    for step in live_runout(out / "bag"):
        data = np.loadtxt(tmp_path / "replay" / RUNOUT_SPECTRA_CSV / nrro_spectrum_csv_name(step), delimiter=",",
                          skiprows=1)
        assert np.array_equal(data[:, 0], step.results[0].nrro_spectrum_frequency_hz)
        for k, r in enumerate(step.results):
            assert np.array_equal(data[:, 1 + k], r.nrro_spectrum_m)


def test_the_rerun_view_shows_each_steps_runout(run, tmp_path):
    """rig.rrd's runout entities (tests/rrd_read.py reads them back): per sensor the RRO curve of the
    last step against the rotor angle (the live /runout's averaged revolution), the 3-sigma NRRO and
    the 1x RRO per step on sim time and on the speed_rpm timeline (the report's numbers), and the NRRO
    against time within each step's record, bounded by the step's NRRO p-p (|x - mean| <= spread)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import rrd_read
    from hdd_spindle_sim.config import load_config as load
    from hdd_spindle_sim.rig.replay import live_runout
    from hdd_spindle_sim.rig.rerun_export import bag_to_rrd
    from hdd_spindle_sim.rig.rerun_runout_view import rro_frame

    out, report = run
    rrd = rrd_read.read(bag_to_rrd(out / "bag", tmp_path / "view.rrd"))
    assert rrd_read.verify(tmp_path / "view.rrd").returncode == 0
    steps = live_runout(out / "bag")
    cfg = load(EXAMPLE2, TWO_STEPS)
    frame = rro_frame(cfg, assemble_spindle(cfg))
    rows = {(r["speed_rpm"], r["sensor"]): r for r in report["runout"]}
    for k, sensor in enumerate(("ldv_axial", "probe_x", "probe_y")):
        strips = [b for b in rrd[f"/runout/rro/{sensor}"] if "LineStrips2D:strips" in b.schema.names]
        last = strips[-1].column("LineStrips2D:strips").to_pylist()[-1][0]
        angle, rro_nm = rrd_read.plot_to_data(frame, last)
        want = steps[-1].results[k].rro_m
        np.testing.assert_allclose(angle, 360.0 * np.arange(len(want) + 1) / len(want), atol=1e-4 * 360)
        np.testing.assert_allclose(rro_nm, 1e9 * np.append(want, want[0]), atol=1e-5 * np.ptp(frame.y_range))
        for path, value in (("nrro_3sigma_nm", lambda r: r["nrro_3sigma_m"]),
                            ("rro_1x_nm", lambda r: r["orders"][0]["amplitude_m"])):
            batches = rrd[f"/runout/{path}/{sensor}"]
            t, v = rrd_read.series(batches)
            assert t == pytest.approx([s.t_end_s for s in steps], abs=1e-9)
            assert v.tolist() == [1e9 * value(rows[(rpm, sensor)]) for rpm in (7200.0, 7215.0)]
            rpm = np.concatenate([b.column("speed_rpm").to_numpy() for b in batches if "speed_rpm" in b.schema.names])
            assert sorted(rpm.tolist()) == [7200, 7215]
        t, v = rrd_read.series(rrd[f"/runout/nrro_nm/{sensor}"])
        spin = [rpm / 60.0 for rpm in (7200.0, 7215.0)]
        for step, f in zip(steps, spin):
            inside = (t > step.t_end_s - 34 / f) & (t <= step.t_end_s)
            assert inside.sum() > 2 * 32 * 8 * 0.9     # min and max of 8 bins per revolution, 32 revolutions
            assert np.max(np.abs(v[inside])) <= 1e9 * rows[(step.results[k].speed_rpm, sensor)]["nrro_peak_to_peak_m"]
            assert np.ptp(v[inside]) > 0.5 * 1e9 * rows[(step.results[k].speed_rpm, sensor)]["nrro_3sigma_m"]
        assert t.size == inside.sum() + ((t > steps[0].t_end_s - 34 / spin[0]) & (t <= steps[0].t_end_s)).sum()
