"""The main job: run the four rig nodes for one sweep, stop them cleanly, write the results.

:func:`run_rig` runs in three phases:

1. **Prepare** (:func:`prepare_run`): load the config, check that ``out_dir`` is writable and has room
   for the bag of the whole sweep (its sim time by the sweep planner's rules), write ``params.yaml``
   (every node's parameters) and ``fastdds_profile.xml`` (:mod:`.fastdds`), and lease a ROS domain no
   other run on this host holds (:mod:`.domain`). Bad input is refused here, before any node starts (the
   fork starter, spawned before this phase to do its imports meanwhile, is ended).
2. **Supervise** (:func:`supervise`): start ``recorder``, ``analyzer``, ``sweep`` and ``spindle_sim``,
   each with ``--ros-args --params-file <out>/params.yaml``, in the leased domain with
   ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; follow, respawn and stop them
   (:class:`~.supervisor.Supervisor`). A starter decides how a node becomes a process: forked from
   one process that has done the imports (``start_nodes="fork"``, :class:`~.node_processes.NodeStarter`),
   one ``python -m`` process each, as ``ros2 run`` starts them (``"exec"``,
   :class:`~.node_processes.ExecStarter`), or all four composed in one process with one executor, as a
   component container runs them (``"composed"``, :class:`~.node_processes.ComposedStarter`). While
   the nodes run, the launcher does nothing else: the rig has both cores.
3. **Post-run** (:func:`post_run`): the run's statistics, the report with its model work and plots,
   and the Rerun view of the bag (:mod:`.rerun_export`, decoded by rclpy in a process of its own,
   started when the nodes have stopped, while the report's model work and plots are done; it gets the
   model part of its view from that model work, :mod:`.post_run_jobs`; a failure there is a warning
   and leaves no ``rig.rrd``). A bag the recorder closed is read through its indexes (:mod:`..io.bag.indexed`).

It leaves in ``out_dir``: ``bag/``, ``rig.rrd``, ``waterfall.png``, ``campbell.png``, ``report.json``,
``report.md``, ``params.yaml``, ``fastdds_profile.xml`` and ``logs/``. Every run ends the same way:
the report is written, and a status other than "ok" raises RigError naming the partial report.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import yaml

from .replay import live_results, live_runout
from ..analysis.spinup import StepFrf
from ..io.msg_codec import decode_frf
from ..config import load_config
from ..errors import BagError, OutputError, RigError
from ..model.spindle import assemble_spindle
from .domain import DOMAIN_FILE, DomainLease, lease_domain
from .fastdds import PROFILE_FILE, fastdds_profile, use_profile
from .node_processes import DEFAULT_STARTER, STARTERS, NodeStarter, node_base_env
from .simulator import refuse_above_critical_speed
from .pacing import ACK_TOPICS
from .post_run_jobs import ModelWork, finish_rrd_export, send_step_models, start_rrd_export
from ..analysis.step_stability import steps_to_run
from .report import build_report, run_status, step_models, write_plots, write_report
from .runout_report import write_runout_plots
from .supervisor import MIN_FREE_BYTES, Supervision, Supervisor, read_json
from .sweep_planner import planner_for

NODES = ("recorder", "analyzer", "sweep", "simulation")   # start order; the simulator last
__all__ = ["DEFAULT_STARTER", "STARTERS", "run_rig"]   # the starters: node_processes, chosen here by name
# commands act 2 blocks after their stamp and the simulator is paced by /sweep/status: deterministic
# runs (nodes/simulation.py); 2 blocks let the simulator compute one block while the sweep answers
COMMAND_LEAD_BLOCKS = 2
RESPAWNABLE = ("analyzer",)   # a new recorder would start a new bag; the sweep and simulator hold the run
# bytes per sample in the bag: displacement, velocity and force (float64, noise does not compress)
BAG_BYTES_PER_SAMPLE = 24


@dataclass
class RunReport:
    """What a rig run left: its exit status, the report dictionary and the output paths."""

    out_dir: Path
    exit_status: str
    message: str
    report: dict[str, Any]
    frfs: list[StepFrf] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.exit_status == "ok"


@dataclass
class RunSetup:
    """What the prepare phase leaves for the others: the config, the output paths, the nodes' arguments
    and environment, and the leased ROS domain (released when the nodes have stopped)."""

    config: Any
    out: Path
    node_args: list[str]
    env: dict[str, str]
    lease: DomainLease
    start_nodes: str
    respawn: tuple[str, ...]
    stall_timeout_s: float


# -- prepare ---------------------------------------------------------------------------------------
def _params(config_path: str, overrides: Sequence[str], out: Path, stall_timeout_s: float,
            node_params: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    common = {"config_file": str(Path(config_path).resolve()), "overrides": list(overrides) or [""],
              "use_sim_time": True}
    stats = {name: str(out / "logs" / f"{name}.stats.json") for name in NODES}
    params = {
        "/**": {"ros__parameters": common},
        "spindle_sim": {"ros__parameters": {"use_sim_time": False, "stats_file": stats["simulation"],
                                            "wait_for_command": True, "command_lead_blocks": COMMAND_LEAD_BLOCKS,
                                            "ack_topics": list(ACK_TOPICS.values())}},
        # the sweep, the analyzer and the recorder take every time from the messages' stamps and time their
        # timers by the wall clock: without a node clock on sim time they have no /clock subscription, a
        # callback per block each
        "sweep": {"ros__parameters": {"use_sim_time": False, "stats_file": stats["sweep"],
                                      "status_file": str(out / "logs" / "status.json"),
                                      "stall_timeout_s": float(stall_timeout_s),
                                      "wait_for_last_frf_s": float(stall_timeout_s),
                                      "wait_for_subscribers": 2, "wait_for_status_subscribers": 3}},
        "analyzer": {"ros__parameters": {"use_sim_time": False, "stats_file": stats["analyzer"]}},
        "recorder": {"ros__parameters": {"use_sim_time": False, "stats_file": stats["recorder"],
                                         "bag_path": str(out / "bag"),
                                         "frf_file": str(out / "logs" / "frf.json")}},
    }
    for node, extra in (node_params or {}).items():
        if node not in params:
            raise RigError(f"node_params key {node!r}: must be one of {', '.join(k for k in params if k != '/**')}")
        params[node]["ros__parameters"].update(extra)
    path = out / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False), encoding="utf-8")
    return path


def sweep_sim_time_s(config: Any, sweep_params: Mapping[str, Any] | None = None) -> float:
    """Sim time [s] the configured sweep needs at most, by the sweep planner's rules (with the sweep
    node's ``impact_series`` and ``plan_ahead`` of ``sweep_params``), the launcher's command lead and
    a state per block."""
    vib, params = config.vibrometer, sweep_params or {}
    block_s = vib.block_size / vib.sample_rate_hz
    planner = planner_for(config, **{k: bool(params[k]) for k in ("impact_series", "plan_ahead") if k in params})
    return planner.sim_time_s(config.sweep.speeds_rad_s(), block_s=block_s, lead_s=COMMAND_LEAD_BLOCKS * block_s)


def bytes_needed(config: Any, sweep_params: Mapping[str, Any] | None = None) -> int:
    """Free space [bytes] the run must find in its out_dir: the bag of the whole sweep plus a margin."""
    return int(sweep_sim_time_s(config, sweep_params) * config.vibrometer.sample_rate_hz * BAG_BYTES_PER_SAMPLE) \
        + MIN_FREE_BYTES


def _prepare_out(out: Path, config: Any, sweep_params: Mapping[str, Any] | None = None) -> None:
    """Check that ``out`` has room for the bag and is writable, then create ``out/logs`` (RigError if not)."""
    from ..io.atomic import unwritable_dir_reason

    existing = out.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    reason = unwritable_dir_reason(out)   # a real probe file: /proc passes os.access for root
    if reason is not None:
        raise RigError(f"out_dir={str(out)!r}: not writable: {reason}")
    need_s, need = sweep_sim_time_s(config, sweep_params), bytes_needed(config, sweep_params)
    free = shutil.disk_usage(existing).free
    if free < need:
        raise RigError(f"out_dir={str(out)!r}: {free / 1e6:.2f} MB free, the run needs about {need / 1e6:.2f} MB "
                       f"(bag of a {need_s:.1f} s sweep at {config.vibrometer.sample_rate_hz:g} Hz)")
    try:
        (out / "logs").mkdir(parents=True, exist_ok=True)
        probe = out / "logs" / ".write_probe"
        probe.write_bytes(b"x")
        probe.unlink()
        for stale in (out / "logs").glob("*.json"):
            stale.unlink()
    except OSError as err:
        raise RigError(f"out_dir={str(out)!r}: not writable: {err.strerror}") from None


def _node_env(out: Path, lease: DomainLease) -> dict[str, str]:
    """The nodes' environment: :func:`~.node_processes.node_base_env` (unbuffered output, the launcher's
    pid, one BLAS thread) with the leased domain on localhost and the run's Fast DDS profile."""
    env = node_base_env()
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(lease.domain_id))
    use_profile(env, out / PROFILE_FILE)
    return env


