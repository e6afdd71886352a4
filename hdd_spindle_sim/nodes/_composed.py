"""The rig's four nodes composed in one process: one rclpy context, one executor, one thread.

As a ROS 2 component container runs its components: ``python -m hdd_spindle_sim.nodes._composed
--log-dir DIR -- NODE_ARGS...`` (the launcher starts it, :class:`hdd_spindle_sim.rig.node_processes.ComposedStarter`)
calls ``rclpy.init(NODE_ARGS)`` once and builds the nodes it is asked for (the node modules' ``SPEC``:
the same classes, parameters and ends as ``ros2 run`` runs them) in one context, so they share one
DDS participant; rclpy has no intra-process communication (``use_intra_process_comms`` is rclcpp's),
so a message is still serialized, but Fast DDS hands it from writer to reader within the process
(no shared-memory segment, no other process to wake). No fork, no second interpreter.

Protocol, one line each (as nodes/_forkserver.py): stdin ``start NAME MODE`` (build node ``NAME``, a
module of this package, its log ``DIR/NAME.log`` new with MODE ``w``, appended with ``a``) and ``stop NAME``
(end it cleanly, as SIGINT ends a node process); stdout ``started NAME PID``, ``error NAME TEXT`` and
``exit NAME CODE``. End of stdin (the launcher is done, or gone): the nodes still running stop
cleanly, the recorder last, and the process exits. SIGINT and SIGTERM of the process do the same.

Each node keeps the contract of a node process: its own log (rclpy's console lines are routed by
logger name, the process's other output goes to ``composed.log``); a user's mistake in building it
is its one error line and status 2; an exception in one of its callbacks (or the simulator's step)
is its traceback in its log and status 1, and the other nodes go on, as they would after a node
process died. ``finish`` (the statistics files) runs when a node ends.

The simulator's pacing is that of nodes/simulation.py (``ready``, ``step``); before each block every
callback that is ready is served, of every node, so a command the sweep sent before the status that
releases its block is in place: the same samples as separate processes (tests/faults/test_determinism.py).
"""

from __future__ import annotations

import importlib
import os
import queue
import re
import signal
import sys
import threading
import traceback

import rclpy
from rclpy.executors import ConditionReachedException, ShutdownException, SingleThreadedExecutor, TimeoutException
from rclpy.signals import SignalHandlerOptions

from ._forkserver import NODE_MODULES
from ._main import ROS_ARGUMENT_ERRORS, NodeSpec, one_line

LOG = "composed.log"
STOP_ORDER = ("sweep", "simulation", "analyzer", "recorder")   # at the end of stdin: as the launcher stops them
IDLE_WAIT_S = 0.02   # the wait for a callback while the simulator may not step (as spin_paced)
STEPS_PER_SPIN = 4   # blocks between waits, as spin_paced
# rcutils' default console format: "[SEVERITY] [TIME] [LOGGER]: message"
_LOGGER = re.compile(r"^\[[A-Z]+\] \[[0-9.]+\] \[([^\]]+)\]")


class LogRouter(threading.Thread):
    """Read the process's stdout and stderr (one pipe) and write each line to the log of the node whose
    logger wrote it, else to ``composed.log``."""

    def __init__(self, log_dir: str, ros_names: dict[str, str]) -> None:
        super().__init__(name="composed-logs", daemon=True)
        self.log_dir, self.by_ros_name = log_dir, {ros: name for name, ros in ros_names.items()}
        self.lock = threading.Lock()
        # appended: the launcher's starter opened it for what comes before (an import error)
        self.files = {"": open(os.path.join(log_dir, LOG), "a", encoding="utf-8", buffering=1)}
        read, write = os.pipe()
        self.read_fd = read
        os.dup2(write, 1)
        os.dup2(write, 2)
        os.close(write)

    def open(self, name: str, mode: str) -> None:
        with self.lock:
            old = self.files.pop(name, None)
            if old is not None:
                old.close()
            self.files[name] = open(os.path.join(self.log_dir, f"{name}.log"), mode, encoding="utf-8", buffering=1)

    def write(self, name: str, text: str) -> None:
        with self.lock:
            out = self.files.get(name) or self.files[""]
            try:
                out.write(text if text.endswith("\n") else text + "\n")
            except OSError:   # a full disk: the line is lost, the nodes go on (and find out themselves)
                pass

    def run(self) -> None:
        with os.fdopen(self.read_fd, "r", encoding="utf-8", errors="replace") as lines:
            for line in lines:
                match = _LOGGER.match(line)
                ros = match.group(1).split(".")[0] if match else ""
                self.write(self.by_ros_name.get(ros, ""), line)

    def close(self) -> None:
        """Flush and end: the pipe's write ends (fd 1 and 2) closed, the rest read."""
        sys.stdout.flush()
        sys.stderr.flush()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)
        self.join(5.0)
        with self.lock:
            for out in self.files.values():
                try:
                    out.close()
                except OSError:
                    pass


