"""Time hdd_spindle_sim.analysis.estimate_frf against pyFRF 1.5.0 on the same impact records.

Run: ``python bench/bench_frf_estimate.py [--n-records 100] [--n-samples 8192]``. Prints the time
per impact record of each, side by side, and the ratio pyFRF / ours. Records: half-sine hammer
pulses (0.6 ms, 25.6 kHz) through an SDOF receptance (400 Hz, zeta = 0.02), built in the
frequency domain, with white noise on both channels. Both compute H1 with the same exponential
window on force and response (where pyFRF's amplitude is right; see
tests/analysis/test_frf_estimate.py), and both results are checked to agree before timing.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

from hdd_spindle_sim.analysis import ImpactWindow, estimate_frf


def make_records(n_records: int, n_samples: int, fs_hz: float, seed: int = 1):
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) / fs_hz
    pulse_s, t0 = 6e-4, 64 / fs_hz
    shape = np.where((t >= t0) & (t <= t0 + pulse_s), np.sin(np.pi * (t - t0) / pulse_s), 0.0)
    m, fn, zeta = 0.02, 400.0, 0.02
    k = m * (2 * np.pi * fn) ** 2
    w = 2 * np.pi * np.fft.rfftfreq(n_samples, 1 / fs_hz)
    H = 1 / (k - m * w**2 + 2j * zeta * np.sqrt(k * m) * w)
    amps = rng.uniform(6, 14, n_records)[:, None]
    force = amps * shape
    resp = np.fft.irfft(H * np.fft.rfft(force, axis=-1), n_samples, axis=-1)
    force = force + rng.normal(0, 0.05, force.shape)
    resp = resp + rng.normal(0, 1e-7, resp.shape)
    return force, resp


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-records", type=int, default=100)
    parser.add_argument("--n-samples", type=int, default=8192)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)
    fs_hz = 25600
    force, resp = make_records(args.n_records, args.n_samples, fs_hz)
    end_value = 0.01
    tau_s = (args.n_samples - 1) / fs_hz / np.log(1 / end_value)
    window = ImpactWindow(exponential_tau_s=tau_s)

    def ours():
        return estimate_frf(force, resp, fs_hz, estimator="H1", window=window).H

    try:
        import pyFRF
    except ImportError:
        pyFRF = None

    def theirs():
        frf = pyFRF.FRF(fs_hz, force, resp, exc_type="f", resp_type="d",
                        window=(f"exponential:{end_value}", f"exponential:{end_value}"))
        return frf.get_FRF(frf_estimator="H1")

    n = args.n_records
    t_ours = min(timeit.repeat(ours, number=1, repeat=args.repeat)) / n
    print(f"records: {n} x {args.n_samples} samples at {fs_hz} Hz, H1, exponential window")
    print(f"{'':>24}{'us/record':>12}")
    print(f"{'hdd_spindle_sim':>24}{t_ours * 1e6:12.1f}")
    if pyFRF is None:
        print(f"{'pyFRF':>24}{'not installed':>12}")
        return
    h_ours, h_theirs = ours()[0, 0, 1:], theirs()[0, 0, 1:]
    err = np.max(np.abs(h_theirs / h_ours - 1))
    t_theirs = min(timeit.repeat(theirs, number=1, repeat=args.repeat)) / n
    print(f"{'pyFRF ' + pyFRF.__version__:>24}{t_theirs * 1e6:12.1f}")
    print(f"ratio pyFRF / ours: {t_theirs / t_ours:.2f}  (max |H_pyFRF/H_ours - 1| = {err:.1e})")


if __name__ == "__main__":
    main()
