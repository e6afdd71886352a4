"""The rig's node processes and the starters that start them, behind one interface.

A starter (``start(name, mode)``, ``cpu_s()``, ``close()``) gives the launcher a :class:`NodeProcess`
for each node it starts; the launcher follows, respawns and stops the nodes through that interface
alone (``pid``, ``poll()``, ``wait(timeout)``, ``send_signal(sig)``, ``returncode`` (``-N`` for signal
N), and ``log``: where the reason of the node's end is). Two starters:

* :class:`NodeStarter` runs ``python -m hdd_spindle_sim.nodes._forkserver`` (its protocol and its fork
  safety are described there) and asks it for each node: one process does the imports, and every
  node is forked from it (a :class:`ForkedNode`). It can be started before the run is known
  (:meth:`NodeStarter.spawn`: its imports overlap the launcher's own and the config's checks) and
  given the run later (:meth:`NodeStarter.setup`: the nodes' arguments, environment, log directory
  and inherited descriptors). A node is asked for at once and forked when the
  starter has done its imports; a signal sent before then is delivered as it starts. Signals go
  through a pidfd where the kernel has them (Linux 5.3), so one never reaches another process that
  took over a reaped node's pid. If the starter itself dies, a node it had not started yet gets the
  starter's exit code and its log (``node_starter.log``); one it had started stops by itself (its
  parent is gone: nodes/_main.py) and gets :data:`STATUS_LOST` once it has.
* :class:`ExecStarter` starts ``python -m hdd_spindle_sim.nodes.<name>`` per node, as ``ros2 run``
  does (an :class:`ExecNode`: each imports rclpy, numpy and the model itself).
* :class:`ComposedStarter` runs ``python -m hdd_spindle_sim.nodes._composed``, which builds every node in
  that one process, with one executor (a :class:`ComposedNode` each; its protocol is described there).
  SIGINT or SIGTERM to a node ends that node alone, cleanly; SIGKILL and SIGSTOP can only reach the
  process, so they reach every node.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import IO, Protocol, Sequence

from ..threads import default_to_single_thread

STATUS_LOST = 255   # the exit status of a node whose starter died before it (no longer knowable)
STARTER_LOG = "node_starter.log"   # nodes/_forkserver.py STARTER_LOG
COMPOSED_LOG = "composed.log"   # the composed process's own output (nodes/_composed.py LOG)
LAUNCHER_PID_VARIABLE = "HDD_SPINDLE_SIM_LAUNCHER_PID"   # nodes/_main.py: a node stops once this process is gone


def node_base_env() -> dict[str, str]:
    """The part of the nodes' environment that does not depend on the run, which a process needs as it
    starts: unbuffered output, the launcher's pid (the nodes stop if it dies, nodes/_main.py) and one
    BLAS thread unless set (four node processes share the cores: a multi-threaded BLAS in each would
    spin its worker threads against the other nodes; read as numpy loads)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", **{LAUNCHER_PID_VARIABLE: str(os.getpid())})
    default_to_single_thread(env)
    return env


class NodeProcess(Protocol):
    """What the launcher knows of a node process, however it was started (module docstring)."""

    name: str
    log: Path
    pid: int | None
    returncode: int | None

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int: ...

    def send_signal(self, sig: int) -> None: ...


