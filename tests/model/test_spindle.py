"""Invariants of the assembled ground-frame spindle model (docs/design.md, 'Model invariants')."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import SpindleConfig, StackConfig
from hdd_spindle_sim.model.disk import clamped_frequencies_rad_s
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import rpm_to_rad_s

SPEEDS = [0.0, rpm_to_rad_s(5400.0), rpm_to_rad_s(11700.0)]


@pytest.fixture(scope="module")
def model():
    return assemble_spindle(SpindleConfig())


def undamped(cfg: SpindleConfig) -> SpindleConfig:
    return cfg.replace(disk=dataclasses.replace(cfg.disk, modal_damping_ratio=0.0),
                       bearings=dataclasses.replace(cfg.bearings, radial_damping_n_s_m=0.0, axial_damping_n_s_m=0.0))


def test_matrix_symmetries(model):
    """M, K0, K2, D symmetric, G1 skew to round-off; M > 0, K(Omega) > 0, D >= 0."""
    for name in ("M", "K0", "K2", "D"):
        a = getattr(model, name)
        assert np.max(np.abs(a - a.T)) <= 1e-14 * np.max(np.abs(a)), name
    assert np.max(np.abs(model.G1 + model.G1.T)) == 0.0
    assert np.linalg.eigvalsh(model.M).min() > 0
    assert np.linalg.eigvalsh(model.D).min() >= -1e-12 * np.max(np.abs(model.D))
    for speed in SPEEDS:
        assert np.linalg.eigvalsh(model.K(speed)).min() > 0


def test_undamped_eigenvalues_are_imaginary():
    """Gyroscopic conservative system: all eigenvalues on the imaginary axis (Meirovitch, Methods of
    Analytical Dynamics, Sec. 6.12)."""
    m = assemble_spindle(undamped(SpindleConfig()))
    for speed in SPEEDS:
        lam = scipy.linalg.eigvals(m.state_space(speed)[0])
        assert np.max(np.abs(lam.real)) < 1e-8 * np.max(np.abs(lam))


def test_rotor_mass(model):
    """Everything that turns: hub 22.9 g plus four 13.03 g disks (Table 1, geometric disk mass)."""
    assert_allclose(model.rotor_mass_kg, 0.0229 + 4 * model.disk.mass_kg, rtol=1e-12)


def test_rigid_elastic_spin_coupling_cancels(model):
    """Membrane equilibrium of the annulus makes the spin-stress and centrifugal couplings between the
    hub tilt and the (0,1) disk modes cancel (module docstring of model.spindle)."""
    hub = list(model.hub_dofs)
    rest = [i for i in range(model.n_dof) if i not in hub]
    assert np.max(np.abs(model.K2[np.ix_(hub, rest)])) < 1e-9 * np.max(np.abs(model.K2[np.ix_(rest, rest)]))


@pytest.mark.parametrize("speed", SPEEDS[1:])
def test_n_ge_2_and_balanced_modes_split_exactly(speed):
    """Ground frame: every n >= 2 mode and every balanced mode sits at f_rot +/- n f_spin, with f_rot the
    rotating-frame frequency of the clamped disk including stress stiffening (relative 1e-9)."""
    model = assemble_spindle(undamped(SpindleConfig()))
    md = modes(model, speed)
    spin_hz = speed / (2 * np.pi)
    for n in range(4):
        f_rot = clamped_frequencies_rad_s(model.disk, n, speed)[0] / (2 * np.pi)
        for direction, sign in (("forward", 1), ("backward", -1)):
            if n >= 2:
                label = f"(0,{n}) {direction}"
            elif n == 1:
                label = f"(0,1) balanced {direction}"
            else:
                label, sign = "(0,0) balanced", 0
            idx = md.find(label)
            expected = abs(f_rot + sign * n * spin_hz)
            count = 4 * (n >= 2) + 3 * (n < 2)  # 4 identical disks; N - 1 = 3 balanced
            assert len(idx) == count, (label, md.labels)
            assert_allclose(md.frequency_hz[idx], expected, rtol=1e-9)


def test_balanced_and_unbalanced_groups_at_rest():
    """Shen & Ku (1997) / paper Sec. 6.1: N - 1 balanced modes at exactly the clamped-disk frequency and one
    unbalanced mode, lowered by the hub's flexibility on its bearings, for n = 0 and n = 1."""
    for n_disks in (3, 4):
        cfg = SpindleConfig(stack=StackConfig(n_disks=n_disks))
        model = assemble_spindle(undamped(cfg))
        md = modes(model, 0.0)
        for n, multiplicity in ((0, 1), (1, 2)):
            f_clamped = clamped_frequencies_rad_s(model.disk, n)[0] / (2 * np.pi)
            balanced = md.frequency_hz[md.find(f"(0,{n}) balanced")]
            unbalanced = md.frequency_hz[md.find(f"(0,{n}) unbalanced")]
            assert len(balanced) == multiplicity * (n_disks - 1)
            assert_allclose(balanced, f_clamped, rtol=1e-9)
            assert len(unbalanced) == multiplicity
            assert np.all(unbalanced < f_clamped)


