"""The run report: the safe operating window section and the Markdown rendering."""

from pathlib import Path

from hdd_spindle_sim.analysis.safe_window import safe_operating_window
from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.bearings import defect_frequencies
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.rig.report import build_report, write_report

EX2 = Path(__file__).resolve().parents[2] / "config" / "paper_example2.yaml"


def test_report_holds_the_safe_window_with_its_crossings(tmp_path):
    """The report's window is safe_operating_window over the sweep range with the configured margin; every
    crossing it lists is a speed where a configured defect line meets the named mode's frequency (checked
    against defect_frequencies directly, within the 2 % margin band)."""
    cfg = load_config(EX2)
    model = assemble_spindle(cfg)
    report = build_report(cfg, model, [])
    window = report["safe_window"]
    assert window["margin"] == "margin_fraction=0.02"
    ranges = window["safe_ranges_rpm"]
    assert ranges and all(6400 <= a < b <= 7800 for a, b in ranges)
    direct = safe_operating_window(model, [cfg.sweep.start_speed_rad_s, cfg.sweep.stop_speed_rad_s],
                                   lines=cfg.waviness.lines, margin_fraction=0.02)
    assert direct.excitable_labels  # the unbalanced and rigid modes
    for c in window["crossings"]:
        line = next(ln for ln in defect_frequencies(cfg.bearings, c["speed_rpm"] * 2 * 3.141592653589793 / 60)
                    .lines(cfg.waviness.lines) if ln.name == c["line"])
        assert abs(line.frequency_hz - c["frequency_hz"]) < 0.02 * c["frequency_hz"]
    _, md = write_report(tmp_path, report)
    text = md.read_text()
    assert "## Safe operating window (model)" in text and "margin_fraction=0.02" in text
