"""Time the offline analysis of an Example-1-like spin-up, with our FRF estimator and with pyFRF's.

Run: ``python bench/bench_analysis.py [--step-rpm 100] [--record-s 0.5] [--repeat 3]``.

Records: ``config/paper_example1.yaml`` simulated by ``SpindleSimulator`` (no ROS), one 0.1 N impact
per speed, 0-11700 rpm, ``--record-s`` per record at 16384 Hz (generation is timed separately and
not part of the comparison). Two things are timed, each side by side:

1. **per-record FRF estimation**: ``estimate_frf`` (H1, rectangular) vs ``pyFRF.FRF(...).get_FRF()``
   (H1, ``window="none"``) on the same records; the two are checked to agree first;
2. **complete offline analysis**: per-record FRFs -> ``build_waterfall`` -> ``track_modes`` (peaks,
   tracks, model labels) -> one ``fit_poles`` per track point; once with each FRF backend (pyFRF
   has no waterfall, tracking or fit, so those stages are ours in both columns).
"""

from __future__ import annotations

import argparse
import sys
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hdd_spindle_sim.analysis import FrfEstimate, estimate_frf  # noqa: E402
from hdd_spindle_sim.analysis.modal_fit import fit_poles  # noqa: E402
from hdd_spindle_sim.analysis.mode_tracking import track_modes  # noqa: E402
from hdd_spindle_sim.analysis.waterfall import build_waterfall  # noqa: E402
from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.model.spindle import assemble_spindle  # noqa: E402
from hdd_spindle_sim.rig.simulator import impact_record  # noqa: E402
from hdd_spindle_sim.units import rpm_to_rad_s  # noqa: E402


def make_records(step_rpm: float, record_s: float):
    cfg = load_config(ROOT / "config/paper_example1.yaml")
    model = assemble_spindle(cfg)
    speeds = rpm_to_rad_s(np.arange(0.0, 11700.0 + 1e-9, step_rpm))
    force, disp = [], []
    for s in speeds:
        blk = impact_record(cfg, s, record_s, model=model)
        force.append(blk.force_n)
        disp.append(blk.displacement_m)
    return model, speeds, np.array(force), np.array(disp), cfg.vibrometer.sample_rate_hz


def ours(force, disp, fs):
    return [estimate_frf(x, y, fs) for x, y in zip(force, disp)]


def theirs(pyFRF, force, disp, fs):
    out = []
    for x, y in zip(force, disp):
        frf = pyFRF.FRF(int(fs), x, y, exc_type="f", resp_type="d", window="none")   # pyFRF wants an int
        h = frf.get_FRF(frf_estimator="H1")
        out.append(FrfEstimate(frequency_hz=frf.get_f_axis(), H=h.reshape(1, 1, -1),
                               coherence=np.ones((1, 1, h.size)), n_averages=1, estimator="H1"))
    return out


def analysis(model, speeds, estimates):
    wf = build_waterfall(zip(speeds, estimates)).band(0.0, 2000.0)
    tracks = track_modes(wf, model, prominence_db=4.0, max_jump_hz=25.0, min_frequency_hz=300.0,
                         max_frequency_hz=1950.0, min_track_length=4)
    n_fit = 0
    for t in tracks:
        for s, f in zip(t.speed_rad_s, t.frequency_hz):
            i = int(np.searchsorted(wf.speed_rad_s, s))
            try:
                fit_poles(wf.frequency_hz, wf.H[i], band_hz=(f - 6.0, f + 6.0))
                n_fit += 1
            except Exception:
                pass
    return len(tracks), n_fit


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step-rpm", type=float, default=100.0)
    parser.add_argument("--record-s", type=float, default=0.5)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    model, speeds, force, disp, fs = make_records(args.step_rpm, args.record_s)
    n = len(speeds)
    print(f"records: {n} speeds x {force.shape[1]} samples at {fs:g} Hz (generated in "
          f"{time.perf_counter() - t0:.1f} s, not timed below)")
    try:
        import pyFRF
    except ImportError:
        pyFRF = None
    t_ours = min(timeit.repeat(lambda: ours(force, disp, fs), number=1, repeat=args.repeat))
    t_full_ours = min(timeit.repeat(lambda: analysis(model, speeds, ours(force, disp, fs)), number=1,
                                    repeat=args.repeat))
    n_tracks, n_fit = analysis(model, speeds, ours(force, disp, fs))
    print(f"analysis: {n_tracks} tracks, {n_fit} pole fits")
    print(f"{'':>34}{'hdd_spindle_sim':>18}{'pyFRF':>14}{'ratio pyFRF/ours':>18}")
    if pyFRF is None:
        print(f"{'FRF per record [ms]':>34}{t_ours / n * 1e3:18.3f}{'not installed':>14}")
        print(f"{'complete analysis [s]':>34}{t_full_ours:18.2f}{'not installed':>14}")
        return
    h_ours = ours(force[:3], disp[:3], fs)
    h_theirs = theirs(pyFRF, force[:3], disp[:3], fs)
    err = max(float(np.max(np.abs(b.H[0, 0, 1:] / a.H[0, 0, 1:] - 1))) for a, b in zip(h_ours, h_theirs))
    t_theirs = min(timeit.repeat(lambda: theirs(pyFRF, force, disp, fs), number=1, repeat=args.repeat))
    t_full_theirs = min(timeit.repeat(lambda: analysis(model, speeds, theirs(pyFRF, force, disp, fs)),
                                      number=1, repeat=args.repeat))
    print(f"{'FRF per record [ms]':>34}{t_ours / n * 1e3:18.3f}{t_theirs / n * 1e3:14.3f}"
          f"{t_theirs / t_ours:18.2f}")
    print(f"{'complete analysis [s]':>34}{t_full_ours:18.2f}{t_full_theirs:14.2f}{t_full_theirs / t_full_ours:18.2f}")
    print(f"agreement: max |H_pyFRF / H_ours - 1| = {err:.1e} (first 3 records, 0 Hz line excluded)")


if __name__ == "__main__":
    main()
