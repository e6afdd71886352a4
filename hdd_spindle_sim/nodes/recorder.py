"""recorder: every topic of the graph -> a rosbag2 MCAP bag (raw CDR bytes) and a Rerun .rrd.

Raw subscriptions (``raw=True``) with the QoS each topic is offered; log time = publish time = the
message's header stamp (sim time; /clock: its value), read from the CDR bytes. The bag is
checkpointed every ``flush_interval_s``. The .rrd gets the LDV displacement and hammer force on sim
time, the speed, each FRF, and at the end the waterfall of all FRFs. SIGINT/SIGTERM: both files are
closed properly before the process exits.
"""

from __future__ import annotations

import struct

import numpy as np
import rclpy
import yaml
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import UInt64

from ..config import config_to_dict
from ..errors import ConfigError, SpindleSimError
from ..io import rerun_log
from ..io.bag import BagWriter
from ._params import WALL, BusyClock, declare, declare_config, declare_stats_file, on_set_checks
from ._qos import ACK_TOPICS, ACKS, TOPICS, bag_qos, message_class


def header_time_ns(cdr: bytes) -> int:
    """``header.stamp`` (or Clock.clock) of a CDR message whose first field is a Time [ns]."""
    little = cdr[1] == 1
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", cdr, 4)
    return max(0, sec * 1_000_000_000 + nanosec)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        self.config = declare_config(self)
        bag_path = declare(self, "bag_path", "", "rosbag2 directory to write", read_only=True)
        rrd_path = declare(self, "rrd_path", "", "Rerun .rrd file to write ('' = none)", read_only=True)
        self.flush_interval_s = declare(self, "flush_interval_s", 1.0, "bag checkpoint interval [s]",
                                        low=0.0, high=60.0, read_only=True)
        self.stats_file = declare_stats_file(self)
        on_set_checks(self, {})
        if not bag_path:
            raise ConfigError("bag_path='': must name the bag directory to write")
        cfg = self.config
        self.bag = BagWriter(bag_path, overwrite=True, flush_interval_s=self.flush_interval_s, custom_data={
            "config_name": cfg.name, "seed": cfg.seed, "config_text": yaml.safe_dump(config_to_dict(cfg))})
        self.rec = rerun_log.open_recording(rrd_path, handle_sigterm=False) if rrd_path else None
        self.busy = BusyClock()
        self.types = {topic: message_class(type_name) for topic, (type_name, _) in TOPICS.items()}
        self.waterfall: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
        self._ends = {"/ldv": 0, "/hammer/force": 0}
        self.pub_ack = self.create_publisher(UInt64, ACK_TOPICS["recorder"], ACKS)
        self.subs = {}
        for topic, (type_name, qos) in TOPICS.items():
            self.bag.add_topic(topic, type_name, qos=bag_qos(qos))
            self.subs[topic] = self.create_subscription(self.types[topic], topic,
                                                        lambda raw, t=topic: self.on_raw(t, raw), qos, raw=True)
        self.create_timer(0.1, self.ack, clock=WALL)
        self.create_timer(max(self.flush_interval_s, 0.05), self.flush, clock=WALL)
        self.closed = False

    def ack(self) -> None:
        if self.subs["/ldv"].get_publisher_count() > 0:
            self.pub_ack.publish(UInt64(data=min(self._ends.values())))

    def flush(self) -> None:
        with self.busy("recording"):
            self.bag.flush()

    def on_raw(self, topic: str, raw: bytes) -> None:
        t_ns = header_time_ns(raw)
        with self.busy("recording"):
            self.bag.write(topic, raw, log_time_ns=t_ns)
        if topic in self._ends or (self.rec is not None and topic in ("/spindle/state", "/frf")):
            with self.busy("rerun"):
                self.log_rerun(topic, deserialize_message(raw, self.types[topic]), t_ns / 1e9)
        if topic in self._ends:
            self.ack()

    def log_rerun(self, topic: str, msg, t_s: float) -> None:
        if topic == "/ldv":
            self._ends[topic] = max(self._ends[topic], msg.first_sample_index + len(msg.displacement_m))
            if self.rec is not None:
                rerun_log.log_samples(self.rec, "/ldv/displacement_m", t_s, msg.sample_rate_hz, msg.displacement_m)
        elif topic == "/hammer/force":
            self._ends[topic] = max(self._ends[topic], msg.first_sample_index + len(msg.force_n))
            if self.rec is not None:
                rerun_log.log_samples(self.rec, "/force/force_n", t_s, msg.sample_rate_hz, msg.force_n)
        elif topic == "/spindle/state":
            rerun_log.log_scalar(self.rec, "/spindle/speed_rad_s", t_s, msg.speed_rad_s)
        elif topic == "/frf":
            h = np.asarray(msg.response_real_m_per_n) + 1j * np.asarray(msg.response_imag_m_per_n)
            f = np.asarray(msg.frequency_hz)
            rerun_log.log_frf(self.rec, "/frf", msg.speed_rad_s, f, h, np.asarray(msg.coherence), time_s=t_s)
            self.waterfall[msg.step_index] = (msg.speed_rad_s, f, np.abs(h))

    def close(self) -> None:
        """Finish both files (idempotent): the waterfall into the .rrd, the bag's summary."""
        if self.closed:
            return
        self.closed = True
        try:
            if self.rec is not None:
                rows = [self.waterfall[k] for k in sorted(self.waterfall)]
                rows = [r for r in rows if r[1].shape == rows[0][1].shape] if rows else []
                if rows:
                    rerun_log.log_waterfall(self.rec, "/waterfall", [r[0] for r in rows], rows[0][1],
                                            np.array([r[2] for r in rows]))
                rerun_log.close_recording(self.rec)
        except SpindleSimError as err:
            self.get_logger().error(f"rrd: {err}")
        finally:
            self.bag.close()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = RecorderNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as err:
        print(f"recorder: error: {err}", flush=True)
        raise SystemExit(2)
    finally:
        if node is not None:
            node.close()
            node.busy.write(node.stats_file)
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
