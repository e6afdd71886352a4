"""The launcher's node starter (rig/node_processes.py, nodes/_forkserver.py) against the real thing: a
node started as its own ``python -m hdd_spindle_sim.nodes.<x>`` process (the reference: what ``ros2 run``
and ``start_nodes="exec"`` start). A forked node must end with the same exit status and the same error
line as that process, take real signals, and stop by itself when its starter is gone."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")

from hdd_spindle_sim.rig.domain import lease_domain  # noqa: E402
from hdd_spindle_sim.rig.node_processes import (COMPOSED_LOG, STARTER_LOG, STATUS_LOST, ComposedStarter,  # noqa: E402
                                                ExecStarter, NodeStarter)
from hdd_spindle_sim.rig.supervisor import death  # noqa: E402

PARAMS = Path(__file__).resolve().parents[2] / "config" / "params_example2.yaml"


@pytest.fixture
def node_env(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # the nodes' relative outputs (the recorder's rig_example2/bag) land there, not in the repo
    with lease_domain() as lease:
        env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   PYTHONUNBUFFERED="1", OPENBLAS_NUM_THREADS="1", HDD_SPINDLE_SIM_LAUNCHER_PID=str(os.getpid()))
        yield env, lease.fd


def _starter(tmp_path: Path, node_env, *extra: str) -> NodeStarter:
    env, fd = node_env
    return NodeStarter(["--ros-args", "--params-file", str(PARAMS), *extra], env=env, log_dir=tmp_path, pass_fds=(fd,))


def _wait_for_node(name: str, env: dict[str, str], monkeypatch, timeout_s: float = 30.0) -> None:
    """Wait until ROS node ``name`` is in the graph of the domain in ``env`` (an rclpy context of the test's)."""
    import rclpy

    monkeypatch.setenv("ROS_DOMAIN_ID", env["ROS_DOMAIN_ID"])
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        probe = rclpy.create_node("probe", context=context)
        deadline = time.monotonic() + timeout_s
        while name not in probe.get_node_names():
            assert time.monotonic() < deadline, f"no node {name!r}: {probe.get_node_names()}"
            time.sleep(0.05)
        probe.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_a_forked_node_refuses_a_bad_parameter_as_its_own_process_does(tmp_path, node_env):
    """Reference: ``python -m hdd_spindle_sim.nodes.simulation`` with the same arguments (exit 2, one line)."""
    bad_file = tmp_path / "bad.params.yaml"   # a -p would lose against the params file's entry for the node
    bad_file.write_text("spindle_sim:\n  ros__parameters:\n    max_blocks_ahead: 0\n")
    bad = ["--params-file", str(bad_file)]
    env, fd = node_env
    own = subprocess.run([sys.executable, "-m", "hdd_spindle_sim.nodes.simulation", "--ros-args", "--params-file",
                          str(PARAMS), *bad], env=env, capture_output=True, text=True, timeout=60, pass_fds=(fd,))
    starter = _starter(tmp_path, node_env, *bad)
    try:
        node = starter.start("simulation")
        assert node.wait(60) == own.returncode == 2
    finally:
        starter.close()
    line = [ln for ln in own.stdout.splitlines() + own.stderr.splitlines() if ": error: " in ln]
    assert line == ["spindle_sim: error: max_blocks_ahead=0: must be an integer in [1, 10000]"]
    assert line[0] in (tmp_path / "simulation.log").read_text().splitlines()


def test_exec_and_forked_nodes_die_alike_for_the_launcher(tmp_path, node_env):
    """One interface: a node of any starter that refuses a bad parameter exits 2, and the launcher's
    account of its death (rig/supervisor.death, read through the node's ``log``) is the same, naming the
    node's one-line error. Reference: the error text of the parameter's range (nodes/_params.py)."""
    bad_file = tmp_path / "bad.params.yaml"
    bad_file.write_text("spindle_sim:\n  ros__parameters:\n    max_blocks_ahead: 0\n")
    env, fd = node_env
    args = ["--ros-args", "--params-file", str(PARAMS), "--params-file", str(bad_file)]
    texts = []
    for kind, starter_class in (("exec", ExecStarter), ("fork", NodeStarter), ("composed", ComposedStarter)):
        (tmp_path / kind).mkdir()
        starter = starter_class(args, env=env, log_dir=tmp_path / kind, pass_fds=(fd,))
        try:
            node = starter.start("simulation")
            assert node.wait(60) == 2 and node.returncode == 2 and node.poll() == 2
            assert node.log == tmp_path / kind / "simulation.log"
            texts.append(death(node, tmp_path))
        finally:
            starter.close()
    expected = ("node simulation exited with code 2 (spindle_sim: error: max_blocks_ahead=0: must be an integer "
                "in [1, 10000])")
    assert texts == [expected] * 3


def test_signals_reach_a_forked_node_as_a_process_of_its_own(tmp_path, node_env, monkeypatch):
    """A signal sent before the node is forked is delivered when it is (SIGKILL: -9); a running node is
    named by its ``/proc/PID/comm``, in a session of its own, ends cleanly on SIGINT (0) and is
    waited for with a timeout like ``subprocess.Popen``."""
    starter = _starter(tmp_path, node_env)
    try:
        early = starter.start("sweep")
        assert early.pid is None   # the starter is still importing
        early.send_signal(signal.SIGKILL)
        assert early.wait(60) == -signal.SIGKILL and early.pid is not None
        node = starter.start("sweep", "a")
        _wait_for_node("sweep", node_env[0], monkeypatch)
        with pytest.raises(subprocess.TimeoutExpired):
            node.wait(0.2)
        assert node.poll() is None
        assert Path(f"/proc/{node.pid}/comm").read_text().strip() == "sweep"
        # its command line is the starter's (the node arguments came on the starter's stdin)
        assert Path(f"/proc/{node.pid}/cmdline").read_bytes() == Path(f"/proc/{starter.proc.pid}/cmdline").read_bytes()
        assert os.getsid(node.pid) == node.pid and os.getsid(node.pid) != os.getsid(starter.proc.pid)
        node.send_signal(signal.SIGINT)
        assert node.wait(30) == 0
        node.send_signal(signal.SIGINT)   # exited already: nothing is sent
    finally:
        starter.close()
    assert starter.proc.returncode == 0


@pytest.mark.parametrize("inherited", ["default", "ignored"])
def test_a_stop_as_a_node_starts_ends_it_by_the_signal_and_never_in_the_starter(tmp_path, node_env, inherited):
    """SIGINT sent before the node is forked reaches it when the launcher reads the fork's ``started``
    line: by then the child may still be before its ``main`` (SIGINT held blocked across the fork: it
    ends as ``python -m`` ends on SIGINT then, status -2) or already in run_node (which stops cleanly,
    0, also before rclpy's handler is in: nodes/_main.py). Either way it ends, without a traceback;
    before SIGINT was blocked across the fork it raised KeyboardInterrupt inside the starter's loop, in
    the child (a traceback in node_starter.log, status 1); before run_node noted an early SIGINT, one
    landing between its handler and rclpy's was lost and the node ran on (this test timed out, about
    1 run in 10). The starter serves on. ``ignored``: the starter inherits SIGINT ignored (as a shell's
    background job runs the launcher); before the node reset it, a stop held blocked across the fork
    was dropped as the node unblocked it, and the node ran on (this test timed out; 2 of 2 tries outside
    pytest hung, both nodes each time)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if inherited == "ignored" else None
    try:
        starter = _starter(tmp_path, node_env)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    try:
        nodes = [starter.start(name) for name in ("sweep", "recorder")]
        for node in nodes:
            node.send_signal(signal.SIGINT)
        assert all(node.wait(60) in (-signal.SIGINT, 0) for node in nodes), [node.returncode for node in nodes]
        later = starter.start("sweep", "a")
        later.send_signal(signal.SIGKILL)
        assert later.wait(60) == -signal.SIGKILL
    finally:
        starter.close()
    assert starter.proc.returncode == 0
    for log in (STARTER_LOG, "sweep.log", "recorder.log"):
        assert "Traceback" not in (tmp_path / log).read_text(), log


def test_a_node_the_starter_has_no_module_for_fails_with_a_reason(tmp_path, node_env):
    starter = _starter(tmp_path, node_env)
    try:
        node = starter.start("player_of_nothing")
        assert node.wait(60) == 1
    finally:
        starter.close()
    assert "the node starter cannot start player_of_nothing: error player_of_nothing no such node" in \
        (tmp_path / "player_of_nothing.log").read_text()


def test_nodes_of_a_killed_starter_stop_by_themselves(tmp_path, node_env, monkeypatch):
    """SIGKILL of the starter: its running node finds its parent gone and stops as on SIGINT
    (nodes/_main.py watch_launcher, 0.5 s period), with the exit status lost; a node asked for later
    fails at once, with the starter's status and log."""
    starter = _starter(tmp_path, node_env)
    try:
        node = starter.start("sweep")
        _wait_for_node("sweep", node_env[0], monkeypatch)
        starter.proc.kill()
        t_kill = time.monotonic()
        assert node.wait(10) == STATUS_LOST
        assert time.monotonic() - t_kill < 5.0
        assert f"the launcher (pid {os.getpid()}) is gone: stopping" in (tmp_path / "sweep.log").read_text()
        late = starter.start("analyzer")
        assert late.poll() == -signal.SIGKILL and late.log == tmp_path / STARTER_LOG
    finally:
        starter.close()


def _composed(tmp_path: Path, node_env) -> ComposedStarter:
    env, fd = node_env
    return ComposedStarter(["--ros-args", "--params-file", str(PARAMS)], env=env, log_dir=tmp_path, pass_fds=(fd,))


def test_composed_nodes_share_one_process_and_stop_one_by_one(tmp_path, node_env, monkeypatch):
    """Composed (nodes/_composed.py): every node is the one process, in the graph under its own name;
    SIGINT to one ends that node alone, cleanly (0, its statistics file written as at a node process's
    end), while the other goes on; the end of the process's stdin stops the rest. Reference: what a node
    process does on SIGINT (status 0, nodes/_main.py)."""
    stats = tmp_path / "node.stats.json"
    env, fd = node_env
    starter = ComposedStarter(["--ros-args", "--params-file", str(PARAMS), "-p", f"stats_file:={stats}"], env=env,
                              log_dir=tmp_path, pass_fds=(fd,))
    try:
        sweep, analyzer = starter.start("sweep"), starter.start("analyzer")
        _wait_for_node("sweep", env, monkeypatch)
        _wait_for_node("analyzer", env, monkeypatch)
        assert sweep.pid == analyzer.pid == starter.proc.pid
        assert os.getsid(sweep.pid) == sweep.pid   # a session of its own, as a node process
        with pytest.raises(subprocess.TimeoutExpired):
            sweep.wait(0.2)
        sweep.send_signal(signal.SIGINT)
        assert sweep.wait(30) == 0 and analyzer.poll() is None and starter.proc.poll() is None
        assert "phase" in json.loads(stats.read_text())   # the sweep's own statistics (nodes/sweep.py)
        sweep.send_signal(signal.SIGINT)   # ended already: nothing is sent
    finally:
        starter.close()
    assert starter.proc.returncode == 0 and analyzer.returncode == 0
    assert "n_frfs" in json.loads(stats.read_text())   # the analyzer's, at the end of stdin (nodes/analyzer.py)


def test_a_killed_composed_process_ends_every_node_with_its_signal(tmp_path, node_env, monkeypatch):
    """SIGKILL reaches the process, which holds every node: each ends with -9, as a node process killed;
    a node asked for later fails at once with the process's log."""
    starter = _composed(tmp_path, node_env)
    try:
        nodes = [starter.start(name) for name in ("sweep", "analyzer")]
        _wait_for_node("analyzer", node_env[0], monkeypatch)
        nodes[0].send_signal(signal.SIGKILL)
        assert [node.wait(30) for node in nodes] == [-signal.SIGKILL] * 2
        late = starter.start("recorder")
        assert late.poll() == -signal.SIGKILL and late.log == tmp_path / COMPOSED_LOG
    finally:
        starter.close()


def test_a_node_the_composed_process_has_no_module_for_fails_with_a_reason(tmp_path, node_env):
    starter = _composed(tmp_path, node_env)
    try:
        node = starter.start("player_of_nothing")
        assert node.wait(60) == 1
    finally:
        starter.close()
    assert "the composed process cannot start player_of_nothing: error player_of_nothing no such node" in \
        (tmp_path / "player_of_nothing.log").read_text()


def _run_python(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_the_starter_loads_every_type_support_a_node_would_load_after_its_fork():
    """nodes/_forkserver.load_type_support, in a fresh Python that has imported the four node modules (as
    the starter has): before it no type support is loaded (what each forked node then did itself, with
    rosidl_generator_py's import); after it, that of every message, service and action class of
    the package and of rclpy's parameter events is, so a forked node creates its publishers with no import."""
    out = _run_python(
        "import sys, json\n"
        "from hdd_spindle_sim.nodes import _forkserver\n"
        "for name in _forkserver.NODE_MODULES:\n"
        "    __import__(f'hdd_spindle_sim.nodes.{name}')\n"
        "import hdd_spindle_sim.msg as m, hdd_spindle_sim.srv as s, hdd_spindle_sim.action as a\n"
        "from rcl_interfaces.msg import ParameterEvent\n"
        "types = [ParameterEvent] + [getattr(p, n) for p in (m, s, a) for n in dir(p) if n[:1].isupper()]\n"
        "before = sum(t._TYPE_SUPPORT is not None for t in types)\n"
        "generator = 'rosidl_generator_py' in sys.modules\n"
        "n = _forkserver.load_type_support()\n"
        "print(json.dumps([len(types), before, generator, n, [t.__name__ for t in types if t._TYPE_SUPPORT is None],\n"
        "                  'rosidl_generator_py' in sys.modules]))\n")
    n_types, before, generator_before, n_loaded, missing, generator_after = json.loads(out.splitlines()[-1])
    assert n_types >= 15   # the package's messages (12), services (2), action (1) and ParameterEvent
    assert (before, generator_before) == (0, False)
    assert missing == [] and generator_after and n_loaded >= n_types


def test_the_node_modules_leave_scipy_optimize_unimported():
    """The starter imports the four node modules before forking them; scipy.optimize (with the sparse,
    special and spatial packages it pulls in, about a sixth of those imports) is left to the fluid-
    bearing solve and the launcher's safe window, which import it when they run."""
    out = _run_python(
        "import sys\n"
        "from hdd_spindle_sim.nodes import _forkserver\n"
        "for name in _forkserver.NODE_MODULES:\n"
        "    __import__(f'hdd_spindle_sim.nodes.{name}')\n"
        "print(sorted(m for m in ('scipy.optimize', 'scipy.sparse', 'scipy.special') if m in sys.modules))\n")
    assert out.splitlines()[-1] == "[]"


def test_a_starter_spawned_before_the_run_forks_its_nodes_with_the_run_given_later(tmp_path, node_env, monkeypatch):
    """NodeStarter.spawn starts the imports before the run is known; setup gives it the run: a node forked
    after it runs with the setup's environment (found in the leased domain, which the spawn's had not),
    holds the descriptors passed with it (the lease), and the starter's stderr of before the setup is
    at the head of node_starter.log."""
    env, fd = node_env
    spawn_env = {k: v for k, v in env.items() if k not in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    starter = NodeStarter.spawn(dict(spawn_env, PYTHONWARNINGS="bogus"))   # a warning line as Python starts
    try:
        starter.setup(["--ros-args", "--params-file", str(PARAMS)], env=env, log_dir=tmp_path, pass_fds=(fd,))
        node = starter.start("sweep")
        _wait_for_node("sweep", env, monkeypatch)
        lease_file = os.readlink(f"/proc/self/fd/{fd}")
        held = [os.readlink(f"/proc/{node.pid}/fd/{n}") for n in os.listdir(f"/proc/{node.pid}/fd")]
        assert lease_file in held
        node.send_signal(signal.SIGINT)
        assert node.wait(30) == 0
    finally:
        starter.close()
    assert starter.proc.returncode == 0
    assert (tmp_path / STARTER_LOG).read_text().startswith("Invalid -W option ignored: invalid action: 'bogus'")


def test_a_spawned_starter_whose_run_is_refused_is_ended_at_once(tmp_path):
    """close() before setup (the prepare phase refused the run) kills the starter mid-import: nothing
    waits for its imports, and nothing is written."""
    starter = NodeStarter.spawn()
    t0 = time.monotonic()
    starter.close()
    assert time.monotonic() - t0 < 2.0 and starter.proc.returncode == -signal.SIGKILL
    assert list(tmp_path.iterdir()) == []


def test_a_spawned_starter_that_died_before_its_run_leaves_its_error_in_its_log(tmp_path, node_env):
    """A starter that could not even start (here: a Python home that does not exist) has died by the
    time it is given the run: its stderr is copied into node_starter.log, and a node asked for fails
    with that log as the reason."""
    env, fd = node_env
    starter = NodeStarter.spawn(dict(env, PYTHONHOME=str(tmp_path / "no-python-home")))
    try:
        starter.proc.wait(30)
        starter.setup(["--ros-args", "--params-file", str(PARAMS)], env=env, log_dir=tmp_path, pass_fds=(fd,))
        node = starter.start("sweep")
        assert node.wait(30) != 0 and node.log == tmp_path / STARTER_LOG
    finally:
        starter.close()
    assert "Python" in (tmp_path / STARTER_LOG).read_text()
