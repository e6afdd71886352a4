"""Tests of hdd_spindle_sim.rig.rerun_export (a rig bag -> rig.rrd) and ``hdd-spindle-rig view``.

References: the samples written into the bag (the view's force series must hold every sample of each
hit exactly, its peak the configured 0.1 N, Yang & Chen 2002 Sec. 6.1) and its FRFs (the waterfall's
pixels); rclpy's and the pure-Python CDR decoders must give the same file content; ``rerun rrd
verify`` for the footer.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from analysis._offline_rig import short_config, write_offline_bag  # noqa: E402
from hdd_spindle_sim.errors import BagError  # noqa: E402
from hdd_spindle_sim.io.bag import read_bag  # noqa: E402
from hdd_spindle_sim.rig import rerun_export  # noqa: E402
from hdd_spindle_sim.rig.rerun_export import bag_to_rrd  # noqa: E402

from rrd_read import expected_waterfall, read as _read, series as _series, verify as _verify  # noqa: E402
from rrd_read import waterfall_panel  # noqa: E402


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    config = short_config(records_s=0.05, speeds_rpm=(0.0, 5850.0))
    path = tmp_path_factory.mktemp("bag") / "bag"
    write_offline_bag(path, config, with_frf=True)
    return path, config


def _force(path):
    t, f = _series(_read(path)["/force/force_n"])
    return t, f


def test_view_of_a_bag_holds_every_hit_sample(bag, tmp_path):
    """The force series of the .rrd: every sample it holds equals the bag's, and each hit's peak is there."""
    path, config = bag
    out = bag_to_rrd(path, tmp_path / "rig.rrd")
    assert out == tmp_path / "rig.rrd" and not (tmp_path / "rig.rrd.tmp").exists()
    assert _verify(out).returncode == 0
    force = np.concatenate([np.asarray(m.force_n) for t, _, m in read_bag(path, ["/hammer/force"])])
    t, f = _force(out)
    k = np.rint(t * config.vibrometer.sample_rate_hz).astype(int)
    np.testing.assert_array_equal(f, force[k])
    assert f.max() == force.max() == pytest.approx(config.hammer.peak_force_n, rel=0.02)
    assert "/campbell/model/mode_00" in _read(out)     # its content: tests/rig/test_rerun_view.py


def test_waterfall_of_a_bag_shows_the_frfs_the_bag_holds(bag, tmp_path):
    """Reference: the bag's /frf messages. Pixel (i, j) of the waterfall is 20 log10 |H| of the i-th
    fastest step's FRF at its j-th line on the 60 dB colour scale (within two of its 256 levels),
    placed at that step's speed and that line's frequency."""
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.rerun_layout import view_frames

    path, config = bag
    out = bag_to_rrd(path, tmp_path / "rig.rrd", frames_per_impact=0)
    steps = [(m.speed_rad_s, np.asarray(m.frequency_hz),
              np.asarray(m.response_real_m_per_n) + 1j * np.asarray(m.response_imag_m_per_n))
             for _, _, m in read_bag(path, ["/frf"])]
    assert len(steps) >= 2
    frame = view_frames(config, assemble_spindle(config)).waterfall
    levels, rpm, f = waterfall_panel(_read(out)["/waterfall/image"], frame)
    np.testing.assert_allclose(f, steps[0][1][:f.size], atol=1e-2)
    assert f[-1] <= frame.x_range[1] < steps[0][1][f.size]         # the band of the plot, every line of it
    expect, expect_rpm = expected_waterfall(steps, f.size)
    np.testing.assert_allclose(rpm, expect_rpm, atol=1e-2)
    assert levels.shape == expect.shape and np.abs(levels - expect).max() <= 2.0


def test_rclpy_and_python_decoders_give_the_same_view(bag, tmp_path):
    """The fast path (rclpy's deserializer, nodes/_bag_decode) and read_bag's schema decoder feed the
    same messages: the two files hold the same series."""
    pytest.importorskip("rclpy")
    from hdd_spindle_sim.nodes._bag_decode import ros_messages

    path, _ = bag
    assert ros_messages(path, rerun_export.rig_topics(path)) is not None   # the fast path is taken
    fast = bag_to_rrd(path, tmp_path / "fast.rrd", decoder=ros_messages)
    slow = bag_to_rrd(path, tmp_path / "slow.rrd")
    for a, b in zip(_force(fast), _force(slow)):
        np.testing.assert_array_equal(a, b)
    ta, la = _series(_read(fast)["/ldv/displacement_um"])
    tb, lb = _series(_read(slow)["/ldv/displacement_um"])
    np.testing.assert_array_equal(ta, tb)
    np.testing.assert_array_equal(la, lb)


def test_a_bag_without_rig_topics_is_refused_and_nothing_is_written(tmp_path):
    from hdd_spindle_sim.io.bag import BagWriter

    path = tmp_path / "other"
    with BagWriter(path) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write_message("/chatter", {"data": "hi"}, log_time_ns=1)
    with pytest.raises(BagError, match=r"^bag path=.*: no custom_data config_text|none of /ldv"):
        bag_to_rrd(path, tmp_path / "rig.rrd")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other"]


@pytest.mark.parametrize("args, expect", [
    (["/nonexistent/bag", "--out", "OUT/v.rrd"], "bag path='/nonexistent/bag': does not exist"),
    (["BAG", "--out", "OUT/v.rrd", "--detail-s", "0"], "--detail-s='0': must be > 0"),
    (["BAG", "--out", "OUT/v.rrd", "--frames-per-impact", "-1"], "--frames-per-impact='-1': must be a whole number"),
    (["BAG", "--out", "/proc/nope/v.rrd"], "--out='/proc/nope/v.rrd': not writable"),
])
def test_view_cli_errors_are_one_line(bag, tmp_path, args, expect):
    """Bad input to ``hdd-spindle-rig view``: exit 2, one line naming the option, no file."""
    out = tmp_path / "out"
    out.mkdir()
    args = [str(bag[0]) if a == "BAG" else a.replace("OUT", str(out)) for a in args]
    proc = subprocess.run([sys.executable, "-m", "hdd_spindle_sim", "view", *args], capture_output=True, text=True,
                          timeout=120)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and expect in lines[0], proc.stderr
    assert list(out.iterdir()) == []


def test_view_cli_writes_the_file(bag, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hdd_spindle_sim", "view", str(bag[0]), "--out",
                           str(tmp_path / "v.rrd"), "--frames-per-impact", "0", "--no-progress"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert _verify(tmp_path / "v.rrd").returncode == 0
    assert Path(tmp_path / "v.rrd").stat().st_size > 10_000


def test_a_closed_bag_gives_the_same_view_from_its_summary_sections(bag, tmp_path):
    """bag_to_rrd(bag_closed=True) takes the topics and the end time from the files' summary sections
    (the launcher's export, after the recorder closed the bag). Reference: the view from a first pass
    over the data (bag_closed=False): the same entities, the same force and LDV series."""
    path, _ = bag
    closed = _read(bag_to_rrd(path, tmp_path / "closed.rrd", bag_closed=True))
    passed = _read(bag_to_rrd(path, tmp_path / "pass.rrd", bag_closed=False))
    assert sorted(closed) == sorted(passed) and "/waterfall/image" in closed
    for entity in ("/force/force_n", "/ldv/displacement_um"):
        for a, b in zip(_series(closed[entity]), _series(passed[entity])):
            np.testing.assert_array_equal(a, b)


def _model_plots(config):
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.rerun_layout import view_frames
    from hdd_spindle_sim.rig.rerun_model_plots import model_plot_products

    model = assemble_spindle(config)
    frames = view_frames(config, model)
    return model, frames, model_plot_products(config, model, frames.rpm_range, frames.f_max_hz)


def test_model_plots_from_a_source_are_taken_for_their_key_only(bag):
    """ModelPlots takes products computed elsewhere when their key is its config, speed range and
    f_max_hz (a marked copy comes back as sent), and computes its own otherwise: another key, none
    sent. Reference: what ModelPlots computes with no source; model_plot_products gives the same."""
    from hdd_spindle_sim.rig.rerun_model_plots import ModelPlots

    _, config = bag
    model, frames, sent = _model_plots(config)
    args = (config, model, frames.rpm_range, frames.f_max_hz)
    own = ModelPlots(*args).result()
    assert sorted(own) == sorted(sent["plots"]) == ["bearing", "branches", "rpm", "window"]
    np.testing.assert_array_equal(sent["plots"]["rpm"], own["rpm"])
    assert sent["plots"]["branches"].keys() == own["branches"].keys()
    for key, f in own["branches"].items():
        np.testing.assert_array_equal(sent["plots"]["branches"][key], f)
    assert sent["plots"]["window"] == own["window"]
    marked = {"key": sent["key"], "plots": {**sent["plots"], "rpm": sent["plots"]["rpm"] + 1.0}}
    np.testing.assert_array_equal(ModelPlots(*args, given=lambda: marked).result()["rpm"], own["rpm"] + 1.0)
    other = {"key": (config, frames.rpm_range, frames.f_max_hz + 1.0), "plots": marked["plots"]}
    for given in (lambda: other, lambda: None):
        np.testing.assert_array_equal(ModelPlots(*args, given=given).result()["rpm"], own["rpm"])


@pytest.mark.parametrize("send", ["marked", "none"])
def test_export_process_takes_the_model_plots_sent_on_its_stdin(bag, tmp_path, send):
    """The launcher's export process (start_export with model_plots_stdin) draws the Campbell bearing
    lines it is sent (a line renamed in the products shows under its new name); when its stdin closes
    with nothing sent (send_model_plots without a model) it computes them itself, as without the pipe."""
    import pickle

    from hdd_spindle_sim.rig.rerun_export import send_model_plots, start_export

    path, config = bag
    _, _, products = _model_plots(config)
    name, line = products["plots"]["bearing"][0]
    products["plots"]["bearing"][0] = ("sent_by_launcher", line)
    out = tmp_path / "rig.rrd"
    proc = start_export(path, out, closed=True, model_plots_stdin=True)
    if send == "marked":
        proc.stdin.write(pickle.dumps(products))
        proc.stdin.close()
    else:
        send_model_plots(proc, config, None, None)
    assert proc.wait(timeout=300) == 0
    entities = _read(out)
    assert ("/campbell/bearing/sent_by_launcher" in entities) == (send == "marked")
    assert (f"/campbell/bearing/{name}" in entities) == (send == "none")


def test_sending_model_plots_to_an_export_that_has_gone_is_quiet(bag):
    """The launcher's model work may send after its export was stopped (its pipe closed by the
    launcher) or after the export ended by itself (a broken pipe): neither raises, both pipes closed."""
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.rerun_export import send_model_plots

    _, config = bag
    model = assemble_spindle(config)
    stopped = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], stdin=subprocess.PIPE)
    stopped.stdin.close()
    stopped.terminate()
    ended = subprocess.Popen([sys.executable, "-c", "pass"], stdin=subprocess.PIPE)
    for proc in (stopped, ended):
        proc.wait(timeout=60)
        send_model_plots(proc, config, model, None)
        assert proc.stdin.closed


def _sent_step_models(path, config, rename=None):
    """What the launcher sends after its report (send_step_models): each step of the bag's /frf with its
    model modes and FRF peaks (report.step_models); ``rename``: step index whose first label is renamed."""
    import dataclasses

    from hdd_spindle_sim.io.msg_codec import decode_frf
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.report import step_models

    frfs = [decode_frf(m) for _, _, m in read_bag(path, ["/frf"])]
    models = step_models(assemble_spindle(config), frfs)
    if rename is not None:
        m = models[rename]
        labels = ("sent_by_launcher",) + tuple(m.modes.labels[1:])
        models[rename] = dataclasses.replace(m, modes=dataclasses.replace(m.modes, labels=labels))
    return models


def _rows(batches, column):
    """``[(sim_time [ns], value), ...]`` of ``column`` in an entity's record batches, sorted by time."""
    out = []
    for b in batches:
        if column in b.schema.names and "sim_time" in b.schema.names:
            out += zip(b.column("sim_time").cast("int64").to_pylist(), b.column(column).to_pylist())
    return sorted(out, key=lambda row: row[0])


FRF_PANEL = {"/frf/magnitude/model_modes": ("LineStrips2D:labels", "LineStrips2D:strips", "LineStrips2D:colors"),
             "/frf/magnitude/measured": ("LineStrips2D:strips",), "/frf/coherence/measured": ("LineStrips2D:strips",),
             "/campbell/cursor_peaks": ("Points2D:positions",), "/log/steps": ("TextLog:text",)}


def test_step_models_from_the_report_give_the_same_frf_panels(bag, tmp_path):
    """Reference: the view that solves each step's modes and finds its FRF peaks itself. Taking the
    report's (report.step_models: every mode at the step's speed, the peaks at any frequency, both cut
    here at the view's band) gives the same FRF panels, row for row: mode lines, labels, colours, the
    curves, the Campbell cursor's peaks and the log lines."""
    path, config = bag
    own = _read(bag_to_rrd(path, tmp_path / "own.rrd"))
    models = _sent_step_models(path, config)
    sent = _read(bag_to_rrd(path, tmp_path / "sent.rrd", step_models_from=lambda: (config, [
        (m.step_index, m.speed_rad_s, m.modes.frequency_hz, m.modes.labels, m.peak_indices) for m in models])))
    for entity, columns in FRF_PANEL.items():
        for column in columns:
            rows = _rows(own[entity], column)
            assert rows and _rows(sent[entity], column) == rows, (entity, column)


def test_export_process_takes_the_step_models_sent_on_its_stdin(bag, tmp_path):
    """The launcher's export process takes the step models sent after the model plots
    (send_model_plots(more=True), then send_step_models): a label renamed in the first step's shows
    in that step's FRF panel only; the reader thread takes the pickles as they come, so a send larger
    than the pipe's buffer does not wait for the export."""
    from hdd_spindle_sim.model.spindle import assemble_spindle
    from hdd_spindle_sim.rig.rerun_export import send_model_plots, send_step_models, start_export

    path, config = bag
    models = _sent_step_models(path, config, rename=0)
    out = tmp_path / "rig.rrd"
    proc = start_export(path, out, closed=True, model_plots_stdin=True)
    send_model_plots(proc, config, assemble_spindle(config), None, more=True)
    assert not proc.stdin.closed
    send_step_models(proc, config, models)
    assert proc.stdin.closed and proc.wait(timeout=300) == 0
    labels = [row[1] for row in _rows(_read(out)["/frf/magnitude/model_modes"], "LineStrips2D:labels")]
    assert len(labels) == len(models) >= 2
    assert labels[0][0].startswith("sent_by_launcher ")
    assert all("sent_by_launcher" not in label for step in labels[1:] for label in step)


def test_the_export_process_without_pandas_writes_the_same_view(bag, tmp_path):
    """The export process leaves pandas unimportable (nodes/_bag_decode.without_pandas: pyarrow's shim
    imported it on rerun's first list): in a process like it, rerun warns of nothing (a warning is an
    error here; ``sys.modules["pandas"] = None`` made rerun drop the blueprint's time ranges), pandas
    stays out, and the file is the one written where pandas is importable (``rerun rrd compare``)."""
    pytest.importorskip("rclpy")
    from rrd_read import ENV, RERUN_CLI

    if RERUN_CLI is None:
        pytest.skip("rerun CLI not found beside the interpreter or on PATH")
    path, _ = bag
    with_pandas = bag_to_rrd(path, tmp_path / "with_pandas.rrd", bag_closed=True)
    code = ("import sys, warnings; warnings.simplefilter('error')\n"
            "from hdd_spindle_sim.nodes._bag_decode import without_pandas\n"
            "without_pandas()\n"
            "from hdd_spindle_sim.rig.rerun_export import bag_to_rrd\n"
            f"bag_to_rrd({str(path)!r}, {str(tmp_path / 'without.rrd')!r}, bag_closed=True)\n"
            "assert 'pandas' not in sys.modules\n"
            "try:\n    import pandas\nexcept ModuleNotFoundError:\n    print('no pandas')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "no pandas"
    same = subprocess.run([RERUN_CLI, "rrd", "compare", "--unordered", str(with_pandas), str(tmp_path / "without.rrd")],
                          capture_output=True, text=True, env=ENV, timeout=120)
    assert same.returncode == 0, same.stdout[-2000:] + same.stderr[-2000:]
