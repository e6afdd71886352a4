"""What a spin-up test shows in the Rerun viewer, laid out from the rig's messages (no ROS needed).

:class:`RigView` is fed the rig's signals as they are recorded (LDV and force blocks, spindle speed,
sweep status, FRFs) and lays them out for the default blueprint of
:func:`~hdd_spindle_sim.rig.rerun_layout.default_blueprint`:

- LDV displacement [µm], hammer force [N] and speed [rpm] against sim time. Around every impact
  (found on the force channel) every sample is kept, ``detail_s`` of LDV ring-down (by default the
  FRF record, at most ``DETAIL_S`` = 0.2 s: the slowest mode of the examples, near 600 Hz with a
  damping ratio of 0.01, has decayed by exp(-7.5) then) and ``force_detail_s`` of force; elsewhere
  only the min and max of each ``envelope_s`` bin
  (:class:`~hdd_spindle_sim.analysis.sample_reduction.SampleReducer`), which is what the viewer's
  min/max aggregation draws at any zoom coarser than a bin.
- The FRF at the time cursor, |H| in dB re 1 m/N over the band of interest
  (:func:`~hdd_spindle_sim.rig.rerun_layout.view_frames`), with the model's modes at the step's
  speed (:func:`~hdd_spindle_sim.solve.modal.modes`) as vertical lines; its coherence; the step's
  FRF peaks as the cursor of the Campbell diagram.
- The disk stack in 3D, moving after each impact (:mod:`.rerun_stack_view`).
- In a runout sweep, each step's runout per sensor (:mod:`.rerun_runout_view`).
- At the end: the waterfall of all FRFs and the model's Campbell diagram with the measured modes
  (the analyzer's per-step modal fit when it publishes /frf/modes, else the FRF peaks), the
  crossings and the safe operating window (:mod:`.rerun_model_plots`).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..analysis.sample_reduction import SampleReducer
from ..config import SpindleConfig
from ..errors import SpindleSimError
from ..io import rerun_plots as rp
from ..io import rerun_recording as rrec
from ..io.mode_colours import family_colour
from ..io.msg_codec import decode_frf, decode_step_modes
from ..model.spindle import SpindleModel, assemble_spindle
from ..solve.modal import modes
from ..units import m_to_um, magnitude_db, rad_s_to_rpm
from .report import frf_peaks
from .rerun_layout import (CAMPBELL_PATH, COHERENCE_PATH, FORCE_PATH, FRF_PATH, LDV_PATH, LOG_PATH, SPEED_PATH,
                           WATERFALL_PATH, view_frames)
from .rerun_model_plots import ModelPlots, log_campbell, log_waterfall
from .rerun_runout_view import RunoutView
from .rerun_stack_view import StackView

DETAIL_S = 0.2                        # default cap of the full-rate LDV window after each impact [s]
SEND_ROWS = 32768                     # rows per send_columns of the LDV / force series


class RigView:
    """Lay a spin-up test out in a Rerun recording (see module docstring).

    Parameters
    ----------
    rec : rerun.RecordingStream
        An open recording (:func:`~hdd_spindle_sim.io.rerun_recording.open_recording`).
    config : SpindleConfig
    model : SpindleModel, optional
        Built from ``config`` when omitted.
    detail_s, force_detail_s : float
        Time after each impact onset kept at the full sample rate on the LDV and force channels [s];
        ``detail_s`` defaults to the FRF record length ``sweep.record_length_s``, at most
        ``DETAIL_S`` (the ring-down that is visible at all; the bag keeps every sample).
    envelope_s : float
        Bin of the min/max envelope elsewhere [s].
    frames_per_impact : int
        3D frames per impact (0: no 3D motion); ``frame_interval_s`` [s] apart.
    model_plots_from : callable, optional
        Returns the model's Campbell branches and safe window computed elsewhere
        (:class:`~.rerun_model_plots.ModelPlots` ``given``); by default computed here.
    step_models_from : callable, optional
        Returns ``(config, [(step_index, speed_rad_s, frequency_hz, labels, peak_indices), ...])``: each
        step's model modes at its speed and its FRF's peaks at any frequency, computed elsewhere for
        this config (the launcher's report, :func:`~.report.step_models`); called once, at
        :meth:`close`, where the FRF panels are then logged (at their times, as without it). A step it
        lacks, or at another speed, is computed here.
    """

    TOPICS = ("/ldv", "/hammer/force", "/spindle/state", "/sweep/status", "/frf", "/frf/modes", *RunoutView.TOPICS)

    def __init__(self, rec: Any, config: SpindleConfig, *, model: SpindleModel | None = None,
                 detail_s: float | None = None, force_detail_s: float = 0.004, envelope_s: float = 0.002,
                 frames_per_impact: int = 8, frame_interval_s: float = 5e-4,
                 model_plots_from: Callable[[], Any] | None = None,
                 step_models_from: Callable[[], Any] | None = None) -> None:
        if detail_s is None:
            detail_s = min(config.sweep.record_length_s, DETAIL_S)
        for name, value, low in (("detail_s", detail_s, 0.0), ("force_detail_s", force_detail_s, 0.0),
                                 ("envelope_s", envelope_s, 0.0), ("frame_interval_s", frame_interval_s, 0.0)):
            if not (np.isfinite(value) and value > low):
                raise SpindleSimError(f"{name}={value!r}: must be a finite number > {low:g}")
        if int(frames_per_impact) != frames_per_impact or not 0 <= frames_per_impact <= 1000:
            raise SpindleSimError(f"frames_per_impact={frames_per_impact!r}: must be an integer in [0, 1000]")
        self.rec, self.config, self.detail_s = rec, config, float(detail_s)
        self.model = model if model is not None else assemble_spindle(config)
        self.fs = fs = config.vibrometer.sample_rate_hz
        self.pre = max(1, round(config.sweep.pre_trigger_s * fs))
        self.reducer = SampleReducer(trigger_n=0.01 * config.hammer.peak_force_n, pre=self.pre,
                                     detail=(max(1, round(force_detail_s * fs)), max(1, round(detail_s * fs))),
                                     envelope=max(2, round(envelope_s * fs)))
        self.t_offset_s: float | None = None
        self.speed_history: list[tuple[float, float]] = []
        self.last_time_s = 0.0
        self.frfs: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}   # step -> (speed_rad_s, f_hz, |H|)
        self.peaks: list[tuple[float, float]] = []
        self.identified: list[tuple[float, float]] = []
        self.status_seen: set[tuple[int, str]] = set()
        self._unsent: tuple[list, list] = ([], [])
        self._n_unsent = [0, 0]
        self._step_models_from = step_models_from
        self._deferred: list[tuple] = []   # the FRF panels waiting for step_models_from
        self.frames = view_frames(config, self.model)
        self.f_max_hz = self.frames.f_max_hz
        self._log_static()
        self.stack = StackView(rec, config, self.model, pre=self.pre, frames_per_impact=int(frames_per_impact),
                               frame_stride=max(1, round(frame_interval_s * fs)), time_of=self._time)
        self._model_plots = ModelPlots(config, self.model, self.frames.rpm_range, self.f_max_hz,
                                       given=model_plots_from)
        self.runout = RunoutView(rec, config, self.model) if config.sweep.mode == "runout" else None

    def _log_static(self) -> None:
        rec, fr = self.rec, self.frames
        rrec.log_series_style(rec, LDV_PATH, "LDV displacement [µm]", (31, 119, 180))
        rrec.log_series_style(rec, FORCE_PATH, "hammer force [N]", (214, 39, 40))
        rrec.log_series_style(rec, SPEED_PATH, "spindle speed [rpm]", (44, 160, 44))
        rp.log_axes(rec, FRF_PATH, fr.frf)
        rp.log_axes(rec, COHERENCE_PATH, fr.coherence)
        rp.log_axes(rec, WATERFALL_PATH, fr.waterfall, grid=False)
        rp.log_axes(rec, CAMPBELL_PATH, fr.campbell)

    # ------------------------------------------------------------------ streams

    def message(self, topic: str, t_s: float, msg: Any) -> None:
        """Dispatch one message of the rig's topics (ROS or bag-decoded, read by field name) at ``t_s`` [s]."""
        if self.runout is not None:
            self.runout.message(topic, msg)
        if topic in ("/ldv", "/hammer/force"):
            self.samples("ldv" if topic == "/ldv" else "force", msg.first_sample_index, t_s,
                         msg.displacement_m if topic == "/ldv" else msg.force_n)
        elif topic == "/spindle/state":
            self.speed(t_s, msg.speed_rad_s)
        elif topic == "/sweep/status":
            self.sweep_status(t_s, msg.step_index, msg.n_steps, msg.state, msg.target_speed_rad_s, msg.message)
        elif topic == "/frf":
            step = decode_frf(msg)
            est = step.estimate
            self.frf(t_s, step.step_index, step.speed_rad_s, est.frequency_hz, est.H[0, 0], est.coherence[0, 0],
                     n_averages=est.n_averages, n_rejected=step.n_rejected, rejection_reasons="\n".join(step.reasons))
        elif topic == "/frf/modes":
            sm = decode_step_modes(msg)
            self.step_modes(sm.speed_rad_s, sm.frequency_hz, list(sm.labels))

    def _time(self, index: np.ndarray | int) -> np.ndarray | float:
        return (self.t_offset_s or 0.0) + np.asarray(index) / self.fs

    def samples(self, channel: str, first_index: int, t0_s: float, values: Any) -> None:
        """Take a block of ``"ldv"`` [m] or ``"force"`` [N] samples, the first at ``t0_s`` [s] (the config's
        sample rate)."""
        if self.t_offset_s is None:
            self.t_offset_s = float(t0_s) - first_index / self.fs
        values = np.asarray(values, dtype=np.float64)
        ch = 0 if channel == "force" else 1
        onsets = self.reducer.add(ch, first_index, values)
        if ch == 0:
            self.stack.force_block(first_index, values, onsets)
        self._send(ch)
        self.last_time_s = max(self.last_time_s, float(t0_s) + values.size / self.fs)

    def _send(self, ch: int, final: bool = False) -> None:
        """Send what the reducer has decided, in batches of ``SEND_ROWS`` (a few large chunks, not many small)."""
        idx, val = self.reducer.take(ch, final=final)
        buf = self._unsent[ch]
        if idx.size:
            buf.append((idx, val))
            self._n_unsent[ch] += idx.size
        if buf and (final or self._n_unsent[ch] >= SEND_ROWS):
            idx = np.concatenate([i for i, _ in buf])
            val = np.concatenate([v for _, v in buf])
            buf.clear()
            self._n_unsent[ch] = 0
            rrec.log_series(self.rec, FORCE_PATH if ch == 0 else LDV_PATH, self._time(idx),
                            val if ch == 0 else m_to_um(val))

    def speed(self, t_s: float, speed_rad_s: float) -> None:
        """Log the spindle speed [rad/s] at ``t_s`` (shown in rpm)."""
        self.stack.speed(t_s, speed_rad_s)
        rpm = float(rad_s_to_rpm(speed_rad_s))
        self.speed_history.append((float(t_s), rpm))
        rrec.log_scalar(self.rec, SPEED_PATH, t_s, rpm)
        self.last_time_s = max(self.last_time_s, float(t_s))

    def sweep_status(self, t_s: float, step_index: int, n_steps: int, state: str, target_rad_s: float,
                     message: str = "") -> None:
        """Log a /sweep/status message: one log line per (step, state) seen first."""
        key = (int(step_index), str(state))
        if key in self.status_seen:
            return
        self.status_seen.add(key)
        level = "ERROR" if state == "failed" else "INFO"
        text = f"step {step_index + 1}/{n_steps}  {float(rad_s_to_rpm(target_rad_s)):.1f} rpm  {state}"
        rrec.log_text(self.rec, LOG_PATH, t_s, text + (f": {message}" if message else ""), level)

    def frf(self, t_s: float, step_index: int, speed_rad_s: float, frequency_hz: Any, H: Any, coherence: Any, *,
            n_averages: int = 0, n_rejected: int | None = None, rejection_reasons: str = "") -> None:
        """Log one step's FRF [m/N]: the FRF and coherence plots at ``t_s``, the step's log line, its peaks."""
        f = np.asarray(frequency_hz, dtype=float)
        H = np.asarray(H)
        coherence = np.asarray(coherence, dtype=float)
        if H.shape != f.shape or coherence.shape != f.shape or f.ndim != 1:
            raise SpindleSimError(f"H.shape={H.shape}, coherence.shape={coherence.shape}: expected {f.shape}")
        self.frfs[int(step_index)] = (float(speed_rad_s), f, np.abs(H))
        panel = (t_s, step_index, speed_rad_s, f, H, coherence, n_averages, n_rejected, rejection_reasons)
        if self._step_models_from is not None:
            self._deferred.append(panel)
        else:
            self._frf_panel(*panel)

    def _frf_panel(self, t_s: float, step_index: int, speed_rad_s: float, f: np.ndarray, H: np.ndarray,
                   coherence: np.ndarray, n_averages: int, n_rejected: int | None, rejection_reasons: str,
                   given: tuple | None = None) -> None:
        """Log one step's FRF panel (:meth:`frf`); ``given``: the step's ``(speed_rad_s, frequency_hz,
        labels, peak_indices)`` of ``step_models_from``, taken at that speed."""
        rec, fr, band = self.rec, self.frames, f <= self.f_max_hz
        rpm = float(rad_s_to_rpm(speed_rad_s))
        if given is not None and given[0] == speed_rad_s:
            # all the modes at the speed, cut as modes(max_frequency_hz=...) cuts them: each label is its
            # mode's own (a degenerate cluster, the one rule that looks at neighbours, shares a frequency)
            keep = np.asarray(given[1]) <= self.f_max_hz
            mode_hz, mode_labels = np.asarray(given[1])[keep], [lab for lab, k in zip(given[2], keep) if k]
            peaks = frf_peaks(f, H, max_frequency_hz=self.f_max_hz, indices=given[3])
        else:
            m = modes(self.model, speed_rad_s, max_frequency_hz=self.f_max_hz)
            mode_hz, mode_labels = m.frequency_hz, list(m.labels)
            peaks = frf_peaks(f, H, max_frequency_hz=self.f_max_hz)
        rrec.log_at(rec, t_s)
        rp.log_curve(rec, f"{FRF_PATH}/measured", fr.frf, f[band], magnitude_db(H[band]))
        rp.log_vertical_marks(rec, f"{FRF_PATH}/model_modes", fr.frf, mode_hz,
                              [f"{lab} {fr_hz:.0f} Hz" for lab, fr_hz in zip(mode_labels, mode_hz)],
                              [family_colour(lab) + (150,) for lab in mode_labels])
        rp.log_text_marks(rec, f"{FRF_PATH}/title", fr.frf, [0.5 * self.f_max_hz], [fr.frf.y_range[1] - 4.0],
                          [f"step {step_index + 1}: {rpm:.0f} rpm, model modes as vertical lines"],
                          colour=rp.BLACK, radius=0.1)
        rp.log_curve(rec, f"{COHERENCE_PATH}/measured", fr.coherence, f[band], coherence[band], colour=(44, 160, 44))
        self.peaks += [(rpm, float(p)) for p in peaks]
        rp.log_vertical_marks(rec, f"{CAMPBELL_PATH}/cursor", fr.campbell, [rpm], [f"step {step_index + 1}"],
                              [(0, 0, 0, 120)])
        if peaks.size:
            rp.log_text_marks(rec, f"{CAMPBELL_PATH}/cursor_peaks", fr.campbell, np.full(peaks.size, rpm), peaks,
                              [], colour=(0, 0, 0), radius=3.5, show_labels=False)
        rejected = "" if n_rejected is None else f", {n_rejected} rejected hit(s)"
        if rejection_reasons:
            rejected += " (" + "; ".join(r for r in rejection_reasons.splitlines() if r) + ")"
        level = "WARN" if n_rejected else "INFO"
        rrec.log_text(rec, LOG_PATH, t_s, f"step {step_index + 1}  {rpm:.1f} rpm  FRF: {n_averages} average(s)"
                      f"{rejected}, {peaks.size} peak(s) <= {self.f_max_hz:.0f} Hz", level)

    def step_modes(self, speed_rad_s: float, frequency_hz: Any, labels: list[str]) -> None:
        """Take the modes identified in one step's FRF (the analyzer's per-step fit; NaN: not identified): shown as
        the measured points of the Campbell diagram instead of the FRF peaks."""
        rpm = float(rad_s_to_rpm(speed_rad_s))
        f = np.asarray(frequency_hz, dtype=float)
        self.identified += [(rpm, float(x)) for x in f[np.isfinite(f)]]

    # ------------------------------------------------------------------ end of run

    def close(self) -> None:
        """Flush the sample streams; log the waterfall, the Campbell diagram, the crossings and the safe window."""
        if self._deferred:
            self._model_plots.result()   # the model plots come first on the source of the step models
            sent = self._step_models_from()
            given = {int(step[0]): step[1:] for step in sent[1]} if sent and sent[0] == self.config else {}
            for panel in self._deferred:
                self._frf_panel(*panel, given=given.get(int(panel[1])))
            self._deferred.clear()
        for ch in (0, 1):
            self._send(ch, final=True)
        self.stack.close()
        if self.runout is not None:
            self.runout.close()
        log_waterfall(self.rec, self.frames.waterfall, self.config, [self.frfs[k] for k in sorted(self.frfs)],
                      self.f_max_hz)
        log_campbell(self.rec, self.frames.campbell, self._model_plots.result(),
                     self.identified or self.peaks,      # identified modes when the analyzer sends them
                     self.speed_history, self.last_time_s)
