"""The one ``main`` of every node, in the style of ros2/demos: init, build, spin, shut down cleanly.

SIGINT and SIGTERM end a node cleanly (also when rclpy's context is invalidated mid-wait, which
rclpy reports as an RCLError). Both go the same way: rclpy's own handler shuts the context down and
the spin loop ends. Python's SIGINT handler is replaced by one that does nothing, because rclpy
chains to it, and a KeyboardInterrupt raised at whatever bytecode runs then is not always
catchable: inside a message's ``__init__`` called from rclpy's C++ (deserialize, take) it
surfaces as pybind11's "TypeError: Unable to convert function return value to a Python type!"
(reproduced 8 of 8 times with a deserialize loop; seen as the recorder exiting 1 on SIGINT). An
inherited "ignore SIGINT" (a job started in the background by a shell) is overridden the same way.
A second SIGINT while the recorder closes its files does not interrupt it. A SIGINT between the
handler's replacement and ``rclpy.init`` (rclpy's handler not in yet) is noted and acted on after the
init as rclpy would (shutdown): before, it was lost and the node ran on (seen as a stop sent as a
forked node started, never ending it). One that comes while the node is built ends it cleanly too:
rcl then refuses to create the node's next entity on the context rclpy shut down (a ValueError or
an RCLError, with a traceback and status 1 before).

A user's mistake (``errors``, and rclpy's refusals of bad ``--ros-args``: ``ROS_ARGUMENT_ERRORS``)
prints one line, ``<name>: error: ...``, and exits with status 2, no traceback.

A node started by the launcher (``LAUNCHER_PID_VARIABLE`` in its environment) stops cleanly by
itself when the launcher is gone (killed, crashed): it was started in a session of its own, so
nothing else would ever stop it, and the recorder must still close the bag. A node forked by the
launcher's node starter (nodes/_forkserver.py, ``PARENT_PID_VARIABLE``) watches that process, which
exits when the launcher is gone.
"""

from __future__ import annotations

import faulthandler
import io
import os
import signal
import threading
from dataclasses import dataclass
from typing import Callable

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException

from ..errors import ConfigError
from . import _memtrace
from ._executor import spin as spin_rig
from ._params import WALL
from ._rclpy_private import init_error_text, parameter_refusal_reason

LAUNCHER_PID_VARIABLE = "HDD_SPINDLE_SIM_LAUNCHER_PID"
PARENT_PID_VARIABLE = "HDD_SPINDLE_SIM_PARENT_PID"   # the node starter that forked this node, if one did
# rclpy's own refusals of a user's --ros-args, raised while the node is built: a value of one of
# rclpy's parameters (use_sim_time:=3, start_type_description_service:=[1]) or a bad name in a remap
ROS_ARGUMENT_ERRORS = (ParameterException, NameValidationException)


def watch_launcher(node, period_s: float = 0.5) -> None:
    """Shut rclpy down (the node ends as on SIGINT) once the launcher process (or the node starter it
    started this node by) is no longer the parent."""
    text = os.environ.get(LAUNCHER_PID_VARIABLE, "")
    if not text.isdigit():
        return
    launcher = int(text)
    starter = os.environ.get(PARENT_PID_VARIABLE, "")
    parent = int(starter) if starter.isdigit() else launcher

    def check() -> None:
        if os.getppid() != parent:
            node.get_logger().error(f"the launcher (pid {launcher}) is gone: stopping")
            rclpy.try_shutdown()

    node.create_timer(period_s, check, clock=WALL)


def one_line(err: BaseException) -> str:
    """The text of a user's error; of rclpy's InvalidParameterValueException, its reason (which our
    parameter checks word as ``name=value: what is allowed``), not rclpy's wrapping around it."""
    return parameter_refusal_reason(err) or str(err)


_SIGINT_SEEN = threading.Event()
TEARDOWN_LIMIT_S = 5.0   # the longest a node's teardown (destroy_node, rclpy shutdown) may take


