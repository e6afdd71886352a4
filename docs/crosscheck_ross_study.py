"""Per-sample cost and agreement of a small tolerance study against ROSS's stochastic rotor (ST_Rotor).

The rotor is the rigid-disk limit of docs/crosscheck_ross.py (disks' Young's modulus x 1e6, the
stack 4 mm and the hub CM -3 mm off the span midpoint, so translation and rocking couple, no
damping). Our study machinery draws the samples: a study spec with five toleranced parameters that
both codes represent exactly (bearing radial stiffness, hub mass, diametral and polar inertia, disk
density), Monte Carlo sample ``i`` from ``SeedSequence(seed, spawn_key=(i,))`` (study/design.py).
The same numbers then go through

- ROSS 2.3.0: ``ST_DiskElement`` (hub and disks: mass, diametral and polar inertia per sample) and
  ``ST_BearingElement`` (stiffness per sample) on the tie shaft of crosscheck_ross.py, an
  ``ST_Rotor`` of them, and ST_Rotor's serial loop over the samples (``iter(ST_Rotor)``, one
  ``Rotor`` per sample, the loop its ``run_campbell`` runs), each solved by ``Rotor.run_modal`` with
  ``sparse=False`` at each speed, as crosscheck_ross.py does;
- ours: the study's per-sample path, ``evaluate_sample`` (``sample_config``, ``assemble_spindle``
  with the exactly rescaled reference disk, labelled ``modes`` at each speed),

serially in this one process with BLAS on one thread (as a study worker runs), so that the costs
per sample compare. It prints the wall and CPU milliseconds per sample of both and their ratio,
and the largest relative difference of the lateral/rocking frequencies over all samples, speeds
and modes; it exits 1 if that exceeds 1e-4. At 0 rpm each lateral and rocking pair is a double
mode, so the split of a pair shows each code's round-off: ROSS's dense solve of the stiff, nearly
massless tie splits pairs by a few 1e-5, the bulk of the difference. ROSS's timed part is building
the ST elements and the ST_Rotor and the loop; turning the samples into masses and inertias for it
(the user's job in ROSS) and ROSS's one-off first solve in the process are not timed (nor is our
nominal sample).

Why not ``ST_Rotor.run_campbell`` itself: it passes no ``sparse`` option on, so ``Rotor.run_modal``
uses ARPACK (shift-invert at sigma = 1), which on this rotor (a tie shaft 1e5 times stiffer than
steel and nearly massless) returns frequencies wrong by up to two orders of magnitude; a softer
tie is no longer rigid (E x 1e-2 already moves the modes by 5e-4). Its ``sort_by_mode_type`` also
looks up each non-lateral mode of the first speed, to 3 decimals in rad/s, at every other speed,
and raises IndexError when one is not found. Which of the two a run meets varies from run to run.
The script runs ``run_campbell`` on the first few samples (``--campbell-samples``) and prints what
it gives.

Run in the ROSS venv of crosscheck_ross.py, with dask added (the study spec parses memory sizes
with it):

    /tmp/rossvenv/bin/pip install dask
    PYTHONPATH=. /tmp/rossvenv/bin/python docs/crosscheck_ross_study.py [--samples 50]

Results: BENCHMARKS.md, "Design studies", and docs/paper_comparison.md, "Cross-check against ROSS".
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"               # before numpy loads BLAS: one thread, as in a study worker

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from crosscheck_ross import (TOLERANCE, rigid_bodies, rigid_config, ross_hz, ross_lateral_hz,  # noqa: E402
                             ross_node, ross_tie_shaft)

from hdd_spindle_sim.config import config_to_dict  # noqa: E402
from hdd_spindle_sim.study.design import design  # noqa: E402
from hdd_spindle_sim.study.evaluate import evaluate_sample, make_evaluator, sample_config  # noqa: E402
from hdd_spindle_sim.study.spec import parse_study  # noqa: E402
from hdd_spindle_sim.units import rpm_to_rad_s  # noqa: E402

SPEEDS_RPM = (0.0, 7200.0)
N_MODES = 4                              # lateral and rocking, each a forward/backward pair
STACK_OFFSET_M, HUB_CM_M = 0.004, -0.003
PARAMETERS = {
    "bearings.radial_stiffness_n_m": {"dist": "normal", "mean": 3.0e7, "std": 1.5e6},
    "hub.mass_kg": {"dist": "uniform", "low": 0.0225, "high": 0.0233},
    "hub.diametral_inertia_kg_m2": {"dist": "lognormal", "mean": 2.38e-6, "std": 7.0e-8},
    "hub.polar_inertia_kg_m2": {"dist": "triangular", "low": 3.2e-6, "mode": 3.3e-6, "high": 3.4e-6},
    "disk.density_kg_m3": {"dist": "truncated_normal", "mean": 2700.0, "std": 15.0, "low": 2670.0, "high": 2730.0},
}


def study_spec(samples: int, folder: Path):
    """The study: the rigid rotor as its base config (written to ``folder``), Monte Carlo of PARAMETERS."""
    base = folder / "rigid_rotor.yaml"
    base.write_text(yaml.safe_dump(config_to_dict(rigid_config(STACK_OFFSET_M, HUB_CM_M))))
    data = {"config": base.name, "method": "monte_carlo", "samples": samples, "seed": 11,
            "parameters": PARAMETERS,
            "outputs": {"modes_at_rpm": list(SPEEDS_RPM), "max_frequency_hz": 20000.0}}
    return parse_study(data, folder / "study.yaml")


def ours(spec, values: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Frequencies ``(samples, speeds, N_MODES)`` [Hz] from the study's per-sample path, wall and CPU s."""
    ev, _ = make_evaluator(spec)                 # once per study (columns from the nominal sample)
    columns = [[c for c in ev.columns if c.startswith(f"frequency_hz@{rpm:g}rpm:") and "axial" not in c]
               for rpm in SPEEDS_RPM]
    f = np.empty((len(values), len(SPEEDS_RPM), N_MODES))
    wall, cpu = time.perf_counter(), time.process_time()
    for i, row in enumerate(values):
        out = evaluate_sample(ev, row)
        for s, cols in enumerate(columns):
            f[i, s] = np.sort([out[c] for c in cols])
    return f, time.perf_counter() - wall, time.process_time() - cpu


