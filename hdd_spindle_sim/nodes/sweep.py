"""sweep: step the spindle speed through the sweep, fire the hammer at each step, report progress.

Time is sim time: the stamps of /spindle/state (the simulator's clock). Every spindle state is answered
with a /sweep/status stamped like it (a heartbeat: the analysis tags impacts with the step of the
status in force at the trigger and must know that no later status is in flight). Per step: command the speed,
wait for a settled state plus ``settle_time_s``, fire ``impacts_per_step`` impacts, each one a full
``record_length_s`` after the previous impact actually started (seen as ``n_impacts_started`` rising
on /spindle/state), then the next step; at the end publish "done". No state for ``stall_timeout_s``
wall seconds: "failed". With ``wait_for_last_frf_s`` > 0 the sweep ends in "analyzing" until the
analyzer's /frf of the last step arrives (or that many wall seconds pass), so a run does not stop
under a consumer that is still catching up (a restarted analyzer). It answers no spindle state in
the meantime, which holds the simulator within ``command_lead_blocks`` of the last answered one:
the end of the run stays at a fixed sim time.
"""

from __future__ import annotations

import json
import os
import time


from hdd_spindle_sim.msg import Frf, ImpactCommand, SpeedCommand, SpindleState, SweepStatus
from hdd_spindle_sim.srv import RunSweep

from ..config import SweepConfig
from ..errors import ConfigError
from ._main import run_node
from ._params import WALL, BusyClock, RigNode, declare, declare_config, declare_stats_file, on_set_checks
from ._qos import LATCHED, RESULTS, STATE
from ._msg import stamp, stamp_s


_STATES = ("idle", "ramping", "settling", "impacting", "analyzing", "done", "failed")


