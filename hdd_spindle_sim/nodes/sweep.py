"""sweep: step the spindle speed through the sweep, fire the hammer at each step, report progress.

The node adapts :class:`~hdd_spindle_sim.rig.sweep_planner.SweepPlanner` (the sweep's rules: its
module docstring) with the hammer's :class:`~hdd_spindle_sim.rig.impact_steps.ImpactSteps` (how a
step's impacts go out: ``impact_series``, ``plan_ahead``), or with ``sweep.mode: runout`` the runout
test's :class:`~hdd_spindle_sim.rig.runout_steps.RunoutSteps` (/runout in place of /frf), to the
graph: /spindle/state and /frf in;
/spindle/speed_command, /hammer/impact_command and /sweep/status out; a wall-clock timer for the
stall rule and the FRF waits.

A sweep starts in one of three ways: at once with ``autostart`` (the configured sweep), by the
``/sweep/run`` service (RunSweep.srv), or as a goal of the ``/sweep`` action (Sweep.action: a list
or range of speeds in rpm and the impacts per step; feedback at every change of step or state and
twice a second during ramps; the result gives the status and the number of FRFs). A cancel ends
the sweep with a "canceled" status. ``status_file`` mirrors /sweep/status into a JSON file for a
launcher without ROS: a status that ends the sweep at once, the others at most every
``STATUS_FILE_PERIOD_S`` (the newest one; the wall-clock timer writes one still due), often enough for
the launcher's progress (rig/supervisor.py polls it every ``POLL_S``, for the first status and the end
sooner): each write replaces the file whole, which costs a file system round trip per status.
"""

from __future__ import annotations

import json
import os
import time

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.logging import LoggingSeverity
from rclpy.task import Future

from hdd_spindle_sim.action import Sweep
from hdd_spindle_sim.msg import Frf, ImpactCommand, SpeedCommand, SpindleState, SweepStatus
from hdd_spindle_sim.srv import RunSweep

from ..errors import ConfigError
from ..rig.sweep_planner import (IDLE_STATES, ImpactSeries, LogLine, SpeedSetpoint, SpindleReading, StatusUpdate,
                                 SweepOutcome, goal_sweep, planner_for, run_request_sweep)
from ..units import rad_s_to_rpm
from ._diagnostics import ERROR, WARN, Diagnostics, Health
from ._main import NodeSpec
from ._params import (WALL, BusyClock, RigNode, declare, declare_config, declare_stats_file, on_set_checks,
                      spindle_model)
from ._qos import LATCHED, RESULTS, STATE
from ._rclpy_private import log
from ._msg import stamp, stamp_s

FEEDBACK_PERIOD_S = 0.5   # wall seconds between feedback messages that report only a new speed
STATUS_FILE_PERIOD_S = 0.1   # wall seconds between status_file writes, but for a status that ends the sweep
TICK_S = 0.1          # wall seconds between the planner's wall-clock rules (stall, FRF waits)
START_TICK_S = 0.01   # the same until the node's first sweep has started: a pending sweep starts on a tick
                      # once its subscribers are matched, and that start is on the rig's start-up path


def planned_speeds(config) -> tuple[list[float], str]:
    """The configured sweep's speeds up to (not including) its first unstable step, and a note saying
    where and why it stops ('' when every step is stable; analysis.step_stability.sweep_plan)."""
    from ..analysis.step_stability import stop_message, sweep_plan

    speeds, stop = sweep_plan(config, spindle_model(config))
    return speeds, "" if stop is None else f"; {stop_message(stop)}"