def _teardown_watchdog() -> bool:
    """Arm faulthandler's watchdog over the teardown: once ``TEARDOWN_LIMIT_S`` have passed it writes
    every thread's stack to stderr (the node's log) and exits the process with status 1. A node's
    teardown takes milliseconds, but one in about 30 of the rig's runs hung in it (in rclpy or the
    middleware, with SIGINT and SIGTERM in rclpy's hands), until the launcher killed it 20 s later;
    by then everything the node owns is written (``finish``). The watchdog is a C thread: it fires even
    if the hang holds the GIL. False (not armed) when stderr has no file descriptor."""
    try:
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True)
    except (ValueError, OSError, AttributeError, io.UnsupportedOperation):
        return False
    return True


def _leave_sigint_to_rclpy(signum, frame) -> None:
    """Python's SIGINT handler in a node: it only notes the signal (rclpy's handler, which calls it,
    shuts down; one that came before ``rclpy.init`` put rclpy's handler in, run_node acts on)."""
    _SIGINT_SEEN.set()


@dataclass(frozen=True)
class NodeSpec:
    """How one node is built and run: what :func:`run_node` takes besides ``args`` (a node module's
    ``SPEC``; its ``main`` runs it alone, nodes/_composed.py runs all four in one process)."""

    name: str                               # the ROS node name (and the prefix of its error line)
    make_node: Callable[[], object]
    spin: Callable | None = None            # replaces _executor.spin (the simulator's paced loop)
    errors: tuple[type[BaseException], ...] = (ConfigError,)   # a user's mistake: one line, exit 2
    on_error: Callable | None = None        # before the error line (the recorder closes its files)
    finish: Callable | None = None          # at exit (statistics files)

    def run(self, args=None) -> None:
        """The node alone in this process (``python -m`` and ``ros2 run``)."""
        run_node(self.name, self.make_node, args=args, spin=self.spin, errors=self.errors, on_error=self.on_error,
                 finish=self.finish)


def run_node(name: str, make_node: Callable[[], object], *, args=None, spin: Callable | None = None,
             errors: tuple[type[BaseException], ...] = (ConfigError,), on_error: Callable | None = None,
             finish: Callable | None = None) -> None:
    """Run the node ``make_node()`` until shutdown.

    ``spin(node)`` replaces :func:`._executor.spin` (``rclpy.spin`` on the rig's executor): the simulator's
    paced loop; ``on_error(node)`` runs before the error line is printed (the recorder closes its files
    first); ``finish(node)`` runs at exit (statistics files).
    """
    main_thread = threading.current_thread() is threading.main_thread()
    if main_thread:
        _SIGINT_SEEN.clear()
        signal.signal(signal.SIGINT, _leave_sigint_to_rclpy)   # before init: rclpy chains to it
    try:
        rclpy.init(args=args)
    except RuntimeError as err:   # RCLError: rcl could not parse the --ros-args (a bad remap rule, ...)
        print(f"{name}: error: --ros-args: {init_error_text(err)}", flush=True)
        raise SystemExit(2) from None
    if main_thread and _SIGINT_SEEN.is_set():   # a SIGINT before rclpy's handler was in: stop, cleanly
        rclpy.try_shutdown()
        return
    node = None
    try:
        _memtrace.start()
        node = make_node()
        _memtrace.dump(name, "built")
        node.log_refusals = True
        watch_launcher(node)
        (spin or spin_rig)(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (*errors, *ROS_ARGUMENT_ERRORS) as err:
        if node is not None and on_error is not None:
            on_error(node)
        try:
            print(f"{name}: error: {one_line(err)}", flush=True)
        except OSError:   # e.g. the log is on a full disk
            pass
        raise SystemExit(2)
    # a stop once SIGINT/SIGTERM shut rclpy down: mid-wait (RCLError "context is not valid") or as the node
    # was built (rcl refuses its next entity on that context: a ValueError); anything else is raised
    except Exception:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            _memtrace.dump(name, "end")
            if finish is not None:
                finish(node)
        watchdog = main_thread and _teardown_watchdog()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        if watchdog:
            faulthandler.cancel_dump_traceback_later()
