"""analyzer: the streaming spin-up analysis (SpinupAnalyzer) on the live topics -> one /frf per step,
and the step's modal identification on /frf/modes.

Feeds /ldv, /hammer/force, /spindle/state and /sweep/status into the very
:class:`~hdd_spindle_sim.analysis.spinup.SpinupAnalyzer` that :func:`~hdd_spindle_sim.rig.replay.analyze_bag`
runs offline (the sample blocks taken raw, their samples read in place from the CDR bytes:
io/cdr_fields.py), and acknowledges consumed LDV samples on /analyzer/ldv_ack (the simulator's pacing).
The FRF settings are parameters (read-only), one per field of :class:`~hdd_spindle_sim.config.FrfSettings`
(its names, ranges and choices; ``n_averages`` is a deprecated name of ``impacts_per_step``), whose
defaults are the config's ``frf`` and ``sweep`` sections; the analyzer publishes the settings once,
latched, on /frf/settings, so a bag holds them once and the replay repeats them. Every time it writes
is a stamp it read (the newest sim time heard; 0 for the settings, published before any message), not
its node clock: it needs no /clock, and a node started without sim time writes no wall time into a
sim-time bag. With
``modal_fit`` each step's FRF is fitted (:func:`~hdd_spindle_sim.analysis.step_modes.identify_step_modes`)
and the result published on /frf/modes (StepModes).

In a runout sweep (``sweep.mode: runout``) it also feeds /ldv, /probe/radial and /sweep/status into
:class:`~hdd_spindle_sim.analysis.runout_steps.RunoutStepAnalyzer` (the replay's too) and publishes
each step's runout on /runout, one Runout message per sensor.
"""

from __future__ import annotations

from rclpy.logging import LoggingSeverity
from rclpy.serialization import deserialize_message

from hdd_spindle_sim.msg import Frf, ForceBlock, LdvBlock, RadialProbeBlock, Runout, SpindleState, StepModes, SweepStatus
from hdd_spindle_sim.msg import FrfSettings as FrfSettingsMsg

from ..analysis.runout_steps import RunoutStepAnalyzer, StepRunout
from ..analysis.spinup import SpinupAnalyzer, StepFrf, default_trigger_level_n
from ..analysis.step_modes import identify_step_modes
from ..config import FrfSettings
from ..io.cdr_fields import sample_block
from ..io.msg_codec import SETTINGS_TOPIC, encode_frf, encode_frf_settings, encode_runout, encode_step_modes
from ..units import rad_s_to_rpm
from ._main import NodeSpec
from ._params import (BusyClock, RigNode, declare, declare_config, declare_frf_settings, declare_stats_file,
                      spindle_model)
from ._ack import BlockAcknowledger
from ._backlog import backlog
from ._diagnostics import WARN, Diagnostics, Health, StreamWatch
from ._qos import ACK_TOPICS, LATCHED, RESULTS, SAMPLES, STATE
from ._rclpy_private import log
from ._msg import stamp_s


