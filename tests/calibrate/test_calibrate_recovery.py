"""``hdd-spindle-rig calibrate``: known parameters recovered from rig bags simulated with perturbed values.

Reference: the values the bag was simulated with (the rig's own physics, SpindleSimulator, through
the offline rig of tests/analysis/_offline_rig.py, LDV noise floor and bearing waviness on). The fit
never sees them: the bag records the nominal Example 2 config, and the calibration starts from
config/paper_example2.yaml. Bearing radial and axial stiffness and the disk density must come back
within 1 %, the disk modal damping within 10 %; the disk pitch, which moves the bearing-excitable
modes by less than 0.2 Hz between 2 and 4 mm (docs/paper_comparison.md), must be reported as not
identifiable. Accurate FRF settings: 1 s records (1 Hz lines), one hit, three speeds.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis._offline_rig import write_offline_bag
from hdd_spindle_sim.calibrate import calibrate
from hdd_spindle_sim.calibrate.measured import load_measurement
from hdd_spindle_sim.cli import main
from hdd_spindle_sim.config import load_config

CONFIG = "config/paper_example2.yaml"
TRUTH = {"bearings.radial_stiffness_n_m": 3.24e7,    # +8 %
         "bearings.axial_stiffness_n_m": 2.25e7,     # -10 %
         "disk.density_kg_m3": 2781.0,               # +3 %
         "disk.modal_damping_ratio": 0.007}          # +40 %
TOLERANCE = {"bearings.radial_stiffness_n_m": 0.01, "bearings.axial_stiffness_n_m": 0.01,
             "disk.density_kg_m3": 0.01, "disk.modal_damping_ratio": 0.10}
SETTINGS = ["sweep.start_speed_rpm=6400", "sweep.stop_speed_rpm=7800", "sweep.step_speed_rpm=700",
            "sweep.record_length_s=1.0", "sweep.impacts_per_step=1", "sweep.ramp_rate_rpm_per_s=1e6"]


@pytest.fixture(scope="module")
def perturbed_bag(tmp_path_factory):
    nominal = load_config(CONFIG, SETTINGS)
    truth = load_config(CONFIG, SETTINGS + [f"{k}={v!r}" for k, v in TRUTH.items()])
    assert truth.waviness.enabled and truth.vibrometer.noise_floor_m > 0
    path = tmp_path_factory.mktemp("calibrate") / "bag"
    write_offline_bag(path, truth, recorded_config=nominal, with_frf=True)
    return path


def _assert_recovered(parameters: dict) -> None:
    for key, truth in TRUTH.items():
        e = parameters[key]
        assert e["identifiable"] and not e["bound_hit"], (key, e)
        assert abs(e["fitted"] / truth - 1.0) < TOLERANCE[key], (key, e["fitted"], truth)
        assert 0.0 < e["standard_error"] < 0.5 * TOLERANCE[key] * truth, (key, e)


def _assert_outputs_hold_the_fit(out, payload: dict) -> None:
    """What ``calibrate --out`` wrote, for content: calibration.json is the printed payload; fitted.yaml
    loads and holds every fitted value (and the pitch it could not fit, unchanged), each with its
    comment's numbers; report.md's parameter table holds the same numbers (6 significant digits), so
    each is within its tolerance of the truth; every residual group's rms dropped; the fitted model's
    safe operating window is the truth's (the report's own function, rig/report.py, on the config
    with the true values: the same ranges within 5 rpm; measured 0.16 rpm, while the initial model's
    edges are 74-109 rpm off)."""
    import re

    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.report import safe_window_section

    assert json.loads((out / "calibration.json").read_text()) == payload
    parameters = payload["parameters"]
    fitted = load_config(out / "fitted.yaml")
    text = (out / "fitted.yaml").read_text()
    for key, truth in TRUTH.items():
        section, name = key.split(".")
        e = parameters[key]
        assert getattr(getattr(fitted, section), name) == e["fitted"], key
        note = re.search(rf"^  {name}: \S+  # fitted: (\S+) \+- (\S+) \(1 sigma\), initial (\S+)$", text, re.M)
        assert note, (key, text)
        assert [float(x) for x in note.groups()] == pytest.approx(
            [e["fitted"], e["standard_error"], e["initial"]], rel=5e-2), (key, note.group(0))
        assert float(note.group(1)) == pytest.approx(e["fitted"], rel=1e-5), key
    assert fitted.stack.pitch_m == 0.003 and "pitch_m: 0.003  # NOT identified" in text
    report = (out / "report.md").read_text()
    assert "initial model" in report and "fitted model" in report and "not identifiable" in report
    for key, truth in TRUTH.items():
        row = re.search(rf"^\| {re.escape(key)} \| (\S+) \| (\S+) \| (\S+) \| (\S+) to (\S+) \| no \|$",
                        report, re.M)
        assert row, (key, report)
        initial, value, _, low, high = (float(x) for x in row.groups())
        assert [low, high] == pytest.approx(parameters[key]["interval_95"], rel=1e-5), key
        assert value == pytest.approx(parameters[key]["fitted"], rel=1e-5), key
        assert initial == pytest.approx(parameters[key]["initial"], rel=1e-5), key
        assert abs(value / truth - 1.0) < TOLERANCE[key], (key, value, truth)
    for group, after in payload["rms_fitted"].items():
        assert after < payload["rms_initial"][group], (group, after, payload["rms_initial"][group])
    truth_config = load_config(CONFIG, [f"{k}={v!r}" for k, v in TRUTH.items()])
    truth_window = safe_window_section(truth_config, assemble_spindle(truth_config))["safe_ranges_rpm"]
    fitted_window = payload["safe_window_fitted"]["safe_ranges_rpm"]
    assert len(fitted_window) == len(truth_window) >= 1, (fitted_window, truth_window)
    np.testing.assert_allclose(fitted_window, truth_window, rtol=0, atol=5.0)


def test_cli_recovers_the_parameters_from_a_bag_and_reports_the_pitch_unidentifiable(perturbed_bag, tmp_path,
                                                                                     capsys):
    out = tmp_path / "cal"
    assert main(["calibrate", CONFIG, "--measured", str(perturbed_bag), "--fit",
                 ",".join(TRUTH) + ",stack.pitch_m=0.002:0.004", "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["source"] == "bag /frf" and payload["n_speeds"] == 3
    # the commanded speeds as written in the config (the plain rad/s -> rpm round trip gives 7800.000000000001)
    assert payload["speed_rpm"] == [6400.0, 7100.0, 7800.0]
    for e in payload["parameters"].values():
        assert {"initial", "fitted", "standard_error", "bound_hit"} <= set(e)
    _assert_recovered(payload["parameters"])
    pitch = payload["parameters"]["stack.pitch_m"]
    assert pitch["fitted"] is None and pitch["standard_error"] is None and not pitch["identifiable"]
    assert payload["unidentifiable"] == ["stack.pitch_m"] and "flat" in pitch["reason"]
    _assert_outputs_hold_the_fit(out, payload)
    for png in ("waterfall_overlay.png", "campbell_overlay.png", "residuals.png"):
        assert (out / png).stat().st_size > 10_000, png
    corr = np.array(payload["correlation"]["matrix"][0][:4], dtype=float)
    assert corr[0] == pytest.approx(1.0) and np.all(np.abs(corr) <= 1.0 + 1e-12)


def test_the_same_from_the_uff58_and_csv_that_analyze_exports(perturbed_bag, tmp_path):
    pytest.importorskip("pyuff", reason="pyuff is installed by tools/setup.sh")
    exported = tmp_path / "analyzed"
    assert main(["analyze", str(perturbed_bag), "--out", str(exported), "--uff", "--csv"]) == 0
    live = load_measurement(perturbed_bag).waterfall
    csv = load_measurement(exported / "csv").waterfall
    assert np.array_equal(csv.H, live.H) and np.allclose(csv.speed_rad_s, live.speed_rad_s, rtol=1e-4)
    replay = load_measurement(perturbed_bag, topics={"frf": "/no_frf_here"})
    assert replay.source == "bag replay" and np.array_equal(replay.waterfall.H, live.H)
    cal = calibrate(load_config(CONFIG), exported / "frfs.uff", ",".join(TRUTH))
    assert cal.measurement.source == "uff58"
    _assert_recovered({e.key: e.as_dict() for e in cal.fit.estimates})


def test_the_analytic_jacobian_equals_central_differences_of_the_residual(perturbed_bag):
    """Reference: central differences of the residual itself (steps 2e-4 and 1e-4 of the scaled
    parameters, Richardson-extrapolated), on the pass-2 kind of residual (poles and FRF bands), away
    from the start point, for every kind of parameter the recovery fits: two bearing stiffnesses (linear in K), the density (M^-1), the modal
    damping (D) and the pitch (the stack's geometry). Measured column errors: 5e-9 to 1e-6, and 8e-6 for
    the pitch, whose column is almost zero outside the few modes it moves (rounding in the matrices'
    forward step)."""
    from hdd_spindle_sim.calibrate.bands import resonance_bands
    from hdd_spindle_sim.calibrate.parameters import ParameterSpace, parse_fit_keys
    from hdd_spindle_sim.calibrate.poles import identify_poles
    from hdd_spindle_sim.calibrate.residuals import CalibrationResidual

    config = load_config(CONFIG)
    space = ParameterSpace(config, parse_fit_keys(",".join(TRUTH) + ",stack.pitch_m=0.002:0.004", config))
    measurement = load_measurement(perturbed_bag)
    wf, tau = measurement.waterfall, measurement.exponential_tau_s
    model = CalibrationResidual(space, wf, [], poles=None, kinds=(), max_frequency_hz=1.0).model(space.x0)
    bands = resonance_bands(wf, model, min_frequency_hz=1.0, max_frequency_hz=2500.0)
    poles = identify_poles(wf, model, bands, max_frequency_hz=3750.0, exponential_tau_s=tau)
    residual = CalibrationResidual(space, wf, bands, poles=poles, kinds=("poles", "frf"), max_frequency_hz=3750.0,
                                   exponential_tau_s=tau)
    assert len(poles) > 10 and len(bands) > 10
    x = space.x0 * np.array([1.03, 0.95, 1.01, 1.2, 1.1])
    jac = residual.jacobian(x)
    assert jac.shape == (len(residual(x)), len(x))
    for k, key in enumerate(space.keys):
        step = np.zeros(len(x))
        step[k] = 2e-4 * max(1.0, abs(x[k]))
        wide, narrow = ((residual(x + h) - residual(x - h)) / (2 * h[k]) for h in (step, step / 2))
        central = (4 * narrow - wide) / 3   # Richardson: the h^2 error term cancels
        assert np.linalg.norm(central) > 0, key
        assert np.linalg.norm(jac[:, k] - central) <= 2e-5 * np.linalg.norm(central), key
    # at an upper bound the matrices' step goes inward (a step outside could leave the config's range)
    at_bound = x.copy()
    at_bound[0] = space.upper[0]
    h = np.zeros(len(x))
    h[0] = 1e-4 * at_bound[0]
    one_sided = (3 * residual(at_bound) - 4 * residual(at_bound - h) + residual(at_bound - 2 * h)) / (2 * h[0])
    column = residual.jacobian(at_bound)[:, 0]   # second-order backward difference as the reference
    assert np.linalg.norm(column - one_sided) <= 1e-4 * np.linalg.norm(one_sided)