def ross_inputs(spec, values: np.ndarray) -> tuple[list, dict, list, np.ndarray, list[np.ndarray]]:
    """What ROSS's ST elements take, from the sample values: the tie shaft and its nodes, the bearing
    heights, the stiffness per sample, and per body ``(samples, 3)`` arrays of mass, Id, Ip."""
    cfgs = [sample_config(spec.base_data, spec.keys, row) for row in values]
    prepared = [rigid_bodies(c) for c in cfgs]
    bearing_z, bodies = prepared[0]
    for bz, b in prepared:                               # only masses and inertias vary, not the heights
        assert np.array_equal(bz, bearing_z) and [z for z, *_ in b] == [z for z, *_ in bodies]
    shaft, nodes = ross_tie_shaft(list(bearing_z) + [z for z, *_ in bodies])
    body = [np.array([p[1][j][1:] for p in prepared]) for j in range(len(bodies))]
    return shaft, nodes, [(z, b) for (z, *_), b in zip(bodies, body)], bearing_z, \
        np.array([c.bearings.radial_stiffness_n_m for c in cfgs])


def st_rotor(shaft, nodes, bodies, bearing_z, k):
    """ROSS's stochastic rotor of the samples: ST_DiskElement per body, ST_BearingElement per bearing."""
    import ross.stochastic as srs

    disks = [srs.ST_DiskElement(n=ross_node(nodes, z), m=b[:, 0], Id=b[:, 1], Ip=b[:, 2], is_random=["m", "Id", "Ip"])
             for z, b in bodies]
    bearings = [srs.ST_BearingElement(n=ross_node(nodes, z), kxx=k, cxx=0.0, is_random=["kxx"]) for z in bearing_z]
    return srs.ST_Rotor(list(shaft), disks, bearings)


def ross_warm_up(spec, values: np.ndarray) -> float:
    """Wall s of ROSS's first rotor and modal solve in this process (one-off set-up, about 12 s here)."""
    wall = time.perf_counter()
    ross_hz(sample_config(spec.base_data, spec.keys, values[0]), 0.0, N_MODES)
    return time.perf_counter() - wall