class ForkedNode:
    """One node process forked by a :class:`NodeStarter` (a :class:`NodeProcess`)."""

    def __init__(self, starter: NodeStarter, name: str, log: Path) -> None:
        self.name, self.log = name, log   # log: where the reason of its end is (its own, or the starter's)
        self.pid: int | None = None
        self.returncode: int | None = None
        self._starter = starter
        self._pidfd: int | None = None
        self._pending: list[int] = []   # signals sent before it was forked

    def _forked(self, pid: int) -> None:
        self.pid = pid
        try:
            self._pidfd = os.pidfd_open(pid)
        except (AttributeError, OSError):   # no pidfds (old kernel), or it is gone already: its exit line follows
            self._pidfd = None
        for sig in self._pending:
            self._signal(sig)
        self._pending.clear()

    def _exited(self, code: int, log: Path | None = None) -> None:
        self.returncode = code
        if log is not None:
            self.log = log
        if self._pidfd is not None:
            os.close(self._pidfd)
            self._pidfd = None

    def _gone(self) -> bool:
        """Whether the process no longer runs (asked only once its starter, which reaps it, is gone)."""
        if self._pidfd is not None:
            return bool(select.select([self._pidfd], [], [], 0)[0])
        try:
            with open(f"/proc/{self.pid}/stat", encoding="utf-8") as stat:
                return stat.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
        except OSError:
            return True

    def _poll(self) -> int | None:   # with the starter's lock held
        if self.returncode is None and self._starter.gone and self.pid is not None and self._gone():
            self._exited(STATUS_LOST)
        return self.returncode

    def poll(self) -> int | None:
        with self._starter.lock:
            return self._poll()

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._starter.lock:
            while self._poll() is None:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise subprocess.TimeoutExpired(f"hdd_spindle_sim.nodes.{self.name}", timeout)
                if self._starter.gone:   # no exit line will come: look again in a moment
                    left = 0.05 if left is None else min(left, 0.05)
                self._starter.changed.wait(left)
            return self.returncode

    def _signal(self, sig: int) -> None:
        try:
            if self._pidfd is not None:
                signal.pidfd_send_signal(self._pidfd, sig)
            else:
                os.kill(self.pid, sig)
        except ProcessLookupError:
            pass

    def send_signal(self, sig: int) -> None:
        with self._starter.lock:
            if self.returncode is not None:
                return
            if self.pid is None:
                self._pending.append(sig)
            else:
                self._signal(sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class _LineServer:
    """A process that takes commands, one per line, on its stdin and answers on its stdout, read by a
    thread (``_read``, the subclass's protocol); its stderr goes to ``stderr``. Its stdin is a pipe, or
    with ``conn`` (our end of a socket pair whose other end is its stdin) that socket, which can carry
    descriptors. A subclass sets up the state its reader uses before calling this ``__init__``, which
    starts the reader."""

    def __init__(self, argv: Sequence[str], stderr: IO, thread_name: str, *, env: dict[str, str],
                 pass_fds: Sequence[int] = (), stdin: socket.socket | None = None) -> None:
        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self._conn: socket.socket | None = None
        self.proc = subprocess.Popen([sys.executable, *argv], env=env, stdout=subprocess.PIPE, stderr=stderr,
                                     stdin=subprocess.PIPE if stdin is None else stdin.fileno(),
                                     start_new_session=True, pass_fds=tuple(pass_fds))
        self._reader = threading.Thread(target=self._read, name=thread_name, daemon=True)
        self._reader.start()

    def command(self, line: str, fds: Sequence[int] = ()) -> None:
        """Send one command line (with ``fds``, over a socket stdin); nothing if the process is gone (its
        reader sees the end)."""
        data = f"{line}\n".encode()
        try:
            if self._conn is None:
                self.proc.stdin.write(data)
                self.proc.stdin.flush()
            elif fds:
                sent = socket.send_fds(self._conn, [data], list(fds))
                self._conn.sendall(data[sent:])
            else:
                self._conn.sendall(data)
        except (OSError, ValueError):   # gone, or its stdin already closed
            pass

    def _end_input(self) -> None:
        try:
            if self._conn is None:
                self.proc.stdin.close()
            else:
                self._conn.close()
        except OSError:
            pass

    def close(self, timeout_s: float = 5.0) -> None:
        """End the process (after its nodes have stopped): end of its stdin (its cue to exit), then SIGKILL
        after ``timeout_s``; then join the reader and close its stdout."""
        self._end_input()
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._reader.join(timeout_s)
        self.proc.stdout.close()


class NodeStarter(_LineServer):
    """``python -m hdd_spindle_sim.nodes._forkserver`` with ``node_args`` for every node, logs in ``log_dir``,
    the nodes' environment ``env`` and the descriptors ``pass_fds`` they inherit: :meth:`spawn` and
    :meth:`setup` at once."""

    def __init__(self, node_args: Sequence[str], *, env: dict[str, str], log_dir: Path,
                 pass_fds: Sequence[int] = ()) -> None:
        self._spawn(env)
        self.setup(node_args, env=env, log_dir=log_dir, pass_fds=pass_fds)

    @classmethod
    def spawn(cls, env: dict[str, str] | None = None) -> NodeStarter:
        """Start the starter before the run is known (its imports begin at once), with ``env`` (default:
        :func:`node_base_env`); :meth:`setup` gives it the run, :meth:`close` ends it either way."""
        starter = cls.__new__(cls)
        starter._spawn(node_base_env() if env is None else env)
        return starter

    def _spawn(self, env: dict[str, str]) -> None:
        self.gone = False
        self.log_dir: Path | None = None
        self.t_spawn = time.monotonic()
        self._waiting: list[ForkedNode] = []   # asked for, not yet forked (the starter answers in order)
        self._running: dict[int, ForkedNode] = {}
        self._early_log = tempfile.TemporaryFile()   # its stderr until setup names the log directory
        ours, theirs = socket.socketpair()
        try:
            super().__init__(["-m", "hdd_spindle_sim.nodes._forkserver"], self._early_log, "node-starter", env=env,
                             stdin=theirs)
        finally:
            theirs.close()
        self._conn = ours

    def setup(self, node_args: Sequence[str], *, env: dict[str, str], log_dir: Path,
              pass_fds: Sequence[int] = ()) -> None:
        """Give the starter its run: ``node_args`` for every node, their environment, ``log_dir`` (its own
        log, ``node_starter.log``, and the nodes') and the descriptors they inherit."""
        with self.lock:
            self.log_dir = Path(log_dir)
            if self.gone:   # died before (an import error): its log is what it wrote so far
                self._save_early_log()
        setup = {"log_dir": str(self.log_dir), "node_args": list(node_args), "env": dict(env)}
        self.command(f"setup {json.dumps(setup)}", fds=pass_fds)

    def _save_early_log(self) -> None:   # with the lock held, the starter gone: its stderr -> node_starter.log
        path = self.log_dir / STARTER_LOG
        if not path.exists():
            self._early_log.seek(0)
            with open(path, "wb") as log:
                shutil.copyfileobj(self._early_log, log)

    def start(self, name: str, mode: str = "w") -> ForkedNode:
        """Ask for node ``name`` (``mode`` ``a``: append to its log, a restart), once :meth:`setup` is done."""
        if self.log_dir is None:
            raise RuntimeError("NodeStarter.start before setup")
        node = ForkedNode(self, name, self.log_dir / f"{name}.log")
        with self.lock:
            if self.gone:
                node._exited(self.proc.returncode or STATUS_LOST, self.log_dir / STARTER_LOG)
                return node
            self._waiting.append(node)
        self.command(f"start {name} {mode}")   # the starter gone: the reader fails the node when it sees the end
        return node

    def _read(self) -> None:
        for raw in self.proc.stdout:
            words = raw.decode("utf-8", "replace").split(maxsplit=2)
            with self.lock:
                if words[:1] == ["started"] and len(words) == 3 and self._waiting:
                    node = self._waiting.pop(0)
                    node._forked(int(words[2]))
                    self._running[node.pid] = node
                elif words[:1] == ["exit"] and len(words) == 3:
                    node = self._running.pop(int(words[1]), None)
                    if node is not None:
                        node._exited(int(words[2]))
                elif words[:1] == ["error"] and self._waiting:   # a name it has no node for: a launcher bug
                    node = self._waiting.pop(0)
                    with open(node.log, "a", encoding="utf-8") as log:
                        log.write(f"[launcher] error: the node starter cannot start {node.name}: {raw.decode()}")
                    node._exited(1)
                self.changed.notify_all()
        code = self.proc.wait()
        with self.lock:
            self.gone = True
            if self.log_dir is not None:
                self._save_early_log()
            for node in self._waiting:   # never forked: the starter's log says why (an import error, ...)
                node._exited(code or STATUS_LOST, self.log_dir / STARTER_LOG)
            self._waiting.clear()
            self.changed.notify_all()

    def close(self, timeout_s: float = 5.0) -> None:
        """End the starter (module docstring of _LineServer.close); one never given a run is killed at once
        (it holds nothing, and may still be importing)."""
        if self.log_dir is None:
            self.proc.kill()
        super().close(timeout_s)
        self._early_log.close()

    def cpu_s(self) -> float:
        """The CPU time [s] the starter itself has used (its imports; its nodes count their own), 0 if unknown."""
        try:
            with open(f"/proc/{self.proc.pid}/stat", encoding="utf-8") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
            return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, ValueError, IndexError):
            return 0.0



