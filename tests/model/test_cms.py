"""Craig-Bampton reduction (Yang & Chen eq. 14-20) checked against exact properties."""

import numpy as np
import scipy.linalg
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import DiskConfig
from hdd_spindle_sim.model.cms import craig_bampton
from hdd_spindle_sim.model.disk import assemble_disk
from hdd_spindle_sim.model.plate_fe import interpolate


def _chain(n: int, rng):
    """A free spring-mass chain with random masses and springs (a component with one rigid-body mode)."""
    k_springs = rng.uniform(1.0, 3.0, n - 1)
    masses = rng.uniform(0.5, 2.0, n)
    k = np.zeros((n, n))
    for i, ks in enumerate(k_springs):
        k[np.ix_([i, i + 1], [i, i + 1])] += ks * np.array([[1, -1], [-1, 1]])
    return np.diag(masses), k


def test_full_basis_reproduces_the_fixed_boundary_eigenproblem_exactly():
    """Invariant: keeping every normal mode, the reduced system has the same eigenvalues as the full one."""
    m, k = _chain(12, np.random.default_rng(1))
    k_ground = k.copy()
    k_ground[0, 0] += 5.0  # ground the chain at DOF 0 so it has no rigid-body mode
    cb = craig_bampton(m, k_ground, boundary=[0, 11], n_modes=10)
    t = cb.transform
    reduced = scipy.linalg.eigh(t.T @ k_ground @ t, t.T @ m @ t, eigvals_only=True)
    assert_allclose(reduced, scipy.linalg.eigh(k_ground, m, eigvals_only=True), rtol=1e-10)


def test_normal_modes_are_interior_mass_normalised():
    """Eq. 16: Phi_N^T M_II Phi_N = I and Phi_N^T K_II Phi_N = diag(omega^2)."""
    m, k = _chain(10, np.random.default_rng(2))
    cb = craig_bampton(m, k, boundary=[0], n_modes=4)
    i = cb.interior
    assert_allclose(cb.normal_modes.T @ m[np.ix_(i, i)] @ cb.normal_modes, np.eye(4), atol=1e-12)
    assert_allclose(cb.normal_modes.T @ k[np.ix_(i, i)] @ cb.normal_modes, np.diag(cb.omega_sq), atol=1e-10)


def test_constraint_modes_of_a_free_chain_are_rigid_motions():
    """Eq. 19: a unit boundary motion of a component with one boundary DOF moves the rest rigidly."""
    m, k = _chain(8, np.random.default_rng(3))
    cb = craig_bampton(m, k, boundary=[0], n_modes=2)
    assert_allclose(cb.constraint_modes[:, 0], np.ones(7), rtol=1e-12)


def test_disk_constraint_modes_are_rigid_translation_and_tilt():
    """docs/design.md (constraint modes): for a rigid rim the constraint modes driven by the hub are the
    disk's rigid motions, W(r) = 1 (axial translation, n = 0) and W(r) = r (tilt, n = 1)."""
    disk = DiskConfig()
    comp = assemble_disk(disk)
    r = np.linspace(disk.inner_radius_m, disk.outer_radius_m, 17)
    w0 = np.array([interpolate(comp.nodes_m, comp.harmonics[0].basis[:, 0], x) for x in r])
    w1 = np.array([interpolate(comp.nodes_m, comp.harmonics[1].basis[:, 0], x) for x in r])
    assert_allclose(w0, 1.0, rtol=1e-10)
    assert_allclose(w1, r, rtol=1e-10)
    # and they store no strain energy
    assert abs(comp.harmonics[1].stiffness[0, 0]) < 1e-9 * comp.harmonics[1].stiffness[1, 1]