class ComposedExecutor(SingleThreadedExecutor):
    """rclpy's single-threaded executor, serving one callback at a time and saying whose it was."""

    @staticmethod
    def _never() -> bool:
        return False

    def run_one(self, timeout_sec: float):
        """Serve one ready callback (waiting up to ``timeout_sec``); ``(node, exception)``, or None if none was."""
        try:
            handler, _, node = self.wait_for_ready_callbacks(timeout_sec, None, self._never)
        except (TimeoutException, ShutdownException, ConditionReachedException):
            return None
        handler()
        return node, handler.exception()


class Composition:
    """The nodes of one process (module docstring)."""

    def __init__(self, log_dir: str, answer) -> None:
        self.specs: dict[str, NodeSpec] = {name: importlib.import_module(f"{__package__}.{name}").SPEC
                                           for name in NODE_MODULES}
        self.log_dir, self.answer = log_dir, answer
        self.router = LogRouter(log_dir, {name: spec.name for name, spec in self.specs.items()})
        self.executor = ComposedExecutor()
        self.nodes: dict[str, object] = {}
        self.commands: queue.Queue[str] = queue.Queue()
        self.stopping = False
        self.parent = os.getppid()

    # -- one node's life -------------------------------------------------------------------------
    def start(self, name: str, mode: str) -> None:
        if name not in self.specs:
            self.answer(f"error {name} no such node (one of {', '.join(NODE_MODULES)})")
            return
        if name in self.nodes:
            self.answer(f"error {name} runs already")
            return
        self.router.open(name, mode)
        self.answer(f"started {name} {os.getpid()}")
        spec = self.specs[name]
        try:
            node = spec.make_node()
        except (*spec.errors, *ROS_ARGUMENT_ERRORS) as err:
            self.router.write(name, f"{spec.name}: error: {one_line(err)}")
            self.answer(f"exit {name} 2")
            return
        except Exception:  # noqa: BLE001 - as a node process: its traceback in its log, status 1
            self.router.write(name, traceback.format_exc())
            self.answer(f"exit {name} 1")
            return
        node.log_refusals = True
        self.nodes[name] = node
        self.executor.add_node(node)

    def end(self, name: str, code: int = 0, err: BaseException | None = None) -> None:
        """End node ``name`` with status ``code``: its error (one line for a user's mistake, else its
        traceback and status 1), ``finish``, destroyed."""
        node = self.nodes.pop(name, None)
        if node is None:
            return
        spec = self.specs[name]
        self.executor.remove_node(node)
        if err is not None:
            if isinstance(err, (*spec.errors, *ROS_ARGUMENT_ERRORS)):
                if spec.on_error is not None:
                    spec.on_error(node)
                self.router.write(name, f"{spec.name}: error: {one_line(err)}")
                code = 2
            else:
                self.router.write(name, "".join(traceback.format_exception(err)))
                code = 1
        try:
            if spec.finish is not None:
                spec.finish(node)
            node.destroy_node()
        except Exception:  # noqa: BLE001 - its end failed: as a node process would, status 1
            self.router.write(name, traceback.format_exc())
            code = code or 1
        self.answer(f"exit {name} {code}")

    def name_of(self, node) -> str:
        return next((name for name, n in self.nodes.items() if n is node), "")

    # -- the loop --------------------------------------------------------------------------------
    def command(self, line: str) -> None:
        words = line.split()
        if len(words) == 3 and words[0] == "start" and words[2] in ("w", "a"):
            self.start(words[1], words[2])
        elif len(words) == 2 and words[0] == "stop":
            self.end(words[1])
        else:
            self.answer(f"error ? not a command: {line!r}")

    def serve_one(self, timeout_sec: float) -> bool:
        """Serve one ready callback; whether one was. A callback's exception ends its node."""
        served = self.executor.run_one(timeout_sec)
        if served is None:
            return False
        node, err = served
        if err is not None:
            name = self.name_of(node)
            if not name:   # not a node's callback (the executor's own): as an error of the process
                raise err
            self.end(name, err=err)
        return True

    def drain(self, max_callbacks: int = 256) -> None:
        """Serve every callback ready now (a command before the status that releases its block)."""
        for _ in range(max_callbacks):
            if not self.serve_one(0.0):
                return

    def spin(self) -> None:
        """Until the end of stdin (or a stop signal): the simulator's paced loop over every node's
        callbacks; then the nodes left end cleanly, the recorder last."""
        try:
            self._loop()
        finally:
            self._end_all()

    def _loop(self) -> None:
        while not self.stopping:
            while not self.commands.empty():
                line = self.commands.get()
                if line is None:
                    self.stopping = True
                    break
                self.command(line)
            if self.stopping:
                break
            sim = self.nodes.get("simulation")
            self.serve_one(0.0 if sim is not None and sim.ready() else IDLE_WAIT_S)
            for _ in range(STEPS_PER_SPIN):
                self.drain()
                sim = self.nodes.get("simulation")
                if sim is None or not sim.ready():
                    break
                try:
                    sim.step()
                except Exception as err:  # noqa: BLE001 - the simulator's crash ends it alone
                    self.end("simulation", err=err)

    def _end_all(self) -> None:
        if os.getppid() != self.parent:   # the launcher is gone (killed, crashed): say so, as nodes/_main.py
            for name, node in self.nodes.items():
                node.get_logger().error(f"the launcher (pid {self.parent}) is gone: stopping")
        for name in STOP_ORDER:
            if name == "recorder":
                self.drain()   # what the others published last
            self.end(name)

    def read_commands(self) -> None:
        """The stdin reader (a thread): each line into the queue, then None at its end; wakes the loop."""
        pending = b""
        while True:
            data = os.read(0, 4096)
            if not data:
                break
            pending += data
            *lines, pending = pending.split(b"\n")
            for line in lines:
                self.commands.put(line.decode("utf-8", "replace"))
            self.executor.wake()
        self.commands.put(None)
        self.executor.wake()