def ross(spec, values: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The same frequencies from ROSS: ST_Rotor's serial loop over the samples (``iter(ST_Rotor)``, one
    ``Rotor`` per sample, as its run_campbell loops), each solved by ``Rotor.run_modal(sparse=False)``
    at each speed; wall and CPU s of building the ST elements and the ST_Rotor and of the loop
    (after :func:`ross_warm_up`, as ours runs after the study's nominal sample)."""
    inputs = ross_inputs(spec, values)                   # the user's part in ROSS: not timed
    speeds = rpm_to_rad_s(np.array(SPEEDS_RPM))
    wall, cpu = time.perf_counter(), time.process_time()
    rotors = st_rotor(*inputs)
    f = np.array([[ross_lateral_hz(rotor.run_modal(w, sparse=False).wd, N_MODES) for w in speeds]
                  for rotor in rotors])
    return f, time.perf_counter() - wall, time.process_time() - cpu


def ross_campbell(spec, values: np.ndarray) -> np.ndarray:
    """ST_Rotor.run_campbell's own frequencies ``(samples, speeds, N_MODES)`` [Hz] (ARPACK: it passes
    no ``sparse`` option on to ``Rotor.run_campbell``); raises what it raises."""
    camp = st_rotor(*ross_inputs(spec, values)).run_campbell(rpm_to_rad_s(np.array(SPEEDS_RPM)),
                                                             frequencies=N_MODES + 4)
    wd = np.asarray(camp.wd)                             # (frequencies, speeds, samples) [rad/s]
    return np.array([[ross_lateral_hz(wd[:, s, i], N_MODES) for s in range(len(SPEEDS_RPM))]
                     for i in range(len(values))])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=50, help="Monte Carlo samples (default 50, at least 2)")
    parser.add_argument("--campbell-samples", type=int, default=3,
                        help="also run ST_Rotor.run_campbell on this many of the samples (default 3, 0: skip)")
    args = parser.parse_args(argv)
    if args.samples < 2:
        parser.error(f"--samples={args.samples}: must be a whole number >= 2")
    if args.campbell_samples < 0:
        parser.error(f"--campbell-samples={args.campbell_samples}: must be a whole number >= 0")
    warnings.simplefilter("ignore")
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        spec = study_spec(args.samples, Path(tmp))
        values = design(spec)
    f_ours, wall_o, cpu_o = ours(spec, values)
    warm_up = ross_warm_up(spec, values)
    f_ross, wall_r, cpu_r = ross(spec, values)
    load1 = os.getloadavg()[0]

    n = len(values)
    rel = np.abs(f_ross - f_ours) / f_ours
    worst = float(np.max(rel))
    i, s, _ = np.unravel_index(int(np.argmax(rel)), rel.shape)
    print(f"{n} Monte Carlo samples of {len(spec.keys)} parameters drawn by study.design ({', '.join(spec.keys)}); "
          f"speeds {', '.join(f'{r:g}' for r in SPEEDS_RPM)} rpm, {N_MODES} lateral/rocking modes each")
    print(f"1-min load average {load0:.2f} at the start, {load1:.2f} at the end; BLAS on one thread")
    print(f"{'':44s} {'wall ms/sample':>15s} {'CPU ms/sample':>14s}")
    print(f"{'ROSS ST_Rotor loop, Rotor.run_modal (dense)':44s} {1e3 * wall_r / n:15.1f} {1e3 * cpu_r / n:14.1f}")
    print(f"{'ours, study evaluate_sample':44s} {1e3 * wall_o / n:15.1f} {1e3 * cpu_o / n:14.1f}")
    print(f"{'ratio ROSS / ours':44s} {wall_r / wall_o:15.1f} {cpu_r / cpu_o:14.1f}")
    print(f"not counted: ROSS's first rotor and modal solve in the process {warm_up:.1f} s; ours, the study's "
          "nominal sample (make_evaluator)")
    print(f"largest difference: sample {i} at {SPEEDS_RPM[s]:g} rpm, ours {np.round(f_ours[i, s], 2)} Hz, "
          f"ROSS {np.round(f_ross[i, s], 2)} Hz")
    if 0.0 in SPEEDS_RPM:                                # standing still, each pair is one double mode
        s0 = SPEEDS_RPM.index(0.0)
        split = [float(np.max(np.abs(np.diff(f[:, s0].reshape(n, -1, 2), axis=-1))[..., 0] / f[:, s0, ::2]))
                 for f in (f_ross, f_ours)]
        print(f"0 rpm, largest relative split of a double mode (round-off): ROSS {split[0]:.1e}, ours {split[1]:.1e}")
    k = min(n, args.campbell_samples)
    if k:
        try:
            f_camp = ross_campbell(spec, values[:k])
            what = (f"largest relative difference to ours {np.max(np.abs(f_camp - f_ours[:k]) / f_ours[:k]):.2e}"
                    if f_camp.shape == f_ours[:k].shape else f"{f_camp.shape[-1]} modes above 100 Hz, not {N_MODES}")
        except Exception as exc:                         # noqa: BLE001 (what ROSS raises is the result)
            what = f"raises {type(exc).__name__}: {exc}"
        print(f"ST_Rotor.run_campbell (ARPACK) on the first {k} samples: {what}")
    print(f"largest relative difference over all samples, speeds and modes: {worst:.2e} (tolerance {TOLERANCE:g})")
    return 0 if worst <= TOLERANCE else 1

if __name__ == "__main__":
    sys.exit(main())
