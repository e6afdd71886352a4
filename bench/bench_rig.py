"""Benchmark: the full Example 2 sweep (94 steps) through the rig graph with recording on, side by side
per starter and with the rig as it was before each of the last changes, one change undone per variant:
``defaults`` forks the nodes from one process that has done the imports (the launcher's default);
``composed`` runs all four in one process with one executor (nodes/_composed.py); ``runout`` and
``runout_composed`` are the 94-step runout sweep of Example 2 (``variant=runout``), forked and composed;
``exec`` starts every node as a ``python -m`` process of its own, each doing its imports (before the
node starter forked them); ``from_rest`` spins the spindle up from rest in the first step as well
(``sweep.start_at_speed=false``); ``no_plan`` has the sweep not plan a step ahead as well (a step's
impacts sent when a state shows the spindle settled, and 4096-sample blocks as before); ``one_by_one``
is the graph as it ran before that (1024-sample blocks, one impact command at a time); ``before`` has
the earlier FRF settings as well (the config's ``as_measured`` variant, one 0.1 s record per step,
and no per-step modal fit).

Prints, per variant, the real-time factor of the whole run and of the sweep phase, the wall time, the
CPU of each node process and each component's own work (as the nodes measure it), then the ratios.
Run: tools/env.sh python bench/bench_rig.py [--config FILE] [--variants defaults before] [--set k=v ...]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from hdd_spindle_sim.rig.launcher import run_rig

ROOT = Path(__file__).resolve().parents[1]
# name -> (config overrides, node parameters, run_rig keywords): the same config and seed
FROM_REST = "sweep.start_at_speed=false"
EXEC = {"start_nodes": "exec"}
ONE_BY_ONE = ([FROM_REST, "vibrometer.block_size=1024"], {"sweep": {"impact_series": False}}, EXEC)
VARIANTS = {
    "defaults": ([], {}, {}),
    # every node in one process, one executor (nodes/_composed.py)
    "composed": ([], {}, {"start_nodes": "composed"}),
    # the runout test of Example 2 (no hammer; each step records whole revolutions), 94 steps
    "runout": (["variant=runout"], {}, {}),
    "runout_composed": (["variant=runout"], {}, {"start_nodes": "composed"}),
    # a python -m process per node, each doing its own imports, as before the node starter
    "exec": ([], {}, EXEC),
    "from_rest": ([FROM_REST], {}, EXEC),
    # the graph before plan_ahead: 4096-sample blocks, a step's impacts sent once a state shows it settled
    "no_plan": ([FROM_REST, "vibrometer.block_size=4096"], {"sweep": {"plan_ahead": False}}, EXEC),
    "one_by_one": ONE_BY_ONE,
    "before": (["variant=as_measured", "frf.modal_fit=false", *ONE_BY_ONE[0]], *ONE_BY_ONE[1:]),
}


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def run_variant(name: str, config: str, overrides: list[str]) -> dict:
    extra, node_params, keywords = VARIANTS[name]
    out = tempfile.mkdtemp(prefix=f"bench_rig_{name}_")
    load = load_average()
    t0 = time.monotonic()
    result = run_rig(config, out, overrides=[*extra, *overrides], node_params=node_params, progress=False, **keywords)
    launcher_wall = time.monotonic() - t0
    stats = result.report["stats"]
    print(f"\n== {name}: {' '.join(extra) or 'config as is'} {node_params or ''} {keywords or ''}  (load average before: {load}, "
          f"after: {load_average()})")
    print(f"steps: {result.report['n_steps']} of {result.report['n_steps_planned']}  out: {out}")
    print(f"wall {stats['wall_s']:.2f} s (run_rig with report and plots {launcher_wall:.2f} s), simulated "
          f"{stats['sim_time_s']:.2f} s, real-time factor {stats['real_time_factor']:.2f}")
    print(f"start-up (processes, imports, discovery) {stats['startup_wall_s']:.2f} s; sweep {stats['sweep_wall_s']:.2f} s "
          f"wall -> sweep real-time factor {stats['sweep_real_time_factor']:.2f}")
    total_cpu = sum(stats["process_cpu_s"].values())
    print(f"CPU of the node processes (and the node starter's imports): {total_cpu:.2f} s on {os.cpu_count()} cores "
          f"({total_cpu / stats['wall_s']:.2f} cores busy on average), {total_cpu / stats['sim_time_s']:.3f} s "
          f"CPU per simulated second; {stats['n_blocks']} blocks")
    for proc, cpu in stats["process_cpu_s"].items():
        print(f"  process {proc:<11} {cpu:7.2f} s CPU")
    for part, share in stats["busy_share_of_cpu"].items():
        print(f"  {part:<11} own work {stats['busy_s'][part]:7.2f} s CPU = {100 * share:5.1f} % of all node CPU")
    return {"rtf": stats["real_time_factor"], "sweep_rtf": stats["sweep_real_time_factor"],
            "wall": launcher_wall, "cpu_per_sim_s": total_cpu / stats["sim_time_s"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "config" / "paper_example2.yaml"))
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--set", action="append", default=[], dest="overrides",
                        help="config override for every variant")
    args = parser.parse_args()
    results = {name: run_variant(name, args.config, args.overrides) for name in args.variants}
    print()
    for name, r in results.items():
        print(f"{name:<16} real-time factor {r['rtf']:6.2f} whole run, {r['sweep_rtf']:6.2f} sweep phase; "
              f"run_rig {r['wall']:6.2f} s; CPU per simulated second {r['cpu_per_sim_s']:.3f} s")
    if len(results) > 1:
        base, *others = args.variants
        print()
        for other in others:
            a, b = results[base], results[other]
            print(f"{base} / {other}: real-time factor x{a['rtf'] / b['rtf']:.2f} (whole run), "
                  f"x{a['sweep_rtf'] / b['sweep_rtf']:.2f} (sweep phase); wall time x{a['wall'] / b['wall']:.2f}; "
                  f"CPU per simulated second x{a['cpu_per_sim_s'] / b['cpu_per_sim_s']:.2f}")


if __name__ == "__main__":
    main()