def prepare_run(config_path: str | os.PathLike[str], out_dir: str | os.PathLike[str], *, overrides: Sequence[str],
                stall_timeout_s: float, node_params: Mapping[str, Mapping[str, Any]] | None, start_nodes: str,
                respawn: Sequence[str], ros_domain_id: int | None) -> RunSetup:
    """The prepare phase (module docstring): ConfigError or RigError before anything is started."""
    config = load_config(config_path, list(overrides))
    if start_nodes not in STARTERS:
        raise RigError(f"start_nodes={start_nodes!r}: must be one of {', '.join(STARTERS)}")
    for name in respawn:
        if name not in RESPAWNABLE:
            raise RigError(f"respawn={name!r}: must be one of {', '.join(RESPAWNABLE)} (the recorder, sweep and "
                           f"simulator hold the run's data and state)")
    if config.bearings.type == "ball":   # refused here, before any node starts, as the simulator would
        refuse_above_critical_speed(assemble_spindle(config), max(config.sweep.speeds_rad_s(), default=0.0),
                                    "sweep.stop_speed_rpm")
    out = Path(out_dir)
    _prepare_out(out, config, (node_params or {}).get("sweep"))
    try:
        params = _params(str(config_path), overrides, out, stall_timeout_s, node_params)
    except OSError as err:
        raise RigError(f"out_dir={str(out)!r}: cannot write params.yaml: {err.strerror}") from None
    try:
        (out / PROFILE_FILE).write_text(fastdds_profile(config.vibrometer.block_size), encoding="utf-8")
    except OSError as err:
        raise RigError(f"out_dir={str(out)!r}: cannot write {PROFILE_FILE}: {err.strerror}") from None
    lease = lease_domain(ros_domain_id)
    try:   # for ROS tools (and tests) that join the running graph: the nodes' environ is their starter's
        (out / "logs" / DOMAIN_FILE).write_text(f"{lease.domain_id}\n", encoding="utf-8")
    except OSError as err:
        lease.release()
        raise RigError(f"out_dir={str(out)!r}: cannot write logs/{DOMAIN_FILE}: {err.strerror}") from None
    return RunSetup(config=config, out=out, node_args=["--ros-args", "--params-file", str(params)],
                    env=_node_env(out, lease), lease=lease, start_nodes=start_nodes, respawn=tuple(respawn),
                    stall_timeout_s=stall_timeout_s)


