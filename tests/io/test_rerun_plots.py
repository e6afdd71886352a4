"""Tests of hdd_spindle_sim.io.rerun_plots: the 2D plot kit (frames, ticks, curves, images).

References: hand-checked tick sets and corner mappings; the values read back from an .rrd (rerun-sdk's
reader) mapped back from plot coordinates with the frame's definition written out here; the colours
of an image decoded with matplotlib's own colormap table.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdd_spindle_sim.errors import SpindleSimError

rr = pytest.importorskip("rerun")
from hdd_spindle_sim.io import rerun_plots as rp  # noqa: E402
from hdd_spindle_sim.io import rerun_recording as rrec  # noqa: E402

from rrd_read import colormap_levels, image, plot_to_data, read as _read, static_value  # noqa: E402


def test_shape_errors(tmp_path):
    rec = rr.RecordingStream("hdd_spindle_sim_test")
    rec.save(tmp_path / "x.rrd")
    frame = rp.PlotFrame((0.0, 1.0), (0.0, 1.0), "x", "y")
    with pytest.raises(SpindleSimError, match=r"y.shape=\(3,\)"):
        rp.log_curve(rec, "/c", frame, np.zeros(4), np.zeros(3))
    with pytest.raises(SpindleSimError, match=r"x_range=\(1.0, 1.0\)"):
        rp.PlotFrame((1.0, 1.0), (0.0, 1.0), "x", "y")
    with pytest.raises(SpindleSimError, match=r"y_range=\(0.0, nan\)"):
        rp.PlotFrame((0.0, 1.0), (0.0, float("nan")), "x", "y")
    rrec.close_recording(rec)


def test_nice_ticks():
    """Hand-checked tick sets: steps of 1, 2 or 5 times a power of ten, inside the range."""
    np.testing.assert_allclose(rp.nice_ticks(0.0, 2000.0), [0, 500, 1000, 1500, 2000])
    np.testing.assert_allclose(rp.nice_ticks(6330.0, 7870.0), [6400, 6600, 6800, 7000, 7200, 7400, 7600, 7800])
    np.testing.assert_allclose(rp.nice_ticks(-190.0, -90.0), [-180, -160, -140, -120, -100])


def test_plot_frame_maps_corners():
    """The data range maps onto the box [0, PLOT_W] x [0, PLOT_H] with y up (screen y down)."""
    fr = rp.PlotFrame((100.0, 300.0), (-1.0, 1.0), "x", "y")
    np.testing.assert_allclose(fr.xy([100.0, 300.0, 200.0], [-1.0, 1.0, 0.0], clip=False),
                               [[0, rp.PLOT_H], [rp.PLOT_W, 0], [rp.PLOT_W / 2, rp.PLOT_H / 2]])


def test_a_curve_and_an_image_read_back_in_data_coordinates(tmp_path):
    """Reference: the data logged, and the frame's map written out in rrd_read.plot_to_data. A NaN
    splits the curve in two strips; y outside the box is held to its edge; the image's pixels hold
    matplotlib's viridis levels of the values and its transform puts the pixel centres on the data
    rectangle's cells."""
    rec = rrec.open_recording(tmp_path / "p.rrd", handle_sigterm=False)
    frame = rp.PlotFrame((0.0, 10.0), (-1.0, 1.0), "x", "y")
    x = np.arange(11.0)
    y = np.sin(x)
    y[4] = np.nan
    y[10] = 3.0                                     # above the box
    rp.log_curve(rec, "/c", frame, x, y, static=True)
    values = np.array([[0.0, 0.5, 1.0], [-1.0, 0.25, 2.0]])    # row 0 is the top row (y from 2 to 1)
    rp.log_image(rec, "/img", frame, rp.colour_map(values, 0.0, 1.0), (1.0, 4.0), (0.0, 1.0))
    rrec.close_recording(rec)
    data = _read(tmp_path / "p.rrd")
    strips = [np.asarray(s, dtype=float) for s in static_value(data["/c"], "LineStrips2D:strips")]
    assert [len(s) for s in strips] == [4, 6]
    xs, ys = plot_to_data(frame, np.concatenate(strips))
    np.testing.assert_allclose(xs, np.r_[x[:4], x[5:]], atol=1e-5)
    np.testing.assert_allclose(ys, np.r_[y[:4], y[5:10], 1.0], atol=1e-6)
    rgb, (tx, ty, _), (sx, sy, _) = image(data["/img"])
    assert colormap_levels(rgb).tolist() == [[0, 128, 255], [0, 64, 255]]
    cx, _ = plot_to_data(frame, np.column_stack([tx + (np.arange(3) + 0.5) * sx, np.zeros(3)]))
    _, cy = plot_to_data(frame, np.column_stack([np.zeros(2), ty + (np.arange(2) + 0.5) * sy]))
    np.testing.assert_allclose(cx, [1.5, 2.5, 3.5], atol=1e-5)
    np.testing.assert_allclose(cy, [0.75, 0.25], atol=1e-6)


@pytest.mark.parametrize("name", ["viridis", "coolwarm"])
def test_stored_colour_tables_are_matplotlibs(name):
    """The tables colour_map uses without matplotlib are matplotlib's own colormap at 256 levels, byte
    for byte, and colour_map maps lo, hi and a value between onto their levels."""
    import matplotlib

    from hdd_spindle_sim.io.colour_tables import TABLES

    ref = (matplotlib.colormaps[name](np.linspace(0.0, 1.0, 256))[:, :3] * 255).astype(np.uint8)
    assert TABLES[name].shape == (256, 3) and np.array_equal(TABLES[name], ref)
    np.testing.assert_array_equal(rp.colour_map([-1.0, 0.0, 0.5, 1.0, 2.0], 0.0, 1.0, name),
                                  ref[[0, 0, 128, 255, 255]])