class SweepNode(RigNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("sweep", **node_kwargs)
        self.config = config = declare_config(self)
        sw = config.sweep
        autostart = declare(self, "autostart", True, "start the configured sweep at once", read_only=True)
        stall_s = declare(self, "stall_timeout_s", 10.0, "wall seconds without a spindle state before the sweep "
                          "fails", low=0.1, high=3600.0)
        self.stats_file = declare_stats_file(self)
        self.n_subscribers = declare(self, "wait_for_subscribers", 0, "subscribers each command/status "
                                     "topic must have before the sweep starts", low=0, high=100, read_only=True)
        n_status = declare(self, "wait_for_status_subscribers", -1, "subscribers /sweep/status must have before "
                           "the sweep starts (-1: wait_for_subscribers; the launcher's paced simulator is one)",
                           low=-1, high=100, read_only=True)
        self.n_status_subscribers = self.n_subscribers if n_status < 0 else n_status
        wait_frf_s = declare(self, "wait_for_last_frf_s", 0.0, "wall seconds to wait after the last step for the "
                             "analyzer's FRF of that step before 'done' (0 = no wait)", low=0.0, high=3600.0,
                             read_only=True)
        series = declare(self, "impact_series", True, "send a step's impacts as one series, with the next step's "
                         "speed command, to a simulator that times commands by their stamps (command_lead_s > 0); "
                         "false: one impact at a time", read_only=True)
        plan_ahead = declare(self, "plan_ahead", True, "with impact_series: send the next step's impacts during "
                             "this step, timed from the ramp (the first one a state period after the spindle is "
                             "due to settle); false: when a state shows it settled", read_only=True)
        self.status_file = declare(self, "status_file", "", "JSON file mirroring /sweep/status (for a "
                                   "launcher without ROS; '' = none)", read_only=True)
        self.busy = BusyClock()
        self.pub_speed = self.create_publisher(SpeedCommand, "/spindle/speed_command", LATCHED)
        self.pub_impact = self.create_publisher(ImpactCommand, "/hammer/impact_command", LATCHED)
        self.pub_status = self.create_publisher(SweepStatus, "/sweep/status", STATE)
        self.pub_for = {SpeedSetpoint: self.pub_speed, ImpactSeries: self.pub_impact, StatusUpdate: self.pub_status}
        self.create_subscription(SpindleState, "/spindle/state", self.on_state, STATE)
        if config.sweep.mode == "runout":   # a runout sweep's per-step results are the analyzer's /runout
            from hdd_spindle_sim.msg import Runout
            self.sub_frf = self.create_subscription(Runout, "/runout", self.on_frf, RESULTS)
        else:
            self.sub_frf = self.create_subscription(Frf, "/frf", self.on_frf, RESULTS)
        self.planner = planner_for(config, impact_series=series, plan_ahead=plan_ahead, stall_timeout_s=stall_s,
                                   wait_for_last_frf_s=wait_frf_s, can_start=self.subscribers_ready,
                                   analyzer_publishes_frf=lambda: self.sub_frf.get_publisher_count() > 0)
        on_set_checks(self, {}, lambda name, v: setattr(self.planner, name, v) if name == "stall_timeout_s" else None)
        if autostart:
            speeds, note = sw.speeds_rad_s(), ""
            if config.bearings.type == "fdb" and config.bearings.fdb.on_unstable == "stop":
                speeds, note = planned_speeds(config)   # the sweep ends before its first unstable step
                if note:
                    self.get_logger().warning(note.lstrip("; "))
            self.planner.request(speeds, sw.impacts_per_step, end_note=note)
        self.create_service(RunSweep, "/sweep/run", self.on_run)
        self.goal = None                   # the action goal being run
        self.goal_plan: tuple[list[float], int] | None = None   # accepted, not yet executing
        self.goal_future: Future | None = None
        self.t_feedback_wall, self.status_file_error = 0.0, False
        self.t_status_file_wall, self.status_due = -STATUS_FILE_PERIOD_S, None   # the newest status not yet written
        self.action_server = ActionServer(self, Sweep, "/sweep", execute_callback=self.execute_goal,
                                          goal_callback=self.on_goal, cancel_callback=lambda _: CancelResponse.ACCEPT)
        self.fast_tick, self.tick_timer = True, self.create_timer(START_TICK_S, self.on_tick, clock=WALL)
        self.diagnostics = Diagnostics(self, self.health, lambda: self.planner.t_now)

    def subscribers_ready(self) -> bool:
        """Whether the command and status topics have the subscribers the sweep waits for."""
        return self.pub_speed.get_subscription_count() >= self.n_subscribers \
            and self.pub_impact.get_subscription_count() >= self.n_subscribers \
            and self.pub_status.get_subscription_count() >= self.n_status_subscribers

    @property
    def canceling(self) -> bool:
        return self.goal is not None and self.goal.is_cancel_requested

    def check_idle(self) -> None:
        """Raise ConfigError if a sweep runs (or a goal waits to run)."""
        if self.planner.phase not in IDLE_STATES or self.goal is not None or self.goal_plan is not None:
            raise ConfigError(f"sweep state={self.planner.phase!r}: a sweep is running")

    def health(self) -> list[Health]:
        """/diagnostics: the sweep's state and how long ago the last spindle state came."""
        p, h = self.planner, Health("sweep", message=self.planner.phase)
        n, age = len(p.speeds), time.monotonic() - p.last_state_wall_s
        h.values = {"state": p.phase, "step_index": p.step, "n_steps": n,
                    "target_speed_rpm": rad_s_to_rpm(p.speeds[p.step]) if p.step < n else 0.0,
                    "speed_rpm": rad_s_to_rpm(p.speed_now), "impacts_done": p.impacts,
                    "last_state_age_s": age if p.got_state else "none yet"}
        if p.phase == "failed":
            h.worse(ERROR, "failed: the simulation stalled")
        elif p.phase not in IDLE_STATES + ("pending", "analyzing") and age > p.stall_timeout_s / 2:
            h.worse(WARN, f"stalling: no /spindle/state for {age:.1f} s (fails at stall_timeout_s="
                          f"{p.stall_timeout_s:g} s)")
        return [h]

    def on_goal(self, goal) -> GoalResponse:
        """Accept a goal when no sweep runs and its speeds are valid (a refusal is logged with the reason)."""
        try:
            self.check_idle()
            self.goal_plan = goal_sweep(goal, self.config.sweep)
        except ConfigError as err:
            self.get_logger().error(f"refused a /sweep goal: {err}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def execute_goal(self, goal_handle):
        """Run the goal's sweep; its :class:`SweepOutcome` completes ``goal_future`` with the result."""
        (speeds, impacts), self.goal_plan, self.goal = self.goal_plan, None, goal_handle
        self.goal_future = Future()
        self.planner.request(speeds, impacts, goal=True)
        self.get_logger().info(f"/sweep goal accepted: {len(speeds)} steps, {impacts} impacts per step")
        return await self.goal_future

    def on_run(self, request, response):
        try:
            self.check_idle()
            speeds, impacts = run_request_sweep(request, self.config.sweep)
        except ConfigError as err:
            response.accepted, response.message = False, str(err)
            return response
        self.planner.request(speeds, impacts)
        response.accepted, response.n_steps = True, len(speeds)
        return response

    def on_state(self, msg) -> None:
        with self.busy("sweep"):
            reading = SpindleReading(stamp_s(msg), msg.speed_rad_s, msg.target_speed_rad_s, msg.settled,
                                     msg.n_impacts_started, msg.command_lead_s)
            self.emit(self.planner.on_state(reading, wall_s=time.monotonic(), cancel=self.canceling))

    def on_tick(self) -> None:
        """The planner's wall-clock rules, and a status_file write still due; the tick slows to ``TICK_S``
        once no sweep is pending."""
        self.emit(self.planner.tick(wall_s=time.monotonic(), cancel=self.canceling))
        self.write_status_due()
        if self.fast_tick and self.planner.phase != "pending":
            self.fast_tick, self.tick_timer.timer_period_ns = False, int(TICK_S * 1e9)

    def on_frf(self, msg) -> None:
        self.emit(self.planner.on_frf(int(msg.step_index), stamp_s(msg), wall_s=time.monotonic()))

    def emit(self, outputs) -> None:
        """Publish the planner's outputs in their order."""
        for out in outputs:
            if isinstance(out, LogLine):
                log_line(self.get_logger(), out)
            elif isinstance(out, SweepOutcome):
                self.end_goal(out)
            else:
                self.pub_for[type(out)].publish(to_message(out))
                if isinstance(out, StatusUpdate):
                    self.mirror_status(out)

    def end_goal(self, out: SweepOutcome) -> None:
        """Send the result of the goal being run (done, canceled or failed)."""
        {"done": self.goal.succeed, "canceled": self.goal.canceled}.get(out.status, self.goal.abort)()
        self.goal, future, self.goal_future = None, self.goal_future, None
        future.set_result(Sweep.Result(status=out.status, message=out.message, n_steps=out.n_steps,
                                       n_steps_done=out.n_steps_done, n_frfs=out.n_frfs))

    def mirror_status(self, s: StatusUpdate) -> None:
        """The goal's feedback (for a heartbeat at most every FEEDBACK_PERIOD_S) and ``status_file`` (changes only)."""
        now = time.monotonic()
        if self.goal is not None and s.n_steps and not (s.heartbeat and now - self.t_feedback_wall < FEEDBACK_PERIOD_S):
            self.t_feedback_wall = now
            self.goal.publish_feedback(Sweep.Feedback(
                step_index=s.step_index, n_steps=s.n_steps, target_speed_rpm=float(rad_s_to_rpm(s.target_speed_rad_s)),
                speed_rpm=float(rad_s_to_rpm(s.speed_rad_s)), state=s.state, impacts_done=s.impacts_done,
                progress=s.progress))
        if self.status_file and not s.heartbeat:
            self.status_due = s
            if s.state in IDLE_STATES or now - self.t_status_file_wall >= STATUS_FILE_PERIOD_S:
                self.write_status_due(now)

    def write_status_due(self, now: float | None = None) -> None:
        """Write the newest status not yet in ``status_file`` (module docstring), if there is one."""
        s, self.status_due = self.status_due, None
        if s is None:
            return
        self.t_status_file_wall = time.monotonic() if now is None else now
        try:
            write_status_file(self.status_file, s)
        except OSError as err:   # e.g. a full disk: /sweep/status still goes out; keep sweeping
            if not self.status_file_error:
                self.get_logger().error(f"status_file={self.status_file!r}: cannot write: {err.strerror}")
            self.status_file_error = True


LOG_SEVERITY = {"error": LoggingSeverity.ERROR, "warning": LoggingSeverity.WARN, "info": LoggingSeverity.INFO}


def log_line(logger, line: LogLine) -> None:
    """Log ``line`` at its level (a few lines per sweep step: without rclpy's caller lookup, _rclpy_private.log)."""
    log(logger, LOG_SEVERITY.get(line.level, LoggingSeverity.INFO), line.text)


def to_message(out: SpeedSetpoint | ImpactSeries | StatusUpdate):
    """The stamped SpeedCommand, ImpactCommand or SweepStatus of a planner output."""
    if isinstance(out, SpeedSetpoint):
        msg = SpeedCommand(target_speed_rad_s=out.target_speed_rad_s, ramp_rate_rad_s2=out.ramp_rate_rad_s2)
    elif isinstance(out, ImpactSeries):
        msg = ImpactCommand(peak_force_n=out.peak_force_n, duration_s=out.duration_s, impact_id=out.first_impact_id,
                            n_impacts=out.n_impacts, period_s=out.period_s)
    else:
        msg = SweepStatus(step_index=out.step_index, n_steps=out.n_steps, target_speed_rad_s=out.target_speed_rad_s,
                          impacts_done=out.impacts_done, impacts_per_step=out.impacts_per_step, state=out.state,
                          message=out.message, progress=out.progress)
    return stamp(msg, out.stamp_s)


def write_status_file(path: str, s: StatusUpdate) -> None:
    """Mirror the status ``s`` into the JSON file ``path`` (replaced whole: a reader never sees half of it)."""
    with open(f"{path}.tmp", "w", encoding="utf-8") as f:
        json.dump({"state": s.state, "step_index": s.step_index, "n_steps": s.n_steps, "progress": s.progress,
                   "message": s.message, "sim_time_s": s.stamp_s}, f)
    os.replace(f"{path}.tmp", path)


def _write_stats(node: SweepNode) -> None:
    node.write_status_due()
    node.busy.write(node.stats_file, phase=node.planner.phase, published=node.published_counts)


SPEC = NodeSpec("sweep", SweepNode, finish=_write_stats)


def main(args=None) -> None:
    SPEC.run(args)


if __name__ == "__main__":
    main()
