"""Tests of hdd_spindle_sim.io.rerun_log.

Reference: ``rerun rrd verify`` (rerun-sdk's CLI) accepts only an .rrd with its footer (docs/ros_notes.md).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from hdd_spindle_sim.errors import SpindleSimError

rr = pytest.importorskip("rerun")
from hdd_spindle_sim.io import rerun_log as rl  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
RERUN_CLI = shutil.which("rerun", path=os.path.dirname(sys.executable)) or shutil.which("rerun")
ENV = dict(os.environ, RERUN_ANALYTICS="0",
           PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))


def _verify(path: Path) -> subprocess.CompletedProcess:
    if RERUN_CLI is None:
        pytest.skip("rerun CLI not found beside the interpreter or on PATH")
    return subprocess.run([RERUN_CLI, "rrd", "verify", str(path)], capture_output=True, text=True,
                          env=ENV, timeout=120)


LOG_ALL = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from hdd_spindle_sim.io import rerun_log as rl
    rec = rl.open_recording(sys.argv[1], "hdd_spindle_sim", "test-run")
    f = np.linspace(0.0, 2000.0, 256)
    H = 1e-6 / (1 - (f / 700.0) ** 2 + 0.02j * f / 700.0)
    rl.log_samples(rec, "/ldv/displacement_m", 0.0, 51200.0, np.sin(np.arange(4096) / 30.0) * 1e-6)
    rl.log_scalar(rec, "/spindle/speed_rad_s", 0.1, 500.0)
    rl.log_frf(rec, "/frf/step_0", 500.0, f, H, np.full(f.size, 0.95), time_s=0.1)
    speeds = np.linspace(0.0, 1000.0, 12)
    rl.log_waterfall(rec, "/waterfall", speeds, f, np.abs(H)[None, :].repeat(12, axis=0))
    rl.log_campbell(rec, "/campbell", speeds, np.outer(np.ones(12), [600.0, 700.0]), ["(0,1)", "(1,1)B"])
    if sys.argv[2] == "close":
        rl.close_recording(rec)
        rl.close_recording(rec)  # idempotent
    else:
        print("ready", flush=True)
        t = 0.2
        while True:
            rl.log_samples(rec, "/ldv/displacement_m", t, 51200.0, np.random.randn(512) * 1e-9)
            t += 0.01
            time.sleep(0.005)
    """
)


def _run(path: Path, mode: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", LOG_ALL, str(path), mode], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV)


def test_log_functions_write_verifiable_rrd(tmp_path):
    path = tmp_path / "all.rrd"
    proc = _run(path, "close")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    result = _verify(path)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("sig, verifies", [(signal.SIGTERM, True), (signal.SIGKILL, False)])
def test_killed_writer(tmp_path, sig, verifies):
    """SIGTERM: the handler's SystemExit lets the atexit hook write the footer (verifies). SIGKILL: no footer."""
    path = tmp_path / f"killed_{sig.name}.rrd"
    proc = _run(path, "loop")
    assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
    time.sleep(0.5)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    if sig == signal.SIGTERM:
        assert proc.returncode == 128 + signal.SIGTERM
    result = _verify(path)
    assert (result.returncode == 0) == verifies, result.stderr


LOCK = textwrap.dedent(
    """
    import signal, sys, time
    import rerun as rr
    from hdd_spindle_sim.io import rerun_log as rl
    rec = rl.open_recording(sys.argv[1], "hdd_spindle_sim", "test-lock", blueprint=None)
    rec.log("/x", rr.Scalars(1.0))
    print("ready", flush=True)
    # SIGTERM while this thread holds the module's lock, as inside open_recording/close_recording
    with rl._lock:
        signal.raise_signal(signal.SIGTERM)   # the handler runs here, on the lock holder's thread
        time.sleep(5)
    print("not reached", flush=True)
    """
)


def test_sigterm_while_lock_held(tmp_path):
    """SIGTERM arriving while the main thread holds the (non-reentrant) lock: no deadlock, a valid file.

    The old handler took the lock itself and flushed inside the handler: it hung here forever. The
    handler now raises SystemExit(143), the with-block releases the lock and the atexit hook closes
    the recording.
    """
    path = tmp_path / "lock.rrd"
    proc = subprocess.Popen([sys.executable, "-c", LOCK, str(path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV)
    assert proc.stdout.readline().strip() == "ready", proc.stderr.read()   # start-up is not timed
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("SIGTERM handler deadlocked on the recording lock")
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "not reached" not in out
    assert _verify(path).returncode == 0


def test_sigterm_ignored_stays_ignored(tmp_path):
    """A process that ignores SIGTERM keeps ignoring it after open_recording (the hook does not override it)."""
    code = textwrap.dedent("""
        import signal, sys
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        from hdd_spindle_sim.io import rerun_log as rl
        rec = rl.open_recording(sys.argv[1])
        signal.raise_signal(signal.SIGTERM)
        print("alive", flush=True)
    """)
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "ign.rrd")], capture_output=True, text=True,
                          env=ENV, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "alive", proc.stderr


def test_shape_errors(tmp_path):
    rec = rr.RecordingStream("hdd_spindle_sim_test")
    rec.save(tmp_path / "x.rrd")
    with pytest.raises(SpindleSimError, match=r"values.shape=\(2, 2\): expected \(n,\)"):
        rl.log_samples(rec, "/x", 0.0, 10.0, np.zeros((2, 2)))
    with pytest.raises(SpindleSimError, match="sample_rate_hz=0"):
        rl.log_samples(rec, "/x", 0.0, 0, np.zeros(3))
    with pytest.raises(SpindleSimError, match=r"H.shape=\(3,\)"):
        rl.log_frf(rec, "/frf", 1.0, np.zeros(4), np.zeros(3))
    with pytest.raises(SpindleSimError, match=r"magnitude.shape=\(2, 3\)"):
        rl.log_waterfall(rec, "/w", np.zeros(3), np.zeros(2), np.zeros((2, 3)))
    with pytest.raises(SpindleSimError, match=r"len\(labels\)=1"):
        rl.log_campbell(rec, "/c", np.zeros(2), np.zeros((2, 2)), ["a"])
    rl.close_recording(rec)
    rl.close_recording(rec)
    with pytest.raises(SpindleSimError, match="directory does not exist"):
        rl.open_recording(tmp_path / "missing" / "x.rrd")


def test_magnitude_db():
    np.testing.assert_allclose(rl.magnitude_db([1.0, 10.0, 1j * 0.1]), [0.0, 20.0, -20.0])