class SweepNode(RigNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("sweep", **node_kwargs)
        self.config = declare_config(self)
        sw = self.config.sweep
        self.autostart = declare(self, "autostart", True, "start the configured sweep at once", read_only=True)
        self.stall_timeout_s = declare(self, "stall_timeout_s", 10.0, "wall seconds without a spindle "
                                       "state before the sweep fails", low=0.1, high=3600.0)
        self.stats_file = declare_stats_file(self)
        self.n_subscribers = declare(self, "wait_for_subscribers", 0, "subscribers each command/status "
                                     "topic must have before the sweep starts", low=0, high=100, read_only=True)
        self.n_status_subscribers = declare(self, "wait_for_status_subscribers", -1, "subscribers /sweep/status "
                                            "must have before the sweep starts (-1: wait_for_subscribers; the "
                                            "launcher's paced simulator is one)", low=-1, high=100, read_only=True)
        self.wait_frf_s = declare(self, "wait_for_last_frf_s", 0.0, "wall seconds to wait after the last step "
                                  "for the analyzer's FRF of that step before 'done' (0 = no wait)", low=0.0,
                                  high=3600.0, read_only=True)
        self.status_file = declare(self, "status_file", "", "JSON file mirroring /sweep/status (for a "
                                   "launcher without ROS; '' = none)", read_only=True)
        on_set_checks(self, {}, lambda name, v: setattr(self, name, v) if name == "stall_timeout_s" else None)
        self.busy = BusyClock()
        self.pub_speed = self.create_publisher(SpeedCommand, "/spindle/speed_command", LATCHED)
        self.pub_impact = self.create_publisher(ImpactCommand, "/hammer/impact_command", LATCHED)
        self.pub_status = self.create_publisher(SweepStatus, "/sweep/status", STATE)
        self.create_subscription(SpindleState, "/spindle/state", self.on_state, STATE)
        self.frf_steps: set[int] = set()
        if self.wait_frf_s > 0:
            self.create_subscription(Frf, "/frf", self.on_frf, RESULTS)
        self.create_service(RunSweep, "/sweep/run", self.on_run)
        self.create_timer(0.1, self.check_stall, clock=WALL)
        self.speeds: list[float] = sw.speeds_rad_s() if self.autostart else []
        self.impacts_per_step = sw.impacts_per_step
        self.phase, self.step, self.impacts, self.t_mark = ("pending" if self.autostart else "idle"), 0, 0, 0.0
        self.n_started, self.impact_id, self.t_impact = 0, 0, None
        self.published = False
        self.status_file_error = False
        self.t_now, self.last_state_wall, self.got_state = 0.0, time.monotonic(), False
        self.t_analyzing_wall = 0.0

    def on_run(self, request, response):
        if self.phase not in ("idle", "done", "failed"):
            response.accepted, response.message = False, f"sweep state={self.phase!r}: a sweep is running"
            return response
        try:
            sw = SweepConfig(start_speed_rad_s=request.start_speed_rad_s, stop_speed_rad_s=request.stop_speed_rad_s,
                             step_speed_rad_s=request.step_speed_rad_s, max_speed_rad_s=self.config.sweep.max_speed_rad_s,
                             impacts_per_step=max(1, request.impacts_per_step))
            self.speeds = sw.speeds_rad_s()
        except ConfigError as err:
            response.accepted, response.message = False, str(err)
            return response
        self.impacts_per_step, self.phase = sw.impacts_per_step, "pending"
        self.frf_steps.clear()
        response.accepted, response.n_steps = True, len(self.speeds)
        return response

    def publish_status(self, state: str, message: str = "", *, heartbeat: bool = False) -> None:
        self.published = True
        n = len(self.speeds)
        done = 1.0 if state == "done" else (self.step + self.impacts / self.impacts_per_step) / max(n, 1)
        msg = SweepStatus(step_index=self.step, n_steps=n, target_speed_rad_s=self.speeds[self.step] if n else 0.0,
                          impacts_done=self.impacts, impacts_per_step=self.impacts_per_step, state=state,
                          message=message, progress=min(done, 1.0))
        self.pub_status.publish(stamp(msg, self.t_now))
        if self.status_file and not heartbeat:
            tmp = f"{self.status_file}.tmp"
            try:
                with open(tmp, "w", encoding="utf-8") as f:
                    json.dump({"state": state, "step_index": self.step, "n_steps": n, "progress": msg.progress,
                               "message": message, "sim_time_s": self.t_now}, f)
                os.replace(tmp, self.status_file)
            except OSError as err:   # e.g. a full disk: /sweep/status still goes out; keep sweeping
                if not self.status_file_error:
                    self.get_logger().error(f"status_file={self.status_file!r}: cannot write: {err.strerror}")
                self.status_file_error = True

    def start_step(self) -> None:
        self.phase, self.impacts, self.t_impact = "ramping", 0, None
        cmd = SpeedCommand(target_speed_rad_s=self.speeds[self.step],
                           ramp_rate_rad_s2=self.config.sweep.ramp_rate_rad_s2)
        self.pub_speed.publish(stamp(cmd, self.t_now))
        self.publish_status("ramping")

    def fire(self) -> None:
        self.phase, self.t_impact, self.impact_id = "impacting", None, self.impact_id + 1
        hammer = self.config.hammer
        # the command before the status: a simulator paced by /sweep/status has it when the status arrives
        self.pub_impact.publish(stamp(ImpactCommand(peak_force_n=hammer.peak_force_n, duration_s=hammer.duration_s,
                                                     impact_id=self.impact_id), self.t_now))
        self.publish_status("impacting")

    def on_frf(self, msg) -> None:
        self.frf_steps.add(int(msg.step_index))
        if self.phase == "analyzing" and len(self.speeds) - 1 in self.frf_steps:
            self.finish()

    def finish(self, note: str = "") -> None:
        self.phase = "done"
        self.publish_status("done", f"{len(self.speeds)} steps{note}")

    def on_state(self, msg) -> None:
        if self.phase == "analyzing":   # hold the simulator (see the module docstring)
            return
        with self.busy("sweep"):
            self.t_now, self.last_state_wall, self.got_state = stamp_s(msg), time.monotonic(), True
            self.published = False
            if msg.n_impacts_started > self.n_started:
                self.n_started, self.t_impact = msg.n_impacts_started, self.t_now
            self.advance(msg)
            if not self.published:
                self.publish_status(self.phase if self.phase in _STATES else "idle", heartbeat=True)

    def advance(self, msg) -> None:
        """The sweep's state machine, driven by one spindle state."""
        sw = self.config.sweep
        if self.phase == "pending":
            self.try_start()
        elif self.phase == "ramping" and msg.settled and msg.target_speed_rad_s == self.speeds[self.step]:
            self.phase, self.t_mark = "settling", self.t_now
            self.publish_status("settling")
        elif self.phase == "settling" and self.t_now >= self.t_mark + sw.settle_time_s:
            self.fire()
        elif self.phase == "impacting" and self.t_impact is not None \
                and self.t_now >= self.t_impact + sw.record_length_s:
            self.impacts += 1
            if self.impacts < self.impacts_per_step:
                self.fire()
            elif self.step + 1 < len(self.speeds):
                self.step += 1
                self.start_step()
            elif self.wait_frf_s > 0 and len(self.speeds) - 1 not in self.frf_steps:
                self.phase, self.t_analyzing_wall = "analyzing", time.monotonic()
                self.publish_status("analyzing")
            else:
                self.finish()

    def try_start(self) -> None:
        n_status = self.n_subscribers if self.n_status_subscribers < 0 else self.n_status_subscribers
        if self.pub_speed.get_subscription_count() >= self.n_subscribers \
                and self.pub_impact.get_subscription_count() >= self.n_subscribers \
                and self.pub_status.get_subscription_count() >= n_status:
            self.step = 0
            self.start_step()

    def check_stall(self) -> None:
        if self.phase == "pending" and self.got_state:
            self.try_start()
        if self.phase == "analyzing" and time.monotonic() - self.t_analyzing_wall > self.wait_frf_s:
            self.finish(f"; no /frf of step {len(self.speeds) - 1} within wait_for_last_frf_s={self.wait_frf_s:g} s")
            self.get_logger().warning(f"no /frf of the last step within wait_for_last_frf_s={self.wait_frf_s:g} s")
        if self.phase in ("idle", "done", "failed", "pending", "analyzing"):
            self.last_state_wall = time.monotonic()
            return
        if time.monotonic() - self.last_state_wall > self.stall_timeout_s:
            self.phase = "failed"
            self.publish_status("failed", f"step_index={self.step}: no /spindle/state for "
                                f"stall_timeout_s={self.stall_timeout_s:g} s (simulation stalled or dead)")
            self.get_logger().error("sweep failed: simulation stalled")


def main(args=None) -> None:
    run_node("sweep", SweepNode, args=args, finish=lambda node: node.busy.write(node.stats_file, phase=node.phase))


if __name__ == "__main__":
    main()
