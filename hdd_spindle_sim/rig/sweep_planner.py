"""The sweep's plan, without ROS: spindle states, FRF arrivals, requests and cancels in; commands out.

:class:`SweepPlanner` is the logic of the ``sweep`` node (nodes/sweep.py adapts it to topics, the
``/sweep`` action and the ``/sweep/run`` service). Its clock is sim time, the stamps of the spindle
states; wall time enters only through the stall rule and the waits for FRFs. Each input returns the
messages to publish, in order: :class:`SpeedSetpoint`, :class:`ImpactSeries`, :class:`StatusUpdate`,
:class:`SweepOutcome` (the end of a ``/sweep`` goal) and :class:`LogLine`.

Per step the planner commands the speed, waits for a state that shows the spindle settled at it,
lets ``sweep.settle_time_s`` pass and hands the step to its :class:`StepProgram`, which measures
(the hammer's :class:`~hdd_spindle_sim.rig.impact_steps.ImpactSteps`: fire ``impacts_per_step``
impacts and let their records pass). Then the next step, and at the end "done".

Rules that hold for every program:

* Every spindle state is answered with a status stamped like it (a heartbeat: the analysis tags
  records with the status in force at their trigger and must know that no later status is in
  flight; a simulator that times commands by their stamps computes no block past the newest status
  plus its command lead, so the commands of a state go out before its status).
* A simulator that times commands by their stamps (``command_lead_s`` > 0 on its states) may get
  the next step's speed command ahead, stamped to act when the step's measurement ends; a step
  that starts with its speed command already sent is advanced on the same state, which may show
  the spindle settled at the new speed already.
* Stall rule: no spindle state for ``stall_timeout_s`` wall seconds while a sweep runs: "failed".
* Record-end rule: the sweep ends in "analyzing" until the analyzer's FRF of the last step arrives
  (or the FRF wait passes), so that a run does not stop under a consumer that is catching up; it
  answers no spindle state meanwhile, which holds a stamp-timed simulator within its command lead
  of the last answered one, so the run ends at a fixed sim time. The wait is
  ``wait_for_last_frf_s``; for a ``/sweep`` goal ``stall_timeout_s`` when that is 0 and an analyzer
  publishes FRFs.
* Cancel (a ``/sweep`` goal): the sweep ends at once with a "canceled" status, which the analysis
  treats as the end of the sweep; a next-step speed command already sent is overridden by one for
  the current speed at the same instant, so the spindle holds its speed. Impacts already sent
  still fire; the analysis drops those after the status. The goal's result follows once the FRFs
  of the steps done have arrived (or the FRF wait passes), so that its FRF count covers them.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, Callable, Sequence, Union

from ..config import SweepConfig
from ..errors import ConfigError
from ..units import rad_s_to_hz, rad_s_to_rpm, rpm_to_rad_s

STATES = ("idle", "ramping", "settling", "impacting", "recording", "analyzing", "done", "failed", "canceled")
IDLE_STATES = ("idle", "done", "failed", "canceled")   # no sweep running: a new one may start
MAX_STEPS = 100000
MAX_GOAL_IMPACTS = 100


@dataclass(frozen=True)
class SpindleReading:
    """What the planner reads of one /spindle/state: sim time [s] (its stamp) and the rig's state."""

    t_s: float
    speed_rad_s: float
    target_speed_rad_s: float
    settled: bool
    n_impacts_started: int
    command_lead_s: float


@dataclass(frozen=True)
class SpeedSetpoint:
    """A /spindle/speed_command: ramp to ``target_speed_rad_s``, acting at its stamp (plus the lead)."""

    stamp_s: float
    target_speed_rad_s: float
    ramp_rate_rad_s2: float


@dataclass(frozen=True)
class ImpactSeries:
    """A /hammer/impact_command: ``n_impacts`` impacts ``period_s`` apart, the first at ``stamp_s``."""

    stamp_s: float
    first_impact_id: int
    n_impacts: int
    period_s: float
    peak_force_n: float
    duration_s: float