class AnalyzerNode(RigNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("analyzer", **node_kwargs)
        config = declare_config(self)
        self.settings = declare_frf_settings(self, FrfSettings.of_config(config), warn=self.get_logger().warning)
        self.config = self.settings.applied_to(config)
        level = declare(self, "trigger_level_n", default_trigger_level_n(self.config),
                        "force trigger level [N]", low=1e-9, high=1e4, read_only=True)
        self.stats_file = declare_stats_file(self)
        self.analysis = SpinupAnalyzer.from_config(self.config, trigger_level_n=level)
        self.model = None
        if self.config.frf.modal_fit:
            self.model = spindle_model(self.config)
        self.busy = BusyClock()
        self.n_frfs = 0
        self._faults_seen: dict[str, tuple[int, int]] = {}
        self.pub_frf = self.create_publisher(Frf, "/frf", RESULTS)
        self.pub_modes = self.create_publisher(StepModes, "/frf/modes", RESULTS)
        self.pub_settings = self.create_publisher(FrfSettingsMsg, SETTINGS_TOPIC, LATCHED)
        self.watch, self.t_last_s = StreamWatch(), 0.0   # the newest sim time heard (no node clock: module notes)
        self.pub_settings.publish(encode_frf_settings(self.settings, FrfSettingsMsg(), self.t_last_s))
        # the sample blocks raw, their samples read in place (io/cdr_fields.py): rclpy's decoding of an
        # 8192-sample LdvBlock (both of its arrays, into new Python objects) cost 0.25-0.4 ms a block
        self.sub_ldv = self.create_subscription(LdvBlock, "/ldv", lambda raw: self.on_block("ldv", raw), SAMPLES,
                                                raw=True)
        self.acks = BlockAcknowledger(self, ACK_TOPICS["analyzer"], self.sub_ldv,
                                      block_size=self.config.vibrometer.block_size)
        self.create_subscription(ForceBlock, "/hammer/force", lambda raw: self.on_block("force", raw), SAMPLES,
                                 raw=True)
        self.create_subscription(SpindleState, "/spindle/state", self.on_state, STATE)
        self.sub_status = self.create_subscription(SweepStatus, "/sweep/status", self.on_status, STATE)
        self.runout = None
        if self.config.sweep.mode == "runout":
            self.runout = RunoutStepAnalyzer(self.config)
            self.pub_runout = self.create_publisher(Runout, "/runout", RESULTS)
            self.create_subscription(RadialProbeBlock, "/probe/radial", lambda m: self.feed_runout("probe", m), SAMPLES)
        self.diagnostics = Diagnostics(self, self.health, lambda: self.t_last_s)

    def health(self) -> list[Health]:
        """/diagnostics: the sample streams as the analysis sees them, FRFs published."""
        faults = self.analysis.stream_faults()
        h = self.watch.health("streams", faults)
        h.values.update(n_frfs=self.n_frfs, n_triggers=self.analysis.n_triggers)
        for kind, (n_held, hole) in self.analysis.held_blocks().items():
            h.values[f"{kind}_n_held_blocks"] = n_held
            if n_held:
                h.worse(WARN, f"{'/ldv' if kind == 'ldv' else '/hammer/force'}: {n_held} blocks wait behind missing "
                              f"samples from {hole} (a gap once more arrive)")
        if faults["n_records_lost_to_gaps"]:
            h.worse(WARN, f"{faults['n_records_lost_to_gaps']} impact records lost to gaps")
        if faults["n_records_untagged"]:
            h.worse(WARN, f"{faults['n_records_untagged']} impact records before the first /spindle/state or "
                          "/sweep/status heard (joined mid-run): step unknown, dropped")
        return [h]

    def on_block(self, kind: str, raw: bytes) -> None:
        """A sample block's CDR bytes (``kind`` ldv or force)."""
        self.watch.block()
        first, _, samples = sample_block(raw)
        self.analyse(self.analysis.add_displacement if kind == "ldv" else self.analysis.add_force, first, samples)
        if kind == "ldv" and self.runout is not None:
            self.feed_runout("ldv", deserialize_message(raw, LdvBlock))
        faults = self.analysis.stream_faults()
        seen = (faults[f"{kind}_n_gaps"], faults[f"{kind}_n_duplicate_blocks"])
        if seen != self._faults_seen.get(kind, (0, 0)):
            self._faults_seen[kind] = seen
            self.get_logger().warning(f"/{'ldv' if kind == 'ldv' else 'hammer/force'} blocks: {seen[0]} gaps "
                                      f"({faults[f'{kind}_n_missing_samples']} samples missing), {seen[1]} "
                                      f"duplicates so far (by first_sample_index)")
        self.acks.consumed(kind, first + samples.size)

    def on_state(self, msg) -> None:
        self.t_last_s = max(self.t_last_s, stamp_s(msg))
        self.acks.joined(round(stamp_s(msg) * self.config.vibrometer.sample_rate_hz))
        self.feed("state", msg)

    def on_status(self, msg) -> None:
        """A status, and those queued behind it (nodes/_backlog.py: statuses outnumber the blocks)."""
        self.feed("status", msg)
        self.feed_runout("status", msg)
        for more in backlog(self.sub_status):
            self.feed("status", more)
            self.feed_runout("status", more)

    def feed_runout(self, kind: str, msg) -> None:
        """A message for the runout analysis (a runout sweep only); publish the steps it completes."""
        if self.runout is None:
            return
        with self.busy("runout"):
            steps = self.runout.feed(kind, msg)
        for step in steps:
            self.publish_runout(step)

    def publish_runout(self, step: StepRunout) -> None:
        for k, result in enumerate(step.results):
            self.pub_runout.publish(encode_runout(step.step_index, step.speed_rad_s, step.t_end_s, result, Runout(), k))
        ldv = step.results[0]
        self.get_logger().info(f"runout step_index {step.step_index}: {rad_s_to_rpm(step.speed_rad_s):.0f} rpm, "
                               f"{ldv.revolutions} revolutions, LDV RRO p-p {ldv.rro_peak_to_peak_m:.3g} m, "
                               f"NRRO 3 sigma {ldv.nrro_3sigma_m:.3g} m")

    def feed(self, kind: str, msg) -> None:
        self.analyse(self.analysis.feed, kind, msg)

    def analyse(self, add, *args) -> None:
        """``add(*args)``, a SpinupAnalyzer input, on the analysis clock; publish the FRFs it completes."""
        with self.busy("analysis"):
            frfs = add(*args)
        for frf in frfs:
            self.publish_frf(frf)

    def publish_frf(self, step: StepFrf) -> None:
        est, cfg = step.estimate, self.config
        msg = encode_frf(step, Frf(), disk_index=cfg.stack.n_disks - 1)
        if self.model is not None:   # before the /frf: a run ends when the last step's /frf is recorded
            with self.busy("modal_fit"):
                sm = identify_step_modes(self.model, step.step_index, step.speed_rad_s, est,
                                         visible_threshold=cfg.frf.visible_mode_threshold)
            self.pub_modes.publish(encode_step_modes(sm, StepModes(), step.trigger_time_s))
        self.pub_frf.publish(msg)
        self.n_frfs += 1
        f = est.frequency_hz
        log(self.get_logger(), LoggingSeverity.INFO,   # a line per step: without rclpy's caller lookup
            f"FRF step_index {step.step_index}: {rad_s_to_rpm(step.speed_rad_s):.0f} rpm, {est.n_averages} averages, "
            f"{step.n_rejected} rejected, {msg.frequency_resolution_hz:.2f} Hz resolution to "
            f"{f[-1] if f.size else 0.0:.0f} Hz" + (f" ({' / '.join(step.reasons)})" if step.n_rejected else ""))


def _write_stats(node: AnalyzerNode) -> None:
    node.busy.write(node.stats_file, n_frfs=node.n_frfs, n_triggers=node.analysis.n_triggers,
                    stream_faults=node.analysis.stream_faults(), published=node.published_counts)


SPEC = NodeSpec("analyzer", AnalyzerNode, finish=_write_stats)


def main(args=None) -> None:
    SPEC.run(args)


if __name__ == "__main__":
    main()
