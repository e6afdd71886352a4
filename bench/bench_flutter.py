"""Cost of disk flutter on the rig simulator, measured side by side in one run.

Example 2's runout variant at 7200 rpm (no ROS, ``SpindleSimulator`` alone, 8192-sample blocks as the
rig publishes them): the same simulated seconds without flutter and with the README's flutter (a
60-deg sector at the rim of each of the 3 disks, 200-4000 Hz). Without flutter every block at one
speed is the stepper's closed form; with it the flutter's own stepper runs the per-sample modal
recursion (one input per disk). Prints the simulated seconds per wall second of each and their ratio,
the best of ``REPEAT`` runs, the two interleaved, and the flutter channel's set-up time (its force
table and its load directions, once per run).

Run: tools/env.sh python bench/bench_flutter.py   (prints a table; numbers go to BENCHMARKS.md)
"""

from __future__ import annotations

import time
from pathlib import Path

from hdd_spindle_sim.threads import default_to_single_thread

default_to_single_thread()   # one BLAS thread, as hdd-spindle-rig runs (unless set); before numpy loads

from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.rig.simulator import SpindleSimulator  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REPEAT = 3
SIMULATED_S = 8.0
BASE = ["variant=runout", "sweep.start_speed_rpm=7200", "sweep.start_at_speed=true"]
FLUTTER = ["disk_flutter.psd_n2_per_hz=1e-12", "disk_flutter.sector_deg=60", "disk_flutter.angle_deg=30",
           "disk_flutter.inner_radius_m=0.03"]


def run(overrides: list[str]) -> tuple[float, float]:
    """(set-up wall time [s], simulated seconds per wall second) of one run."""
    cfg = load_config(ROOT / "config" / "paper_example2.yaml", [*BASE, *overrides])
    t0 = time.perf_counter()
    sim = SpindleSimulator(cfg)
    t1 = time.perf_counter()
    n_blocks = int(SIMULATED_S * sim.sample_rate_hz) // 8192
    for _ in range(n_blocks):
        sim.advance(8192)
    return t1 - t0, n_blocks * 8192 / sim.sample_rate_hz / (time.perf_counter() - t1)


def main() -> None:
    best = {"without flutter": (float("inf"), 0.0), "with flutter": (float("inf"), 0.0)}
    for _ in range(REPEAT):
        for name, overrides in (("without flutter", []), ("with flutter", FLUTTER)):
            setup, speed = run(overrides)
            best[name] = (min(best[name][0], setup), max(best[name][1], speed))
    print(f"Example 2 runout variant, 7200 rpm, {SIMULATED_S:g} s simulated in 8192-sample blocks, best of {REPEAT}")
    print(f"{'case':<18} {'set-up [s]':>11} {'simulated s per wall s':>23}")
    for name, (setup, speed) in best.items():
        print(f"{name:<18} {setup:11.3f} {speed:23.1f}")
    print(f"ratio (without / with flutter): {best['without flutter'][1] / best['with flutter'][1]:.1f}")


if __name__ == "__main__":
    main()
