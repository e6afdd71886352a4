"""Disk finite elements against the exact Bessel solution of the clamped-free annular Kirchhoff plate."""

import numpy as np
import pytest
from exact_plate import clamped_free_frequencies_hz, clamped_free_lambdas
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import DiskConfig
from hdd_spindle_sim.model.disk import assemble_disk, clamped_frequencies_rad_s, plate_section
from hdd_spindle_sim.model.plate_fe import spin_stress


@pytest.mark.parametrize("inner_radius_m", [0.0094, 0.017, 0.0235, 0.030])
def test_clamped_disk_frequencies_match_bessel_solution(inner_radius_m):
    """Reference: exact Bessel-function solution (tests/exact_plate.py, Leissa NASA SP-160 eq. 2.48).

    n = 0..5 nodal diameters, s = 0..1 nodal circles, radius ratios 0.2, 0.36 (the paper's disk),
    0.5 and 0.64, within 0.05 %.
    """
    disk = DiskConfig(inner_radius_m=inner_radius_m, max_nodal_diameters=5, n_nodal_circles=2)
    component = assemble_disk(disk)
    for n in range(6):
        exact = clamped_free_frequencies_hz(n, disk.inner_radius_m, disk.outer_radius_m, disk.youngs_modulus_pa,
                                            disk.poisson_ratio, disk.density_kg_m3, disk.thickness_m, 2)
        fe = clamped_frequencies_rad_s(component, n) / (2 * np.pi)
        assert_allclose(fe, exact, rtol=5e-4, err_msg=f"n={n}")


def test_exact_solver_reproduces_leissa_table():
    """Reference: Leissa (1969) Table 2.20, clamped inside / free outside annulus, b/a = 0.5, nu = 0.3:
    lambda^2 = 13.0 for (0,0) and 13.3 for (0,1) -- checks the test's own reference solver."""
    assert_allclose(clamped_free_lambdas(0, 0.5, 0.3, 1)[0] ** 2, 13.0, atol=0.05)
    assert_allclose(clamped_free_lambdas(1, 0.5, 0.3, 1)[0] ** 2, 13.3, atol=0.05)


def test_frequency_error_converges_at_fourth_order():
    """Cubic Hermite (C1) elements: frequency error ~ h^4 (Strang & Fix, An Analysis of the FEM, Sec. 6.3)."""
    base = DiskConfig()
    exact = clamped_free_frequencies_hz(2, base.inner_radius_m, base.outer_radius_m, base.youngs_modulus_pa,
                                        base.poisson_ratio, base.density_kg_m3, base.thickness_m, 2)[1]
    errors = []
    for n_el in (3, 6, 12):
        disk = DiskConfig(n_elements=n_el, max_nodal_diameters=2, n_nodal_circles=2)
        errors.append(clamped_frequencies_rad_s(assemble_disk(disk), 2)[1] / (2 * np.pi) / exact - 1)
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.array(errors) > 0), "conforming elements bound the frequencies from above"
    assert np.all(rates > 3.5), rates


def test_disk_mass_is_the_geometric_mass():
    """Reference: rho h pi (Ro^2 - Ri^2) = 13.03 g for Table 1 (the paper prints 13.53 g)."""
    disk = DiskConfig()
    expected = disk.density_kg_m3 * disk.thickness_m * np.pi * (disk.outer_radius_m**2 - disk.inner_radius_m**2)
    assert_allclose(assemble_disk(disk).mass_kg, expected, rtol=1e-12)
    assert_allclose(expected, 0.01303, atol=1e-5)


def test_spin_stress_satisfies_equilibrium_and_boundary_conditions():
    """Reference: the plane-stress equations of a spinning annulus (Timoshenko & Goodier Sec. 32):
    d(r sigma_r)/dr - sigma_theta + rho Omega^2 r^2 = 0, sigma_r(Ro) = 0, u_r(Ri) = 0."""
    disk = DiskConfig()
    sec = plate_section(disk)
    r = np.linspace(disk.inner_radius_m, disk.outer_radius_m, 2001)
    s_r, s_t = spin_stress(r, disk.inner_radius_m, disk.outer_radius_m, sec)
    residual = np.gradient(r * s_r, r) - s_t + disk.density_kg_m3 * r**2
    assert np.max(np.abs(residual[5:-5])) < 1e-6 * np.max(np.abs(s_t))
    assert abs(s_r[-1]) < 1e-9 * np.max(np.abs(s_r))
    u_r_inner = disk.inner_radius_m * (s_t[0] - disk.poisson_ratio * s_r[0]) / disk.youngs_modulus_pa
    assert abs(u_r_inner) < 1e-20
    assert s_r[0] > 0 and s_t[0] > 0, "a spinning disk is in tension at the hub"


def test_spin_stiffening_of_reduced_disk_matches_full_fe():
    """Reference: the full ring-element eigenproblem (K + Omega^2 K_sigma) with every radial DOF, against
    the Craig-Bampton disk with the paper's one mode per family: within 0.5 % at 11.7 krpm (the CMS
    truncation error), and within 0.01 % with two modes per family. Frequencies rise with speed and
    follow Southwell's form f^2 = f0^2 + lambda f_spin^2 to within 1 % (docs/design.md)."""
    import scipy.linalg

    from hdd_spindle_sim.model.plate_fe import assemble_ring

    disk = DiskConfig()
    speed = 11700 * 2 * np.pi / 60
    one, two = assemble_disk(disk), assemble_disk(disk, n_nodal_circles=2)
    for n in range(4):
        ring = assemble_ring(n, one.nodes_m, plate_section(disk))
        keep = slice(2, None)  # clamped inner rim
        k = ring.bending[keep, keep] + speed**2 * ring.spin[keep, keep]
        full = np.sqrt(scipy.linalg.eigh(k, ring.mass[keep, keep], eigvals_only=True)[0])
        assert_allclose(clamped_frequencies_rad_s(one, n, speed)[0], full, rtol=5e-3)
        assert_allclose(clamped_frequencies_rad_s(two, n, speed)[0], full, rtol=1e-4)
        f0 = clamped_frequencies_rad_s(two, n, 0.0)[0]
        half = clamped_frequencies_rad_s(two, n, speed / 2)[0]
        lam_half = (half**2 - f0**2) / (speed / 2) ** 2
        lam_full = (clamped_frequencies_rad_s(two, n, speed)[0] ** 2 - f0**2) / speed**2
        assert lam_full > 0
        assert abs(lam_full / lam_half - 1) < 0.01
