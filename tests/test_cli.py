"""The hdd-spindle-rig CLI: model commands, JSON fields with units, PNGs, and one-line errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hdd_spindle_sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
EX1 = str(ROOT / "config" / "paper_example1.yaml")
EX2 = str(ROOT / "config" / "paper_example2.yaml")


def run_json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_bearing_json_has_paper_lines(capsys):
    """Reference: Yang & Chen Sec. 6.2 (340, 553, 521, 645 Hz at 6400 rpm)."""
    out = run_json(capsys, "bearing", EX2, "--rpm", "6400")
    got = {row["name"]: row["frequency_hz"] for row in out["lines"]}
    for name, ref in (("outer_backward", 340), ("outer_forward", 553), ("ball_backward", 521), ("ball_forward", 645)):
        assert abs(got[name] - ref) < 1.0
    assert out["speed_rpm"] == 6400.0


def test_modes_json_and_fixed_hub(capsys):
    """Reference: the exact Bessel solution of the clamped-free annular plate (tests/exact_plate.py):
    with --fixed-hub at rest every disk mode sits on it; with the hub on its bearings the unbalanced
    (0,0) and (0,1) modes drop below it (bearing compliance) and the balanced ones stay on it."""
    from exact_plate import clamped_free_frequencies_hz

    from hdd_spindle_sim.config import load_config

    disk = load_config(EX1).disk
    exact = {n: clamped_free_frequencies_hz(n, disk.inner_radius_m, disk.outer_radius_m, disk.youngs_modulus_pa,
                                            disk.poisson_ratio, disk.density_kg_m3, disk.thickness_m, 1)[0]
             for n in range(4)}
    fixed = run_json(capsys, "modes", EX1, "--rpm", "0", "--fixed-hub")
    assert len(fixed["modes"]) == 4 * (1 + 2 * 3)   # 4 disks x (0,0) + 2 x (0,1)..(0,3)
    for m in fixed["modes"]:
        n = int(m["label"][3])
        assert m["frequency_hz"] == pytest.approx(exact[n], rel=1e-4), m
    free = run_json(capsys, "modes", EX1, "--rpm", "0")
    for m in free["modes"]:
        if m["label"].startswith("(0,"):
            n = int(m["label"][3])
            if "unbalanced" in m["label"]:
                assert m["frequency_hz"] < 0.995 * exact[n], m
            else:
                assert m["frequency_hz"] == pytest.approx(exact[n], rel=1e-4), m


def test_campbell_and_frf_write_pngs(capsys, tmp_path):
    png = tmp_path / "c.png"
    out = run_json(capsys, "campbell", EX1, "--rpm", "0:11700:2925", "--png", str(png))
    assert len(out["speed_rpm"]) == 5 and png.stat().st_size > 10000
    png2 = tmp_path / "f.png"
    out = run_json(capsys, "frf", EX1, "--rpm", "5000", "--png", str(png2), "--n-freq", "200")
    assert len(out["magnitude_m_per_n"]) == 200 and png2.read_bytes()[:4] == b"\x89PNG"


def test_set_overrides_a_field(capsys):
    """Reference: the rigid-body lateral mode of the rotor on its two bearings, f = sqrt(2 k / m) / (2 pi)
    with m the hub plus the disks (disks are rigid in their plane), at the stiffness --set gives."""
    from hdd_spindle_sim.config import load_config

    cfg = load_config(EX1)
    disk = cfg.disk
    disk_mass = disk.density_kg_m3 * disk.thickness_m * np.pi * (disk.outer_radius_m**2 - disk.inner_radius_m**2)
    mass = cfg.hub.mass_kg + cfg.stack.n_disks * disk_mass
    for k_n_m in (1e7, 3e7):
        out = run_json(capsys, "modes", EX1, "--rpm", "0", "--set", f"bearings.radial_stiffness_n_m={k_n_m:g}")
        lateral = [m["frequency_hz"] for m in out["modes"] if m["label"] == "lateral"]
        assert lateral == pytest.approx([np.sqrt(2 * k_n_m / mass) / (2 * np.pi)] * 2, rel=1e-3)


@pytest.mark.parametrize("argv,message", [
    (["modes", EX1, "--rpm", "-5"], "hdd-spindle-rig: error: --rpm='-5': must be a number of rev/min >= 0"),
    (["campbell", EX1, "--rpm", "0:100"], "hdd-spindle-rig: error: --rpm='0:100': must be START:STOP:STEP"),
    (["modes", EX1, "--rpm", "10", "--set", "bearings.contact_angle_deg=95"],
     "hdd-spindle-rig: error: bearings.contact_angle_deg=95: must be > 0 and < 90"),
    (["frf", EX1, "--rpm", "10", "--n-freq", "0"], "hdd-spindle-rig: error: --n-freq='0': must be > 0"),
    (["modes", "/nonexistent.yaml", "--rpm", "10"], "hdd-spindle-rig: error: config file '/nonexistent.yaml': not found"),
    (["run", EX1, "--out", "/tmp/never-written", "--ros-domain-id", "300"],
     "hdd-spindle-rig: error: --ros-domain-id='300': must be a whole number in 0..232"),
    (["run", EX1, "--out", "/tmp/never-written", "--ros-domain-id", "x1"],
     "hdd-spindle-rig: error: --ros-domain-id='x1': must be a whole number in 0..232"),
    (["run", EX1, "--out", "/tmp/never-written", "--nodes", "threads"],
     "hdd-spindle-rig: error: --nodes='threads': must be one of fork, exec, composed"),
])
def test_user_errors_are_one_line_without_traceback(argv, message):
    proc = subprocess.run([sys.executable, "-m", "hdd_spindle_sim", *argv], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith(message)
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def _files(tmp_path):
    """Inputs of the cases below: a binary file as CONFIG, an empty YAML, a section that is a number,
    and a regular file where an output directory should be."""
    (tmp_path / "binary.yaml").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "empty.yaml").write_text("# only a comment\n")
    (tmp_path / "stack3.yaml").write_text("stack: 3\n")
    (tmp_path / "file").write_text("x")


@pytest.mark.parametrize("argv,message", [
    (["modes", "{t}/binary.yaml", "--rpm", "10"],
     "config file '{t}/binary.yaml': not a text file (byte 128 is not UTF-8); must be a YAML file"),
    (["modes", "{t}/empty.yaml", "--rpm", "10"], "config file '{t}/empty.yaml': is empty; must be a YAML mapping"),
    (["modes", "{t}/stack3.yaml", "--rpm", "10", "--set", "stack.n_disks=2"],
     "stack=3: must be a mapping of keys to values (--set 'stack.n_disks=2' sets a key in it)"),
    (["modes", EX1, "--rpm", "10", "--set", "name=[1,2]"], "name=[1, 2]: must be a text"),
    (["frf", EX1, "--rpm", "10", "--png", "/proc/nope/f.png"], "--png='/proc/nope/f.png': not writable: "),
    (["frf", EX1, "--rpm", "10", "--png", "{t}/file/f.png"],
     "--png='{t}/file/f.png': not writable: '{t}/file' is not a directory"),
    (["frf", EX1, "--rpm", "10", "--png", "{t}"], "--png='{t}': is a directory; must name a file"),
    (["campbell", EX1, "--rpm", "0:1e300:1e-300"], "--rpm='0:1e300:1e-300': gives too many speeds; at most 100000"),
    (["campbell", EX1, "--rpm", "0:1e6:1"], "--rpm='0:1e6:1': gives 1e+06 speeds; at most 100000"),
    (["frf", EX1, "--rpm", "10", "--n-freq", "100000000"], "--n-freq='100000000': must be > 0 and <= 100000"),
    (["analyze", "{t}/no_bag", "--out", "{t}/file/out"],
     "--out='{t}/file/out': not writable: '{t}/file' is not a directory"),
    (["run", EX1, "--out", "/proc/nope"], "--out='/proc/nope': not writable: "),
])
def test_more_user_errors_are_one_line_and_write_nothing(tmp_path, argv, message):
    """Each of these bad inputs used to give a traceback (UnicodeDecodeError, TypeError, FileNotFoundError,
    OverflowError, NotADirectoryError), ran for minutes (--n-freq), said "0.00 MB free" (/proc) or was
    accepted (empty YAML, a list as name). Reference: the README's promise, one line naming the field, the
    value and what is allowed, exit 2; and the output tree is left as it was."""
    _files(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    argv = [a.replace("{t}", str(tmp_path)) for a in argv]
    proc = subprocess.run([sys.executable, "-m", "hdd_spindle_sim", *argv], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("hdd-spindle-rig: error: " + message.replace("{t}", str(tmp_path))), proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def _children() -> list[int]:
    """This process's child pids (every thread's, /proc/PID/task/*/children)."""
    tasks = Path(f"/proc/{os.getpid()}/task")
    return [int(pid) for task in tasks.iterdir() for pid in (task / "children").read_text().split()]


@pytest.mark.parametrize("extra", [[], ["--nodes", "exec"], ["--nodes", "threads"]])
def test_run_refused_before_its_nodes_leaves_no_node_starter(tmp_path, capsys, extra):
    """``run`` spawns the fork starter before its own imports (the package's main); a run refused on
    its config (or on --nodes) exits 2 with one line and leaves no starter process and no output."""
    pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
    before = set(_children())
    code = main(["run", EX2, "--set", "sweep.stop_speed_rpm=-5", "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("hdd-spindle-rig: error: "), err
    assert set(_children()) <= before and not (tmp_path / "out").exists()


def test_the_run_guess_ahead_of_the_parser():
    """Which command lines the package's main spawns the fork starter for, before the parser decides."""
    from hdd_spindle_sim.cli import _wants_fork_starter

    assert _wants_fork_starter(["run", "c.yaml", "--out", "o"])
    assert _wants_fork_starter(["run", "c.yaml", "--nodes", "fork"]) and _wants_fork_starter(["run", "--nodes=fork"])
    assert not any(_wants_fork_starter(a) for a in (["run", "--nodes", "exec"], ["run", "--nodes=composed"],
                                                     ["run", "--help"], ["modes", "c.yaml"], [], ["run", "--nodes"]))
