"""Run the rig's nodes for one sweep: start them, follow the sweep, respawn, stop (the launcher's middle phase).

A :class:`Supervisor` starts the nodes through a starter (:mod:`.node_processes`: forked from one
process that has done the imports, or one ``python -m`` process each; any object with ``start``,
``cpu_s`` and ``close`` whose nodes are :class:`~.node_processes.NodeProcess`\\ es will do), follows
the sweep through the JSON file the sweep node mirrors /sweep/status into (no rclpy here: only
:mod:`hdd_spindle_sim.nodes` imports it) and ends the run with one verdict:

* "ok": the sweep is done and the recorder has written the last step's FRF (and its modes) and the
  LDV samples the analyzer used, so a replay of the bag repeats the last step; no node has stopped
  by itself;
* "failed": the sweep failed (its message says why: a stall), a node died (the run waits
  ``stall_timeout_s`` + 2 s for the sweep to name the step it stalled in, unless the sweep itself
  died), or ``timeout_s`` passed;
* "interrupted": SIGINT/SIGTERM (the launcher's ``stop`` event) or ``interrupt_after_s``.

A node named in ``respawn`` is started again when it dies, up to ``MAX_RESTARTS`` times, as
``respawn`` in ros2 launch; the new process joins the run in progress (latched state, status and
commands; nodes/_ack.py). The nodes are stopped in ``STOP_ORDER``: SIGINT, then SIGTERM, then
SIGKILL after timeouts.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from .node_processes import NodeProcess

STOP_ORDER = ("sweep", "simulation", "analyzer", "recorder")
MAX_RESTARTS = 3
DEATH_GRACE_S = 2.0   # beyond stall_timeout_s: time for the sweep to report the step a dead node stalled
POLL_S = 0.02   # status.json: the sweep's first status and its "done" are seen within this (a read of a small file)
MIN_FREE_BYTES = 1 << 20   # below a quarter of this, a node's death is put down to a full out_dir


@dataclass
class Supervision:
    """How the nodes' part of a run ended: the verdict, the sweep's last status and the nodes' exit codes."""

    status: str
    message: str
    last_status: dict[str, Any]
    exit_codes: dict[str, int]
    restarts: dict[str, list[int]]    # node -> the exit codes it was restarted after
    t_start: float                    # time.monotonic() at the start, the first status and the end
    t_first_status: float | None
    t_end: float
    starter_cpu_s: float | None       # the starter's own CPU (the nodes' imports), None without a starter
    starter_head_start_s: float = 0.0  # how long the starter ran before t_start (spawned early: its imports)


def read_json(path: Path) -> dict[str, Any]:
    """The JSON object in ``path``, or {} while it is missing or half-written."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def last_error_line(log: Path) -> str:
    """The last line of a node log that says ``error`` (or '')."""
    try:
        lines = log.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return ""
    mine = [ln.strip() for ln in lines if ": error: " in ln]   # the nodes' own one-line errors first
    errors = mine or [ln.strip() for ln in lines if "error" in ln.lower() and not ln.startswith(" ")]
    return errors[-1] if errors else ""


def death(node: NodeProcess, out_dir: Path) -> str:
    """What the run says of a node that exited by itself: its exit code, its log's last error line (or
    where its log is: a node never forked has its starter's) and a full ``out_dir``."""
    text = f"node {node.name} exited with code {node.returncode}"
    line = last_error_line(node.log)
    text += f" ({line})" if line else f" (see {node.log})"
    free = shutil.disk_usage(out_dir).free
    if free < MIN_FREE_BYTES // 4:
        text += f" with out_dir full ({free} bytes free: No space left on device)"
    return text


