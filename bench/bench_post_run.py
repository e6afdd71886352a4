"""Benchmark: the main job's post-run phase (``launcher.post_run``: from the nodes' stop to the report,
the PNGs and ``rig.rrd``) on a finished run, side by side with the phase as it was before:

- ``now``: as the launcher runs it. The recorder closed the bag, so the FRFs and modal fits are read
  through the bag's indexes (io/bag/indexed.py), and so is the .rrd export's bag; the export process
  gets the model part of its view (Campbell branches, safe window) from the launcher's model work on
  its stdin; it imports neither matplotlib (its colours are stored tables) nor scipy.optimize.
- ``before``: the same code with three of those choices undone: the launcher's read of the bag
  linear (``closed=False``), the export computing its own model plots, and its process importing
  matplotlib, scipy.optimize and scipy.interpolate up front as it did. Not undone (so not in the
  ratio): the export's own read through the indexes (about 0.1 s) and the report's one eigenproblem
  per step instead of two (about 0.3 s).

The finished run is a copy of ``RUN`` (a main-job output directory: ``bag/``, ``logs/``,
``params.yaml``); each repeat runs ``before`` and ``now`` one after the other, and the results are
checked equal (report.json, report.md and the PNGs byte for byte; the .rrd by ``rerun rrd compare
--unordered`` when the rerun CLI is found). Prints per run the wall time of post_run, the CPU of the launcher's process and of the export's
(less sensitive to other load than the wall time), when its own path (report, plots) was done and
how long it then waited for the export, then the ratios.
Run: tools/env.sh python bench/bench_post_run.py RUN [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hdd_spindle_sim.threads import SINGLE_THREAD_ENV, default_to_single_thread

default_to_single_thread()   # before numpy loads OpenBLAS, as the CLI does

from hdd_spindle_sim.rig import launcher  # noqa: E402
from hdd_spindle_sim.rig import rerun_export  # noqa: E402
from hdd_spindle_sim.rig.replay import bag_config  # noqa: E402
from hdd_spindle_sim.rig.supervisor import Supervision, read_json  # noqa: E402

EAGER = "import matplotlib, scipy.optimize, scipy.interpolate, runpy; " \
        f"runpy.run_module({rerun_export.EXPORT_MODULE!r}, run_name='__main__')"
FILES = ("report.json", "report.md", "waterfall.png", "modes.png", "campbell.png")


class _Lease:
    domain_id = 0

    def release(self) -> None:
        pass


def _before_export(out: Path, *, closed: bool = False) -> subprocess.Popen | None:
    """The export as before: its own model plots, matplotlib and scipy.optimize imported up front."""
    log = open(out / "logs" / "rerun_export.log", "w", encoding="utf-8")
    try:
        cmd = [sys.executable, "-c", EAGER, str(out / "bag"), str(out / "rig.rrd")] + (["--closed"] if closed else [])
        return subprocess.Popen(cmd, stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env={**os.environ, **SINGLE_THREAD_ENV})
    finally:
        log.close()


def run_variant(name: str, run_dir: Path, out: Path) -> dict[str, float]:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    for part in ("bag", "logs"):
        shutil.copytree(run_dir / part, out / part)
    shutil.copy(run_dir / "params.yaml", out / "params.yaml")
    config = bag_config(out / "bag")
    setup = launcher.RunSetup(config=config, out=out, node_args=[], env={}, lease=_Lease(), start_nodes="fork",
                              respawn=(), stall_timeout_s=10.0)
    run = Supervision(status="ok", message="", last_status=read_json(out / "logs" / "status.json"),
                      exit_codes={node: 0 for node in launcher.NODES}, restarts={}, t_start=0.0, t_first_status=1.0,
                      t_end=2.0, starter_cpu_s=None)
    times: dict[str, float] = {}
    finish, start, collect = launcher.finish_rrd_export, launcher.start_rrd_export, launcher.collect_results
    t0 = time.monotonic()

    def timed_finish(proc, where, *, kill=False):
        times["own_path_s"] = time.monotonic() - t0
        finish(proc, where, kill=kill)

    launcher.finish_rrd_export = timed_finish
    if name == "before":
        launcher.start_rrd_export = _before_export
        launcher.collect_results = lambda *a, **k: collect(*a, **{**k, "closed": False})
    try:
        t0 = time.monotonic()
        cpu0 = time.process_time()
        child0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        result = launcher.post_run(setup, run, rrd=True)
        times["wall_s"] = time.monotonic() - t0
        times["cpu_s"] = time.process_time() - cpu0
        child = resource.getrusage(resource.RUSAGE_CHILDREN)   # the export process, waited for by post_run
        times["export_cpu_s"] = child.ru_utime + child.ru_stime - child0.ru_utime - child0.ru_stime
    finally:
        launcher.finish_rrd_export, launcher.start_rrd_export, launcher.collect_results = finish, start, collect
    assert result.exit_status == "ok" and (out / "rig.rrd").is_file(), (name, result.message)
    times["export_wait_s"] = times["wall_s"] - times["own_path_s"]
    return times


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def same_outputs(a: Path, b: Path) -> str:
    """'' if the two outputs are the same, else what differs."""
    diff = [f for f in FILES if f != "report.json" and (a / f).read_bytes() != (b / f).read_bytes()]
    # report.json's stats.process_age_at_start_s is this bench process's age against a made-up clock start
    # (the Supervision here starts at 0): it differs from call to call; everything else must not
    reports = [json.loads((d / "report.json").read_text()) for d in (a, b)]
    for r in reports:
        r["stats"].pop("process_age_at_start_s", None)
    diff += [] if reports[0] == reports[1] else ["report.json"]
    cli = shutil.which("rerun", path=str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""))
    if cli is not None:
        same = subprocess.run([cli, "rrd", "compare", "--unordered", str(a / "rig.rrd"), str(b / "rig.rrd")],
                              capture_output=True).returncode == 0
        diff += [] if same else ["rig.rrd"]
    return ", ".join(diff)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished main-job output directory (bag/, logs/, params.yaml)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_post_run_"))
    rows: dict[str, list[dict[str, float]]] = {"before": [], "now": []}
    for i in range(args.repeats):
        for name in rows:
            load = load_average()
            t = run_variant(name, args.run, work / name)
            rows[name].append(t)
            print(f"repeat {i + 1} {name:<6} post_run {t['wall_s']:6.2f} s wall, CPU {t['cpu_s']:.2f} s in the "
                  f"launcher process + {t['export_cpu_s']:.2f} s in the export's; its own path done at "
                  f"{t['own_path_s']:5.2f} s, then waited {t['export_wait_s']:5.2f} s for the .rrd export  "
                  f"(load average {load})")
        differs = same_outputs(work / "before", work / "now")
        print(f"repeat {i + 1}: outputs {'the same' if not differs else 'DIFFER: ' + differs}")
    print()
    for name, ts in rows.items():
        walls = sorted(t["wall_s"] for t in ts)
        cpus = sorted(t["cpu_s"] + t["export_cpu_s"] for t in ts)
        print(f"{name:<6} post_run wall {walls[0]:.2f}-{walls[-1]:.2f} s (median {walls[len(walls) // 2]:.2f}); "
              f"CPU of both processes {cpus[0]:.2f}-{cpus[-1]:.2f} s (median {cpus[len(cpus) // 2]:.2f})")
    for what, key in (("wall", lambda t: t["wall_s"]), ("CPU", lambda t: t["cpu_s"] + t["export_cpu_s"])):
        ratio = [key(b) / key(n) for b, n in zip(rows["before"], rows["now"])]
        print(f"before / now, {what}, per repeat: " + ", ".join(f"x{r:.2f}" for r in ratio))
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
