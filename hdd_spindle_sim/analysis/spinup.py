"""Streaming spin-up analysis: impacts in a force stream -> one averaged FRF per sweep step.

This is the one analysis that both the live analyzer node and the offline bag replay run, so the
FRFs of a replay equal the live ones bit for bit. It therefore depends only on message *content*
(sample indices and sim-time stamps), never on the order in which the topics arrive:

* the force and displacement blocks are joined into two contiguous streams by
  ``first_sample_index`` (blocks may arrive out of order; a gap stops the stream there);
* a hysteresis trigger (:func:`~hdd_spindle_sim.analysis.impacts.detect_impacts` semantics) scans
  the force stream; each trigger opens a record of ``n_record`` samples that starts
  ``n_pretrigger`` samples earlier; a trigger inside the previous record is its second hit;
* a record is **finalized** once both streams cover it, a spindle state stamped at or after its
  last sample has arrived and a sweep status stamped at or after its trigger has arrived (each
  topic arrives in order, so the state and the status needed for its tags are there; the sweep
  node repeats its status with every spindle state, so this never waits long). It is tagged with
  the speed of the last state stamped at or before the trigger (a state gives the speed at the end
  of its block, so that is the speed the block holding the trigger started at: the spindle has
  settled before a step's impacts, while the next step's speed command may act later in that block
  when a record is shorter than a block) and with the step index of the last sweep status stamped
  at or before the trigger, and checked by
  :func:`~hdd_spindle_sim.analysis.impacts.cut_impact_records` (double hit, clipping);
* a step's FRF (:func:`~hdd_spindle_sim.analysis.frf_estimate.estimate_frf` over its accepted
  records) is emitted when ``impacts_per_step`` records of the step are finalized, when a record of
  a later step is finalized, or when the analysis has passed a ``done``/``failed``/``canceled`` sweep status
  (and on :meth:`SpinupAnalyzer.finish`); a record triggered after that status is not the sweep's and
  is dropped (the end status is known when it is finalized, since its tagging status comes later).

Messages are read by attribute (``msg.header.stamp.sec``, ``msg.force_n`` ...), which rclpy
messages and the decoded objects of :func:`hdd_spindle_sim.io.bag.read_bag` both provide.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.analysis.block_counter import BlockCounter
from hdd_spindle_sim.analysis.frf_estimate import FrfEstimate, check_estimator, estimate_frf
from hdd_spindle_sim.analysis.impacts import ImpactRecord, cut_impact_records
from hdd_spindle_sim.analysis.windows import ImpactWindow, exponential_tau_for_end_value
from hdd_spindle_sim.errors import ConfigError

__all__ = ["StepFrf", "SpinupAnalyzer", "default_trigger_level_n", "frf_window", "stamp_ns", "TOPICS"]

TOPICS = {"force": "/hammer/force", "ldv": "/ldv", "state": "/spindle/state", "status": "/sweep/status"}
END_STATES = ("done", "failed", "canceled")


def default_trigger_level_n(config: Any) -> float:
    """Default force trigger level [N]: 5 % of the configured hammer peak force."""
    return 0.05 * config.hammer.peak_force_n


FORCE_WINDOW_MARGIN_S = 1e-3   # the default force window ends this long after the hammer contact


def frf_window(config: Any) -> ImpactWindow | None:
    """The :class:`ImpactWindow` of ``config.frf`` (``None``: rectangular).

    ``force_exponential``: both windows start at the record's first sample, so force and response
    are zero before ``t0`` up to the pre-trigger noise and ``H_w(i w) = H(i w + 1/tau)`` holds
    (:mod:`~hdd_spindle_sim.analysis.windows`). The exponential ends at ``frf.exponential_end_value``
    on the record's last sample; the force window is flat over ``frf.force_window_s`` (default: the
    pre-trigger, the hammer contact and 1 ms for the force gauge's ringing).
    """
    frf, sweep = config.frf, config.sweep
    if frf.window == "rectangular":
        return None
    fs = config.vibrometer.sample_rate_hz
    n_record = int(round(sweep.record_length_s * fs))
    tau = exponential_tau_for_end_value(n_record, fs, frf.exponential_end_value)
    flat = frf.force_window_s
    if flat is None:
        flat = sweep.pre_trigger_s + config.hammer.duration_s + FORCE_WINDOW_MARGIN_S
    return ImpactWindow(exponential_tau_s=tau, force_flat_s=min(flat, sweep.record_length_s), start_s=0.0)


def stamp_ns(msg: Any) -> int:
    """Return ``msg.header.stamp`` in integer nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(getattr(stamp, "nanosec", getattr(stamp, "nsec", 0)))


