"""Tests of what hdd_spindle_sim.rig.rerun_view (RigView) writes into an .rrd, and of its layout.

References: the values read back from the .rrd (rerun-sdk's own reader, ``rerun.chunk.RrdReader``)
are compared with the samples that were fed in (the force peak of every hit is the configured 0.1 N,
paper Sec. 6.1), with the min and max of each envelope bin computed directly from the raw samples,
and with the units module's rpm conversion. The 3D view's reconstructed motion at the LDV spot is
compared with the simulator's own LDV output (a separate integration: hammer sub-steps, exact
half-sine). The Campbell panel is compared with the model's eigenvalues at each plotted speed
(``solve.modal.modes``) and the bearing lines of eq. 22-28; the waterfall panel with the FRFs that
were fed in (20 log10 |H| of each step), decoded from the image with matplotlib's colormap table.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.model.bearings import line_frequencies
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import rpm_to_rad_s

rr = pytest.importorskip("rerun")
from hdd_spindle_sim.io import rerun_plots as rp  # noqa: E402
from hdd_spindle_sim.io import rerun_recording as rrec  # noqa: E402
from hdd_spindle_sim.rig import rerun_layout  # noqa: E402

from rrd_read import REPO, expected_waterfall, plot_to_data, read as _read, series as _series  # noqa: E402
from rrd_read import static_value, waterfall_panel  # noqa: E402
from rrd_read import verify as _verify  # noqa: E402


def test_labelled_range_holds_two_power_of_ten_labels():
    """Hand-checked: the time-series views label at multiples of a power of ten only. Example 2's
    padded sweep (6344-7856 rpm) holds one multiple of 1000 and widens to 6000-8000; Example 1's
    (0-12168 rpm) holds 0 and 10000 and stays; a range is never narrowed."""
    assert rerun_layout.labelled_range(6344.0, 7856.0) == (6000.0, 8000.0)
    assert rerun_layout.labelled_range(0.0, 12168.0) == (0.0, 12168.0)
    assert rerun_layout.labelled_range(150.0, 260.0) == (100.0, 300.0)
    assert rerun_layout.labelled_range(5150.0, 5650.0) == (5150.0, 5650.0)
    for lo, hi in ((6344.0, 7856.0), (123.0, 149.0), (0.5, 0.9)):
        a, b = rerun_layout.labelled_range(lo, hi)
        step = 10.0 ** np.floor(np.log10(hi - lo))
        assert a <= lo and b >= hi and np.floor(b / step) - np.ceil(a / step) >= 1


# --------------------------------------------------------------------------- a rig run through RigView

@pytest.fixture(scope="module")
def rig_rrd(tmp_path_factory):
    """Four steps of Example 2 on the simulator (no ROS), logged through RigView, read back."""
    from hdd_spindle_sim.config import load_config
    from hdd_spindle_sim.rig.rerun_view import RigView
    from hdd_spindle_sim.rig.simulator import SpindleSimulator
    from hdd_spindle_sim.solve.frf import frf

    cfg = load_config(REPO / "config" / "paper_example2.yaml")
    sim = SpindleSimulator(cfg)
    path = tmp_path_factory.mktemp("rig") / "rig.rrd"
    rec = rrec.open_recording(path, recording_id="rig-test", handle_sigterm=False,
                              blueprint=rerun_layout.default_blueprint(rerun_layout.speed_axis_rpm(cfg)))
    view = RigView(rec, cfg, model=sim.model)
    fed = {"ldv": [], "force": [], "speed": []}
    frfs = []
    f = np.arange(0.0, 8192.0, 10.0)

    def advance(n_blocks):
        for _ in range(n_blocks):
            b = sim.advance(1024)
            view.samples("ldv", b.first_sample_index, b.t0_s, b.displacement_m)
            view.samples("force", b.first_sample_index, b.t0_s, b.force_n)
            view.speed(b.t0_s + 1024 / b.sample_rate_hz, b.speed_rad_s[-1])
            fed["ldv"].append(b.displacement_m)
            fed["force"].append(b.force_n)
            fed["speed"].append((b.t0_s + 1024 / b.sample_rate_hz, b.speed_rad_s[-1]))

    speeds = cfg.sweep.speeds_rad_s()[:4]
    for i, s in enumerate(speeds):
        sim.command_speed(s)
        view.sweep_status(sim.time_s, i, len(speeds), "ramping", s)
        advance(40 if i == 0 else 3)
        sim.trigger_impact()
        advance(2)
        frfs.append((s, f, frf(sim.model, s, f).H[0, 0]))
        view.frf(sim.time_s, i, s, f, frfs[-1][2], np.full(f.size, 0.99), n_averages=1, n_rejected=i % 2)
    view.close()
    rrec.close_recording(rec)
    fed = {k: (np.concatenate(v) if k != "speed" else np.array(v)) for k, v in fed.items()}
    return path, view, {**fed, "frf": frfs}, cfg


def test_rig_rrd_reads_back(rig_rrd):
    """Force peaks 0.100 N, LDV in µm equal to the samples, exact envelope, speed in rpm, the step log."""
    from hdd_spindle_sim.units import rad_s_to_rpm

    path, view, fed, cfg = rig_rrd
    assert _verify(path).returncode == 0
    data = _read(path)
    fs = cfg.vibrometer.sample_rate_hz
    t_f, force = _series(data["/force/force_n"])
    k = np.rint(t_f * fs).astype(int)
    np.testing.assert_allclose(force, fed["force"][k], rtol=0, atol=0)
    # every hit's peak is in the file: the configured 0.1 N (paper Sec. 6.1), not a pixel average
    onsets = view.reducer.onsets
    assert len(onsets) == 4
    for o in onsets:
        near = (k >= o - 20) & (k < o + 40)
        assert force[near].max() == fed["force"][o - 20:o + 40].max()
        np.testing.assert_allclose(force[near].max(), cfg.hammer.peak_force_n, rtol=0.02)
    t_x, ldv_um = _series(data["/ldv/displacement_um"])
    kx = np.rint(t_x * fs).astype(int)
    np.testing.assert_allclose(ldv_um, fed["ldv"][kx] * 1e6, rtol=1e-15)
    for o in view.reducer.onsets:                                   # ring-down at full rate
        win = np.arange(o - view.pre, min(o + round(view.detail_s * fs), fed["ldv"].size))
        assert set(win) <= set(kx)
    # between impacts: the min and max of every 2 ms bin are there
    env = view.reducer.envelope
    first = view.reducer.onsets[0] - view.pre
    for b in range(first // env - 20, first // env - 1):
        seg = fed["ldv"][b * env:(b + 1) * env] * 1e6
        got = ldv_um[(kx >= b * env) & (kx < (b + 1) * env)]
        assert got.min() == seg.min() and got.max() == seg.max() and got.size == 2
    t_s, rpm = _series(data["/spindle/speed_rpm"])
    np.testing.assert_allclose(rpm, rad_s_to_rpm(fed["speed"][:, 1]), rtol=1e-12)
    log = [x for b in data["/log/steps"] for x in b.column("TextLog:text").to_pylist()]
    assert any("step 2  6415.0 rpm  FRF: 1 average(s), 1 rejected hit(s)" in str(x) for x in log), log


def test_rig_rrd_size_per_simulated_second(rig_rrd):
    """The LDV/force series cost far less than every sample would: rows kept vs samples fed."""
    path, view, fed, cfg = rig_rrd
    t_x, _ = _series(_read(path)["/ldv/displacement_um"])
    n_fed = fed["ldv"].size
    windows = 4 * (view.pre + round(view.detail_s * cfg.vibrometer.sample_rate_hz))
    assert t_x.size <= windows + 2 * (n_fed - windows) / view.reducer.envelope + 8
    assert t_x.size < 0.45 * n_fed


def test_stack_motion_matches_the_ldv(rig_rrd):
    """The 3D frames' motion at the LDV spot, divided by the magnification, is the LDV signal.

    The reconstruction integrates the recorded force from rest with the model (first-order hold at
    the sample rate); the simulator integrated the exact half-sine on a 16x finer grid, plus the
    waviness response and the measurement noise. Agreement within 3 % of the ring-down's peak.
    """
    path, view, fed, cfg = rig_rrd
    data = _read(path)
    fs = cfg.vibrometer.sample_rate_hz
    t, z = [], []
    for b in data["/stack/ldv_spot"]:
        if "sim_time" in b.schema.names:
            t.append(b.column("sim_time").cast("int64").to_numpy() / 1e9)
            z.append(np.array([p[0][2] for p in b.column("Points3D:positions").to_pylist()]))
    t, z = np.concatenate(t), np.concatenate(z)
    z_disk = np.float32(view.model.disk_z_m[-1])
    moving = z != z_disk                                 # the rest frames sit exactly on the disk
    assert moving.sum() == 4 * view.stack.frames_per_impact
    k = np.rint(t[moving] * fs).astype(int)
    w_view = (z[moving] - z_disk) / view.stack.magnification
    w_ldv = fed["ldv"][k]
    scale = np.max(np.abs(w_ldv))
    np.testing.assert_allclose(w_view, w_ldv, atol=0.03 * scale)


# --------------------------------------------------------------------------- the Campbell and waterfall panels

PAPER_LINES_6400_HZ = {"outer_backward": 340.0, "outer_forward": 553.0, "ball_backward": 521.0,
                       "ball_forward": 645.0}   # Yang & Chen Sec. 6.2, rounded to 1 Hz
F32_HZ = 2e-3     # what float32 plot coordinates resolve: 1e-7 of a 1000 x 560 box over up to 3 kHz


def _curve(batches, frame) -> tuple[np.ndarray, np.ndarray, str]:
    """``(x, y, label)`` of a static curve in data coordinates, without the points held to the box's edge."""
    (label,) = set(static_value(batches, "LineStrips2D:labels"))
    xy = np.concatenate([np.asarray(s, dtype=float) for s in static_value(batches, "LineStrips2D:strips")])
    xy = xy[(xy[:, 1] > 0.0) & (xy[:, 1] < rp.PLOT_H)]
    return (*plot_to_data(frame, xy), label)


