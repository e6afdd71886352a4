"""Speed of the model core, measured side by side in one run.

1. One 0.5 s hammer record at the LDV rate (Example 1, config/paper_example1.yaml, 7200 rpm, 66 states),
   every state: ``simulate_exact`` against ``scipy.signal.lsim`` and ``scipy.signal.cont2discrete(method='foh')``
   plus ``scipy.signal.dlsim``, given the same state space ``(A, B, I, 0)`` and input, as a user calls them;
   and the same on a random force at every sample (no free decay to write in closed form).
2. The rig's streaming use: 1024-sample blocks of a random force at one speed, three outputs, the state
   carried from block to block: ``ExactStepper`` against ``lsim`` called per block with ``X0``; and the
   per-mode recursion alone (``filter_modes``, a scaled running sum, its tables built once per speed as
   in the stepper) against ``scipy.signal.lfilter`` called once per mode, on Example 1's 33 modes.
3. ``simulate_exact`` against the BDF integrator ``simulate_bdf`` (scipy ``solve_ivp(method="BDF")`` on our
   own Python right-hand side, one ``np.interp`` per input per call, the analytic Jacobian, ``max_step`` one
   sample) on a 0.1 s record, both best of ``REPEAT_BDF``; errors against a tight BDF reference (rtol 1e-11).
4. Model build and the Example 1 Campbell diagram (0-11.7 krpm, 118 speeds), each against the time of
   one 66x66 state-space eigendecomposition, as ratios.

Times are the best of the stated number of runs, the alternatives interleaved. Relative differences are
the largest over the displacements and the velocities (or over the outputs), each against its own
largest value. One BLAS thread, as ``hdd-spindle-rig`` runs, unless ``OPENBLAS_NUM_THREADS`` is set.

Run: tools/env.sh python bench/bench_model.py   (prints tables; numbers go to BENCHMARKS.md)
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from hdd_spindle_sim.threads import default_to_single_thread

default_to_single_thread()   # one BLAS thread, as hdd-spindle-rig runs (unless set); before numpy loads

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
import scipy.signal  # noqa: E402

from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.model.spindle import assemble_spindle  # noqa: E402
from hdd_spindle_sim.solve.campbell import campbell  # noqa: E402
from hdd_spindle_sim.solve.frf import hammer_point  # noqa: E402
from hdd_spindle_sim.solve.modal_recursion import filter_modes, modal_basis, scaled_sum_tables  # noqa: E402
from hdd_spindle_sim.solve.time_response import (ExactStepper, half_sine_pulse, input_matrix,  # noqa: E402
                                                 simulate_bdf, simulate_exact)
from hdd_spindle_sim.units import rpm_to_rad_s  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REPEAT = 7
REPEAT_BDF = 3


def timed(fn, repeat=1):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def best_of(cases: dict, repeat: int) -> tuple[dict, dict]:
    """Best time and last result of each case, the cases run in turn ``repeat`` times."""
    best, out = {name: np.inf for name in cases}, {}
    for _ in range(repeat):
        for name, fn in cases.items():
            t = time.perf_counter()
            out[name] = fn()
            best[name] = min(best[name], time.perf_counter() - t)
    return best, out


def relative_difference(x: np.ndarray, ref: np.ndarray, n_dof: int) -> float:
    return max(float(np.abs(x[:, part] - ref[:, part]).max() / np.abs(ref[:, part]).max())
               for part in (slice(0, n_dof), slice(n_dof, None)))


def record_cases(model, speed, b, u, fs) -> dict:
    """The three ways to all states of one record: ours, lsim, cont2discrete(foh) + dlsim."""
    a, _ = model.state_space(speed)
    n_state = len(a)
    system = (a, input_matrix(model, b[:, None]), np.eye(n_state), np.zeros((n_state, 1)))
    t = np.arange(len(u)) / fs

    def ours():
        r = simulate_exact(model, speed, b[:, None], u[:, None], fs)
        return np.hstack([r.displacement, r.velocity])

    def dlsim():   # its state is x - Gamma_b u (so y = x with C = I): start it at -Gamma_b u_0 = -D_d u_0
        ad, bd, cd, dd, dt = scipy.signal.cont2discrete(system, 1.0 / fs, method="foh")
        return scipy.signal.dlsim((ad, bd, cd, dd, dt), u[:, None], t, x0=-dd @ u[:1])[1]

    return {"simulate_exact": ours, "scipy.signal.lsim": lambda: scipy.signal.lsim(system, u, t)[2],
            "cont2discrete(foh) + dlsim": dlsim}


def print_records(model, speed, b, fs, inputs: dict) -> None:
    print(f"\n1. one record, all {2 * model.n_dof} states (best of {REPEAT})")
    print(f"{'input':<14}{'method':<30}{'time_ms':>10}{'ratio':>9}{'rel_diff_vs_lsim':>18}")
    for label, u in inputs.items():
        best, out = best_of(record_cases(model, speed, b, u, fs), REPEAT)
        ref = out["scipy.signal.lsim"]
        for name, t in best.items():
            print(f"{label:<14}{name:<30}{1e3 * t:10.2f}{t / best['simulate_exact']:9.1f}"
                  f"{relative_difference(out[name], ref, model.n_dof):18.1e}")


def print_streaming(model, speed, b, c_theta, fs) -> None:
    n_dof = model.n_dof
    c_out = np.zeros((3, 2 * n_dof))   # the rig's: c p, c p', c_theta p at the hammer point
    c_out[0, :n_dof], c_out[1, n_dof:], c_out[2, :n_dof] = b, b, c_theta
    blocks = np.random.default_rng(2).normal(size=(16, 1024)) * 0.01
    a, _ = model.state_space(speed)
    system = (a, input_matrix(model, b[:, None]), c_out, np.zeros((3, 1)))
    t = np.arange(1025) / fs

    def ours():
        stepper = ExactStepper(model, b[:, None], fs, output_matrix=c_out)
        stepper.set_speed(speed)
        return np.vstack([stepper.step(block[:, None]) for block in blocks])

    def lsim_blocks():
        x, u_last, out = np.zeros(2 * n_dof), 0.0, []
        for block in blocks:
            _, y, states = scipy.signal.lsim(system, np.concatenate([[u_last], block]), t, X0=x)
            x, u_last = states[-1], block[-1]
            out.append(y[1:])
        return np.vstack(out)

    best, out = best_of({"ExactStepper": ours, "lsim per block": lsim_blocks}, 3)
    simulated = blocks.size / fs
    diff = float(np.max(np.abs(out["ExactStepper"] - out["lsim per block"]).max(axis=0)
                        / np.abs(out["lsim per block"]).max(axis=0)))
    print(f"\n2. streaming: 16 blocks of 1024 samples, 3 outputs, state carried (best of 3)")
    for name, t_run in best.items():
        print(f"{name:<30}{simulated / t_run:8.0f}x real time")
    print(f"ratio {best['lsim per block'] / best['ExactStepper']:.1f}, max relative difference {diff:.1e}")

    exponent = modal_basis(a).eigenvalues / fs
    rng = np.random.default_rng(4)
    for n in (1024, 8192):
        drive = rng.normal(size=(n, len(exponent))) + 1j * rng.normal(size=(n, len(exponent)))

        def lfilter_per_mode():
            lam_d, by_mode = np.exp(exponent), np.ascontiguousarray(drive.T)
            return np.array([scipy.signal.lfilter([1.0], [1.0, -lam], row) for lam, row in zip(lam_d, by_mode)]).T

        z0, tables = np.zeros(len(exponent), complex), scaled_sum_tables(exponent)   # cached per speed, as in the rig
        best, out = best_of({"filter_modes": lambda: filter_modes(exponent, drive, z0, lambda n_steps: tables),
                             "lfilter per mode": lfilter_per_mode}, 5)
        ref = out["lfilter per mode"]
        diff = float(np.abs(out["filter_modes"] - ref).max() / np.abs(ref).max())
        print(f"{len(exponent)} modes x {n} steps: filter_modes {1e3 * best['filter_modes']:.2f} ms, lfilter per mode "
              f"{1e3 * best['lfilter per mode']:.2f} ms (ratio {best['lfilter per mode'] / best['filter_modes']:.1f}), "
              f"max relative difference {diff:.1e}")


def print_bdf(model, speed, b, fs, cfg) -> None:
    n = int(round(0.1 * fs))
    u = half_sine_pulse(cfg.hammer.peak_force_n, cfg.hammer.duration_s, fs, n, start_s=cfg.sweep.pre_trigger_s)
    out = lambda r: r.displacement @ b  # noqa: E731
    t_ref, ref = timed(lambda: out(simulate_bdf(model, speed, b[:, None], u[:, None], fs, rtol=1e-11)))
    best, res = best_of({"exact": lambda: out(simulate_exact(model, speed, b[:, None], u[:, None], fs)),
                         "bdf": lambda: out(simulate_bdf(model, speed, b[:, None], u[:, None], fs, rtol=1e-8))},
                        REPEAT_BDF)
    err = {k: float(np.linalg.norm(y - ref) / np.linalg.norm(ref)) for k, y in res.items()}
    print(f"\n3. 0.1 s record ({n} samples), LDV displacement; best of {REPEAT_BDF} each, the reference timed once")
    print(f"{'case':<40}{'time_s':>10}{'rel_error':>12}{'ratio':>10}")
    print(f"{'BDF reference (rtol 1e-11), once':<40}{t_ref:10.3f}{0.0:12.1e}{'':>10}")
    print(f"{'simulate_bdf (rtol 1e-8)':<40}{best['bdf']:10.3f}{err['bdf']:12.1e}{best['bdf'] / best['exact']:10.0f}")
    print(f"{'simulate_exact':<40}{best['exact']:10.4f}{err['exact']:12.1e}{1.0:10.0f}")


def main() -> None:
    load_before = os.getloadavg()
    cfg = load_config(ROOT / "config" / "paper_example1.yaml")
    t_build, model = timed(lambda: assemble_spindle(cfg), repeat=5)
    fs = cfg.vibrometer.sample_rate_hz
    hp = hammer_point(model)
    b, c_theta = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)
    n = int(round(cfg.sweep.record_length_s * fs))
    speed = rpm_to_rad_s(7200.0)
    print(f"model: {model.n_dof} DOFs ({2 * model.n_dof} states); record {n} samples at {fs:g} Hz, 7200 rpm; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    hammer = half_sine_pulse(cfg.hammer.peak_force_n, cfg.hammer.duration_s, fs, n, start_s=cfg.sweep.pre_trigger_s)
    noise = np.random.default_rng(1).normal(size=n) * cfg.hammer.peak_force_n
    print_records(model, speed, b, fs, {"hammer": hammer, "random force": noise})
    print_streaming(model, speed, b, c_theta, fs)
    print_bdf(model, speed, b, fs, cfg)

    a, _ = model.state_space(speed)
    t_eig, _ = timed(lambda: scipy.linalg.eig(a), repeat=20)
    t_campbell, _ = timed(lambda: campbell(model, cfg.sweep.speeds_rad_s()), repeat=3)
    print(f"\n4. {'case':<40}{'time_s':>10}{'ratio':>10}")
    print(f"{'one state-space eig':<43}{t_eig:10.4f}{1.0:10.0f}")
    print(f"{'model build (assemble_spindle)':<43}{t_build:10.4f}{t_build / t_eig:10.1f}")
    print(f"{'Campbell, 118 speeds, labelled':<43}{t_campbell:10.4f}{t_campbell / t_eig:10.1f}")
    load_after = os.getloadavg()
    print(f"\nload average (1 min) {load_before[0]:.1f} before, {load_after[0]:.1f} after, on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