class ExecNode:
    """One ``python -m hdd_spindle_sim.nodes.<name>`` process (a :class:`NodeProcess`)."""

    def __init__(self, name: str, proc: subprocess.Popen, log: Path) -> None:
        self.name, self.log, self._proc = name, log, proc

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def returncode(self) -> int | None:
        return self._proc.returncode

    def poll(self) -> int | None:
        return self._proc.poll()

    def wait(self, timeout: float | None = None) -> int:
        return self._proc.wait(timeout)

    def send_signal(self, sig: int) -> None:
        self._proc.send_signal(sig)


class ExecStarter:
    """Start each node as ``python -m hdd_spindle_sim.nodes.<name>`` with ``node_args``, logs in ``log_dir``."""

    def __init__(self, node_args: Sequence[str], *, env: dict[str, str], log_dir: Path,
                 pass_fds: Sequence[int] = ()) -> None:
        self.node_args, self.env, self.log_dir, self.pass_fds = list(node_args), env, Path(log_dir), tuple(pass_fds)

    def start(self, name: str, mode: str = "w") -> ExecNode:
        """Start node ``name`` (``mode`` ``a``: append to its log, a restart)."""
        log = self.log_dir / f"{name}.log"
        with open(log, mode, encoding="utf-8") as out:
            proc = subprocess.Popen([sys.executable, "-m", f"hdd_spindle_sim.nodes.{name}", *self.node_args],
                                    env=self.env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                                    pass_fds=self.pass_fds)
        return ExecNode(name, proc, log)

    def cpu_s(self) -> float | None:
        """None: no process of its own (each node counts its own imports)."""
        return None

    def close(self) -> None:
        """Nothing to end: the nodes are the launcher's children."""


