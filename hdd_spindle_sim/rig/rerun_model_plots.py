"""The end-of-run plots of the rig's Rerun view: the waterfall and the model's Campbell diagram.

- The waterfall of all FRFs (|H| in dB re 1 m/N, 60 dB of colour scale below the top) with the
  configured bearing defect lines (eq. 22-28).
- The Campbell diagram of the model (:func:`~hdd_spindle_sim.solve.campbell.campbell`, one branch per
  label and rank at 40 speeds over the speed axis) with the bearing lines, the first three spin orders,
  the measured modes, the crossings (numbered) and the safe operating window
  (:func:`~hdd_spindle_sim.rig.report.safe_window_section`, paper Sec. 6.2); the crossings and the
  safe window also as marks in the speed plot and as text-log lines at the time the speed passes
  them (``crossing N (R rpm): line x mode``).

The model's part takes a second or more: :class:`ModelPlots` computes it on a worker thread while
the run goes on, or takes it from a source that has computed it already (:func:`model_plot_products`
with the same key: the launcher's model work sends it to its export process, rig/rerun_export.py).
"""

from __future__ import annotations

import threading
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..config import SpindleConfig
from ..io import rerun_plots as rp
from ..io import rerun_recording as rrec
from ..io.mode_colours import family_colour
from ..model.bearings import line_frequency_table
from ..model.spindle import SpindleModel
from ..solve.campbell import campbell
from ..units import magnitude_db, rad_s_to_rpm, rpm_to_rad_s
from .report import safe_window_section
from .rerun_layout import CAMPBELL_PATH, LOG_PATH, WATERFALL_PATH

ORDERS = (1, 2, 3)
N_CAMPBELL_SPEEDS = 40


