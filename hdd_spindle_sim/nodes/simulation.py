"""spindle_sim: the virtual rig (SpindleSimulator) publishing LDV, force, state, bearing lines and /clock.

Each loop iteration advances one LDV block and publishes it; the loop is paced so the simulator is at
most ``max_blocks_ahead`` blocks ahead of every acknowledging subscriber (``ack_topics``: the last
LDV sample index + 1 each has consumed; nothing is published before each has acknowledged once), and
with ``real_time`` also by the wall clock. Bad commands are refused with the ConfigError text.

While no sweep is running (``idle_real_time``, on by default) the simulator is paced by the wall clock
too, as a real rig runs on between tests: before any /sweep/status, and after one that says "idle",
"done", "failed" or "canceled". A graph started node by node (``ros2 run``) then records at the real-time rate
once its sweep is done, instead of filling the disk as fast as the consumers can take it. Sim time
runs on from where it is when the pacing starts; a sweep status of any other state ("ramping",
"settling", "impacting", "analyzing") lets the simulator run as fast as its consumers again. Pacing
decides only when a block is computed, never what it holds, so it does not touch determinism.

Determinism (``command_lead_blocks`` > 0, as the launcher runs it): a speed or impact command
stamped ``t`` takes effect at sample ``round(t * fs) + lead`` (``lead = command_lead_blocks *
block_size``), inside a block if it falls there, not when it happens to arrive, and the simulator
never computes a block that ends more than ``lead`` samples past the newest /sweep/status stamp of a
running sweep (the sweep answers every spindle state with a status, published after its commands;
the statuses it answers with once the sweep has ended, "done" and the like, release no block, so a
run ends at the sim time its last running status allows, however long its nodes take to be stopped). So the instant a
command acts on is fixed by its stamp, a command stamped no earlier than the newest status is never
late, and two runs of one config and seed give identical samples. A command may be stamped ahead
(the sweep sends a step's impacts together, one record apart). Before each block every pending
callback is served, so a command sent before the status that releases its block is in place. A
command that still comes too late is applied at once and counted (``n_late_commands`` in the stats,
an error in the log). ``command_lead_blocks`` = 0: commands act on arrival and /sweep/status is not
waited for (a simulator without a sweep node). /spindle/state carries that lead (``command_lead_s``).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import rclpy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import UInt64

from hdd_spindle_sim.msg import BearingLines, ForceBlock, LdvBlock, RadialProbeBlock, SpindleState, SweepStatus
from hdd_spindle_sim.srv import TriggerImpact

from ..errors import ConfigError
from ..model.bearings import defect_frequencies
from ..rig.pacing import PACING_WINDOW_BLOCKS
from ..rig.simulator import SpindleSimulator, join_blocks
from ._diagnostics import Diagnostics, PacingWatch
from ._executor import serving
from ._main import NodeSpec
from ._params import (BusyClock, RigNode, declare, declare_config, declare_stats_file, on_set_checks,
                      spindle_model)
from ._msg import NS, float_array, stamp, stamp_s
from ._qos import ACKS, EVENTS, LATCHED, SAMPLES, STATE

IDLE_SWEEP_STATES = ("idle", "done", "failed", "canceled")   # /sweep/status states in which no sweep is running
MAX_SERIES = 1000   # impacts in one ImpactCommand


class SimulationNode(RigNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("spindle_sim", **node_kwargs)
        config = declare_config(self)
        vib = config.vibrometer
        self.real_time = declare(self, "real_time", False, "pace the simulation by the wall clock")
        self.idle_real_time = declare(self, "idle_real_time", True, "pace the simulation by the wall clock "
                                      "while no sweep is running (no /sweep/status yet, or idle/done/failed)")
        noise = declare(self, "noise_floor_m", vib.noise_floor_m, "rms LDV noise [m]", low=0.0, high=1e-3)
        waviness = declare(self, "waviness_on", config.waviness.enabled, "bearing waviness excitation on")
        self.publish_clock = declare(self, "publish_clock", True, "publish /clock (sim time)", read_only=True)
        rate = declare(self, "sample_rate_hz", vib.sample_rate_hz, "LDV sample rate [Hz] (start-up only; "
                       "0 reaches the check)", low=0.0, high=1e6)
        self.max_ahead = declare(self, "max_blocks_ahead", PACING_WINDOW_BLOCKS, "blocks the simulator may run ahead of "
                                 "the acknowledging subscribers", low=1, high=10000, read_only=True)
        self.waiting = declare(self, "wait_for_command", False, "hold sim time at 0 until the first speed "
                               "command arrives", read_only=True)
        ack_topics = declare(self, "ack_topics", [], "acknowledgement topics to wait for", read_only=True)
        self.lead_blocks = declare(self, "command_lead_blocks", 0, "blocks after its stamp at which a command "
                                   "takes effect; > 0 also paces the simulator by /sweep/status (deterministic "
                                   "runs); 0 = commands act on arrival", low=0, high=1000, read_only=True)
        self.stats_file = declare_stats_file(self)
        config = config.replace(vibrometer=dataclasses.replace(vib, sample_rate_hz=rate, noise_floor_m=noise),
                                waviness=dataclasses.replace(config.waviness, enabled=waviness))
        self.sim = SpindleSimulator(config, model=spindle_model(config))
        self.busy = BusyClock()
        self.last_error = ""
        self._seen_impacts: set[int] = set()
        self._lines_speed: float | None = None
        self._acks: dict[str, int | None] = {t: None for t in ack_topics if t}
        self._t_start = time.monotonic()   # wall-clock pacing: sim time t is due at wall time _t_start + t
        self._sweep_running = False
        self._wall_paced = self.real_time or self.idle_real_time
        self._lead = self.lead_blocks * vib.block_size
        self._commands: list[tuple[int, int, int, object]] = []   # (sample index, kind, arrival, msg)
        self._n_arrivals = 0
        self.n_late_commands = 0
        self.n_callbacks = 0
        self._status_index: int | None = None
        self.pub_ldv = self.create_publisher(LdvBlock, "/ldv", SAMPLES)
        self.pub_force = self.create_publisher(ForceBlock, "/hammer/force", SAMPLES)
        self.pub_state = self.create_publisher(SpindleState, "/spindle/state", STATE)
        self.pub_lines = self.create_publisher(BearingLines, "/bearing/lines", LATCHED)
        self.pub_clock = self.create_publisher(Clock, "/clock", EVENTS)
        # the runout test's probe pair and rotor angle, only when the config runs one
        self.pub_probe = None if self.sim.runout is None else \
            self.create_publisher(RadialProbeBlock, "/probe/radial", SAMPLES)
        self._index_count = 0
        self._last_angle = 0.0
        from hdd_spindle_sim.msg import ImpactCommand, SpeedCommand
        self.create_subscription(SpeedCommand, "/spindle/speed_command", self._counted(self.on_speed), LATCHED)
        self.create_subscription(ImpactCommand, "/hammer/impact_command", self._counted(self.on_impact), LATCHED)
        self.create_subscription(SweepStatus, "/sweep/status", self._counted(self.on_status), STATE)
        for topic in self._acks:
            self.create_subscription(UInt64, topic, self._counted(lambda m, t=topic: self._acks.__setitem__(t, m.data)),
                                     ACKS)
        self.create_service(TriggerImpact, "/hammer/trigger_impact", self.on_trigger)
        self.publish_state()   # the initial state (t = 0) tells the sweep the rig is up
        on_set_checks(self, {"sample_rate_hz": self._check_rate, "noise_floor_m": self._check_noise}, self._apply)
        self.pacing = PacingWatch()   # /diagnostics: real-time factor, lag behind the wall clock, who holds it
        Diagnostics(self, lambda: [self.pacing.health(
            sim_time_s=self.sim.time_s, wall_paced=self._wall_paced, wall_origin=self._t_start, waiting=self.waiting,
            acks=self._acks, sample_index=self.sim.sample_index, block_size=self.sim.config.vibrometer.block_size,
            status_hold=bool(self._lead) and (self._status_index is None
                                              or self._block_end() > self._status_index + self._lead))],
            lambda: self.sim.time_s)

    # -- parameters and commands -----------------------------------------------------------------
    def _check_rate(self, value: float) -> None:
        dataclasses.replace(self.sim.config.vibrometer, sample_rate_hz=value)
        if value != self.sim.sample_rate_hz:
            raise ConfigError(f"sample_rate_hz={value:g}: read at start-up only (now {self.sim.sample_rate_hz:g})")

    def _check_noise(self, value: float) -> None:
        dataclasses.replace(self.sim.config.vibrometer, noise_floor_m=value)

    def _apply(self, name: str, value) -> None:
        cfg = self.sim.config
        if name == "noise_floor_m":
            self.sim.config = cfg.replace(vibrometer=dataclasses.replace(cfg.vibrometer, noise_floor_m=value))
        elif name == "waviness_on":
            self.sim.waviness_on = bool(value)
        elif name == "real_time":
            self.real_time = bool(value)
        elif name == "idle_real_time":
            self.idle_real_time = bool(value)

    def _refuse(self, err: Exception) -> str:
        self.last_error = str(err)
        self.get_logger().error(f"refused: {err}")
        return self.last_error

    def _counted(self, callback):
        def wrapped(msg):
            self.n_callbacks += 1
            callback(msg)
        return wrapped

    def _schedule(self, kind: int, msg, offsets: tuple[int, ...] = (0,)) -> None:
        """Queue a command (kind 0 speed, 1 impact) for its sample (now without a lead), once per sample
        offset (an impact series)."""
        if self._lead:
            index = int(round(stamp_s(msg) * self.sim.sample_rate_hz)) + self._lead
        else:
            index = self.sim.sample_index
        for offset in offsets:
            self._n_arrivals += 1
            self._commands.append((index + offset, kind, self._n_arrivals, msg))
        self._commands.sort(key=lambda c: c[:3])

    def _run_command(self, kind: int, msg) -> None:
        try:
            if kind == 0:
                self.sim.command_speed(msg.target_speed_rad_s, msg.ramp_rate_rad_s2 or None)
            else:
                self.sim.trigger_impact(msg.peak_force_n or None, msg.duration_s or None)
        except ConfigError as err:
            self._refuse(err)

    def _apply_due_commands(self) -> None:
        """Run the queued commands due at or before the next sample (late ones counted)."""
        while self._commands and self._commands[0][0] <= self.sim.sample_index:
            index, kind, _, msg = self._commands.pop(0)
            if index < self.sim.sample_index:
                self.n_late_commands += 1
                self.get_logger().error(f"command stamped {stamp_s(msg):.6f} s due at sample {index} arrived at "
                                        f"sample {self.sim.sample_index}: applied late (run not deterministic)")
            self._run_command(kind, msg)

    def on_speed(self, msg) -> None:
        if self.waiting:   # sim time held at 0 until now: the wall clock starts here, not at start-up
            self.waiting, self._t_start = False, time.monotonic() - self.sim.time_s
        self._schedule(0, msg)

    def on_impact(self, msg) -> None:
        if msg.impact_id in self._seen_impacts:
            return
        self._seen_impacts.add(msg.impact_id)
        n = max(1, msg.n_impacts)
        if n > MAX_SERIES or (n > 1 and not (1.0 / self.sim.sample_rate_hz <= msg.period_s <= 3600.0)):
            self._refuse(ConfigError(f"n_impacts={msg.n_impacts}, period_s={msg.period_s:g}: a series needs "
                                     f"n_impacts <= {MAX_SERIES} and period_s in [1 sample, 3600 s]"))
            return
        self._schedule(1, msg, tuple(int(round(i * msg.period_s * self.sim.sample_rate_hz)) for i in range(n)))

    def on_status(self, msg) -> None:
        self._sweep_running = msg.state not in IDLE_SWEEP_STATES
        if self._lead and self._sweep_running:   # an ended sweep's answers release no block (module docstring)
            index = int(round(stamp_s(msg) * self.sim.sample_rate_hz))
            self._status_index = index if self._status_index is None else max(self._status_index, index)

    def on_trigger(self, request, response):
        try:
            response.impact_id = self.sim.trigger_impact(request.peak_force_n or None, request.duration_s or None)
            response.accepted = True
        except ConfigError as err:
            response.accepted, response.message = False, self._refuse(err)
        return response

    def publish_state(self) -> None:
        sim = self.sim
        self.pub_state.publish(stamp(SpindleState(speed_rad_s=sim.speed_rad_s, target_speed_rad_s=sim.target_speed_rad_s,
                                                   spin_angle_rad=sim.spin_angle_rad, settled=sim.settled,
                                                   waviness_on=sim.waviness_on,
                                                   n_impacts_started=sim.n_impacts_started,
                                                   command_lead_s=self._lead / sim.sample_rate_hz), sim.time_s))

    # -- the loop --------------------------------------------------------------------------------
    @property
    def wall_paced(self) -> bool:
        """Whether the wall clock paces the simulation now (``real_time``, or idle with ``idle_real_time``)."""
        return self.real_time or (self.idle_real_time and not self._sweep_running)

    def ready(self) -> bool:
        if self.waiting:
            return False
        paced = self.wall_paced
        if paced != self._wall_paced:   # pacing starts from the sim time it finds, not from 0
            self._wall_paced, self._t_start = paced, time.monotonic() - self.sim.time_s
        if paced and self.sim.time_s > time.monotonic() - self._t_start:
            return False
        if self._lead and (self._status_index is None or self._block_end() > self._status_index + self._lead):
            return False
        limit = self.sim.sample_index - self.max_ahead * self.sim.config.vibrometer.block_size
        return all(ack is not None and ack >= limit for ack in self._acks.values())

    def _block_end(self) -> int:
        """One past the last sample of the next block."""
        return self.sim.sample_index + self.sim.config.vibrometer.block_size

    def step(self) -> None:
        sim, vib = self.sim, self.sim.config.vibrometer
        with self.busy("simulation"):
            end, parts = self._block_end(), []
            while True:   # up to each queued command that falls inside the block, then on
                self._apply_due_commands()
                stop = min([end] + [c[0] for c in self._commands if c[0] < end])
                parts.append(sim.advance(stop - sim.sample_index))
                if sim.sample_index == end:
                    break
            block = join_blocks(parts)
        with self.busy("transport"):
            ldv = stamp(LdvBlock(), block.t0_s)
            ldv.first_sample_index, ldv.sample_rate_hz = block.first_sample_index, block.sample_rate_hz
            ldv.spot_radius_m = vib.radius_m or sim.config.disk.outer_radius_m
            ldv.spot_angle_rad, ldv.disk_index = vib.angle_rad, sim.config.stack.n_disks - 1
            ldv.displacement_m, ldv.velocity_m_s = float_array(block.displacement_m), float_array(block.velocity_m_s)
            ldv.n_samples, ldv.noise_floor_m = block.n_samples, vib.noise_floor_m
            self.pub_ldv.publish(ldv)
            force = stamp(ForceBlock(), block.t0_s)
            force.first_sample_index, force.sample_rate_hz = block.first_sample_index, block.sample_rate_hz
            force.point_radius_m = sim.config.hammer.radius_m or sim.config.disk.outer_radius_m
            force.point_angle_rad, force.disk_index = sim.config.hammer.angle_rad, ldv.disk_index
            force.force_n, force.n_impacts_started = float_array(block.force_n), block.n_impacts_started
            self.pub_force.publish(force)
            if self.pub_probe is not None:
                self.pub_probe.publish(self._probe_block(block))
            self.publish_state()
            if sim.speed_rad_s != self._lines_speed:
                self._lines_speed = sim.speed_rad_s
                lines = defect_frequencies(sim.config.bearings, sim.speed_rad_s).lines() \
                    if sim.config.bearings.type == "ball" else []   # a fluid film has no defect lines
                self.pub_lines.publish(stamp(BearingLines(
                    speed_rad_s=sim.speed_rad_s, n_lines=len(lines), frequency_hz=[ln.frequency_hz for ln in lines],
                    direction=[int(ln.direction) for ln in lines], names=[ln.name for ln in lines]), sim.time_s))
            if self.publish_clock:
                clock = Clock()
                ns = int(round(sim.time_s * NS))
                clock.clock.sec, clock.clock.nanosec = ns // NS, ns % NS
                self.pub_clock.publish(clock)


    def _probe_block(self, block) -> RadialProbeBlock:
        """The block's radial probe samples and rotor angles; the index pulses counted where the angle wraps."""
        angle = block.rotor_angle_rad
        pulses = int(np.count_nonzero(np.diff(angle, prepend=self._last_angle) < 0.0))
        self._index_count += pulses
        self._last_angle = float(angle[-1]) if len(angle) else self._last_angle
        msg = stamp(RadialProbeBlock(), block.t0_s)
        msg.first_sample_index, msg.sample_rate_hz = block.first_sample_index, block.sample_rate_hz
        msg.height_m, msg.noise_floor_m = self.sim.config.probe.height_m, self.sim.config.probe.noise_floor_m
        msg.n_samples, msg.index_count, msg.index_pulses_in_block = block.n_samples, self._index_count, pulses
        msg.x_m, msg.y_m = float_array(block.probe_m[:, 0]), float_array(block.probe_m[:, 1])
        msg.rotor_angle_rad = float_array(angle)
        return msg


def drain(executor, node, max_callbacks: int = 64) -> None:
    """Serve every callback that is ready now (commands before the status that releases their block)."""
    for _ in range(max_callbacks):
        n = node.n_callbacks
        executor.spin_once(timeout_sec=0.0)
        if node.n_callbacks == n:
            break


def spin_paced(node: SimulationNode) -> None:
    """Step while allowed (a few blocks between spins keep the executor overhead small), then serve
    callbacks; when paced, block in the wait set until an acknowledgement or a status arrives."""
    with serving(node) as executor:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.0 if node.ready() else 0.02)
            for _ in range(4):
                drain(executor, node)
                if not node.ready():
                    break
                node.step()


def _write_stats(node: SimulationNode) -> None:
    node.busy.write(node.stats_file, sim_time_s=node.sim.time_s, n_blocks=node.busy.counts.get("simulation", 0),
                    n_late_commands=node.n_late_commands, published=node.published_counts)


SPEC = NodeSpec("spindle_sim", SimulationNode, spin=spin_paced, finish=_write_stats)


def main(args=None) -> None:
    SPEC.run(args)


if __name__ == "__main__":
    main()