class ComposedNode:
    """One node of a :class:`ComposedStarter`'s process (a :class:`NodeProcess`): SIGINT and SIGTERM end
    it alone, cleanly, as they end a node process; any other signal (SIGKILL, SIGSTOP) goes to the
    process, which holds every node."""

    def __init__(self, starter: ComposedStarter, name: str, log: Path) -> None:
        self.name, self.log = name, log
        self.returncode: int | None = None
        self._starter = starter
        self._started = False

    @property
    def pid(self) -> int:
        return self._starter.proc.pid

    def _exited(self, code: int, log: Path | None = None) -> None:
        self.returncode = code
        if log is not None:
            self.log = log

    def poll(self) -> int | None:
        with self._starter.lock:
            return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._starter.lock:
            while self.returncode is None:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise subprocess.TimeoutExpired(f"hdd_spindle_sim.nodes.{self.name}", timeout)
                self._starter.changed.wait(left)
            return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is not None:
            return
        if sig in (signal.SIGINT, signal.SIGTERM):
            self._starter.command(f"stop {self.name}")
        else:
            try:
                self._starter.proc.send_signal(sig)
            except ProcessLookupError:
                pass


class ComposedStarter(_LineServer):
    """``python -m hdd_spindle_sim.nodes._composed`` with ``node_args``: every node in that one process, with
    one executor (its protocol there), logs in ``log_dir``. If the process dies, every node it held
    ends with its exit code (``-9``: SIGKILL), and one it had not built has ``composed.log`` as its log."""

    def __init__(self, node_args: Sequence[str], *, env: dict[str, str], log_dir: Path,
                 pass_fds: Sequence[int] = ()) -> None:
        self._nodes: dict[str, ComposedNode] = {}
        self.log_dir = Path(log_dir)
        with open(self.log_dir / COMPOSED_LOG, "w", encoding="utf-8") as log:
            super().__init__(["-m", "hdd_spindle_sim.nodes._composed", "--log-dir", str(self.log_dir), "--",
                              *node_args], log, "composed-starter", env=env, pass_fds=pass_fds)

    def start(self, name: str, mode: str = "w") -> ComposedNode:
        """Ask for node ``name`` (``mode`` ``a``: append to its log, a restart)."""
        node = ComposedNode(self, name, self.log_dir / f"{name}.log")
        with self.lock:
            if self.proc.poll() is not None:
                node._exited(self.proc.returncode or STATUS_LOST, self.log_dir / COMPOSED_LOG)
                return node
            self._nodes[name] = node
        self.command(f"start {name} {mode}")
        return node

    def _read(self) -> None:
        for raw in self.proc.stdout:
            words = raw.decode("utf-8", "replace").split(maxsplit=2)
            with self.lock:
                node = self._nodes.get(words[1]) if len(words) == 3 else None
                if node is not None and words[0] == "started":
                    node._started = True
                elif node is not None and words[0] == "exit":
                    node._exited(int(words[2]))
                elif node is not None and words[0] == "error":   # a name it has no node for: a launcher bug
                    with open(node.log, "a", encoding="utf-8") as log:
                        log.write(f"[launcher] error: the composed process cannot start {node.name}: {raw.decode()}")
                    node._exited(1)
                self.changed.notify_all()
        code = self.proc.wait()
        with self.lock:
            for node in self._nodes.values():
                if node.returncode is None:   # never built (an import error): the process's log says why
                    node._exited(code or STATUS_LOST, None if node._started else self.log_dir / COMPOSED_LOG)
            self.changed.notify_all()

    def cpu_s(self) -> float | None:
        """None: the process's CPU is in its nodes' statistics (each writes the whole process's)."""
        return None


DEFAULT_STARTER = "fork"   # the README says why
STARTERS = {"fork": NodeStarter, "exec": ExecStarter, "composed": ComposedStarter}   # run_rig(start_nodes=...)
