"""What a runout sweep shows in the Rerun viewer (docs/runout.md), next to :class:`~.rerun_view.RigView`.

:class:`RunoutView` runs the analyzer's own per-step runout analysis
(:class:`~hdd_spindle_sim.analysis.runout_steps.RunoutStepAnalyzer`) on the recorded ``/ldv``,
``/probe/radial`` and ``/sweep/status``, so it shows the numbers of the live ``/runout`` bit for bit
(and the NRRO itself, which ``/runout`` does not carry). Per sensor (``ldv_axial``, ``probe_x``,
``probe_y``), at each step's end (the record's last sample):

- ``/runout/rro/<sensor>``: the synchronous-average RRO [nm] against the rotor angle from the index
  [deg], in a 2D plot (:data:`RRO_PATH`) whose cursor is the current step;
- ``/runout/nrro_nm/<sensor>``: the NRRO [nm] against sim time over the step's record: of each bin of
  :data:`BINS_PER_REVOLUTION` per revolution of the angle-locked samples, the smallest and the largest
  at their times (what the viewer's min/max aggregation draws at any zoom coarser than a bin; the bag
  keeps every sample, :func:`min_max_envelope`);
- ``/runout/nrro_3sigma_nm/<sensor>`` and ``/runout/rro_1x_nm/<sensor>``: the step's 3-sigma NRRO and
  1x RRO amplitude [nm], scalars on ``sim_time`` and on the sequence timeline ``speed_rpm`` (the step's
  speed, rounded to whole rpm): pick that timeline in the viewer to see them against rpm.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..analysis.runout_steps import RUNOUT_TOPICS, SENSORS, RunoutStepAnalyzer, StepRunout
from ..config import SpindleConfig
from ..io import rerun_plots as rp
from ..io import rerun_recording as rrec
from ..model.spindle import SpindleModel
from ..units import rad_s_to_rpm
from .rerun_layout import NRRO_3SIGMA_PATH, NRRO_PATH, RRO_1X_PATH, RRO_PATH

NM = 1e9
SPEED_TIMELINE = "speed_rpm"
BINS_PER_REVOLUTION = 8
COLOURS = {"ldv_axial": (31, 119, 180), "probe_x": (255, 127, 14), "probe_y": (44, 160, 44)}


def rro_frame(config: SpindleConfig, model: SpindleModel) -> rp.PlotFrame:
    """The RRO plot's axes: 0-360 deg against +-1.25 times the largest predicted sum of order amplitudes
    over the sensors at the start and the stop speed, rounded up to 10 nm (at least 10 nm)."""
    from ..solve.runout_prediction import predict_runout

    sw = config.sweep
    bound = max(sum(o.amplitude_m for o in orders) for speed in (sw.start_speed_rad_s, sw.stop_speed_rad_s)
                for orders in predict_runout(model, speed, flutter=False).orders.values())
    top = max(10.0, 10.0 * np.ceil(1.25 * NM * bound / 10.0))
    return rp.PlotFrame((0.0, 360.0), (-top, top), "rotor angle from the index [deg]", "RRO [nm]")


def min_max_envelope(times_s: np.ndarray, values: np.ndarray, bin_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Of each run of ``bin_size`` samples (``len(values)`` a multiple of it), the smallest and the largest
    sample, at their times, in time order (one sample when both are the same)."""
    t, v = np.asarray(times_s, dtype=float).ravel(), np.asarray(values, dtype=float).ravel()
    rows = v.reshape(-1, bin_size)
    base = np.arange(rows.shape[0]) * bin_size
    keep = np.unique(np.concatenate([base + rows.argmin(axis=1), base + rows.argmax(axis=1)]))
    return t[keep], v[keep]


def envelope_bin(samples_per_revolution: int) -> int:
    """The envelope's bin: the largest divisor of ``N`` up to ``N / BINS_PER_REVOLUTION`` (at least 1)."""
    n = int(samples_per_revolution)
    return max(d for d in range(1, max(1, n // BINS_PER_REVOLUTION) + 1) if n % d == 0)


class RunoutView:
    """Lay a runout sweep's analysis out in a Rerun recording (module docstring)."""

    TOPICS = ("/probe/radial",)   # beside RigView's /ldv and /sweep/status

    def __init__(self, rec: Any, config: SpindleConfig, model: SpindleModel) -> None:
        self.rec = rec
        self.analyzer = RunoutStepAnalyzer(config)
        self.frame = rro_frame(config, model)
        self._kind = {topic: kind for kind, topic in RUNOUT_TOPICS.items()}
        rp.log_axes(rec, RRO_PATH, self.frame)
        for sensor in SENSORS:
            for path, what in ((NRRO_PATH, "NRRO"), (NRRO_3SIGMA_PATH, "NRRO 3 sigma"), (RRO_1X_PATH, "1x RRO")):
                rrec.log_series_style(rec, f"{path}/{sensor}", f"{sensor} {what} [nm]", COLOURS[sensor])

    def message(self, topic: str, msg: Any) -> None:
        """Feed one message of ``/ldv``, ``/probe/radial`` or ``/sweep/status``; log the steps it completes."""
        kind = self._kind.get(topic)
        if kind is not None:
            for step in self.analyzer.feed(kind, msg):
                self._log(step)

    def close(self) -> None:
        """Log what the end of the streams completes."""
        for step in self.analyzer.finish():
            self._log(step)

    def _log(self, step: StepRunout) -> None:
        rec, t = self.rec, step.t_end_s
        rpm = int(round(float(rad_s_to_rpm(step.speed_rad_s))))
        rr = rrec.rerun_sdk()
        indexes = [rr.TimeColumn(rrec.SIM_TIME, duration=[t]), rr.TimeColumn(SPEED_TIMELINE, sequence=[rpm])]
        rrec.log_at(rec, t)
        for r in step.results:
            n = len(r.rro_m)
            angle = 360.0 * np.arange(n + 1) / n
            rp.log_curve(rec, f"{RRO_PATH}/{r.sensor}", self.frame, angle, NM * np.append(r.rro_m, r.rro_m[:1]),
                         colour=COLOURS[r.sensor])
            rrec.log_series(rec, f"{NRRO_PATH}/{r.sensor}",
                            *min_max_envelope(r.times_s, NM * r.nrro_m, envelope_bin(r.samples_per_revolution)))
            for path, value in ((NRRO_3SIGMA_PATH, r.nrro_3sigma_m), (RRO_1X_PATH, r.orders[0].amplitude_m)):
                rec.send_columns(f"{path}/{r.sensor}", indexes=indexes, columns=rr.Scalars.columns(scalars=[NM * value]))