# -- supervise -------------------------------------------------------------------------------------
@contextmanager
def _stop_on_signals() -> Iterator[Callable[[], str]]:
    """While in the block, SIGINT and SIGTERM (in the main thread) only note their name; yields a
    function that returns it ('' before any)."""
    caught = {"signal": ""}

    def on_signal(signum, frame):
        caught["signal"] = signal.Signals(signum).name

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)
    try:
        yield lambda: caught["signal"]
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextmanager
def _progress(setup: RunSetup, enabled: bool) -> Iterator[Callable[[dict[str, Any]], None]]:
    """A progress bar over the sweep's steps (off: nothing); yields the function that shows a status."""
    if not enabled:
        yield lambda status: None
        return
    from tqdm import tqdm

    # not a terminal (a CI log, a file): a line every 10 s, not one per refresh
    bar = tqdm(total=steps_to_run(setup.config), unit="step",
               desc=f"{setup.config.name} (ROS_DOMAIN_ID={setup.lease.domain_id})",
               mininterval=0.1 if sys.stderr.isatty() else 10.0)

    def show(status: dict[str, Any]) -> None:
        bar.n = int(status["step_index"]) + (1 if status["state"] == "done" else 0)
        bar.set_postfix_str(f"{status['state']} t_sim={status.get('sim_time_s', 0):.2f}s", refresh=False)
        bar.update(0)   # redrawn at most every mininterval

    try:
        yield show
    finally:
        bar.close()