def test_campbell_panel_holds_the_models_modes(rig_rrd):
    """At every plotted speed the model branches hold exactly the model's modes inside the box
    (solve.modal.modes at that speed: the same labels, each frequency within the float32 resolution
    of the plot); the k x spin orders are k rpm / 60; the bearing lines are the paper's at 6400 rpm
    and proportional to the speed (eq. 22-28)."""
    path, view, _, _ = rig_rrd
    data = _read(path)
    fr = view.frames.campbell
    speeds: list[float] = []
    points: dict[int, list] = {}
    for entity in (e for e in data if e.startswith("/campbell/model/")):
        rpm, f, label = _curve(data[entity], fr)
        for r, fi in zip(rpm, f):
            near = [k for k, s in enumerate(speeds) if abs(s - r) < 0.01]
            if not near:
                speeds.append(float(r))
            points.setdefault(near[0] if near else len(speeds) - 1, []).append((label, fi))
    assert len(speeds) >= 20
    lo, hi = fr.y_range
    for k, pts in points.items():
        md = modes(view.model, rpm_to_rad_s(speeds[k]), max_frequency_hz=hi + 10.0)
        expect = sorted((lab, f) for lab, f in zip(md.labels, md.frequency_hz) if lo + 0.01 < f < hi - 0.01)
        got = sorted((lab, f) for lab, f in pts if lo + 0.01 < f < hi - 0.01)
        assert [g[0] for g in got] == [e[0] for e in expect], speeds[k]
        assert_allclose([g[1] for g in got], [e[1] for e in expect], atol=F32_HZ)
    for k in (1, 2, 3):
        rpm, f, label = _curve(data[f"/campbell/orders/{k}x"], fr)
        assert label == f"{k}x spin" and rpm.size >= 20
        assert_allclose(f, k * rpm / 60.0, atol=F32_HZ)
    for name, paper_hz in PAPER_LINES_6400_HZ.items():
        rpm, f, label = _curve(data[f"/campbell/bearing/{name}"], fr)
        assert label == f"bearing {name}"
        assert abs(np.interp(6400.0, rpm, f) - paper_hz) < 1.0
        assert_allclose(f, f[-1] * rpm / rpm[-1], atol=F32_HZ)