@dataclass(frozen=True)
class StatusUpdate:
    """A /sweep/status (and, for a goal, its feedback); ``heartbeat``: the answer to a state, no change."""

    stamp_s: float
    state: str
    message: str
    step_index: int
    n_steps: int
    target_speed_rad_s: float
    speed_rad_s: float
    impacts_done: int
    impacts_per_step: int
    progress: float
    heartbeat: bool


@dataclass(frozen=True)
class SweepOutcome:
    """The result of a ``/sweep`` goal: ``status`` done, canceled or failed, and what it achieved."""

    status: str
    message: str
    n_steps: int
    n_steps_done: int
    n_frfs: int


@dataclass(frozen=True)
class LogLine:
    """A line for the node's log; ``level`` is info, warning or error."""

    level: str
    text: str


Output = Union[SpeedSetpoint, ImpactSeries, StatusUpdate, SweepOutcome, LogLine]


def goal_speeds_rad_s(goal: Any, max_speed_rad_s: float) -> list[float]:
    """Return the speed steps [rad/s] of a Sweep goal: its ``speeds_rpm`` list, else its rpm range.

    Raises ConfigError naming the field for a speed outside [0, ``max_speed_rad_s``], a bad range or
    more than ``MAX_STEPS`` steps.
    """
    if len(goal.speeds_rpm):
        max_rpm = rad_s_to_rpm(max_speed_rad_s)
        for i, rpm in enumerate(goal.speeds_rpm):
            if not 0.0 <= rpm <= max_rpm:
                raise ConfigError(f"speeds_rpm[{i}]={rpm:g}: must be in [0, {max_rpm:g}] (sweep.max_speed_rpm)")
        if len(goal.speeds_rpm) > MAX_STEPS:
            raise ConfigError(f"speeds_rpm: {len(goal.speeds_rpm)} speeds; at most {MAX_STEPS} are allowed")
        return [float(rpm_to_rad_s(rpm)) for rpm in goal.speeds_rpm]
    values = {"start_speed_rpm": goal.start_speed_rpm, "stop_speed_rpm": goal.stop_speed_rpm,
              "step_speed_rpm": goal.step_speed_rpm}
    for name, rpm in values.items():
        if not (rpm >= 0.0 and rpm < float("inf")):
            raise ConfigError(f"{name}={rpm:g}: must be a finite number of rpm >= 0")
    if goal.step_speed_rpm <= 0.0:
        raise ConfigError(f"step_speed_rpm={goal.step_speed_rpm:g}: must be > 0 (or give speeds_rpm)")
    n = (goal.stop_speed_rpm - goal.start_speed_rpm) / goal.step_speed_rpm
    if n >= MAX_STEPS:
        raise ConfigError(f"step_speed_rpm={goal.step_speed_rpm:g}: gives more than {MAX_STEPS} steps")
    return SweepConfig(start_speed_rad_s=float(rpm_to_rad_s(goal.start_speed_rpm)),
                       stop_speed_rad_s=float(rpm_to_rad_s(goal.stop_speed_rpm)),
                       step_speed_rad_s=float(rpm_to_rad_s(goal.step_speed_rpm)),
                       max_speed_rad_s=max_speed_rad_s).speeds_rad_s()


def goal_sweep(goal: Any, sweep: SweepConfig) -> tuple[list[float], int]:
    """Return the speeds [rad/s] and impacts per step of a Sweep goal (0 impacts: ``sweep.impacts_per_step``)."""
    speeds = goal_speeds_rad_s(goal, sweep.max_speed_rad_s)
    if not 0 <= goal.impacts_per_step <= MAX_GOAL_IMPACTS:
        raise ConfigError(f"impacts_per_step={goal.impacts_per_step}: must be in [0, {MAX_GOAL_IMPACTS}] "
                          f"(0 = sweep.impacts_per_step)")
    return speeds, goal.impacts_per_step or sweep.impacts_per_step


def run_request_sweep(request: Any, sweep: SweepConfig) -> tuple[list[float], int]:
    """Return the speeds [rad/s] and impacts per step (at least 1) of a RunSweep request (ConfigError if bad)."""
    sw = SweepConfig(start_speed_rad_s=request.start_speed_rad_s, stop_speed_rad_s=request.stop_speed_rad_s,
                     step_speed_rad_s=request.step_speed_rad_s, max_speed_rad_s=sweep.max_speed_rad_s,
                     impacts_per_step=max(1, request.impacts_per_step))
    return sw.speeds_rad_s(), sw.impacts_per_step


