"""Helpers for the tests that start the installed node executables one by one, as ``ros2 run`` would.

Each process is ``install/hdd_spindle_sim/lib/hdd_spindle_sim/<node> --ros-args --params-file
config/params_example2.yaml`` (plus a few ``-p``), started in a working directory of the test and in
a ROS domain leased for it; :class:`Listener` is an rclpy node of the test in that domain.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
EXE = ROOT / "install" / "hdd_spindle_sim" / "lib" / "hdd_spindle_sim"
PARAMS = ROOT / "config" / "params_example2.yaml"
# three 15-rpm steps of Example 2 with 50 ms records: ~2.5 s of sim time (the ramp from 0 to 6400 rpm)
SHORT = ["sweep.stop_speed_rpm=6430", "sweep.record_length_s=0.05"]




class Graph:
    """Node processes started one by one in ``cwd`` on ROS domain ``domain_id``; stopped by SIGINT."""

    def __init__(self, cwd: Path, domain_id: int) -> None:
        self.cwd, self.procs = Path(cwd), {}
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        PYTHONUNBUFFERED="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        self.env.pop("HDD_SPINDLE_SIM_LAUNCHER_PID", None)

    def start(self, node: str, overrides=SHORT, **params) -> subprocess.Popen:
        """Start ``node`` with the params file, then a second one with ``overrides`` and ``params`` under
        the node's name (a ``-p`` on the command line would lose against the file's entry for the node)."""
        extra = self.cwd / f"{node}.params.yaml"
        extra.write_text(yaml.safe_dump({node: {"ros__parameters": {"overrides": list(overrides), **params}}}))
        log = open(self.cwd / f"{node}.log", "w", encoding="utf-8")
        cmd = [str(EXE / node), "--ros-args", "--params-file", str(PARAMS), "--params-file", str(extra)]
        self.procs[node] = subprocess.Popen(cmd, cwd=self.cwd, env=self.env, stdout=log, stderr=subprocess.STDOUT)
        return self.procs[node]

    def run(self, *cmd: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
        return subprocess.run(list(cmd), cwd=self.cwd, env=self.env, capture_output=True, text=True,
                              timeout=timeout_s)

    def log(self, node: str) -> str:
        return (self.cwd / f"{node}.log").read_text(encoding="utf-8", errors="replace")

    def wait_log(self, node: str, text: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.log(node):
                return
            dead = {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}
            assert not dead, (dead, {n: self.log(n)[-2000:] for n in dead})
            time.sleep(0.1)
        raise TimeoutError(f"{node} never logged {text!r}: {self.log(node)[-3000:]}")

    def stop(self, timeout_s: float = 30.0) -> dict[str, int]:
        """SIGINT in the launcher's order (sweep, simulator, analyzer, recorder); the exit codes."""
        for name in ("sweep", "spindle_sim", "analyzer", "player", "recorder"):
            p = self.procs.get(name)
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
                time.sleep(0.05)
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
        return codes


class Listener:
    """An rclpy node of the test in ``domain_id``, spun in a thread, collecting messages by topic."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("test_listener", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.got: dict[str, list] = {}
        self.lock = threading.Lock()
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self._stop:
            try:
                with self.lock:
                    self.executor.spin_once(timeout_sec=0.02)
            except Exception:  # noqa: BLE001 - the context shut down under us
                return

    def subscribe(self, msg_type, topic: str, qos) -> list:
        out = self.got.setdefault(topic, [])
        with self.lock:
            self.node.create_subscription(msg_type, topic, out.append, qos)
        return out

    def close(self) -> None:
        import rclpy

        self._stop = True
        self.thread.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def bag_bytes(bag: Path) -> int:
    return sum(p.stat().st_size for p in Path(bag).glob("*.mcap"))
