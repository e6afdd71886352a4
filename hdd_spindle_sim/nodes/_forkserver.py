"""The launcher's node starter: one process imports the four nodes once and forks each node from there.

Started as four ``python -m hdd_spindle_sim.nodes.<x>`` processes, the nodes imported rclpy, numpy,
scipy and the model four times over, on two cores at once: 0.35-0.7 s of CPU each alone, 0.9-1.6 s of
wall time before the last one could build its node (a sixth of a whole Example 2 run). This process
does the imports once; a node forked from it starts with them done and shares their memory.

``python -m hdd_spindle_sim.nodes._forkserver`` (the launcher starts it, :mod:`hdd_spindle_sim.rig.node_processes`)
does its imports at once, before it knows the run: the launcher starts it first thing and loads and
checks the config meanwhile. Its stdin is a Unix socket; the first line on it is
``setup {"log_dir": DIR, "node_args": [...], "env": {...}}`` (JSON), with the descriptors the nodes must
inherit attached (the ROS domain's lease, rig/domain.py): the nodes' environment replaces this
process's own (it started with the part read at start-up: the BLAS threads, unbuffered output), its
stderr, until then a temporary file of the launcher's, goes on in ``DIR/node_starter.log`` with what
it holds, and it loads the run's config once for all the nodes (:func:`preload_run_config`); before it forks
the first node of ``MODEL_NODES`` it reduces that config's disk once for them (nodes/_params.preload_disks),
while the node forked before it (the recorder) builds. Then it reads commands on stdin and answers on stdout, one line each:

- ``start NAME MODE`` -> ``started NAME PID``: fork node ``NAME`` (a module of this package: ``sweep``,
  ``simulation``, ...) with ``sys.argv = [NAME, *NODE_ARGS]``, in a session of its own, stdin from
  /dev/null, stdout and stderr to ``DIR/NAME.log`` (MODE ``w``: a new log, ``a``: appended, a restart);
  ``error NAME TEXT`` if it cannot.
- ``exit PID CODE`` when a node has exited: CODE as ``subprocess.Popen.returncode`` (``-N``: signal N).
- End of stdin (the launcher is done, or gone; before the setup line: the run was refused): this
  process exits. A node still running then finds its parent gone and stops as on SIGINT
  (nodes/_main.py ``watch_launcher``).

A node runs exactly as it does started alone: ``main()`` of its module, which calls rclpy.init and
builds its node in the child. Fork safety: nothing here initializes rclpy, starts a thread or opens a
DDS participant. Loading rclpy's libraries starts LTTng-UST's two listener threads (the wheels' and a
traced ROS 2 build's tracing); LTTng's own fork hooks (``ust_before_fork`` / ``ust_after_fork_*``,
what ``liblttng-ust-fork.so`` wraps ``fork`` with) are called around every fork, so a node's tracing
starts over in the child as in a process of its own. SIGINT and SIGTERM stay blocked from before the
fork until the node's ``main`` runs: a stop sent as a node starts ends that node (as ``python -m``
ends on it: status -2 for SIGINT), never code of this server in the child; the child takes SIGINT and
SIGTERM as a process started from a foreground shell does, also when this server inherited SIGINT
ignored (a shell's background job), which would have dropped such a stop. The node's
``/proc/PID/comm`` is its name (what ``ps -e`` and ``top`` show); its command line is this process's.
"""

from __future__ import annotations

import ctypes
import gc
import importlib
import json
import os
import selectors
import signal
import socket
import sys
import traceback


NODE_MODULES = ("recorder", "analyzer", "sweep", "simulation")
MODEL_NODES = ("analyzer", "sweep", "simulation")   # may assemble the model: the disk is reduced before the first
STARTER_LOG = "node_starter.log"   # this process's stderr once the setup line has named the log directory
MAX_FDS = 16   # descriptors the setup line may carry
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
POLL_S = 0.02   # how often exited nodes are looked for (between commands)