class StepProgram(abc.ABC):
    """What the sweep does at a speed step once the spindle has settled there: the sweep's mode.

    The planner calls these hooks; a program reads the planner's state (``t_now``, ``step``,
    ``speeds``, ``lead_s``, ``state_period_s``, ``next_speed_stamp``) and acts through its
    ``send_speed``, ``send_next_speed``, ``send`` and ``status`` methods and its ``phase`` and
    ``impacts`` fields. ``measuring_state`` is the status of a step while it is measured. Every hook is
    abstract: a program that lacks one is refused when it is constructed (``TypeError`` naming it), not
    when the planner first calls it mid-sweep.
    """

    measuring_state = "impacting"

    @abc.abstractmethod
    def describe(self, count: int) -> str:
        """Say what ``count`` units of a step's measurement are, for the log (``3 impacts``)."""

    @abc.abstractmethod
    def prepare_step(self, planner: SweepPlanner) -> str:
        """Reset for the step that starts ramping now; return a note for its log line ('' for none)."""

    @abc.abstractmethod
    def start_step(self, planner: SweepPlanner) -> None:
        """Act after the step's speed command and its "ramping" status went out."""

    @abc.abstractmethod
    def on_state(self, planner: SweepPlanner, state: SpindleReading) -> None:
        """Read a spindle state before the planner advances on it (in any phase)."""

    @abc.abstractmethod
    def on_settled(self, planner: SweepPlanner) -> None:
        """Act when a state shows the spindle settled at the step's speed (the "settling" status is out)."""

    @abc.abstractmethod
    def on_settling_elapsed(self, planner: SweepPlanner) -> None:
        """Act when ``settle_time_s`` has passed in "settling" (the program did not start measuring earlier)."""

    @abc.abstractmethod
    def on_measuring(self, planner: SweepPlanner, state: SpindleReading) -> bool:
        """Advance the measurement on a state in ``measuring_state``; return True when the step is done."""

    @abc.abstractmethod
    def step_sim_time_s(self, ramp_s: float, *, block_s: float, lead_s: float) -> float:
        """Return the sim time [s] a step with a ``ramp_s`` ramp takes at most under this program."""


