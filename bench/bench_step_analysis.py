"""Time one sweep step's analysis with the accurate default FRF settings and with the as-measured ones.

Run: ``python bench/bench_step_analysis.py [--repeat 5]``.

Per step the analyzer node estimates the FRF from its records (``estimate_frf``) and, with
``frf.modal_fit``, identifies every visible mode (``identify_step_modes``: the model's modes at the
step's speed, then one rational-fraction fit per group of modes). Both are timed side by side on
Example 2 records from ``SpindleSimulator`` at 7100 rpm (generation not timed): the default (three
0.5 s records) and the paper's as-measured setting (variant ``as_measured``: one 0.1 s record). The
ratio is what the longer records and the averages cost the analysis, beside the simulated time they
cost (15 times per step).
"""

from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hdd_spindle_sim.analysis import estimate_frf  # noqa: E402
from hdd_spindle_sim.analysis.spinup import frf_window  # noqa: E402
from hdd_spindle_sim.analysis.step_modes import identify_step_modes  # noqa: E402
from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.model.spindle import assemble_spindle  # noqa: E402
from hdd_spindle_sim.rig.simulator import impact_record  # noqa: E402
from hdd_spindle_sim.units import rpm_to_rad_s  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    speed = rpm_to_rad_s(7100.0)
    rows = []
    for name, extra in (("default (3 x 0.5 s)", []), ("as measured (1 x 0.1 s)", ["variant=as_measured"])):
        cfg = load_config(ROOT / "config" / "paper_example2.yaml", extra)
        model = assemble_spindle(cfg)
        n = cfg.sweep.impacts_per_step
        blocks = [impact_record(cfg.replace(seed=k), speed, cfg.sweep.record_length_s, model=model) for k in range(n)]
        force = np.stack([b.force_n for b in blocks])
        disp = np.stack([b.displacement_m for b in blocks])
        fs = cfg.vibrometer.sample_rate_hz

        def frf():
            return estimate_frf(force, disp, fs, estimator=cfg.frf.estimator, window=frf_window(cfg))

        est = frf()
        t_frf = min(timeit.repeat(frf, number=1, repeat=args.repeat))
        t_fit = min(timeit.repeat(lambda: identify_step_modes(model, 0, speed, est), number=1, repeat=args.repeat))
        rows.append((name, t_frf, t_fit))
    print("per-step analysis, Example 2 at 7100 rpm (best of", args.repeat, "runs; one process, same load)")
    print(f"{'setting':<26} {'FRF estimate [ms]':>18} {'modal fit [ms]':>15} {'total [ms]':>11}")
    for name, a, b in rows:
        print(f"{name:<26} {1e3 * a:18.2f} {1e3 * b:15.2f} {1e3 * (a + b):11.2f}")
    (_, a0, b0), (_, a1, b1) = rows
    print(f"ratio default / as measured: FRF {a0 / a1:.1f}x, modal fit {b0 / b1:.1f}x, total {(a0 + b0) / (a1 + b1):.1f}x")


if __name__ == "__main__":
    main()