class _LttngFork:
    """LTTng-UST's fork hooks of every copy of LTTng-UST rclpy's libraries loaded in this process (the
    wheels bring one per package; none: no-ops). The hooks block signals over the fork and start the
    child's listener threads anew."""

    def __init__(self) -> None:
        self._libs: list[tuple[ctypes.CDLL, ctypes.Array]] = []
        try:
            maps = open("/proc/self/maps", encoding="utf-8").read().split("\n")
        except OSError:
            return
        paths = {line.split()[-1] for line in maps if "/liblttng-ust" in line}
        for path in sorted(p for p in paths if "tracepoint" not in os.path.basename(p)):
            try:
                lib = ctypes.CDLL(path)
                lib.ust_before_fork, lib.ust_after_fork_parent, lib.ust_after_fork_child   # noqa: B018 - exported
            except (OSError, AttributeError):
                continue
            self._libs.append((lib, ctypes.create_string_buffer(128)))   # a sigset_t: the mask before the fork

    def before(self) -> None:
        for lib, sigset in self._libs:
            lib.ust_before_fork(sigset)

    def after(self, child: bool) -> None:
        for lib, sigset in reversed(self._libs):
            (lib.ust_after_fork_child if child else lib.ust_after_fork_parent)(sigset)


def load_type_support() -> int:
    """Load the C type support of every message, service and action type imported so far, as a
    node's first publisher, subscription or service of the type does (``rclpy.type_support``), and
    return how many types that is. Done here once, not in every node after the fork: the first one
    also imports ``rosidl_generator_py`` (``rosidl_parser`` with ``lark``), 0.15-0.25 s in each node
    that had to do it (its parameter-event publisher). Loading a type support library starts no
    thread and opens no DDS participant."""
    from rclpy.type_support import check_for_type_support

    n = 0
    for name, module in list(sys.modules.items()):
        parts = name.split(".")
        if len(parts) != 3 or parts[1] not in ("msg", "srv", "action") or not parts[2].startswith("_"):
            continue
        for value in list(vars(module).values()):
            if (isinstance(value, type) and value.__module__ == name and hasattr(value, "_TYPE_SUPPORT")
                    and hasattr(type(value), "__import_type_support__")):
                check_for_type_support(value)
                n += 1
    return n


def _exit_code(main) -> int:
    """Run a node's ``main()`` and return the exit status ``python -m`` would have (``-2``: SIGINT)."""
    try:
        main()
    except KeyboardInterrupt:   # a stop before the node took SIGINT over (run_node): as python -m, by SIGINT
        return -signal.SIGINT
    except SystemExit as err:
        if err.code is None or isinstance(err.code, int):
            return err.code or 0
        print(err.code, file=sys.stderr)
        return 1
    except BaseException:  # noqa: BLE001 - an unexpected error: its traceback in the node's log, status 1
        traceback.print_exc()
        return 1
    return 0


def _run_child(name: str, mode: str, log_dir: str, node_args: list[str], main, server_pid: int,
               mask: set[int], after_fork, inherited: tuple) -> None:
    """In the forked child: become node ``name`` and run it; never returns. SIGINT and SIGTERM are
    blocked from before the fork until ``main`` runs (``mask``: the signal mask to run with), so a stop
    sent as the node starts ends it there, never in the server's code it was forked from."""
    code = 1
    try:
        after_fork()
        for resource in inherited:   # the server's selector and its end of the protocol pipe
            resource.close()
        os.setsid()
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.close(null)
        flags = os.O_WRONLY | os.O_CREAT | (os.O_APPEND if mode == "a" else os.O_TRUNC)
        log = os.open(os.path.join(log_dir, f"{name}.log"), flags, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        try:
            with open("/proc/self/comm", "w", encoding="utf-8") as comm:
                comm.write(name[:15])
        except OSError:
            pass
        from ._main import PARENT_PID_VARIABLE

        os.environ[PARENT_PID_VARIABLE] = str(server_pid)
        sys.argv = [name, *node_args]
        # as a process of its own from a foreground shell, whatever this server inherited: under a shell's
        # background job SIGINT is ignored, and a stop held blocked across the fork was dropped as it was
        # unblocked (the node then ran on until its starter ended)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        code = _exit_code(lambda: (signal.pthread_sigmask(signal.SIG_SETMASK, mask), main()))
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
            if code < 0:   # end by that signal, as the process would have
                signal.signal(-code, signal.SIG_DFL)
                os.kill(os.getpid(), -code)
        finally:
            os._exit(code & 0xFF)


def _reap(answer) -> None:
    """Report every node that has exited."""
    while True:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        answer(f"exit {pid} {os.waitstatus_to_exitcode(status)}")


def read_setup(conn: socket.socket) -> tuple[dict | None, list[int], bytes]:
    """The setup line on ``conn`` (module docstring) as a dict, the descriptors that came with it and the
    bytes read past it; None for the dict at the end of input before a whole line (the run was refused)."""
    data, fds = b"", []
    while b"\n" not in data:
        chunk, got, _flags, _addr = socket.recv_fds(conn, 65536, MAX_FDS)
        fds += got
        if not chunk:
            return None, fds, b""
        data += chunk
    line, rest = data.split(b"\n", 1)
    words = line.decode("utf-8", "replace").split(maxsplit=1)
    if len(words) != 2 or words[0] != "setup":
        raise SystemExit(f"node starter: the first line must be 'setup JSON', not {line[:80]!r}")
    return json.loads(words[1]), fds, rest


def log_stderr_to(path: str) -> None:
    """Write this process's stderr to ``path`` (a new file) from now on, starting with what its stderr so
    far (the launcher's temporary file) holds."""
    log = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        sys.stderr.flush()
        offset = 0
        while chunk := os.pread(2, 65536, offset):
            os.write(log, chunk)
            offset += len(chunk)
    except OSError:   # not a regular file (started by hand on a terminal): nothing to carry over
        pass
    os.dup2(log, 2)
    os.close(log)


def preload_run_config(node_args: list[str]) -> bool:
    """Load the run's config once here for every node forked (nodes/_params.preload_config): the
    ``config_file`` and ``overrides`` of the ``/**`` section of the ``--params-file`` in ``node_args``,
    as the launcher writes it (rig/launcher.py). Anything else (no such file, another layout) preloads
    nothing: each node then loads its config itself. True if the config was kept."""
    import yaml

    from ._params import preload_config

    if "--params-file" not in node_args[:-1]:
        return False
    try:
        with open(node_args[node_args.index("--params-file") + 1], encoding="utf-8") as f:
            common = yaml.load(f, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))["/**"]["ros__parameters"]
        path, overrides = common["config_file"], [text for text in common.get("overrides", []) if text]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return False
    return isinstance(path, str) and bool(path) and preload_config(path, overrides)


