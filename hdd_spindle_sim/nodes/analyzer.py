"""analyzer: the streaming spin-up analysis (SpinupAnalyzer) on the live topics -> one /frf per step.

Feeds /ldv, /hammer/force, /spindle/state and /sweep/status into the very
:class:`~hdd_spindle_sim.analysis.spinup.SpinupAnalyzer` that :func:`~hdd_spindle_sim.rig.replay.analyze_bag`
runs offline, and acknowledges consumed LDV samples on /analyzer/ldv_ack (the simulator's pacing).
"""

from __future__ import annotations


from hdd_spindle_sim.msg import Frf, ForceBlock, LdvBlock, SpindleState, SweepStatus

from ..analysis.frf_estimate import ESTIMATORS
from ..analysis.spinup import SpinupAnalyzer, StepFrf, default_trigger_level_n
from ..errors import ConfigError
from ._main import run_node
from ._params import BusyClock, RigNode, declare, declare_config, declare_stats_file, on_set_checks
from ._ack import BlockAcknowledger
from ._qos import ACK_TOPICS, RESULTS, SAMPLES, STATE
from ._msg import float_array, stamp, stamp_s


def _check_estimator(value: str) -> None:
    if value not in ESTIMATORS:
        raise ConfigError(f"estimator={value!r}: must be one of {', '.join(ESTIMATORS)}")


class AnalyzerNode(RigNode):
    def __init__(self) -> None:
        super().__init__("analyzer")
        self.config = declare_config(self)
        estimator = declare(self, "estimator", "H1", "FRF estimator: H1, H2 or Hv", read_only=True)
        level = declare(self, "trigger_level_n", default_trigger_level_n(self.config),
                        "force trigger level [N]", low=1e-9, high=1e4, read_only=True)
        self.stats_file = declare_stats_file(self)
        on_set_checks(self, {"estimator": _check_estimator})
        _check_estimator(estimator)
        self.analysis = SpinupAnalyzer.from_config(self.config, estimator=estimator, trigger_level_n=level)
        self.busy = BusyClock()
        self.n_frfs = 0
        self._faults_seen: dict[str, tuple[int, int]] = {}
        self.pub_frf = self.create_publisher(Frf, "/frf", RESULTS)
        self.sub_ldv = self.create_subscription(LdvBlock, "/ldv", lambda m: self.on_block("ldv", m), SAMPLES)
        self.acks = BlockAcknowledger(self, ACK_TOPICS["analyzer"], self.sub_ldv,
                                      block_size=self.config.vibrometer.block_size)
        self.create_subscription(ForceBlock, "/hammer/force", lambda m: self.on_block("force", m), SAMPLES)
        self.create_subscription(SpindleState, "/spindle/state", self.on_state, STATE)
        self.create_subscription(SweepStatus, "/sweep/status", lambda m: self.feed("status", m), STATE)

    def on_block(self, kind: str, msg) -> None:
        self.feed(kind, msg)
        faults = self.analysis.stream_faults()
        seen = (faults[f"{kind}_n_gaps"], faults[f"{kind}_n_duplicate_blocks"])
        if seen != self._faults_seen.get(kind, (0, 0)):
            self._faults_seen[kind] = seen
            self.get_logger().warning(f"/{'ldv' if kind == 'ldv' else 'hammer/force'} blocks: {seen[0]} gaps "
                                      f"({faults[f'{kind}_n_missing_samples']} samples missing), {seen[1]} "
                                      f"duplicates so far (by first_sample_index)")
        self.acks.consumed(kind, msg.first_sample_index + len(msg.force_n if kind == "force" else msg.displacement_m))

    def on_state(self, msg) -> None:
        self.acks.joined(round(stamp_s(msg) * self.config.vibrometer.sample_rate_hz))
        self.feed("state", msg)

    def feed(self, kind: str, msg) -> None:
        with self.busy("analysis"):
            frfs = self.analysis.feed(kind, msg)
        for frf in frfs:
            self.publish_frf(frf)

    def publish_frf(self, step: StepFrf) -> None:
        est = step.estimate
        h = est.H[0, 0]
        f = est.frequency_hz
        msg = stamp(Frf(), step.trigger_time_s)
        msg.speed_rad_s, msg.step_index, msg.n_averages = step.speed_rad_s, step.step_index, est.n_averages
        msg.frequency_hz = float_array(f)
        msg.response_real_m_per_n = float_array(h.real)
        msg.response_imag_m_per_n = float_array(h.imag)
        msg.coherence = float_array(est.coherence[0, 0])
        top = self.config.stack.n_disks - 1
        msg.input_disk_index = msg.output_disk_index = top
        msg.estimator, msg.response_quantity = est.estimator, est.frf_quantity
        msg.frequency_resolution_hz = float(f[1] - f[0]) if f.size > 1 else 0.0
        self.pub_frf.publish(msg)
        self.n_frfs += 1
        self.get_logger().info(f"FRF step {step.step_index}: {step.speed_rad_s:.1f} rad/s, "
                               f"{est.n_averages} averages, {step.n_rejected} rejected")


def _write_stats(node: AnalyzerNode) -> None:
    node.busy.write(node.stats_file, n_frfs=node.n_frfs, n_triggers=node.analysis.n_triggers,
                    stream_faults=node.analysis.stream_faults())


def main(args=None) -> None:
    run_node("analyzer", AnalyzerNode, args=args, finish=_write_stats)


if __name__ == "__main__":
    main()