class SweepPlanner:
    """The sweep's state machine (module docstring): inputs in, the :data:`Output` list to publish out.

    Parameters
    ----------
    sweep : SweepConfig
        Ramp rate and settling time; ``impacts_per_step`` until a request gives its own.
    program : StepProgram
        What each step measures once settled.
    stall_timeout_s : float
        Wall seconds without a spindle state before a running sweep fails.
    wait_for_last_frf_s : float
        Wall seconds to wait for the last step's FRF before "done" (0: no wait, except for a goal).
    can_start : callable
        Whether a requested sweep may start now (the node: its command topics have their subscribers).
    analyzer_publishes_frf : callable
        Whether an analyzer publishes FRFs (the FRF wait of a goal when ``wait_for_last_frf_s`` is 0).
    """

    def __init__(self, sweep: SweepConfig, program: StepProgram, *, stall_timeout_s: float = 10.0,
                 wait_for_last_frf_s: float = 0.0, can_start: Callable[[], bool] = lambda: True,
                 analyzer_publishes_frf: Callable[[], bool] = lambda: False) -> None:
        self.sweep, self.program = sweep, program
        self.stall_timeout_s, self.wait_for_last_frf_s = float(stall_timeout_s), float(wait_for_last_frf_s)
        self._can_start, self._analyzer_publishes_frf = can_start, analyzer_publishes_frf
        self.speeds: list[float] = []
        self.end_note = ""                   # added to the "done" message (request)
        self.impacts_per_step = sweep.impacts_per_step
        self.phase, self.step, self.impacts, self.t_mark = "idle", 0, 0, 0.0
        self.goal = False                    # the sweep running is a /sweep goal (its end is a SweepOutcome)
        self.frf_steps: set[int] = set()     # steps of the running sweep with an FRF
        self.next_speed_stamp: float | None = None   # stamp of the next step's speed command, sent ahead
        self.state_period_s = 0.0            # largest gap between two spindle states seen (one block)
        self.t_now, self.speed_now, self.lead_s = 0.0, 0.0, 0.0
        self.got_state, self.last_state_wall_s = False, 0.0
        self.t_sweep_start, self.t_wait_wall_s = 0.0, 0.0
        self._canceled: str | None = None    # a canceled goal's message, its result waiting for FRFs
        self._out: list[Output] = []
        self._published = False

    # -- inputs ----------------------------------------------------------------------------------
    def request(self, speeds_rad_s: Sequence[float], impacts_per_step: int, *, goal: bool = False,
                end_note: str = "") -> None:
        """Queue a sweep over ``speeds_rad_s``; it starts on the next state (or tick) that finds ``can_start()``.
        ``end_note`` is added to its "done" message (why it ends where it does, e.g. before an unstable
        step); with no speeds it is "done" at once."""
        self.speeds, self.impacts_per_step = list(speeds_rad_s), int(impacts_per_step)
        self.phase, self.step, self.impacts, self.goal = "pending", 0, 0, goal
        self.end_note = end_note

    def on_state(self, state: SpindleReading, *, wall_s: float, cancel: bool = False) -> list[Output]:
        """Advance on a spindle state (``cancel``: the goal's client asked to cancel); none in "analyzing"."""
        if self.phase == "analyzing":   # hold a stamp-timed simulator (record-end rule)
            return []
        if self.got_state and state.t_s > self.t_now:
            self.state_period_s = max(self.state_period_s, state.t_s - self.t_now)
        self.t_now, self.last_state_wall_s, self.got_state = state.t_s, wall_s, True
        self.speed_now, self.lead_s = state.speed_rad_s, state.command_lead_s
        self._published = False
        if cancel:
            self._cancel(wall_s)
        self.program.on_state(self, state)
        self._advance(state, wall_s)
        if not self._published:
            self.status(self.phase if self.phase in STATES else "idle", heartbeat=True)
        return self._flush()

    def on_frf(self, step_index: int, stamp_s: float, *, wall_s: float) -> list[Output]:
        """Count an FRF of the running sweep (one stamped before it started belongs to an earlier one)."""
        if self.phase in ("idle", "pending") or stamp_s < self.t_sweep_start:
            return []
        self.frf_steps.add(int(step_index))
        if self.phase == "analyzing" and len(self.speeds) - 1 in self.frf_steps:
            self._finish()
        self._end_canceled(wall_s)
        return self._flush()

    def tick(self, *, wall_s: float, cancel: bool = False) -> list[Output]:
        """Apply the wall-clock rules (stall, FRF waits) and start a pending sweep once a state has come."""
        if cancel:
            self._cancel(wall_s)
        if self.phase == "pending" and self.got_state:
            self._try_start()
        wait_s = self.frf_wait_s()
        if self.phase == "analyzing" and wall_s - self.t_wait_wall_s > wait_s:
            self.log("warning", f"no /frf of the last step within {wait_s:g} s (wait_for_last_frf_s)")
            self._finish(f"; no /frf of step {len(self.speeds) - 1} within wait_for_last_frf_s={wait_s:g} s")
        self._end_canceled(wall_s)
        if self.phase in IDLE_STATES + ("pending", "analyzing"):
            self.last_state_wall_s = wall_s
            return self._flush()
        if wall_s - self.last_state_wall_s > self.stall_timeout_s:
            self.phase = "failed"
            why = f"no /spindle/state for stall_timeout_s={self.stall_timeout_s:g} s"
            self.status("failed", f"step_index={self.step}: {why} (simulation stalled or dead)")
            self.log("error", f"sweep failed at {self.step_text()}: {why} (simulation stalled)")
            self._outcome("failed", f"step_index={self.step}: {why}")
        return self._flush()

    # -- what programs use -----------------------------------------------------------------------
    def send(self, output: Output) -> None:
        """Queue ``output`` for publishing."""
        self._out.append(output)

    def log(self, level: str, text: str) -> None:
        self._out.append(LogLine(level, text))

    def send_speed(self, speed_rad_s: float, at_s: float) -> None:
        """Command ``speed_rad_s`` at the configured ramp rate, stamped ``at_s``."""
        self._out.append(SpeedSetpoint(at_s, speed_rad_s, self.sweep.ramp_rate_rad_s2))

    def send_next_speed(self, at_s: float) -> None:
        """Send the next step's speed command ahead, stamped ``at_s`` (nothing after the last step)."""
        if self.step + 1 < len(self.speeds):
            self.next_speed_stamp = at_s
            self.send_speed(self.speeds[self.step + 1], at_s)

    def status(self, state: str, message: str = "", *, heartbeat: bool = False) -> None:
        """Queue a status of the sweep as it stands, stamped with the newest state's sim time."""
        self._published = True
        n = len(self.speeds)
        done = 1.0 if state == "done" else (self.step + self.impacts / self.impacts_per_step) / max(n, 1)
        self._out.append(StatusUpdate(
            stamp_s=self.t_now, state=state, message=message, step_index=self.step, n_steps=n,
            target_speed_rad_s=self.speeds[self.step] if n else 0.0, speed_rad_s=self.speed_now,
            impacts_done=self.impacts, impacts_per_step=self.impacts_per_step, progress=min(done, 1.0),
            heartbeat=heartbeat))

    def ramp_s(self, from_rad_s: float, to_rad_s: float) -> float:
        """Return the sim time [s] the motor takes from one speed to another at the configured rate."""
        return abs(to_rad_s - from_rad_s) / self.sweep.ramp_rate_rad_s2

    def step_text(self) -> str:
        """Return ``step 4/21 (step_index 3, 5850 rpm = 97.5 Hz)`` for the log."""
        speed = self.speeds[self.step]
        return (f"step {self.step + 1}/{len(self.speeds)} (step_index {self.step}, {rad_s_to_rpm(speed):.0f} rpm "
                f"= {rad_s_to_hz(speed):.2f} Hz)")

    def frf_wait_s(self) -> float:
        """Return the wall seconds to wait for FRFs at the end (module docstring, record-end rule)."""
        if self.wait_for_last_frf_s > 0 or not self.goal:
            return self.wait_for_last_frf_s
        return self.stall_timeout_s if self._analyzer_publishes_frf() else 0.0

    def sim_time_s(self, speeds_rad_s: Sequence[float], *, block_s: float, lead_s: float,
                   start_speed_rad_s: float = 0.0) -> float:
        """Return the sim time [s] a sweep over ``speeds_rad_s`` takes at most: the program's bound of
        each step with its ramp, states ``block_s`` apart and commands acting ``lead_s`` after their stamps."""
        t, speed = 0.0, start_speed_rad_s
        for target in speeds_rad_s:
            t += self.program.step_sim_time_s(self.ramp_s(speed, target), block_s=block_s, lead_s=lead_s)
            speed = target
        return t

    # -- the state machine -----------------------------------------------------------------------
    def _flush(self) -> list[Output]:
        out, self._out = self._out, []
        return out

    def _try_start(self) -> None:
        if self._can_start():
            self.step = 0
            if not self.speeds:   # nothing to run (a sweep that ends before its first step)
                self._finish()
                return
            self._start_step()

    def _start_step(self) -> None:
        if self.step == 0:
            self.t_sweep_start = self.t_now
            self.frf_steps.clear()
            rpm = rad_s_to_rpm(self.speeds)
            self.log("info", f"sweep started: {len(self.speeds)} steps, {min(rpm):.0f}-{max(rpm):.0f} rpm, "
                             f"{self.program.describe(self.impacts_per_step)} per step (sim time {self.t_now:.3f} s)")
        note = self.program.prepare_step(self)
        self.log("info", f"{self.step_text()}: ramping{note}")
        self.phase, self.impacts = "ramping", 0
        if self.next_speed_stamp is None:   # else sent ahead during the last step
            self.send_speed(self.speeds[self.step], self.t_now)
        self.next_speed_stamp = None
        self.status("ramping")
        self.program.start_step(self)

    def _advance(self, state: SpindleReading, wall_s: float) -> None:
        if self.phase == "pending":
            self._try_start()
        elif self.phase == "ramping" and state.settled and state.target_speed_rad_s == self.speeds[self.step]:
            self.phase, self.t_mark = "settling", self.t_now
            self.log("info", f"{self.step_text()}: settled at sim time {self.t_now:.3f} s, "
                             f"{self.sweep.settle_time_s:g} s settling, then "
                             f"{self.program.describe(self.impacts_per_step)}")
            self.status("settling")
            self.program.on_settled(self)
        elif self.phase == "settling" and self.t_now >= self.t_mark + self.sweep.settle_time_s:
            self.program.on_settling_elapsed(self)
        elif self.phase == self.program.measuring_state and self.program.on_measuring(self, state):
            self._step_done(state, wall_s)

    def _step_done(self, state: SpindleReading, wall_s: float) -> None:
        if self.step + 1 < len(self.speeds):
            sent_ahead = self.next_speed_stamp is not None
            self.step += 1
            self._start_step()
            if sent_ahead:   # this state may show the spindle settled at the new speed already
                self._advance(state, wall_s)
        elif self.frf_wait_s() > 0 and len(self.speeds) - 1 not in self.frf_steps:
            self.phase, self.t_wait_wall_s = "analyzing", wall_s
            self.status("analyzing")
        else:
            self._finish()

    def _finish(self, note: str = "") -> None:
        self.phase = "done"
        note += self.end_note
        self.log("info", f"sweep done: {len(self.speeds)} steps{note} (sim time {self.t_now:.3f} s)")
        self.status("done", f"{len(self.speeds)} steps{note}")
        self._outcome("done", f"{len(self.speeds)} steps{note}")

    def _cancel(self, wall_s: float) -> None:
        if self.phase in IDLE_STATES:
            return
        if self.next_speed_stamp is not None:   # the next step's speed, sent ahead: hold this one instead
            self.send_speed(self.speeds[self.step], max(self.next_speed_stamp, self.t_now))
            self.next_speed_stamp = None
        self.phase = "canceled"
        note = f"canceled by the /sweep client at {self.step_text()}" if self.speeds else "canceled"
        self.log("info", f"sweep {note} (sim time {self.t_now:.3f} s)")
        self.status("canceled", note)
        self._canceled, self.t_wait_wall_s = note, wall_s
        self._end_canceled(wall_s)

    def _end_canceled(self, wall_s: float) -> None:
        """Send a canceled goal's result once the FRFs of its steps done are in, or the FRF wait passed."""
        if self._canceled is None:
            return
        missing = [k for k in range(self.step) if k not in self.frf_steps]
        wait_s = self.frf_wait_s()
        if missing and wall_s - self.t_wait_wall_s <= wait_s:
            return
        if missing:
            self.log("warning", f"no /frf of step_index {', '.join(map(str, missing))} within {wait_s:g} s of "
                                f"the cancel (wait_for_last_frf_s)")
        note, self._canceled = self._canceled, None
        self._outcome("canceled", note)

    def _outcome(self, status: str, message: str) -> None:
        if not self.goal:
            return
        done = len(self.speeds) if status == "done" else self.step
        self._out.append(SweepOutcome(status, message, len(self.speeds), done, len(self.frf_steps)))
        self.goal = False


def planner_for(config: Any, *, impact_series: bool = True, plan_ahead: bool = True, **kwargs: Any) -> SweepPlanner:
    """Build the planner of ``config``'s sweep with its step program, the one place a sweep's mode is
    chosen: ``sweep.mode`` impact, the hammer's :class:`~hdd_spindle_sim.rig.impact_steps.ImpactSteps`
    with ``impact_series`` and ``plan_ahead``; runout, :class:`~hdd_spindle_sim.rig.runout_steps.RunoutSteps`
    (no hammer). ``kwargs`` go to :class:`SweepPlanner`."""
    from .impact_steps import ImpactSteps   # the programs build on this module
    from .runout_steps import RunoutSteps

    if config.sweep.mode == "runout":
        return SweepPlanner(config.sweep, RunoutSteps(config.sweep), **kwargs)
    program = ImpactSteps(config.sweep, config.hammer, series=impact_series, plan_ahead=plan_ahead)
    return SweepPlanner(config.sweep, program, **kwargs)