def stop_nodes(nodes: dict[str, NodeProcess], timeout_s: float) -> dict[str, int]:
    """SIGINT every node (in STOP_ORDER, without waiting between them; the recorder once the others have
    exited or ``timeout_s`` has passed, so that it records everything they published), then SIGTERM, then
    SIGKILL; return the exit codes."""
    deadline = time.monotonic() + timeout_s
    for name in STOP_ORDER:
        node = nodes.get(name)
        if node is not None and node.poll() is None:
            if name == "recorder":
                for other in [nodes[n] for n in STOP_ORDER if n != name and n in nodes]:
                    try:
                        other.wait(max(0.0, deadline - time.monotonic()))
                    except subprocess.TimeoutExpired:
                        pass
            node.send_signal(signal.SIGINT)   # the others at once, one after the other: they end side by side
    for sig, wait_s in ((signal.SIGTERM, timeout_s), (signal.SIGKILL, timeout_s / 2)):
        deadline = time.monotonic() + wait_s
        for node in nodes.values():
            try:
                node.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for node in nodes.values():
            if node.poll() is None:
                node.send_signal(sig)
    for node in nodes.values():
        node.wait()
    return {name: node.returncode for name, node in nodes.items()}


def wait_for_recorded_frf(frf_file: Path, step_index: int, timeout_s: float, recorder: NodeProcess | None, *,
                          modes: bool = False, ldv_end_s: float = 0.0) -> bool:
    """Wait until the recorder's ``frf_file`` lists ``step_index`` (it wrote that step's /frf or /runout,
    and with ``modes`` its /frf/modes, to the bag) and has /ldv in the bag up to sim time ``ldv_end_s``, the recorder
    exits, or ``timeout_s`` passes; True if it is there. A missing FRF is then reported by
    :func:`~hdd_spindle_sim.rig.report.run_status`, not waited for longer."""
    deadline = time.monotonic() + timeout_s
    keys = ("result_step_indices", "modes_step_indices") if modes else ("result_step_indices",)
    while True:
        recorded = read_json(frf_file)
        if (all(step_index in recorded.get(key, []) for key in keys)
                and float(recorded.get("ldv_end_s", 0.0)) >= ldv_end_s - 1e-6):
            return True
        if time.monotonic() > deadline or (recorder is not None and recorder.poll() is not None):
            return False
        time.sleep(0.02)


