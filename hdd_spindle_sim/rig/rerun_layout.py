"""The layout of the rig's Rerun view: entity paths, the default blueprint and the axes of its 2D plots.

Read like an NVH bench (:func:`default_blueprint`). The frequency axis of every plot is the band of
interest (:func:`view_frames`): up to 1.1 times the report's peak-search limit (1.15 times the highest
disk family (0,0)-(0,3) at the top speed), rounded up to 250 Hz; the speed axis is the sweep range
padded by 4 % (:func:`speed_axis_rpm`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import SpindleConfig
from ..io.rerun_plots import PlotFrame, plot_view
from ..io.rerun_recording import SIM_TIME
from ..model.spindle import SpindleModel
from ..solve.frf import frf
from ..units import magnitude_db, rad_s_to_rpm
from .report import disk_mode_limit_hz

LDV_PATH, FORCE_PATH, SPEED_PATH = "/ldv/displacement_um", "/force/force_n", "/spindle/speed_rpm"
LOG_PATH = "/log/steps"
STACK_PATH = "/stack"
FRF_PATH, COHERENCE_PATH = "/frf/magnitude", "/frf/coherence"
WATERFALL_PATH, CAMPBELL_PATH = "/waterfall", "/campbell"
# a runout sweep's entities (rig/rerun_runout_view.py)
RRO_PATH, NRRO_PATH = "/runout/rro", "/runout/nrro_nm"
NRRO_3SIGMA_PATH, RRO_1X_PATH = "/runout/nrro_3sigma_nm", "/runout/rro_1x_nm"


def labelled_range(lo: float, hi: float) -> tuple[float, float]:
    """Return ``(lo, hi)`` widened to whole steps of ``10^floor(log10(hi - lo))`` when fewer than two such
    steps fall inside: the time-series views label their y axis at powers of ten only, so a
    6344-7856 rpm axis would carry the one label 7000 (it becomes 6000-8000: three labels)."""
    step = 10.0 ** np.floor(np.log10(hi - lo))
    first, last = np.ceil(lo / step), np.floor(hi / step)
    if last - first >= 1:
        return (float(lo), float(hi))
    return (float(np.floor(lo / step) * step), float(np.ceil(hi / step) * step))


def _whole_run_axis() -> Any:
    import rerun as rr
    import rerun.blueprint as rrb

    return rrb.TimeAxis(view_range=rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                end=rrb.TimeRangeBoundary.infinite()))


def default_blueprint(speed_range_rpm: tuple[float, float] | None = None, *, runout: bool = False) -> Any:
    """Return the default layout, read like an NVH bench.

    Top row: LDV displacement [µm], hammer force [N] and spindle speed [rpm] against sim time, the
    whole run in view, min/max aggregation (a pixel shows the extremes of its samples, not their
    mean). Middle: the FRF at the time cursor (|H| in dB re 1 m/N against Hz with the model's modes),
    its coherence, the disk stack in 3D. Bottom: the waterfall, the Campbell diagram (static) and
    the log of the steps. ``speed_range_rpm`` fixes the speed plot's axis (the sweep range; None: fit).
    A ``runout`` sweep (no FRF) has in the middle the RRO against the rotor angle at the cursor and
    the NRRO against sim time, at the bottom the 3-sigma NRRO and the 1x RRO per step
    (:mod:`.rerun_runout_view`; against rpm on the ``speed_rpm`` timeline) beside the Campbell diagram.
    """
    import rerun.blueprint as rrb

    series = dict(axis_x=_whole_run_axis(), plot_legend=rrb.PlotLegend(visible=True))
    speed_axis = None if speed_range_rpm is None else rrb.ScalarAxis(range=labelled_range(*speed_range_rpm))
    stack = rrb.Spatial3DView(origin=STACK_PATH, name="Disk stack: axial motion magnified, colour w (blue -, red +)",
                              eye_controls=rrb.EyeControls3D(position=(0.075, -0.095, 0.045),
                                                             look_target=(0.0, 0.0, -0.004)))
    campbell = plot_view(CAMPBELL_PATH, "Campbell diagram: [Hz] vs speed [rpm]")
    if runout:
        middle = [plot_view(RRO_PATH, "RRO at the cursor [nm] vs rotor angle from the index [deg]"),
                  rrb.TimeSeriesView(origin=NRRO_PATH, name="NRRO [nm] vs sim time [s]", **series), stack]
        bottom = [rrb.TimeSeriesView(origin=NRRO_3SIGMA_PATH, name="NRRO 3 sigma [nm] per step", **series),
                  rrb.TimeSeriesView(origin=RRO_1X_PATH, name="1x RRO [nm] per step", **series), campbell]
    else:
        middle = [plot_view(FRF_PATH, "FRF |H| at the cursor [dB re 1 m/N] vs [Hz]"),
                  plot_view(COHERENCE_PATH, "Coherence at the cursor vs [Hz]"), stack]
        bottom = [plot_view(WATERFALL_PATH, "Waterfall |H| [dB re 1 m/N]: speed [rpm] vs [Hz]", colour_bar=True),
                  campbell]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="/ldv", name="LDV displacement [µm] vs sim time [s]", **series),
                rrb.TimeSeriesView(origin="/force", name="Hammer force [N] vs sim time [s]", **series),
                rrb.TimeSeriesView(origin="/spindle", name="Spindle speed [rpm] vs sim time [s]; crossings red, "
                                   "safe window green", axis_x=_whole_run_axis(), axis_y=speed_axis,
                                   plot_legend=rrb.PlotLegend(visible=False)),
            ),
            rrb.Horizontal(*middle),
            rrb.Horizontal(*bottom, rrb.TextLogView(origin="/log", name="Steps")),
            row_shares=[1.0, 1.25, 1.25],
        ),
        rrb.TimePanel(state="collapsed", timeline=SIM_TIME, play_state="following"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


def speed_axis_rpm(config: SpindleConfig) -> tuple[float, float]:
    """Return the speed axis of the plots [rpm]: the sweep range padded by 4 % (at least 50 rpm)."""
    sw = config.sweep
    lo = float(rad_s_to_rpm(sw.start_speed_rad_s))
    hi = float(rad_s_to_rpm(max(sw.stop_speed_rad_s, sw.start_speed_rad_s)))
    pad = max(0.04 * (hi - lo), 50.0)
    return (max(0.0, lo - pad), hi + pad)


@dataclass(frozen=True)
class ViewFrames:
    """The axes of the view's 2D plots: the band of interest ``[0, f_max_hz]`` and the speed axis ``rpm_range``."""

    f_max_hz: float
    rpm_range: tuple[float, float]
    frf: PlotFrame
    coherence: PlotFrame
    waterfall: PlotFrame
    campbell: PlotFrame


def view_frames(config: SpindleConfig, model: SpindleModel) -> ViewFrames:
    """Return the plot axes of the view of a sweep of ``config`` on ``model`` (module docstring); the
    FRF's dB axis spans 100 dB below the model's receptance peak at the start speed, rounded up."""
    sw = config.sweep
    top = max(sw.stop_speed_rad_s, sw.start_speed_rad_s)
    f_max_hz = float(np.ceil(1.1 * disk_mode_limit_hz(model, top) / 250.0) * 250.0)
    rpm_range = speed_axis_rpm(config)
    f = np.linspace(1.0, f_max_hz, 200)
    h = frf(model, sw.start_speed_rad_s, f).H[0, 0]
    db_top = 10.0 * np.ceil(float(np.max(magnitude_db(h))) / 10.0) + 10.0
    band = (0.0, f_max_hz)
    return ViewFrames(f_max_hz, rpm_range,
                      frf=PlotFrame(band, (db_top - 100.0, db_top), "frequency [Hz]", "|H| [dB re 1 m/N]"),
                      coherence=PlotFrame(band, (0.0, 1.05), "frequency [Hz]", "coherence [-]"),
                      waterfall=PlotFrame(band, rpm_range, "frequency [Hz]", "speed [rpm]"),
                      campbell=PlotFrame(rpm_range, band, "speed [rpm]", "frequency [Hz]"))