@dataclass(frozen=True)
class StepFrf:
    """The FRF of one sweep step.

    ``trigger_time_s`` is the sim time of the step's first trigger [s]; ``n_records`` counts every
    record cut in the step, ``n_rejected`` those left out of the average (with ``reasons``).
    """

    step_index: int
    speed_rad_s: float
    trigger_time_s: float
    estimate: FrfEstimate
    n_records: int
    n_rejected: int
    reasons: tuple[str, ...] = ()


MAX_GAP_FILL_SAMPLES = 1 << 20  # a larger jump restarts the stream instead of filling it with NaN


class _Stream:
    """A contiguous sample stream rebuilt from blocks; ``base`` is the index of ``data[0]``.

    Blocks are joined by ``first_sample_index``, in the order and with the counts of
    :class:`~hdd_spindle_sim.analysis.block_counter.BlockCounter` (the recorder's counter too): a
    duplicate is ignored, a block past a hole waits for it, and a hole declared a gap (more than
    ``MAX_PENDING_BLOCKS`` blocks waiting behind it, or still open at :meth:`close_gaps`) is filled
    with NaN (records over it are dropped).
    """

    def __init__(self) -> None:
        self.base = 0
        self.data = np.zeros(0)
        self.started = False
        self.counter = BlockCounter()
        self.pending: dict[int, np.ndarray] = {}   # new samples of the blocks the counter holds back

    @property
    def end(self) -> int:
        return self.base + self.data.size

    def add(self, first: int, values: npt.ArrayLike) -> None:
        values = np.asarray(values, dtype=np.float64)
        start = self.counter.add(first, values.size)
        if start is None:
            return
        if not self.started:
            self.base, self.data, self.started = first, values.copy(), True
            return
        self.pending[start] = values[start - first:]
        self._join()
        while self.counter.overfull:
            self._fill(*self.counter.close_gap())
            self._join()

    def _join(self) -> None:
        for start in self.counter.ready():
            self.data = np.concatenate([self.data, self.pending.pop(start)])

    def _fill(self, start: int, n_missing: int) -> None:
        if n_missing > MAX_GAP_FILL_SAMPLES:   # restart at the next block
            self.base, self.data = start + n_missing, np.zeros(0)
        else:
            self.data = np.concatenate([self.data, np.full(n_missing, np.nan)])

    def close_gaps(self) -> None:
        """Declare every hole before the pending blocks a gap (NaN-filled, counted) and join them."""
        while self.counter.pending:
            self._fill(*self.counter.close_gap())
            self._join()

    def faults(self) -> dict[str, int]:
        return self.counter.counts()

    def slice(self, start: int, stop: int) -> np.ndarray:
        return self.data[start - self.base:stop - self.base]

    def drop_before(self, index: int) -> None:
        k = min(max(0, index - self.base), self.data.size)
        if k:
            self.data, self.base = self.data[k:], self.base + k


