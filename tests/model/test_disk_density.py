"""``with_density``: the reduced disk of another density derived exactly from an assembled one.

Reference: :func:`assemble_disk` run again at the new density (mass and spin stress are proportional
to the density, bending is not: the derivation is exact, so the two agree to the eigensolver's round-off).
"""

import dataclasses

import numpy as np
import pytest

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.disk import assemble_disk, with_density


@pytest.mark.parametrize("density", [1350.0, 2781.0, 8000.0])
def test_with_density_equals_a_fresh_assembly(density):
    disk = load_config("config/paper_example2.yaml").disk
    derived = with_density(assemble_disk(disk), density)
    fresh = assemble_disk(dataclasses.replace(disk, density_kg_m3=density))
    assert derived.config == fresh.config
    for a, b in zip(derived.harmonics, fresh.harmonics):
        for name in ("basis", "mass", "stiffness", "spin"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.max(np.abs(x - y)) <= 1e-8 * np.max(np.abs(y)), (a.n, name)
        np.testing.assert_allclose(a.omega_clamped_sq, b.omega_clamped_sq, rtol=1e-7)
    assert derived.mass_kg == pytest.approx(fresh.mass_kg, rel=1e-12)
