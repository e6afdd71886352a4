"""2D plots in plot coordinates for the Rerun viewer: axes, curves, marks, bands, images, colour bars.

Rerun's time-series view only plots against a timeline, so plots against frequency or speed are
drawn into 2D views: :class:`PlotFrame` maps data into a box of ``PLOT_W`` x ``PLOT_H`` viewer units
(y up on screen), :func:`log_axes` draws its box, grid, ticks and labels, and the ``log_*``
functions draw into it; :func:`plot_view` is the blueprint view that shows one box. Static (the
default of the speed- and frequency-domain plots) or at the recording's current time. Engineering
units at the edge: rpm, Hz, dB re 1 m/N.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.errors import SpindleSimError
from hdd_spindle_sim.io.colour_tables import TABLES
from hdd_spindle_sim.io.rerun_recording import rerun_sdk

if TYPE_CHECKING:
    import rerun as rr

PLOT_W, PLOT_H = 1000.0, 560.0     # the plot box of every 2D plot, in viewer units (y points down)
VIEW_ASPECT = 1.6                   # width / height of the region a 2D view fits (narrower than the views)
COLOUR_BAR_MARGIN = 190.0           # room right of the box for a colour bar and its labels
LIGHT = (225, 225, 225, 255)
BLACK = (30, 30, 30, 255)


def nice_ticks(lo: float, hi: float, n: int = 6) -> np.ndarray:
    """Return round tick values inside ``[lo, hi]``, about ``n`` of them: the step is the 1, 2 or 5 times a power of
    ten nearest (in ratio) to ``(hi - lo) / n``."""
    if not hi > lo:
        return np.array([lo])
    raw = (hi - lo) / max(n, 1)
    mag = 10.0 ** np.floor(np.log10(raw))
    step = min((m * mag for m in (1.0, 2.0, 5.0, 10.0)), key=lambda st: abs(np.log(st / raw)))
    first = np.ceil(lo / step - 1e-9) * step
    return np.arange(first, hi + 1e-9 * step, step)


@dataclass(frozen=True)
class PlotFrame:
    """Map data ``(x, y)`` into the plot box ``[0, PLOT_W] x [0, PLOT_H]`` (y up on screen)."""

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    x_label: str
    y_label: str

    def __post_init__(self) -> None:
        for name, (a, b) in (("x_range", self.x_range), ("y_range", self.y_range)):
            if not (np.isfinite(a) and np.isfinite(b) and b > a):
                raise SpindleSimError(f"{name}=({a!r}, {b!r}): must be finite and ascending")

    def x(self, x: npt.ArrayLike) -> np.ndarray:
        x0, x1 = self.x_range
        return PLOT_W * (np.asarray(x, dtype=float) - x0) / (x1 - x0)

    def y(self, y: npt.ArrayLike) -> np.ndarray:
        y0, y1 = self.y_range
        return PLOT_H * (1.0 - (np.asarray(y, dtype=float) - y0) / (y1 - y0))

    def xy(self, x: npt.ArrayLike, y: npt.ArrayLike, *, clip: bool = True) -> np.ndarray:
        """Return ``(n, 2)`` plot coordinates; with ``clip`` y is held to the box (x is the caller's band)."""
        px, py = self.x(x), self.y(y)
        if clip:
            py = np.clip(py, 0.0, PLOT_H)
        return np.column_stack([px, py]).astype(np.float32)


def _fmt(v: float) -> str:
    v = float(v) + 0.0    # no "-0"
    return f"{v:.0f}" if abs(v) >= 10 or v == int(v) else f"{v:.2g}"


def log_axes(rec: "rr.RecordingStream", path: str, frame: PlotFrame, *, grid: bool = True) -> None:
    """Log (static) the box, grid, tick labels and axis titles of ``frame`` under ``<path>/axes``."""
    rr = rerun_sdk()
    xt = nice_ticks(*frame.x_range)
    yt = nice_ticks(*frame.y_range)
    box = np.array([[0, 0], [PLOT_W, 0], [PLOT_W, PLOT_H], [0, PLOT_H], [0, 0]], dtype=np.float32)
    strips = [box]
    if grid:
        strips += [np.array([[x, 0.0], [x, PLOT_H]], np.float32) for x in frame.x(xt)]
        strips += [np.array([[0.0, y], [PLOT_W, y]], np.float32) for y in frame.y(yt)]
    colours = [BLACK] + [LIGHT] * (len(strips) - 1)
    rec.log(f"{path}/axes/lines", rr.LineStrips2D(strips, colors=colours, radii=[1.0] + [0.5] * (len(strips) - 1),
                                                    draw_order=-10.0), static=True)
    pos = [(x, PLOT_H + 14.0) for x in frame.x(xt)] + [(-50.0, y) for y in frame.y(yt)]
    pos += [(PLOT_W / 2, PLOT_H + 48.0), (60.0, -28.0)]
    labels = [_fmt(v) for v in xt] + [_fmt(v) for v in yt] + [frame.x_label, frame.y_label]
    rec.log(f"{path}/axes/labels", rr.Points2D(pos, radii=0.1, labels=labels, show_labels=True,
                                                colors=[BLACK] * len(pos), draw_order=10.0), static=True)


def log_curve(rec: "rr.RecordingStream", path: str, frame: PlotFrame, x: npt.ArrayLike, y: npt.ArrayLike, *,
              colour=(31, 119, 180), width: float = 1.2, label: str | None = None, static: bool = False) -> None:
    """Log one polyline ``y(x)`` in ``frame`` (NaN in ``y`` breaks the line)."""
    rr = rerun_sdk()
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise SpindleSimError(f"y.shape={y.shape}: expected x.shape={x.shape} (1-D)")
    ok = np.isfinite(y)
    # split at NaN gaps
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    strips = [frame.xy(x[a:b], y[a:b]) for a, b in zip(edges[::2], edges[1::2]) if b - a >= 1]
    rec.log(path, rr.LineStrips2D(strips, colors=[colour] * len(strips), radii=width, show_labels=False,
                                  labels=None if label is None else [label] * len(strips)), static=static)


def log_vertical_marks(rec: "rr.RecordingStream", path: str, frame: PlotFrame, x: Sequence[float],
                       labels: Sequence[str], colours: Sequence[tuple], *, static: bool = False) -> None:
    """Log vertical lines across the box at ``x`` (e.g. the model's mode frequencies), with hover labels."""
    rr = rerun_sdk()
    strips = [np.array([[px, 0.0], [px, PLOT_H]], np.float32) for px in frame.x(np.asarray(x, dtype=float))]
    rec.log(path, rr.LineStrips2D(strips, colors=list(colours), radii=0.8, labels=list(labels),
                                  show_labels=False, draw_order=-5.0), static=static)


def log_text_marks(rec: "rr.RecordingStream", path: str, frame: PlotFrame, x: npt.ArrayLike, y: npt.ArrayLike,
                   labels: Sequence[str], *, colour=(200, 0, 0), radius: float = 4.0, show_labels: bool = True,
                   static: bool = False) -> None:
    """Log markers at data points ``(x, y)`` with text labels (crossings, peaks, titles)."""
    rr = rerun_sdk()
    pos = frame.xy(x, y, clip=False)
    rec.log(path, rr.Points2D(pos, radii=radius, colors=[colour] * len(pos), labels=list(labels) or None,
                              show_labels=show_labels, draw_order=5.0), static=static)


def log_band(rec: "rr.RecordingStream", path: str, frame: PlotFrame, x0: float, x1: float, *,
             colour=(60, 180, 75), label: str = "", label_row: int = 0) -> None:
    """Log a speed band from ``x0`` to ``x1`` (static), e.g. a safe window: a bar along the top of the box
    and its edges as lines across it, with its label ``label_row`` rows below the bar.

    Lines, not a translucent fill: a filled image of one RGBA pixel rendered as an opaque grey block
    in the web viewer's software rasterizer and hid the curves under it.
    """
    rr = rerun_sdk()
    a, b = float(frame.x(x0)), float(frame.x(x1))
    colour = tuple(colour[:3])
    edges = [np.array([[x, 0.0], [x, PLOT_H]], np.float32) for x in (a, b)]
    rec.log(f"{path}/edges", rr.LineStrips2D(edges, colors=[colour] * 2, radii=0.6, draw_order=-8.0), static=True)
    rec.log(f"{path}/bar", rr.LineStrips2D([np.array([[a, 3.0], [b, 3.0]], np.float32)], colors=[colour], radii=3.0,
                                           labels=[label], show_labels=False, draw_order=-7.0), static=True)
    rec.log(f"{path}/label", rr.Points2D([[(a + b) / 2, 16.0 + 18.0 * label_row]], radii=0.1, labels=[label],
                                         show_labels=True, colors=[colour]), static=True)


_LUTS: dict[str, np.ndarray] = {}


def colour_map(values: npt.ArrayLike, lo: float, hi: float, name: str = "viridis") -> np.ndarray:
    """Return ``values`` mapped to RGB uint8 with matplotlib's colormap ``name`` (256 levels) over ``[lo, hi]``
    (``viridis`` and ``coolwarm`` from :mod:`.colour_tables`, without importing matplotlib)."""
    lut = _LUTS.get(name, TABLES.get(name))
    if lut is None:
        import matplotlib

        lut = _LUTS[name] = (matplotlib.colormaps[name](np.linspace(0.0, 1.0, 256))[:, :3] * 255).astype(np.uint8)
    norm = np.clip((np.asarray(values, dtype=float) - lo) / (hi - lo), 0.0, 1.0)
    return lut[np.rint(norm * 255).astype(np.intp)]


def log_image(rec: "rr.RecordingStream", path: str, frame: PlotFrame, rgb: np.ndarray, x_edges: tuple[float, float],
              y_edges: tuple[float, float]) -> None:
    """Log an RGB image (row 0 = highest y) over the data rectangle ``x_edges x y_edges`` (static)."""
    rr = rerun_sdk()
    rows, cols = rgb.shape[:2]
    x0, x1 = (float(v) for v in frame.x(np.asarray(x_edges)))
    top, bottom = float(frame.y(y_edges[1])), float(frame.y(y_edges[0]))
    rec.log(path, rr.Image(rgb, draw_order=-15.0), static=True)
    rec.log(path, rr.Transform3D(translation=[x0, top, 0.0], scale=[(x1 - x0) / cols, (bottom - top) / rows, 1.0]),
            static=True)


def log_colour_bar(rec: "rr.RecordingStream", path: str, lo: float, hi: float, unit: str,
                   name: str = "viridis") -> None:
    """Log a vertical colour scale right of the box, ``lo`` at the bottom, ``hi`` at the top, labelled (static)."""
    rr = rerun_sdk()
    levels = np.linspace(hi, lo, 128)[:, None]
    rgb = colour_map(levels, lo, hi, name)
    x0, width = PLOT_W + 25.0, 25.0
    rec.log(f"{path}/image", rr.Image(rgb, draw_order=-15.0), static=True)
    rec.log(f"{path}/image", rr.Transform3D(translation=[x0, 0.0, 0.0], scale=[width, PLOT_H / 128, 1.0]),
            static=True)
    ticks = nice_ticks(lo, hi, 5)
    ys = PLOT_H * (1.0 - (ticks - lo) / (hi - lo))
    pos = [(x0 + width + 30.0, y) for y in ys] + [(x0 + width, -28.0)]
    rec.log(f"{path}/labels", rr.Points2D(pos, radii=0.1, labels=[_fmt(t) for t in ticks] + [unit],
                                          show_labels=True, colors=[BLACK] * len(pos)), static=True)


def plot_view(origin: str, name: str, *, colour_bar: bool = False) -> Any:
    """Return a 2D view of the plot box under ``origin`` (titled ``name``), its tick labels and, with
    ``colour_bar``, the colour bar right of it in sight."""
    import rerun.blueprint as rrb

    left, right = -120.0, PLOT_W + (COLOUR_BAR_MARGIN if colour_bar else 30.0)
    # the viewer fits the height of the bounds and centres the width: a region narrower than the view
    # keeps the tick labels and the colour bar in sight
    half = max((right - left) / VIEW_ASPECT, PLOT_H + 130.0) / 2
    mid = PLOT_H / 2 + 10.0
    return rrb.Spatial2DView(origin=origin, name=name, background=[255, 255, 255],
                             visual_bounds=rrb.VisualBounds2D(x_range=[left, right], y_range=[mid - half, mid + half]))