def test_campbell_crossings_sit_on_their_line_and_mode(rig_rrd):
    """The numbered crossings of the Campbell panel, each named by its mark in the speed plot
    (``crossing N (R rpm): LINE x MODE``, a line at that speed): the point lies on the bearing line
    LINE (the paper's 6400-rpm line scaled with the speed within its 1 Hz rounding; model.bearings
    within the plot's resolution) and on a model mode labelled MODE at that speed (solve.modal.modes,
    within 0.01 Hz)."""
    path, view, _, cfg = rig_rrd
    data = _read(path)
    rpm, f = plot_to_data(view.frames.campbell, static_value(data["/campbell/crossings"], "Points2D:positions"))
    numbers = static_value(data["/campbell/crossings"], "Points2D:labels")
    assert numbers == [str(k + 1) for k in range(len(numbers))] and numbers
    for k in range(len(numbers)):
        (name,) = static_value(data[f"/spindle/marks/crossing_{k}"], "SeriesLines:names")
        match = re.fullmatch(rf"crossing {k + 1} \((\d+) rpm\): (\w+) x (.+)", name)
        assert match, name
        assert abs(float(match[1]) - rpm[k]) <= 0.5
        assert_allclose(_series(data[f"/spindle/marks/crossing_{k}"])[1], rpm[k], atol=0.01)   # the speed plot's mark
        line, label = match[2], match[3]
        assert abs(PAPER_LINES_6400_HZ[line] * rpm[k] / 6400.0 - f[k]) < rpm[k] / 6400.0
        assert dict(line_frequencies(cfg, rpm_to_rad_s(rpm[k])))[line] == pytest.approx(f[k], abs=F32_HZ)
        md = modes(view.model, rpm_to_rad_s(rpm[k]))
        assert np.min(np.abs(md.frequency_hz[md.find(label)] - f[k])) < 0.01 + F32_HZ, (name, f[k])


