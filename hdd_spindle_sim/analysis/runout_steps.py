"""Streaming runout analysis of a runout sweep: LDV, radial probes and rotor angle -> runout per step.

The one analysis that both the live analyzer node and the offline bag replay run (as
:mod:`.spinup` for the FRFs), so a replay's numbers equal the live ones bit for bit. It depends
only on message content (sample indices and sim-time stamps):

* ``/ldv`` displacement and the ``/probe/radial`` x, y and rotor-angle samples are joined into
  contiguous streams by ``first_sample_index`` (:class:`~hdd_spindle_sim.analysis.spinup._Stream`);
* a step's record starts at the stamp ``t0`` of its first "recording" sweep status
  (:mod:`hdd_spindle_sim.rig.runout_steps`) and is the ``runout_revolutions`` whole revolutions
  from the first index (rotor angle through 0) after it, at the status's target speed;
* once every stream covers it, each sensor (``ldv_axial``, ``probe_x``, ``probe_y``) is resampled
  on the unwrapped rotor angle to ``samples_per_revolution`` angles per revolution
  (:func:`~hdd_spindle_sim.analysis.runout.resample_on_angle`) and analysed
  (:func:`~hdd_spindle_sim.analysis.runout.analyze_runout`) with the configured waviness lines at
  the step's speed (eq. 22-28), when the waviness is on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.bearings import configured_lines
from ..units import TWO_PI, rad_s_to_hz, reported_rpm
from .runout import RunoutResult, analyze_runout, resample_on_angle
from .spinup import _Stream, stamp_ns

__all__ = ["RUNOUT_TOPICS", "SENSORS", "StepRunout", "RunoutStepAnalyzer"]

RUNOUT_TOPICS = {"ldv": "/ldv", "probe": "/probe/radial", "status": "/sweep/status"}
SENSORS = ("ldv_axial", "probe_x", "probe_y")
SPLINE_MARGIN_SAMPLES = 8   # samples taken beyond the last revolution for the resampling spline's end


@dataclass(frozen=True)
class StepRunout:
    """The runout of one step: one :class:`~hdd_spindle_sim.analysis.runout.RunoutResult` per sensor
    (:data:`SENSORS` order); ``t_end_s`` the sim time of the record's last sample."""

    step_index: int
    speed_rad_s: float
    t_end_s: float
    results: tuple[RunoutResult, ...]


class RunoutStepAnalyzer:
    """Cut each runout step's record from the streams and analyse it (module docstring).

    Parameters
    ----------
    config : SpindleConfig
        The LDV rate, ``sweep.runout_revolutions``, ``sweep.samples_per_revolution``, the bearings and
        the waviness lines.
    """

    def __init__(self, config: Any) -> None:
        self.config = config
        self.sample_rate_hz = float(config.vibrometer.sample_rate_hz)
        self.revolutions = int(config.sweep.runout_revolutions)
        self.samples_per_revolution = int(config.sweep.samples_per_revolution)
        self._streams = {name: _Stream() for name in ("ldv", "x", "y", "angle")}
        self._starts: dict[int, tuple[int, float]] = {}   # step -> (first sample, speed [rad/s])
        self._done: set[int] = set()

    def record_samples(self, speed_rad_s: float) -> int:
        """Samples from a step's record start that hold its revolutions after the first index."""
        return int(math.ceil((self.revolutions + 1) * self.sample_rate_hz / rad_s_to_hz(speed_rad_s))) \
            + SPLINE_MARGIN_SAMPLES

    def feed(self, kind: str, msg: Any) -> list[StepRunout]:
        """Add one message of ``kind`` (a key of :data:`RUNOUT_TOPICS`): LdvBlock, RadialProbeBlock or SweepStatus."""
        if kind == "ldv":
            self._streams["ldv"].add(int(msg.first_sample_index), msg.displacement_m)
        elif kind == "probe":
            for name, values in (("x", msg.x_m), ("y", msg.y_m), ("angle", msg.rotor_angle_rad)):
                self._streams[name].add(int(msg.first_sample_index), values)
        elif kind == "status":
            step = int(msg.step_index)
            if msg.state == "recording" and step not in self._starts and step not in self._done:
                index = int(round(stamp_ns(msg) * self.sample_rate_hz / 1e9))
                self._starts[step] = (index, float(msg.target_speed_rad_s))
        else:
            raise ValueError(f"kind={kind!r}: must be one of {', '.join(RUNOUT_TOPICS)}")
        return self._update()

    def finish(self) -> list[StepRunout]:
        """Close the streams' gaps and emit what they cover (end of a run or of a bag)."""
        for stream in self._streams.values():
            stream.close_gaps()
        return self._update()

    def _update(self) -> list[StepRunout]:
        out = []
        for step in sorted(self._starts):
            start, speed = self._starts[step]
            stop = start + self.record_samples(speed)
            if any(s.end < stop for s in self._streams.values()):
                break   # steps in order: a later one waits for this one
            if any(s.base > start for s in self._streams.values()):   # the streams began after it
                del self._starts[step]
                continue
            out.append(self._analyze(step, start, stop, speed))
            del self._starts[step]
            self._done.add(step)
            for stream in self._streams.values():
                stream.drop_before(stop)
        return out

    def _analyze(self, step: int, start: int, stop: int, speed: float) -> StepRunout:
        s = self._streams
        phi = np.unwrap(s["angle"].slice(start, stop))
        t = (start + np.arange(stop - start)) / self.sample_rate_hz
        lines = [(ln.name, ln.frequency_hz) for ln in configured_lines(self.config, speed)] \
            if self.config.waviness.enabled else []
        results = []
        for sensor, name in zip(SENSORS, ("ldv", "x", "y")):
            x = s[name].slice(start, stop)
            locked, times = resample_on_angle(phi, x, self.samples_per_revolution, t)
            results.append(analyze_runout(locked[:self.revolutions], speed / TWO_PI, sensor=sensor,
                                          speed_rpm=reported_rpm(speed), lines=lines,
                                          times_s=times[:self.revolutions]))
        return StepRunout(step_index=step, speed_rad_s=speed, t_end_s=(stop - 1) / self.sample_rate_hz,
                          results=tuple(results))
