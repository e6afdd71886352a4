"""The 95 % intervals of ``calibrate`` hold the truth as often as they claim, and a model that lacks something says so.

References:

* the values each rig was simulated with (SpindleSimulator through the offline rig of
  tests/analysis/_offline_rig.py, independent LDV noise per rig by its seed), never shown to the fit;
* the binomial law: 20 independent intervals of true coverage 95 % hold the truth in 17 or more with
  probability 0.984;
* for the covariance itself, an exact leave-one-cluster-out refit of a linear least-squares
  problem (numpy.linalg.lstsq), which the cluster jackknife equals for a linear model.

The rigs: Example 2 at 5 speeds (6400-7800 rpm), 0.5 s records, three hits per step, the LDV noise
1000 times the configured floor (so that the noise, not the simulated measurement chain's own
0.1 %-level deviation from the analytic receptance, sets the error), fitting both bearing
stiffnesses and the disk density from the config's values.

Cost: the coverage test simulates and fits 20 rigs, about 90 s on the 2-core machine (one of the
suite's slowest tests); the model-form case one rig and one CLI run, about 12 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis._offline_rig import write_offline_bag
from hdd_spindle_sim.calibrate import calibrate
from hdd_spindle_sim.calibrate.uncertainty import MISFIT_CHI2_LIMIT, robust_covariance
from hdd_spindle_sim.config import load_config

CONFIG = "config/paper_example2.yaml"
SETTINGS = ["sweep.start_speed_rpm=6400", "sweep.stop_speed_rpm=7800", "sweep.step_speed_rpm=350",
            "sweep.record_length_s=0.5", "sweep.impacts_per_step=3", "sweep.ramp_rate_rpm_per_s=1e6"]
KEYS = ("bearings.radial_stiffness_n_m", "bearings.axial_stiffness_n_m", "disk.density_kg_m3")


def _rig(path, seed: int, noise: float, model_lacks: tuple[str, ...] = ()):
    """Simulate one rig (``model_lacks``: overrides of the truth the fit is not told of) and calibrate it."""
    nominal = load_config(CONFIG, SETTINGS)
    noisy = [f"vibrometer.noise_floor_m={nominal.vibrometer.noise_floor_m * noise!r}"]
    start = load_config(CONFIG, SETTINGS + noisy)
    truth = load_config(CONFIG, SETTINGS + noisy + [f"seed={seed}", *model_lacks])
    write_offline_bag(path, truth, recorded_config=start, with_frf=True)
    cal = calibrate(start, path, ",".join(KEYS), n_starts=1, n_local=1)
    values = {k: getattr(getattr(truth, k.split(".")[0]), k.split(".")[1]) for k in KEYS}
    return cal, values


def test_the_95_percent_intervals_hold_the_truth_in_17_to_20_of_20_noisy_rigs(tmp_path):
    held = dict.fromkeys(KEYS, 0)
    warnings, chi2 = 0, []
    for seed in range(20):
        cal, truth = _rig(tmp_path / f"bag{seed}", seed, noise=1000.0)
        for e in cal.fit.estimates:
            lo, hi = e.interval_95
            assert e.identifiable and lo < e.fitted < hi, e
            held[e.key] += lo <= truth[e.key] <= hi
        warnings += cal.misfit["model_form_error"]
        chi2.append(cal.misfit["reduced_chi_square"])
    assert all(17 <= n <= 20 for n in held.values()), held
    assert warnings <= 1, warnings   # measured: 0 of 20 (reduced chi-square 1.08-1.26, lag-1 -0.33 to 0.28)
    # the noise reference: with the model right, the FRF residual is the coherence's noise (measured 1.08-1.26)
    assert 0.8 < np.median(chi2) < 1.5, chi2


def test_a_vibrometer_spot_the_model_does_not_know_warns_and_widens_the_intervals_over_the_truth(tmp_path, capsys):
    """The truth's LDV spot sits 20 degrees from the hammer; the model keeps it at the hammer point:
    the residues (mode visibility) change, the frequencies do not."""
    from hdd_spindle_sim.calibrate.calibration import calibrate_command

    cal, truth = _rig(tmp_path / "bag", 0, noise=100.0, model_lacks=("vibrometer.angle_deg=20",))
    misfit = cal.misfit
    assert misfit["model_form_error"] and misfit["reduced_chi_square"] > MISFIT_CHI2_LIMIT
    assert misfit["warning"].startswith("model-form error: reduced chi-square")
    assert misfit["scale_factor"] == pytest.approx(np.sqrt(misfit["reduced_chi_square"]))
    # per speed, at the commanded speeds as written in the config (no 7800.000000000001 from the rpm round trip)
    assert set(misfit["by_speed"]["speed_rpm"]) <= {6400.0, 6750.0, 7100.0, 7450.0, 7800.0}
    assert len(misfit["by_speed"]["speed_rpm"]) == len(misfit["by_speed"]["normalised_residual_rms"]) >= 3
    for e in cal.fit.estimates:
        lo, hi = e.interval_95
        assert lo <= truth[e.key] <= hi, (e.key, truth[e.key], e.interval_95)
        assert e.standard_error > e.iid_standard_error, e
    # the CLI: the warning in one line, the misfit in --json
    start = load_config(CONFIG, SETTINGS + [f"vibrometer.noise_floor_m={1e-9!r}"])
    assert calibrate_command(start, str(tmp_path / "bag"), ",".join(KEYS), str(tmp_path / "out"), topics=None,
                             residuals="poles,frf", n_starts="1", json_output=False) == 0
    out = capsys.readouterr()
    printed = [ln for ln in out.out.splitlines() if "model-form error" in ln]
    assert len(printed) == 1 and printed[0].startswith("WARNING: model-form error"), printed
    assert sum("model-form error" in ln for ln in out.err.splitlines()) == 1, out.err   # the progress line
    assert "misfit: reduced chi-square" in out.out and "95 %:" in out.out
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Misfit" in report and "**Warning**: model-form error" in report


def test_the_cluster_jackknife_equals_leave_one_cluster_out_refits_of_a_linear_problem():
    """For linear least squares, ``delta_b`` is exactly the change of the solution when cluster ``b`` is
    dropped; with the kernel off between clusters the covariance is (G-1)/G sum delta delta^T."""
    rng = np.random.default_rng(3)
    n_clusters, rows, n = 12, 9, 3
    jac = rng.standard_normal((n_clusters * rows, n))
    r = rng.standard_normal(n_clusters * rows)
    band = np.repeat(np.arange(n_clusters), rows)
    beta = np.linalg.lstsq(jac, r, rcond=None)[0]
    r = r - jac @ beta   # the residual at the solution: J^T r = 0
    shifts = []
    for b in range(n_clusters):
        keep = band != b
        shifts.append(-np.linalg.lstsq(jac[keep], r[keep], rcond=None)[0])   # refit of the residual without b
    shifts = np.array(shifts)
    expected = (n_clusters - 1) / n_clusters * shifts.T @ shifts
    track = np.arange(n_clusters)   # every band its own track: no kernel between them
    cov, white, lag, dof = robust_covariance(jac, r, band, track, np.zeros(n_clusters, dtype=np.int64),
                                             np.linalg.inv(jac.T @ jac))
    np.testing.assert_allclose(cov, expected, rtol=1e-10)
    assert lag == 0 and dof == n_clusters - 1 and white.n_pairs == 0