class SpinupAnalyzer:
    """Detect impacts, cut records, average them per sweep step and return one FRF per step.

    Parameters
    ----------
    sample_rate_hz : float
        Sample rate of force and displacement [Hz].
    record_length_s : float
        Record length [s] (``sweep.record_length_s``).
    pre_trigger_s : float
        Samples kept before the trigger [s].
    impacts_per_step : int
        Records that complete a step; a sweep status with ``impacts_per_step`` > 0 (a sweep
        started by a service or action request with its own count) replaces it.
    trigger_level_n : float
        Force trigger level [N]; re-arms below half of it.
    estimator : {"H1", "H2", "Hv"}
    window : ImpactWindow, optional
        Windows for :func:`estimate_frf`; ``None``: rectangular.
    hv_noise_ratio : float, optional
        ``k`` of the Hv estimator (:func:`estimate_frf`).
    """

    def __init__(self, sample_rate_hz: float, record_length_s: float, pre_trigger_s: float, *,
                 impacts_per_step: int, trigger_level_n: float, estimator: str = "H1",
                 window: ImpactWindow | None = None, hv_noise_ratio: float = 1.0) -> None:
        if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ConfigError(f"sample_rate_hz={sample_rate_hz!r}: must be > 0")
        check_estimator(estimator)
        if estimator == "Hv" and not (np.isfinite(hv_noise_ratio) and hv_noise_ratio > 0):
            raise ConfigError(f"hv_noise_ratio={hv_noise_ratio!r}: must be a finite number > 0")
        if not (np.isfinite(trigger_level_n) and trigger_level_n > 0):
            raise ConfigError(f"trigger_level_n={trigger_level_n!r}: must be > 0")
        if int(impacts_per_step) != impacts_per_step or impacts_per_step < 1:
            raise ConfigError(f"impacts_per_step={impacts_per_step!r}: must be an integer >= 1")
        self.sample_rate_hz = float(sample_rate_hz)
        self.n_record = int(round(record_length_s * sample_rate_hz))
        self.n_pretrigger = int(round(pre_trigger_s * sample_rate_hz))
        if self.n_record < 2 or not 0 <= self.n_pretrigger < self.n_record:
            raise ConfigError(f"record_length_s={record_length_s!r}, pre_trigger_s={pre_trigger_s!r}: need "
                              f">= 2 samples per record and 0 <= pre_trigger_s < record_length_s")
        self.impacts_per_step = int(impacts_per_step)
        self.trigger_level_n = float(trigger_level_n)
        self.rearm_level_n = 0.5 * self.trigger_level_n
        self.estimator = estimator
        self.window = window
        self.hv_noise_ratio = float(hv_noise_ratio)
        self._force, self._disp = _Stream(), _Stream()
        self._scan = 0                 # next force sample index to scan
        self._armed = True
        self._record_end = -1          # one past the last opened record
        self._pending: list[int] = []  # trigger indices waiting for data
        self._state_idx: list[int] = []
        self._state_speed: list[float] = []
        self._status_idx: list[int] = []
        self._status_step: list[int] = []
        self._end_idx: int | None = None
        self._final = False            # finish() called: no further message will arrive
        self._steps: dict[int, list[tuple[ImpactRecord, float]]] = {}
        self._emitted: set[int] = set()
        self.n_triggers = 0
        self.n_records_lost_to_gaps = 0
        self.n_records_untagged = 0

    # -- inputs ----------------------------------------------------------------------------------
    @classmethod
    def from_config(cls, config: Any, *, estimator: str | None = None,
                    trigger_level_n: float | None = None) -> "SpinupAnalyzer":
        """Build the analyzer of a :class:`~hdd_spindle_sim.config.SpindleConfig`: its LDV rate, the
        sweep's record length, pre-trigger and hits per step, and the ``frf`` section's estimator,
        window and Hv noise ratio (``estimator`` overrides the config's)."""
        sweep, frf = config.sweep, config.frf
        level = default_trigger_level_n(config) if trigger_level_n is None else trigger_level_n
        return cls(config.vibrometer.sample_rate_hz, sweep.record_length_s, sweep.pre_trigger_s,
                   impacts_per_step=sweep.impacts_per_step, trigger_level_n=level,
                   estimator=frf.estimator if estimator is None else estimator, window=frf_window(config),
                   hv_noise_ratio=frf.hv_noise_ratio)

    def _index(self, t_ns: int) -> int:
        return int(round(t_ns * self.sample_rate_hz / 1e9))

    def add_force(self, first_sample_index: int, force_n: npt.ArrayLike) -> list[StepFrf]:
        """Add a block of hammer force [N] starting at sample ``first_sample_index``."""
        self._force.add(int(first_sample_index), force_n)
        self._scan_triggers()
        return self._update()

    def add_displacement(self, first_sample_index: int, displacement_m: npt.ArrayLike) -> list[StepFrf]:
        """Add a block of LDV displacement [m] starting at sample ``first_sample_index``."""
        self._disp.add(int(first_sample_index), displacement_m)
        return self._update()

    def add_state(self, t_ns: int, speed_rad_s: float) -> list[StepFrf]:
        """Add a spindle state: speed [rad/s] at sim time ``t_ns``."""
        idx = self._index(t_ns)
        if not self._state_idx or idx >= self._state_idx[-1]:
            self._state_idx.append(idx)
            self._state_speed.append(float(speed_rad_s))
        return self._update()

    def add_status(self, t_ns: int, step_index: int, state: str, impacts_per_step: int = 0) -> list[StepFrf]:
        """Add a sweep status: step ``step_index`` in ``state`` from sim time ``t_ns`` (with the sweep's
        ``impacts_per_step``, if > 0)."""
        if impacts_per_step > 0:
            self.impacts_per_step = int(impacts_per_step)
        idx = self._index(t_ns)
        pos = bisect.bisect_right(self._status_idx, idx)
        self._status_idx.insert(pos, idx)
        self._status_step.insert(pos, int(step_index))
        if state in END_STATES:
            self._end_idx = idx if self._end_idx is None else min(self._end_idx, idx)
        elif self._end_idx is not None and idx > self._end_idx and not self._steps:
            self._end_idx, self._emitted = None, set()   # a new sweep after the last one ended
        return self._update()

    def feed(self, kind: str, msg: Any) -> list[StepFrf]:
        """Add one message of ``kind`` (a key of :data:`TOPICS`): ForceBlock, LdvBlock, SpindleState or SweepStatus."""
        if kind == "force":
            return self.add_force(msg.first_sample_index, msg.force_n)
        if kind == "ldv":
            return self.add_displacement(msg.first_sample_index, msg.displacement_m)
        if kind == "state":
            return self.add_state(stamp_ns(msg), msg.speed_rad_s)
        if kind == "status":
            return self.add_status(stamp_ns(msg), msg.step_index, msg.state, getattr(msg, "impacts_per_step", 0))
        raise ConfigError(f"kind={kind!r}: must be one of {', '.join(TOPICS)}")

    def stream_faults(self) -> dict[str, int]:
        """Gaps and duplicates seen in the force and displacement blocks (by ``first_sample_index``).

        ``{ldv,force}_{n_blocks,n_duplicate_blocks,n_gaps,n_missing_samples}`` and
        ``n_records_lost_to_gaps`` (impact records dropped because a gap lies inside them) and
        ``n_records_untagged`` (records whose trigger precedes the first spindle state or sweep status
        heard: a stream joined mid-run, whose step and speed are unknown).
        """
        out = {f"ldv_{k}": v for k, v in self._disp.faults().items()}
        out.update({f"force_{k}": v for k, v in self._force.faults().items()})
        out["n_records_lost_to_gaps"] = self.n_records_lost_to_gaps
        out["n_records_untagged"] = self.n_records_untagged
        return out

    def held_blocks(self) -> dict[str, tuple[int, int]]:
        """Per stream (``ldv``, ``force``): blocks waiting behind a hole not yet declared a gap, and the
        first missing sample index (``(0, end)`` when none wait)."""
        return {"ldv": (len(self._disp.pending), self._disp.end), "force": (len(self._force.pending), self._force.end)}

    def finish(self) -> list[StepFrf]:
        """Emit every step that still holds records (end of a run or of a bag)."""
        self._final = True
        self._force.close_gaps()
        self._disp.close_gaps()
        self._scan_triggers()
        out = self._update()
        return out + [frf for step in sorted(self._steps) if (frf := self._emit(step)) is not None]

    # -- processing ------------------------------------------------------------------------------
    def _scan_triggers(self) -> None:
        x = self._force.slice(self._scan, self._force.end)
        i = 0
        while i < x.size:
            if self._armed:
                above = np.flatnonzero(x[i:] >= self.trigger_level_n)
                if not above.size:
                    i = x.size   # all scanned: a quiet stretch must not be kept (or rescanned) forever
                    break
                i += int(above[0])
                t = self._scan + i
                self._armed = False
                self.n_triggers += 1
                if t >= self._record_end and t - self.n_pretrigger >= self._force.base:
                    self._pending.append(t)
                    self._record_end = t - self.n_pretrigger + self.n_record
            else:
                below = np.flatnonzero(x[i:] < self.rearm_level_n)
                if not below.size:
                    i = x.size
                    break
                i += int(below[0])
                self._armed = True
        self._scan = self._force.end if i >= x.size else self._scan + i

    def _frontier(self) -> int:
        """Sample index up to which every stream is complete."""
        state = self._state_idx[-1] if self._state_idx else -1
        return min(self._force.end, self._disp.end if self._disp.started else -1, state)

    def _status_cover(self) -> int:
        """Sample index up to which the sweep status (the step tag) is known."""
        if self._final:
            return np.iinfo(np.int64).max
        return self._status_idx[-1] if self._status_idx else -1

    def _update(self) -> list[StepFrf]:
        out: list[StepFrf] = []
        frontier, status = self._frontier(), self._status_cover()
        while self._pending and self._pending[0] - self.n_pretrigger + self.n_record <= frontier \
                and self._pending[0] <= status:
            out.extend(self._finalize(self._pending.pop(0)))
        if self._end_idx is not None and frontier >= self._end_idx and not self._pending:
            out.extend(frf for step in sorted(self._steps) if (frf := self._emit(step)) is not None)
        keep = min([self._scan] + [t - self.n_pretrigger for t in self._pending]) - self.n_pretrigger
        self._force.drop_before(keep)
        self._disp.drop_before(keep)
        self._drop_tags_before(min([self._scan] + self._pending))
        return out

    def _drop_tags_before(self, first_trigger: int) -> None:
        """Forget the states and statuses no trigger at or after ``first_trigger`` (every trigger still to
        be finalised: pending, or still to be scanned) is tagged by: all but the last at or before it. A
        run's tags (a state and a status per block) are then held for the records in flight only, not for
        the whole run."""
        for idx, values in ((self._state_idx, self._state_speed), (self._status_idx, self._status_step)):
            k = bisect.bisect_right(idx, first_trigger) - 1
            if k > 0:
                del idx[:k], values[:k]

    def _finalize(self, t: int) -> list[StepFrf]:
        start, stop = t - self.n_pretrigger, t - self.n_pretrigger + self.n_record
        if start < self._disp.base or start < self._force.base:
            return []  # not recorded that far back
        if not (np.isfinite(self._force.slice(start, stop)).all() and np.isfinite(self._disp.slice(start, stop)).all()):
            self.n_records_lost_to_gaps += 1
            return []  # a gap (missing blocks) inside the record
        records = cut_impact_records(self._force.slice(start, stop), self._disp.slice(start, stop),
                                     trigger_level_n=self.trigger_level_n, rearm_level_n=self.rearm_level_n,
                                     n_record=self.n_record, n_pretrigger=self.n_pretrigger)
        record = next(r for r in records if r.trigger_index == self.n_pretrigger)
        if self._end_idx is not None and t > self._end_idx:
            return []   # a hit after the sweep's end (sent before a cancel, landing after it): not the sweep's
        j = bisect.bisect_right(self._status_idx, t) - 1
        if j < 0 or t < self._state_idx[0]:
            # Before the first status or state heard (a consumer that joined mid-run, a bag cut at the
            # front): its step and speed are not known, and tagging it with the first ones heard would
            # put a record of an earlier step into a later one.
            self.n_records_untagged += 1
            return []
        speed = self._state_speed[bisect.bisect_right(self._state_idx, t) - 1]   # t >= the first state's index
        step = self._status_step[j]
        out = [frf for s in sorted(self._steps) if s < step and (frf := self._emit(s)) is not None]
        if step in self._emitted:
            return out  # a late record of a step already emitted: dropped
        group = self._steps.setdefault(step, [])
        group.append((_shift(record, start), speed))
        if len(group) >= self.impacts_per_step and (frf := self._emit(step)) is not None:
            out.append(frf)
        return out

    def _emit(self, step: int) -> StepFrf | None:
        group = self._steps.pop(step, [])
        self._emitted.add(step)
        good = [(r, s) for r, s in group if r.accepted]
        if not good:
            return None
        est = estimate_frf(np.stack([r.force for r, _ in good]), np.stack([r.response for r, _ in good]),
                           self.sample_rate_hz, estimator=self.estimator, window=self.window,
                           hv_noise_ratio=self.hv_noise_ratio)
        return StepFrf(step_index=step, speed_rad_s=float(np.mean([s for _, s in good])),
                       trigger_time_s=group[0][0].trigger_index / self.sample_rate_hz, estimate=est,
                       n_records=len(group), n_rejected=len(group) - len(good),
                       reasons=tuple(r.reason for r, _ in group if not r.accepted))


def _shift(record: ImpactRecord, offset: int) -> ImpactRecord:
    """Return ``record`` with its indices counted in the whole stream."""
    return ImpactRecord(start_index=record.start_index + offset, trigger_index=record.trigger_index + offset,
                        force=record.force, response=record.response, peak_force_n=record.peak_force_n,
                        flags=record.flags, reason=record.reason)