def supervise(setup: RunSetup, *, progress: bool, timeout_s: float | None, stop_timeout_s: float,
              interrupt_after_s: float | None, starter: NodeStarter | None = None) -> Supervision:
    """The supervise phase (module docstring): start the nodes, follow the sweep to its verdict, stop
    them, release the domain. ``starter``: a fork starter spawned before the prepare phase
    (:meth:`~.node_processes.NodeStarter.spawn`), given the run here. A starter of another kind goes
    into :data:`STARTERS`: the supervisor only starts, polls, signals and waits for what it returns."""
    try:
        with _stop_on_signals() as signalled, _progress(setup, progress) as show:
            kwargs = {"env": setup.env, "log_dir": setup.out / "logs", "pass_fds": (setup.lease.fd,)}
            if starter is None:
                starter = STARTERS[setup.start_nodes](setup.node_args, **kwargs)
            else:
                starter.setup(setup.node_args, **kwargs)
            # fewer steps than planned when fluid bearings stop the sweep before an unstable step
            sup = Supervisor(starter, NODES, setup.out, last_step=steps_to_run(setup.config) - 1,
                             stall_timeout_s=setup.stall_timeout_s,
                             modal_fit=setup.config.frf.modal_fit and setup.config.sweep.mode != "runout",  # no FRF
                             respawn=setup.respawn)

            def stopped() -> str:
                late = interrupt_after_s is not None and time.monotonic() - sup.t_start > interrupt_after_s
                return signalled() or ("interrupt_after_s" if late else "")

            verdict = ("failed", "the launcher stopped")   # replaced unless an exception is on its way
            try:
                sup.start()
                verdict = sup.follow(stopped=stopped, timeout_s=timeout_s, on_status=show)
            finally:
                supervision = sup.stop(verdict, stop_timeout_s)
    finally:
        setup.lease.release()
    return supervision


# -- post-run --------------------------------------------------------------------------------------
def collect_results(bag: Path, config: Any, status: str = "ok", message: str = "", *,
                    sweep_message: str = "", closed: bool = False) -> tuple[list[StepFrf], list[Any], str, str]:
    """The live FRFs and modal fits of a run's bag, and the run's status and message after checking them.

    A run that was "ok" so far stays "ok" only if every planned step has its FRF in the bag: else
    "incomplete" (with the missing steps and what the sweep said, e.g. that the last FRF came late);
    a bag that cannot be read or has no ``/frf`` topic makes it "failed". ``closed``: the recorder closed
    the bag (its results are read through the files' indexes, :func:`~.replay.live_results`).
    """
    frfs: list[StepFrf] = []
    step_modes: list[Any] = []
    try:
        messages, modes = live_results(bag, closed=closed)
        frfs = sorted((decode_frf(m) for m in messages), key=lambda s: s.step_index)
        step_modes = sorted(modes, key=lambda m: m.step_index)
    except BagError as err:
        return [], [], "failed", f"{message + '; ' if message else ''}no FRF results: {err}"
    if status == "ok":
        status, message = run_status(config, frfs)
        if status != "ok" and sweep_message:
            message += f" (sweep: {sweep_message})"
    return frfs, step_modes, status, message


def collect_runout(bag: Path, config: Any, status: str = "ok", message: str = "") -> tuple[list[Any], str, str]:
    """A runout sweep's live runout per step from its bag, and the run's status and message: "ok"
    stays "ok" only if every planned step has its runout (as :func:`collect_results` for the FRFs)."""
    try:
        steps = live_runout(bag)
    except BagError as err:
        return [], "failed", f"{message + '; ' if message else ''}no runout results: {err}"
    if status == "ok":
        status, message = run_status(config, steps, what="runout")
    return steps, status, message