def test_waterfall_panel_shows_the_frfs_fed_in(rig_rrd):
    """Pixel (i, j) of the waterfall is |H| of the i-th fastest step at the j-th frequency line, in dB on
    the 60 dB colour scale (within two of its 256 levels: the rounding to a level, and neighbouring levels
    that share one 8-bit colour), placed at that step's speed and that line's frequency, over the band
    of the plot."""
    path, view, fed, _ = rig_rrd
    levels, rpm, f = waterfall_panel(_read(path)["/waterfall/image"], view.frames.waterfall)
    lines = fed["frf"][0][1]
    assert_allclose(f, lines[:f.size], atol=1e-2)
    assert lines[f.size - 1] <= view.frames.f_max_hz < lines[f.size]
    expect, expect_rpm = expected_waterfall(fed["frf"], f.size)
    assert_allclose(rpm, expect_rpm, atol=1e-2)
    assert levels.shape == expect.shape and np.abs(levels - expect).max() <= 2.0
    assert np.ptp(levels) > 100                            # resonances and valleys, not a flat image


# --------------------------------------------------------------------------- the 3D frames' speed, by stamp

def _stack_frames(tmp_path, cfg, model, blocks, order):
    """``(sim_time, z)`` of the ``/stack/ldv_spot`` points a RigView logs for ``blocks`` (simulator blocks).
    Each block's /spindle/state, stamped at the block's end as the simulation node stamps it, is fed before
    the block's force (``order="state_first"``), after it (``"force_first"``) or one block late
    (``"state_late"``); ``"stamped_early"`` stamps it at the block's start instead (a wrong stamp)."""
    from hdd_spindle_sim.rig.rerun_view import RigView

    path = tmp_path / f"{order}.rrd"
    rec = rrec.open_recording(path, recording_id=order, handle_sigterm=False)
    view = RigView(rec, cfg, model=model)
    late = None
    for b in blocks:
        end_s = b.t0_s + b.force_n.size / b.sample_rate_hz
        state = (b.t0_s if order == "stamped_early" else end_s, b.speed_rad_s[-1])
        if order in ("state_first", "stamped_early"):
            view.speed(*state)
        view.samples("force", b.first_sample_index, b.t0_s, b.force_n)
        if order == "force_first":
            view.speed(*state)
        if order == "state_late":
            if late is not None:
                view.speed(*late)
            late = state
    if late is not None:
        view.speed(*late)
    view.close()
    rrec.close_recording(rec)
    batches = [b for b in _read(path)["/stack/ldv_spot"] if "sim_time" in b.schema.names]
    t = np.concatenate([b.column("sim_time").cast("int64").to_numpy() for b in batches])
    z = np.concatenate([np.array([p[0][2] for p in b.column("Points3D:positions").to_pylist()]) for b in batches])
    return t, z


def test_stack_frames_take_the_speed_by_stamp_whatever_the_topics_interleaving(tmp_path):
    """Reference: an invariant. A bag interleaves /spindle/state and /hammer/force in whatever order the
    recorder took them. The 3D frames of an impact during a ramp (about 100 rpm between consecutive
    states) must come out the same for any order: the speed is the last state's stamped at or before
    the onset. Stamping the states a block early picks the next state's speed, and the frames move: the
    comparison can tell the speeds apart."""
    from hdd_spindle_sim.config import load_config
    from hdd_spindle_sim.rig.simulator import SpindleSimulator
    from hdd_spindle_sim.units import rpm_to_rad_s

    cfg = load_config(REPO / "config" / "paper_example2.yaml", ["waviness.enabled=false",
                                                                 "vibrometer.noise_floor_m=0"])
    sim = SpindleSimulator(cfg)
    blocks = [sim.advance(1024) for _ in range(2)]
    sim.command_speed(sim.speed_rad_s + float(rpm_to_rad_s(3000.0)), float(rpm_to_rad_s(1600.0)))
    blocks += [sim.advance(1024) for _ in range(2)]
    sim.trigger_impact()
    blocks += [sim.advance(1024) for _ in range(3)]
    speeds = np.array([b.speed_rad_s[-1] for b in blocks])
    assert np.min(np.diff(speeds[2:])) > float(rpm_to_rad_s(90.0))   # ramping: ~100 rpm per block
    frames = {order: _stack_frames(tmp_path, cfg, sim.model, blocks, order)
              for order in ("state_first", "force_first", "state_late", "stamped_early")}
    t0, z0 = frames["state_first"]
    assert t0.size == 1 + 8 + 1   # the rest frame at 0; the impact's 8 frames (the default), then at rest
    for order in ("force_first", "state_late"):
        t, z = frames[order]
        np.testing.assert_array_equal(t, t0, err_msg=order)
        np.testing.assert_array_equal(z, z0, err_msg=order)
    t, z = frames["stamped_early"]
    np.testing.assert_array_equal(t, t0)
    assert not np.array_equal(z, z0)
