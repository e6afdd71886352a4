"""Cross-check of the spindle's rigid-body modes against ROSS (ross-rotordynamics), an independent rotor code.

The spindle model (model/spindle.py) with rigid disks (Young's modulus x 1e6) is a rigid rotor on two
bearings: hub and disks as rigid bodies at their heights, lateral springs at the bearings, and the
gyroscopic coupling of the spin. ROSS builds the same rotor from its own finite elements: disk
elements for the hub and each disk (mass, diametral and polar inertia at their nodes), a shaft so
stiff and light that it only ties them together, and bearing elements. Cases the closed-form test
(tests/model/test_spindle.py) does not reach: the stack and the hub CM off the span midpoint, which
couple translation and rocking, at several speeds.

Run in a venv with ROSS (it needs plotly<6; about 1.4 GB, so it is not part of the test set-up):

    python3.11 -m venv /tmp/rossvenv && /tmp/rossvenv/bin/pip install ross-rotordynamics "plotly<6" pyyaml
    PYTHONPATH=. /tmp/rossvenv/bin/python docs/crosscheck_ross.py

It prints the lateral/rocking frequencies of both codes and their largest relative difference, and
exits 1 if that exceeds 1e-4. Results: docs/paper_comparison.md, "Cross-check against ROSS".
"""

from __future__ import annotations

import dataclasses
import sys
import warnings

import numpy as np

from hdd_spindle_sim.config import SpindleConfig, StackConfig
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import rpm_to_rad_s

TOLERANCE = 1e-4
SPEEDS_RPM = (0.0, 5400.0, 11700.0)


def rigid_config(stack_offset_m: float, hub_cm_m: float) -> SpindleConfig:
    base = SpindleConfig()
    return base.replace(
        disk=dataclasses.replace(base.disk, youngs_modulus_pa=base.disk.youngs_modulus_pa * 1e6,
                                 modal_damping_ratio=0.0),
        stack=StackConfig(n_disks=base.stack.n_disks, pitch_m=base.stack.pitch_m, center_offset_m=stack_offset_m),
        hub=dataclasses.replace(base.hub, cm_offset_m=hub_cm_m),
        bearings=dataclasses.replace(base.bearings, radial_damping_n_s_m=0.0, axial_damping_n_s_m=0.0))


def ours_hz(cfg: SpindleConfig, speed_rad_s: float) -> np.ndarray:
    """Lateral and rocking frequencies [Hz] of our model (the axial mode left out: ROSS's is not comparable)."""
    model = assemble_spindle(cfg)
    md = modes(model, speed_rad_s, max_frequency_hz=20000.0)
    keep = ["axial" not in label for label in md.labels]
    return np.sort(md.frequency_hz[keep])


def rigid_bodies(cfg: SpindleConfig) -> tuple[np.ndarray, list[tuple[float, float, float, float]]]:
    """Bearing heights [m] and the rigid bodies ``(height m, mass kg, diametral, polar inertia kg m^2)``:
    the hub at its CM, and each disk as a thin rigid annulus at its height."""
    model = assemble_spindle(cfg)
    d, h = cfg.disk, cfg.hub
    m_d = model.disk.mass_kg
    ip_d = m_d * (d.inner_radius_m**2 + d.outer_radius_m**2) / 2   # thin rigid annulus
    bodies = [(float(h.cm_offset_m), h.mass_kg, h.diametral_inertia_kg_m2, h.polar_inertia_kg_m2)]
    bodies += [(float(z), m_d, ip_d / 2, ip_d) for z in model.disk_z_m]
    return np.asarray(model.bearing_z_m, dtype=float), bodies


def ross_tie_shaft(z_m: list[float]) -> tuple[list, dict[float, int]]:
    """ROSS's stiff, light tie shaft with a node at each height of ``z_m``, and the node of each height
    (keys rounded to 1e-12 m, see :func:`ross_node`)."""
    import ross as rs

    z_nodes = np.unique(np.round(np.asarray(z_m, dtype=float), 12))
    steel_like_rigid = rs.Material(name="rigid_tie", rho=1e-3, E=2e16, G_s=8e15)
    shaft = [rs.ShaftElement(L=float(z1 - z0), idl=0.0, odl=0.005, material=steel_like_rigid, n=i)
             for i, (z0, z1) in enumerate(zip(z_nodes[:-1], z_nodes[1:]))]
    return shaft, {round(float(z), 12): i for i, z in enumerate(z_nodes)}


def ross_node(nodes: dict[float, int], z_m: float) -> int:
    return nodes[round(float(z_m), 12)]


def ross_lateral_hz(wd_rad_s: np.ndarray, n_modes: int) -> np.ndarray:
    """The ``n_modes`` lowest lateral/rocking frequencies [Hz] among ROSS's damped frequencies [rad/s].

    ROSS's elements also carry axial and torsional freedoms that nothing holds here: zero-frequency
    modes (computed at 1-3 Hz), far below the rigid-body modes of the spindle (> 1.5 kHz).
    """
    f = np.sort(np.abs(np.asarray(wd_rad_s)) / (2 * np.pi))
    return f[f > 100.0][:n_modes]


def ross_hz(cfg: SpindleConfig, speed_rad_s: float, n_modes: int) -> np.ndarray:
    import ross as rs

    bearing_z, bodies = rigid_bodies(cfg)
    shaft, nodes = ross_tie_shaft(list(bearing_z) + [z for z, *_ in bodies])
    disks = [rs.DiskElement(n=ross_node(nodes, z), m=m, Id=i_d, Ip=i_p) for z, m, i_d, i_p in bodies]
    bearings = [rs.BearingElement(n=ross_node(nodes, z), kxx=cfg.bearings.radial_stiffness_n_m, cxx=0.0)
                for z in bearing_z]
    rotor = rs.Rotor(shaft, disks, bearings)
    result = rotor.run_modal(speed_rad_s, num_modes=2 * n_modes + 8, sparse=False)
    return ross_lateral_hz(result.wd, n_modes)


def main() -> int:
    warnings.simplefilter("ignore")
    worst = 0.0
    for stack_offset_m, hub_cm_m in ((0.0, 0.0), (0.006, 0.0), (0.004, -0.003)):
        cfg = rigid_config(stack_offset_m, hub_cm_m)
        for rpm in SPEEDS_RPM:
            ours = ours_hz(cfg, rpm_to_rad_s(rpm))
            theirs = ross_hz(cfg, rpm_to_rad_s(rpm), len(ours))
            rel = np.max(np.abs(theirs - ours) / ours)
            worst = max(worst, rel)
            print(f"stack +{stack_offset_m * 1e3:.0f} mm, hub CM {hub_cm_m * 1e3:+.0f} mm, {rpm:7.0f} rpm: "
                  f"ours {np.round(ours, 2)} Hz, ROSS {np.round(theirs, 2)} Hz, max rel. diff {rel:.1e}")
    print(f"largest relative difference: {worst:.2e} (tolerance {TOLERANCE:g})")
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    sys.exit(main())