def test_rigid_disk_limit_is_the_rigid_rotor_on_two_bearings():
    """Disks made rigid (E x 1e6): lateral sqrt(2k/m), axial sqrt(2 k_z/m) and the gyroscopic rocking pair
    I_d w^2 -+ I_p Omega w - k S^2/2 = 0 of a rigid rotor (Genta, Dynamics of Rotating Systems, Sec. 3.4),
    with I_d, I_p of hub plus thin rigid disks (I_p = m (Ri^2 + Ro^2)/2, I_d = I_p/2 + m z^2)."""
    base = SpindleConfig()
    cfg = undamped(base.replace(disk=dataclasses.replace(base.disk, youngs_modulus_pa=6.7e16)))
    model = assemble_spindle(cfg)
    d, h, b = cfg.disk, cfg.hub, cfg.bearings
    m_d = model.disk.mass_kg
    ip_d = m_d * (d.inner_radius_m**2 + d.outer_radius_m**2) / 2
    mass = h.mass_kg + cfg.stack.n_disks * m_d
    i_p = h.polar_inertia_kg_m2 + cfg.stack.n_disks * ip_d
    i_d = h.diametral_inertia_kg_m2 + np.sum(ip_d / 2 + m_d * model.disk_z_m**2)
    k_tilt = b.radial_stiffness_n_m * b.span_m**2 / 2
    lateral = np.sqrt(2 * b.radial_stiffness_n_m / mass)
    axial = np.sqrt(2 * b.axial_stiffness_n_m / mass)
    for speed in SPEEDS:
        md = modes(model, speed, max_frequency_hz=20000.0)
        root = np.sqrt((i_p * speed) ** 2 + 4 * i_d * k_tilt)
        rocking = [(root - i_p * speed) / (2 * i_d), (root + i_p * speed) / (2 * i_d)]
        expected = np.sort([lateral, lateral, axial, *rocking]) / (2 * np.pi)
        assert len(md) == 5, md.labels  # the five rigid-body DOFs; elastic modes are ~1000x higher
        assert_allclose(md.frequency_hz, expected, rtol=1e-5)
        if speed:
            assert md.labels[np.argmin(np.abs(md.frequency_hz - rocking[1] / (2 * np.pi)))] == "rocking forward"


def test_stack_off_centre_couples_translation_and_rocking():
    """A stack above the span midpoint couples lateral and rocking motion: both frequencies move away
    from the centred values (an invariant of the parallel-axis terms)."""
    centred = modes(assemble_spindle(SpindleConfig()), 0.0)
    shifted = modes(assemble_spindle(SpindleConfig(stack=StackConfig(center_offset_m=0.006))), 0.0)
    f_c = centred.frequency_hz[centred.hub_energy_fraction > 0.5]
    f_s = shifted.frequency_hz[shifted.hub_energy_fraction > 0.5]
    assert not np.allclose(np.sort(f_c), np.sort(f_s), rtol=1e-3)


def test_fixed_hub_gives_the_clamped_disks():
    """modes --fixed-hub: with the hub held, every disk mode is the clamped-disk mode, N-fold."""
    model = assemble_spindle(undamped(SpindleConfig())).fixed_hub()
    md = modes(model, 0.0)
    f_clamped = np.sort(np.concatenate([clamped_frequencies_rad_s(assemble_spindle(SpindleConfig()).disk, n)
                                        for n in range(4)]) / (2 * np.pi))
    multiplicity = np.array([4, 8, 8, 8])
    assert_allclose(md.frequency_hz, np.repeat(f_clamped, multiplicity), rtol=1e-9)