def bearing_lines(config: SpindleConfig, speeds_rad_s: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Return ``(name, frequency_hz)`` of the configured bearing lines at ``speeds_rad_s``."""
    return list(line_frequency_table(config, speeds_rad_s).items())


def campbell_branches(model: SpindleModel, speeds_rad_s: np.ndarray, max_frequency_hz: float
                      ) -> dict[tuple[str, int], np.ndarray]:
    """Return the Campbell diagram as branches: ``(label, rank)`` -> frequency [Hz] at each speed (NaN
    where the speed has fewer modes of that label), the rank counting the modes of one label upwards."""
    result = campbell(model, speeds_rad_s, max_frequency_hz=max_frequency_hz)
    branches: dict[tuple[str, int], np.ndarray] = {}
    for s_i, s in enumerate(speeds_rad_s):
        rank: dict[str, int] = {}
        for k in np.flatnonzero(result.speed_rad_s == s):
            lab = result.labels[k]
            r = rank.get(lab, 0)
            rank[lab] = r + 1
            branches.setdefault((lab, r), np.full(len(speeds_rad_s), np.nan))[s_i] = result.frequency_hz[k]
    return branches


def model_plot_products(config: SpindleConfig, model: SpindleModel, rpm_range: tuple[float, float],
                        f_max_hz: float, *, window: dict[str, Any] | None = None) -> dict[str, Any]:
    """The model's part of the plots: ``{key, plots: {rpm, branches, bearing, window}}``, the Campbell
    branches and bearing lines at ``N_CAMPBELL_SPEEDS`` speeds over ``rpm_range`` up to 1.05 ``f_max_hz``
    and the safe window (``window``: ``safe_window_section(config, model)`` if computed already). ``key``
    says what they were computed for (:class:`ModelPlots` takes them only for the same)."""
    rpm = np.linspace(*rpm_range, N_CAMPBELL_SPEEDS)
    speeds = rpm_to_rad_s(rpm)
    branches = campbell_branches(model, speeds, 1.05 * f_max_hz)
    return {"key": (config, tuple(rpm_range), float(f_max_hz)),
            "plots": {"rpm": rpm, "branches": branches, "bearing": bearing_lines(config, speeds),
                      "window": window if window is not None else safe_window_section(config, model)}}


class ModelPlots:
    """The model's Campbell branches, bearing lines and safe window over ``rpm_range``, computed on a
    worker thread started at construction; :meth:`result` waits for them. ``given``: a function the
    worker calls first, returning :func:`model_plot_products` computed elsewhere (or None); taken if
    its key is this config, range and ``f_max_hz``, else they are computed here."""

    def __init__(self, config: SpindleConfig, model: SpindleModel, rpm_range: tuple[float, float],
                 f_max_hz: float, *, given: Callable[[], Mapping[str, Any] | None] | None = None) -> None:
        self.config, self.model, self.rpm_range, self.f_max_hz = config, model, rpm_range, f_max_hz
        self._given = given
        self._plots: dict[str, Any] = {}
        self._worker = threading.Thread(target=self._compute, name="rerun-model-plots", daemon=True)
        self._worker.start()

    def _compute(self) -> None:
        try:
            given = self._given() if self._given is not None else None
            key = (self.config, tuple(self.rpm_range), float(self.f_max_hz))
            if given is None or given.get("key") != key:
                given = model_plot_products(self.config, self.model, self.rpm_range, self.f_max_hz)
            self._plots.update(given["plots"])
        except Exception as err:  # noqa: BLE001 - reported by log_campbell in the recording's log
            self._plots["error"] = f"{type(err).__name__}: {err}"

    def result(self) -> dict[str, Any]:
        """Return ``{rpm, branches, bearing, window}``, or ``{error}`` if the computation failed."""
        self._worker.join()
        return self._plots


def log_waterfall(rec: Any, frame: rp.PlotFrame, config: SpindleConfig,
                  frfs: Sequence[tuple[float, np.ndarray, np.ndarray]], f_max_hz: float) -> None:
    """Log the waterfall of ``frfs`` (``(speed_rad_s, frequency_hz, |H|)`` by step; those on the first
    one's frequency axis) up to ``f_max_hz``, its colour bar and the bearing lines (static)."""
    rows = [r for r in frfs if r[1].shape == frfs[0][1].shape] if frfs else []
    if not rows:
        return
    rpm = np.array([rad_s_to_rpm(r[0]) for r in rows])
    f = rows[0][1]
    band = f <= f_max_hz
    db = magnitude_db(np.array([r[2][band] for r in rows]))
    hi = float(np.ceil(np.max(db) / 10.0) * 10.0)
    lo = hi - 60.0
    order = np.argsort(rpm)[::-1]                       # row 0 = highest speed (top)
    df = float(f[1] - f[0]) if f.size > 1 else 1.0
    dr = float(np.median(np.diff(np.sort(rpm)))) if rpm.size > 1 else 15.0
    rp.log_image(rec, f"{WATERFALL_PATH}/image", frame, rp.colour_map(db[order], lo, hi),
                 (float(f[band][0]) - df / 2, float(f[band][-1]) + df / 2),
                 (float(rpm.min()) - dr / 2, float(rpm.max()) + dr / 2))
    rp.log_colour_bar(rec, f"{WATERFALL_PATH}/colour_bar", lo, hi, "dB re 1 m/N")
    speeds = rpm_to_rad_s(np.linspace(rpm.min(), rpm.max(), 30))
    for name, fl in bearing_lines(config, speeds):
        rp.log_curve(rec, f"{WATERFALL_PATH}/bearing/{name}", frame, fl, rad_s_to_rpm(speeds),
                     colour=(255, 255, 255), width=0.8, label=name, static=True)


def log_campbell(rec: Any, frame: rp.PlotFrame, plots: dict[str, Any], measured: Sequence[tuple[float, float]],
                 speed_history: Sequence[tuple[float, float]], last_time_s: float) -> None:
    """Log the Campbell diagram of :meth:`ModelPlots.result` with the ``measured`` modes ``(rpm, Hz)``,
    and the safe window and crossings as speed marks (``speed_history``: ``(t_s, rpm)`` of the run)."""
    if "error" in plots:
        rrec.log_text(rec, LOG_PATH, last_time_s, f"Campbell diagram not drawn: {plots['error']}", "ERROR")
        return
    rpm = plots["rpm"]
    for j, ((lab, r), fb) in enumerate(sorted(plots["branches"].items(), key=lambda kv: np.nanmean(kv[1]))):
        rp.log_curve(rec, f"{CAMPBELL_PATH}/model/mode_{j:02d}", frame, rpm, fb, colour=family_colour(lab),
                     width=1.5, label=lab, static=True)
    for name, fl in plots["bearing"]:
        rp.log_curve(rec, f"{CAMPBELL_PATH}/bearing/{name}", frame, rpm, fl, colour=(60, 60, 60), width=0.7,
                     label=f"bearing {name}", static=True)
    for k in ORDERS:
        rp.log_curve(rec, f"{CAMPBELL_PATH}/orders/{k}x", frame, rpm, k * rpm / 60.0, colour=(170, 170, 170),
                     width=0.7, label=f"{k}x spin", static=True)
    if measured:
        pr, pf = np.array(measured).T
        rp.log_text_marks(rec, f"{CAMPBELL_PATH}/measured", frame, pr, pf, [], colour=(0, 0, 0), radius=2.0,
                          show_labels=False, static=True)

    def mark(name: str, at_rpm: float, colour: tuple, text: str) -> None:
        log_speed_mark(rec, name, at_rpm, colour, text, speed_history, last_time_s)

    window = plots["window"]
    for k, (a, b) in enumerate(window["safe_ranges_rpm"]):
        # labels of neighbouring narrow bands on three staggered rows, so that they do not overprint
        rp.log_band(rec, f"{CAMPBELL_PATH}/safe_window/{k}", frame, a, b, label=f"safe {a:.0f}-{b:.0f} rpm",
                    label_row=k % 3)
        mark(f"safe_{k}_from", a, (60, 180, 75), f"safe window from {a:.0f} rpm")
        mark(f"safe_{k}_to", b, (60, 180, 75), f"safe window to {b:.0f} rpm")
    crossings = window["crossings"]
    if crossings:
        # numbers at the points (crossings a few rpm apart would overprint full texts); the log
        # names each number's line and mode when the speed passes it
        rp.log_text_marks(rec, f"{CAMPBELL_PATH}/crossings", frame, [c["speed_rpm"] for c in crossings],
                          [c["frequency_hz"] for c in crossings],
                          [str(k + 1) for k in range(len(crossings))], static=True)
    for k, c in enumerate(crossings):
        mark(f"crossing_{k}", c["speed_rpm"], (200, 0, 0),
             f"crossing {k + 1} ({c['speed_rpm']:.0f} rpm): {c['line']} x {c['mode_label']}")


def log_speed_mark(rec: Any, name: str, rpm: float, colour: tuple, text: str,
                   speed_history: Sequence[tuple[float, float]], last_time_s: float) -> None:
    """Log a horizontal line at ``rpm`` in the speed plot over the whole run, and a log line when the
    speed (``speed_history``: ``(t_s, rpm)``) first passes it."""
    path = f"/spindle/marks/{name}"
    rrec.log_series_style(rec, path, text, colour)
    t_end = max(last_time_s, speed_history[-1][0] if speed_history else 0.0)
    rrec.log_series(rec, path, [0.0, t_end], [rpm, rpm])
    hist = np.array(speed_history) if speed_history else np.zeros((0, 2))
    above = hist[:, 1] >= rpm
    passed = np.flatnonzero(above[1:] != above[:-1]) + 1
    if passed.size:
        level = "WARN" if name.startswith("crossing") else "INFO"
        rrec.log_text(rec, LOG_PATH, float(hist[passed[0], 0]), f"speed passes {text}", level)
