"""model.disk.rescale_disk: a disk rescaled in E, rho and h is the disk assembled from scratch.

Reference: assemble_disk run on the changed config (finite elements, Craig-Bampton), independent of
the scaling argument; compared on the clamped frequencies, the disk mass and the ground-frame modes
of the whole spindle.
"""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.disk import assemble_disk, rescale_disk
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.modal import modes


def test_rescaled_disk_equals_the_assembled_one():
    cfg = load_config("config/paper_example2.yaml", ["disk.n_elements=10"])
    ref = assemble_disk(cfg.disk)
    changed = dataclasses.replace(cfg.disk, youngs_modulus_pa=7.1e10, density_kg_m3=2650.0, thickness_m=8.3e-4,
                                  modal_damping_ratio=0.01)
    fresh, scaled = assemble_disk(changed), rescale_disk(ref, changed)
    assert_allclose(scaled.mass_kg, fresh.mass_kg, rtol=1e-10)
    for a, b in zip(scaled.harmonics, fresh.harmonics):
        assert_allclose(a.omega_clamped_sq, b.omega_clamped_sq, rtol=1e-8)   # eigen-solver round-off: 3e-10
    c2 = cfg.replace(disk=changed)
    f_scaled = modes(assemble_spindle(c2, disk=scaled), 754.0).frequency_hz
    f_fresh = modes(assemble_spindle(c2, disk=fresh), 754.0).frequency_hz
    assert not np.allclose(f_fresh, modes(assemble_spindle(cfg, disk=ref), 754.0).frequency_hz, rtol=1e-3)
    assert_allclose(f_scaled, f_fresh, rtol=1e-8)
    with pytest.raises(ValueError, match="differ in more than"):
        rescale_disk(ref, dataclasses.replace(cfg.disk, outer_radius_m=0.046))
