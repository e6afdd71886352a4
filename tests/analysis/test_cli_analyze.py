"""`hdd-spindle-rig analyze BAG --out DIR --uff --csv`: the offline replay from the command line, with the FRF
exports read back by an independent reader (pyuff) and the csv module."""

import csv

import numpy as np
import pytest

from hdd_spindle_sim.cli import main

from .test_replay import offline_bag  # noqa: F401  (the shared offline bag fixture)


def test_analyze_exports_uff58_and_csv(offline_bag, tmp_path, capsys):  # noqa: F811
    pyuff = pytest.importorskip("pyuff", reason="pyuff is installed by tools/setup.sh")
    path, expected = offline_bag
    assert main(["analyze", str(path), "--out", str(tmp_path), "--uff", "--csv"]) == 0
    assert f"{len(expected)} step FRFs" in capsys.readouterr().out
    sets = [s for s in pyuff.UFF(str(tmp_path / "frfs.uff")).read_sets() if s["func_type"] == 4]
    assert len(sets) == len(expected)
    by_speed = sorted(expected, key=lambda s: s.speed_rad_s)
    for data, step in zip(sets, by_speed):
        h = step.estimate.H[0, 0]
        np.testing.assert_allclose(data["data"], h, rtol=1e-9, atol=1e-12 * np.abs(h).max())
    files = sorted((tmp_path / "csv").glob("step_*.csv"))
    assert len(files) == len(expected)
    with open(files[0], newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["frequency_hz", "real_m_per_n", "imag_m_per_n"]
    step0 = min(expected, key=lambda s: s.step_index)
    assert float(rows[1 + 10][1]) == step0.estimate.H[0, 0, 10].real


def test_analyze_rejects_a_bad_topic_option_and_writes_nothing(offline_bag, tmp_path, capsys):  # noqa: F811
    path, _ = offline_bag
    out = tmp_path / "out"
    assert main(["analyze", str(path), "--out", str(out), "--topic", "speed=/x"]) == 2
    assert capsys.readouterr().err.strip() == ("hdd-spindle-rig: error: --topic 'speed=/x': must be KIND=/topic "
                                               "with KIND one of force, ldv, state, status")
    assert not out.exists()


def test_analyze_frf_options_reach_the_analysis(offline_bag, tmp_path, capsys):  # noqa: F811
    """--window/--impacts-per-step/--exponential-end-value set the replay's FRF settings (report.json says so,
    and the FRFs carry the window's time constant: (n_record - 1) / fs / ln(1/0.05)); a bad value is one
    line naming the setting, exit 2."""
    import json

    path, expected = offline_bag
    out = tmp_path / "out"
    assert main(["analyze", str(path), "--out", str(out), "--window", "force_exponential",
                 "--exponential-end-value", "0.05", "--impacts-per-step", "1", "--no-modal-fit"]) == 0
    settings = json.loads((out / "report.json").read_text())["frf_settings"]
    assert (settings["window"], settings["impacts_per_step"], settings["exponential_end_value"]) == \
        ("force_exponential", 1, 0.05)
    from hdd_spindle_sim.rig.replay import bag_config

    n_record = round(bag_config(path).sweep.record_length_s * 16384.0)
    assert settings["exponential_tau_s"] == pytest.approx((n_record - 1) / 16384.0 / np.log(20.0), rel=1e-6)
    capsys.readouterr()
    assert main(["analyze", str(path), "--out", str(tmp_path / "bad"), "--exponential-end-value", "2"]) == 2
    assert capsys.readouterr().err.strip() == ("hdd-spindle-rig: error: frf.exponential_end_value=2: "
                                               "must be > 0 and < 1")


def test_n_averages_is_a_deprecated_name_of_impacts_per_step(offline_bag, tmp_path, capsys):  # noqa: F811
    """--n-averages N still sets impacts_per_step, with a one-line warning; given beside a different
    --impacts-per-step it is refused (one line, exit 2, nothing written)."""
    import json

    path, _ = offline_bag
    assert main(["analyze", str(path), "--out", str(tmp_path / "a"), "--n-averages", "1", "--no-modal-fit"]) == 0
    assert json.loads((tmp_path / "a" / "report.json").read_text())["frf_settings"]["impacts_per_step"] == 1
    err = capsys.readouterr().err
    assert "hdd-spindle-rig: warning: option --n-averages is deprecated: use --impacts-per-step (the same setting)" \
        in err
    assert main(["analyze", str(path), "--out", str(tmp_path / "b"), "--n-averages", "1",
                 "--impacts-per-step", "2"]) == 2
    assert capsys.readouterr().err.strip().endswith(
        "hdd-spindle-rig: error: --n-averages='1': a deprecated name of --impacts-per-step='2'; give "
        "--impacts-per-step only")
    assert not (tmp_path / "b").exists()


def test_analyze_options_are_the_frf_settings(capsys):
    """One option per FrfSettings field, with the setting's choices; the deprecated alias beside it."""
    from hdd_spindle_sim.cli.commands import build_parser
    from hdd_spindle_sim.config.frf_settings import SETTING_FIELDS

    analyze = build_parser()._subparsers._group_actions[0].choices["analyze"]
    options = {a.option_strings[0]: a for a in analyze._actions if a.option_strings}
    for f in SETTING_FIELDS:
        option = ("--no-" if f.default is True else "--") + f.name.replace("_", "-")
        assert options[option].dest == f.name
        assert options[option].choices == f.metadata["choices"]
    assert options["--window"].choices == ("rectangular", "force_exponential")
    assert options["--estimator"].choices == ("H1", "H2", "Hv")
    assert options["--n-averages"].dest == "n_averages"