def _stats(out: Path, wall_s: float, starter_cpu_s: float | None = None, *,
           one_process: bool = False) -> dict[str, Any]:
    """The run's statistics from the nodes' stats files; ``starter_cpu_s``: the node starter's CPU (the
    nodes' imports, done once for all of them), counted with the nodes' as ``node_starter``;
    ``one_process``: the nodes were composed in one process, whose CPU each stats file holds up to its
    node's end (the last to end is the whole process's, ``composed``)."""
    stats = {name: read_json(out / "logs" / f"{name}.stats.json") for name in NODES}
    sim_time_s = float(stats["simulation"].get("sim_time_s", 0.0))
    busy = {"simulation": stats["simulation"].get("busy_s", {}).get("simulation", 0.0),
            "transport": stats["simulation"].get("busy_s", {}).get("transport", 0.0),
            "analysis": stats["analyzer"].get("busy_s", {}).get("analysis", 0.0),
            "modal_fit": stats["analyzer"].get("busy_s", {}).get("modal_fit", 0.0),
            "recording": stats["recorder"].get("busy_s", {}).get("recording", 0.0),
            "sweep": stats["sweep"].get("busy_s", {}).get("sweep", 0.0)}
    cpu = {name: float(s.get("process_cpu_s", 0.0)) for name, s in stats.items()}
    if one_process:
        cpu = {"composed": max(cpu.values())}
    if starter_cpu_s is not None:
        cpu["node_starter"] = starter_cpu_s
    total_cpu = sum(cpu.values())
    return {"wall_s": wall_s, "sim_time_s": sim_time_s, "real_time_factor": sim_time_s / wall_s if wall_s else 0.0,
            "busy_s": busy, "busy_share_of_wall": {k: v / wall_s for k, v in busy.items()} if wall_s else {},
            "process_cpu_s": cpu,
            "busy_share_of_cpu": {k: v / total_cpu for k, v in busy.items()} if total_cpu else {},
            "n_blocks": stats["simulation"].get("n_blocks", 0),
            "n_late_commands": stats["simulation"].get("n_late_commands", 0),
            "seed": None,
            # gaps / duplicates of the LDV and force blocks (by first_sample_index) as each consumer saw them
            "stream_faults_analyzer": stats["analyzer"].get("stream_faults", {}),
            "stream_faults_recorder": stats["recorder"].get("stream_faults", {})}


def _process_age_s() -> float | None:
    """How long this process has run [s] (Linux: its start time in /proc/self/stat against
    CLOCK_BOOTTIME, to the clock tick), None if unknown."""
    try:
        with open("/proc/self/stat", encoding="utf-8") as stat:
            start_ticks = int(stat.read().rsplit(")", 1)[1].split()[19])
        return time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def _run_stats(setup: RunSetup, run: Supervision) -> dict[str, Any]:
    """The report's ``stats``: the nodes' own, the wall time split at the sweep's first status, the
    exit codes and restarts."""
    wall_s = run.t_end - run.t_start
    stats = _stats(setup.out, wall_s, run.starter_cpu_s, one_process=setup.start_nodes == "composed")
    stats["seed"] = setup.config.seed
    stats["ros_domain_id"] = setup.lease.domain_id
    stats["restarts"] = {name: codes for name, codes in run.restarts.items() if codes}
    # the sweep itself, from its first status to the end, without process start-up and discovery
    first = run.t_first_status
    stats["sweep_wall_s"] = run.t_end - first if first is not None else 0.0
    stats["startup_wall_s"] = (first - run.t_start) if first is not None else wall_s
    # the node starter's run before the launcher's clock started (its imports, beside the CLI's own and
    # the prepare phase): in the command's time, not in wall_s
    stats["starter_head_start_s"] = run.starter_head_start_s
    # the launcher's process's age as the clock started: run from the CLI, the CLI's time before the launcher
    # (a wrapper that execs the CLI, as tools/env.sh does, counts from the wrapper's start: the same process)
    age = _process_age_s()
    stats["process_age_at_start_s"] = None if age is None else age - (time.monotonic() - run.t_start)
    stats["sweep_real_time_factor"] = stats["sim_time_s"] / stats["sweep_wall_s"] if stats["sweep_wall_s"] else 0.0
    stats["exit_codes"] = run.exit_codes
    return stats