class Supervisor:
    """The nodes of one run (module docstring).

    Parameters
    ----------
    starter
        Starts a node: ``start(name, mode) -> NodeProcess`` (``mode`` ``a``: a restart, its log appended).
    names : sequence of str
        The nodes, in start order.
    out_dir : Path
        The run's directory: ``logs/status.json`` (the sweep's status), ``logs/frf.json`` (the recorder's).
    last_step : int
        The sweep's last step index (whose FRF the recorder must have written).
    stall_timeout_s : float
        The sweep's stall timeout; also how long the recorder may take for the last FRF.
    modal_fit : bool
        The analyzer fits modes: the recorder must have written the last step's /frf/modes too.
    respawn : sequence of str
        Nodes started again when they die.
    """

    def __init__(self, starter: Any, names: Sequence[str], out_dir: Path, *, last_step: int, stall_timeout_s: float,
                 modal_fit: bool = False, respawn: Sequence[str] = ()) -> None:
        self.starter, self.names, self.out_dir = starter, tuple(names), Path(out_dir)
        self.last_step, self.stall_timeout_s, self.modal_fit = last_step, stall_timeout_s, modal_fit
        self.nodes: dict[str, NodeProcess] = {}
        self.restarts: dict[str, list[int]] = {name: [] for name in respawn}
        self.t_start, self.t_first_status = time.monotonic(), None
        self.status: dict[str, Any] = {}

    def start(self) -> None:
        """Start every node, in order."""
        for name in self.names:
            self.nodes[name] = self.starter.start(name)

    def follow(self, *, stopped: Callable[[], str], timeout_s: float | None = None,
               on_status: Callable[[dict[str, Any]], None] = lambda status: None) -> tuple[str, str]:
        """Follow the sweep until its verdict (module docstring); ``stopped()`` names the reason to stop
        now ('' for none), ``on_status`` sees each status read."""
        died, t_dead = "", 0.0
        while True:
            self.status = read_json(self.out_dir / "logs" / "status.json")
            if self.status and self.t_first_status is None:
                self.t_first_status = time.monotonic()
            if self.status:
                on_status(self.status)
            dead = self.respawn_dead()
            if self.status.get("state") == "done":   # a node dead by now fails the run in after_sweep
                return self.after_sweep()
            if dead and not died:   # a dead node stalls the graph; the sweep reports the failed step
                died, t_dead = death(self.nodes[dead[0]], self.out_dir), time.monotonic()
            verdict = self.verdict(died, "sweep" in dead or (died and time.monotonic() - t_dead > self.grace_s),
                                   stopped(), timeout_s)
            if verdict is not None:
                return verdict
            time.sleep(POLL_S)

    @property
    def grace_s(self) -> float:
        return self.stall_timeout_s + DEATH_GRACE_S

    def verdict(self, died: str, given_up: bool, stop_reason: str, timeout_s: float | None) -> tuple[str, str] | None:
        """The run's end on the status just read, or None to go on following it."""
        st = self.status
        if st.get("state") == "failed":
            return "failed", f"{died + '; ' if died else ''}sweep failed: {st.get('message', '')}"
        if died and given_up:
            return "failed", f"{died}; during step_index={st.get('step_index', '?')} (state {st.get('state', '?')!r})"
        if stop_reason:
            return "interrupted", f"run interrupted ({stop_reason})"
        if timeout_s is not None and time.monotonic() - self.t_start > timeout_s:
            return "failed", f"timeout_s={timeout_s:g}: sweep not done in time"
        return None

    def respawn_dead(self) -> list[str]:
        """Start the dead nodes named in ``respawn`` again (each up to MAX_RESTARTS times); the names of
        the dead nodes left."""
        dead = [name for name, node in self.nodes.items() if node.poll() is not None]
        if self.status.get("state") == "done":
            return dead
        for name in [n for n in dead if n in self.restarts and len(self.restarts[n]) < MAX_RESTARTS]:
            code = self.nodes[name].returncode
            self.restarts[name].append(code)
            with open(self.nodes[name].log, "a", encoding="utf-8") as log:
                log.write(f"[launcher] {name} exited with code {code} at step_index="
                          f"{self.status.get('step_index', '?')}: restart {len(self.restarts[name])} of "
                          f"{MAX_RESTARTS}\n")
            self.nodes[name] = self.starter.start(name, "a")
            dead.remove(name)
        return dead

    def after_sweep(self) -> tuple[str, str]:
        """The verdict once the sweep is done: "ok" unless a node has stopped by itself."""
        if self.last_step >= 0:   # a sweep of no steps (it ends before an unstable first step) has no FRF
            end_s = float(self.status.get("sim_time_s", 0.0))
            recorder = self.nodes.get("recorder")
            if (not wait_for_recorded_frf(self.out_dir / "logs" / "frf.json", self.last_step, self.stall_timeout_s,
                                          recorder, modes=self.modal_fit, ldv_end_s=end_s)
                    and (recorder is None or recorder.poll() is None)):   # a recorder gone fails the run below
                warnings.warn(f"the recorder had not written step_index {self.last_step}'s result and /ldv up to "
                              f"t_sim={end_s:.3f} s within stall_timeout_s={self.stall_timeout_s:g}: the bag may "
                              f"end short of the sweep", UserWarning, stacklevel=2)
        # none stops by itself: one that did (also mid-sweep, when the rest of the sweep went on within
        # the simulator's pacing window of its last acknowledgement) fails the run
        gone = [name for name, node in self.nodes.items() if node.poll() is not None]
        if gone:
            return "failed", f"{death(self.nodes[gone[0]], self.out_dir)}; the sweep had ended"
        return "ok", ""

    def stop(self, verdict: tuple[str, str], timeout_s: float) -> Supervision:
        """Stop the nodes and the starter; what the run's nodes left, with ``verdict`` (status, message)."""
        codes = stop_nodes(self.nodes, timeout_s) if self.nodes else {}
        cpu_s = self.starter.cpu_s()
        head_start_s = max(0.0, self.t_start - getattr(self.starter, "t_spawn", self.t_start))
        self.starter.close()
        return Supervision(*verdict, last_status=self.status, exit_codes=codes, restarts=self.restarts,
                           t_start=self.t_start, t_first_status=self.t_first_status, t_end=time.monotonic(),
                           starter_cpu_s=cpu_s, starter_head_start_s=head_start_s)