def serve(log_dir: str, node_args: list[str]) -> int:
    out = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")   # the protocol, before fd 1 goes to the logs
    lock = threading.Lock()

    def answer(line: str) -> None:
        with lock:
            try:
                out.write(line + "\n")
            except OSError:   # the launcher is gone (a broken pipe): the nodes still end cleanly
                pass

    try:
        rclpy.init(args=["composed", *node_args], signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as err:   # RCLError: bad --ros-args; every node it is asked for fails with it
        print(f"composed: error: --ros-args: {err}", file=sys.stderr)
        return 2
    comp = Composition(log_dir, answer)
    comp.router.start()

    def on_signal(signum, frame) -> None:
        comp.commands.put(None)
        comp.executor.wake()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    threading.Thread(target=comp.read_commands, name="composed-commands", daemon=True).start()
    try:
        comp.spin()
    finally:
        rclpy.try_shutdown()
        comp.router.close()
        try:
            out.flush()
        except OSError:
            pass
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 3 or argv[0] != "--log-dir" or argv[2] != "--":
        print("usage: python -m hdd_spindle_sim.nodes._composed --log-dir DIR -- NODE_ARGS...", file=sys.stderr)
        return 2
    code = serve(argv[1], argv[3:])
    os._exit(code)   # the nodes have ended cleanly: no interpreter teardown (as a forked node)


if __name__ == "__main__":
    main()