def serve() -> int:
    from ._params import preload_disks

    mains = {name: importlib.import_module(f"{__package__}.{name}").main for name in NODE_MODULES}
    load_type_support()
    conn = socket.socket(fileno=os.dup(0))   # the launcher's socket (a duplicate: fd 0 stays for the loop)
    setup, inherited_fds, pending = read_setup(conn)
    conn.close()
    if setup is None:
        return 0
    os.environ.clear()
    os.environ.update(setup["env"])
    log_dir, node_args = setup["log_dir"], list(setup["node_args"])
    for fd in inherited_fds:   # kept open: every node forked from here holds them as it would as a child
        os.set_inheritable(fd, True)
    log_stderr_to(os.path.join(log_dir, STARTER_LOG))
    preload_run_config(node_args)
    lttng = _LttngFork()
    gc.freeze()   # the imports' objects: never scanned by a node's collector (which would copy their pages)
    out = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)   # stray prints of an import go nowhere, not into the protocol
    os.close(null)

    def answer(line: str) -> None:
        out.write(line + "\n")

    selector = selectors.DefaultSelector()
    selector.register(0, selectors.EVENT_READ)
    disks_done = False
    while True:
        if b"\n" not in pending and selector.select(POLL_S):
            data = os.read(0, 4096)
            if not data:
                return 0
            pending += data
        *lines, pending = pending.split(b"\n")
        for line in lines:
            words = line.decode("utf-8", "replace").split()
            if len(words) != 3 or words[0] != "start" or words[2] not in ("w", "a"):
                answer(f"error ? not a command: {line!r}")
                continue
            name, mode = words[1], words[2]
            if name not in mains:
                answer(f"error {name} no such node (one of {', '.join(NODE_MODULES)})")
                continue
            if name in MODEL_NODES and not disks_done:   # the recorder (started first) builds meanwhile
                disks_done = True
                preload_disks()
                gc.freeze()
            sys.stderr.flush()
            out.flush()
            server_pid = os.getpid()
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
            lttng.before()
            pid = os.fork()
            if pid == 0:
                _run_child(name, mode, log_dir, node_args, mains[name], server_pid, mask,
                           lambda: lttng.after(child=True), (selector, out))
            lttng.after(child=False)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            answer(f"started {name} {pid}")
        _reap(answer)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv:
        print("usage: python -m hdd_spindle_sim.nodes._forkserver  (stdin: a socket; the setup line first)",
              file=sys.stderr)
        return 2
    return serve()


if __name__ == "__main__":
    from ._lazy_numpy import defer_unused_numpy_submodules

    defer_unused_numpy_submodules()   # before the imports (serve), light until here
    status = main()
    # its nodes have exited and been reaped, its answers written: the interpreter's teardown (rclpy, numpy,
    # the model's modules) is skipped, as the launcher waits for this process's exit at the end of every run
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