def post_run(setup: RunSetup, run: Supervision, *, rrd: bool) -> RunReport:
    """The post-run phase (module docstring): the report of the run the nodes left, with its status."""
    config, out = setup.config, setup.out
    stats = _run_stats(setup, run)
    # After the nodes, not beside them: on two cores these jobs slowed the rig by as much as they saved
    # (BENCHMARKS.md, the rig's timing design). The export, the longest, first.
    closed = run.exit_codes.get("recorder") == 0   # the recorder closed the bag: its indexes are complete
    export = start_rrd_export(out, closed=closed) if rrd else None
    model_work = ModelWork(config, out / "logs" / "campbell.png", export)
    model_work.start()
    try:
        frfs, step_modes, status, message = collect_results(out / "bag", config, run.status, run.message,
                                                            sweep_message=run.last_status.get("message") or "",
                                                            closed=closed)
        runout = None
        if config.sweep.mode == "runout":   # no FRFs: the run is judged by its runout results
            runout, status, message = collect_runout(out / "bag", config, run.status, run.message)
        model, safe_window = model_work.products()
        models = step_models(model, frfs)   # for the report's rows and the export's FRF panels: solved once
        send_step_models(export, config, models)
        report = build_report(config, model, frfs, stats=stats, exit_status=status, message=message,
                              step_modes=step_modes, safe_window=safe_window, runout=runout, models=models)
        try:
            if frfs:
                write_plots(out, config, model, frfs, step_modes=step_modes, safe_window=report["safe_window"],
                            campbell_png=model_work.campbell_png)
            if runout:
                write_runout_plots(out, config, runout)
            write_report(out, report)
        except (OSError, OutputError) as err:   # e.g. a full disk: no half-written report is left behind
            for name in ("report.json", "report.md", "waterfall.png", "campbell.png", "modes.png"):
                (out / name).unlink(missing_ok=True)
            why = err.strerror if isinstance(err, OSError) else str(err)
            raise RigError(f"{message + '; ' if message else ''}out_dir={str(out)!r}: cannot write the report: "
                           f"{why}") from None
    except BaseException:
        finish_rrd_export(export, out, kill=True)   # no export left running behind an error
        raise
    finally:
        model_work.campbell_png.unlink(missing_ok=True)   # not moved into place: no FRFs, or an error
    finish_rrd_export(export, out)
    return RunReport(out_dir=out, exit_status=status, message=message, report=report, frfs=frfs)


def run_rig(config_path: str | os.PathLike[str], out_dir: str | os.PathLike[str], *,
            overrides: Sequence[str] = (), progress: bool = True, timeout_s: float | None = None,
            stall_timeout_s: float = 10.0, stop_timeout_s: float = 10.0, rrd: bool = True,
            interrupt_after_s: float | None = None, ros_domain_id: int | None = None,
            respawn: Sequence[str] = (), node_params: Mapping[str, Mapping[str, Any]] | None = None,
            start_nodes: str = DEFAULT_STARTER, starter: NodeStarter | None = None) -> RunReport:
    """Run the rig graph on ``config_path`` (+ ``overrides``) and leave the results in ``out_dir``.

    ``node_params`` adds ROS parameters per node (``{"recorder": {"flush_interval_s": 0.25}}``).
    An unwritable ``out_dir`` or one without room for the bag is refused before anything starts.
    ``respawn``: nodes (only ``analyzer``) restarted when they die, up to ``MAX_RESTARTS``
    times each, as ``respawn`` in ros2 launch; the exit codes are in ``stats.restarts``. The new
    process joins the run in progress (latched state, status and commands; nodes/_ack.py).
    ``ros_domain_id``: the nodes' ``ROS_DOMAIN_ID`` (to watch the run with ROS tools); default: a
    free one, in ``report.json`` under ``stats.ros_domain_id``. ``start_nodes``: ``"fork"`` (the nodes
    forked by one process that has imported them, :mod:`.node_processes`), ``"exec"`` (a ``python -m``
    process per node, each importing rclpy, numpy and the model itself) or ``"composed"`` (all four in
    one process with one executor, nodes/_composed.py). The fork starter is spawned first
    (``starter``: one the caller spawned earlier still, as the CLI does before its own imports), so its
    imports overlap the prepare phase; it is ended if the run is refused there.

    Raises
    ------
    ConfigError
        Bad config (before any node is started).
    RigError
        A node died, the sweep failed, ``timeout_s`` passed or the run was interrupted; the partial
        report is written first.
    """
    if starter is None and start_nodes == "fork":
        starter = NodeStarter.spawn()
    try:
        if starter is not None and start_nodes != "fork":
            raise RigError(f"start_nodes={start_nodes!r}: a spawned node starter is for start_nodes='fork'")
        setup = prepare_run(config_path, out_dir, overrides=overrides, stall_timeout_s=stall_timeout_s,
                            node_params=node_params, start_nodes=start_nodes, respawn=respawn,
                            ros_domain_id=ros_domain_id)
    except BaseException:
        if starter is not None:
            starter.close()
        raise
    run = supervise(setup, progress=progress, timeout_s=timeout_s, stop_timeout_s=stop_timeout_s,
                    interrupt_after_s=interrupt_after_s, starter=starter)
    result = post_run(setup, run, rrd=rrd)
    if not result.ok:
        raise RigError(f"{result.message}; partial report in {setup.out / 'report.md'}")
    return result
