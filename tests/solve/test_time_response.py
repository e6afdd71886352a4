"""Time integration: exact discretisation vs BDF, exactness on a scalar ODE, energy conservation,
and which modes bearing and impact forces excite (docs/design.md invariants)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from numpy.testing import assert_allclose

from hdd_spindle_sim.config import SpindleConfig, StackConfig, WavinessConfig, load_config
from hdd_spindle_sim.model.bearings import waviness_directions
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.frf import hammer_point
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.solve.modal_recursion import (decoupled_blocks, filter_modes, foh_gains, modal_basis, powers,
                                                   sum_of_exponentials)
from hdd_spindle_sim.solve.time_response import (ExactStepper, foh_discretization, half_sine_pulse, input_matrix,
                                                 simulate_bdf, simulate_exact)
from hdd_spindle_sim.units import rpm_to_rad_s

FS = 16384.0


EXAMPLE1 = Path(__file__).resolve().parents[2] / "config" / "paper_example1.yaml"


@pytest.fixture(scope="module")
def model():
    return assemble_spindle(SpindleConfig())


class DenseRecursion:
    """The definition of the exact first-order-hold discretisation, stepped sample by sample:
    ``x_k = Phi x_(k-1) + Gamma_a u_(k-1) + Gamma_b u_k`` (matrices from :func:`foh_discretization`)."""

    def __init__(self, model, directions, x0=None, u_last=None):
        self.model, self.b = model, input_matrix(model, directions)
        self.x = np.zeros(2 * model.n_dof) if x0 is None else np.array(x0, dtype=float)
        self.u_last = np.zeros(directions.shape[1]) if u_last is None else np.array(u_last, dtype=float)

    def step(self, speed, u, substeps=1):
        phi, g_a, g_b = foh_discretization(self.model.state_space(speed)[0], self.b, 1.0 / FS / substeps)
        out = []
        for k, u_k in enumerate(u):
            self.x = phi @ self.x + g_a @ self.u_last + g_b @ u_k
            self.u_last = u_k
            if (k + 1) % substeps == 0:
                out.append(self.x)
        return np.array(out)


def _lsim_states(model, speed, b, u, fs):
    """All states of ``scipy.signal.lsim`` (first-order hold, its default) for the input ``u`` along ``b``."""
    a, _ = model.state_space(speed)
    n_state = len(a)
    _, _, x = scipy.signal.lsim((a, input_matrix(model, b[:, None]), np.eye(n_state), np.zeros((n_state, 1))),
                                u, np.arange(len(u)) / fs)
    return x


def _relative_difference(response, states):
    """Largest difference of displacements and of velocities, each relative to its own largest value."""
    n = response.displacement.shape[1]
    return max(np.abs(response.displacement - states[:, :n]).max() / np.abs(states[:, :n]).max(),
               np.abs(response.velocity - states[:, n:]).max() / np.abs(states[:, n:]).max())


def _hammer(model):
    hp = hammer_point(model)
    return model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0]


def test_first_order_hold_is_exact_for_a_ramp_input():
    """Reference: x' = -a x + u with u = t has x(t) = t/a - 1/a^2 + e^{-a t}/a^2 for x(0) = 0."""
    a, dt = 3.0, 0.05
    phi, g_a, g_b = foh_discretization(np.array([[-a]]), np.array([[1.0]]), dt)
    t = np.arange(0, 41) * dt
    x = [0.0]
    for k in range(40):
        x.append((phi @ [x[-1]] + g_a @ [t[k]] + g_b @ [t[k + 1]])[0])
    assert_allclose(x, t / a - 1 / a**2 + np.exp(-a * t) / a**2, rtol=1e-12, atol=1e-15)


def test_exact_discretisation_agrees_with_bdf_on_an_impact(model):
    """Exact discretisation and implicit BDF (the paper's method) agree to 1e-6 relative on the
    LDV response to a hammer impact at 7200 rpm (20 ms record)."""
    hp = hammer_point(model)
    b, _ = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)
    n = int(0.02 * FS)
    u = half_sine_pulse(0.1, 2.5e-4, FS, n, start_s=1e-3)[:, None]
    speed = rpm_to_rad_s(7200.0)
    exact = simulate_exact(model, speed, b[:, None], u, FS).displacement @ b
    bdf = simulate_bdf(model, speed, b[:, None], u, FS, rtol=1e-10).displacement @ b
    assert np.linalg.norm(exact - bdf) / np.linalg.norm(exact) < 1e-6


def test_stepper_blocks_equal_one_long_run(model):
    """Stepping in blocks of any size gives the same samples as one call (state carried over)."""
    hp = hammer_point(model)
    b, _ = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)
    u = half_sine_pulse(0.1, 2.5e-4, FS, 3000, start_s=1e-3)[:, None]
    one = ExactStepper(model, b[:, None], FS)
    one.set_speed(800.0)
    full = one.step(u)
    many = ExactStepper(model, b[:, None], FS)
    many.set_speed(800.0)
    parts = np.vstack([many.step(u[i:i + 777]) for i in range(0, 3000, 777)])
    assert_allclose(parts, full, rtol=0, atol=1e-14 * np.abs(full).max())


def test_undamped_stepping_conserves_energy():
    """Invariant: with D = 0 the ground-frame energy 1/2 p'^T M p' + 1/2 p^T K(Omega) p is conserved
    (G does no work); after an impact it stays constant to 1e-9 relative over 0.1 s."""
    cfg = SpindleConfig()
    cfg = cfg.replace(disk=dataclasses.replace(cfg.disk, modal_damping_ratio=0.0),
                      bearings=dataclasses.replace(cfg.bearings, radial_damping_n_s_m=0.0, axial_damping_n_s_m=0.0))
    m = assemble_spindle(cfg)
    hp = hammer_point(m)
    b, _ = m.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)
    u = half_sine_pulse(0.1, 2.5e-4, FS, int(0.1 * FS), start_s=1e-3)[:, None]
    speed = rpm_to_rad_s(10000.0)
    r = simulate_exact(m, speed, b[:, None], u, FS)
    k = m.K(speed)
    energy = 0.5 * np.einsum("ti,ij,tj->t", r.velocity, m.M, r.velocity) + 0.5 * np.einsum(
        "ti,ij,tj->t", r.displacement, k, r.displacement)
    after = energy[int(2e-3 * FS):]
    assert after.max() > 0
    assert (after.max() - after.min()) / after.max() < 1e-9


def _participation(model, speed, force_direction):
    """|left eigenvector . force| per mode, normalised: the share of each mode in the forced response."""
    a, m_inv = model.state_space(speed)
    lam, left, right = scipy.linalg.eig(a, left=True)
    keep = lam.imag > 0
    b = np.concatenate([np.zeros(model.n_dof), m_inv @ force_direction])
    scale = np.abs(np.einsum("ik,ik->k", left.conj(), right))
    part = np.abs(left.conj().T @ b) / scale * np.linalg.norm(right[: model.n_dof], axis=0)
    md = modes(model, speed)
    order = np.argsort(lam.imag[keep])
    return part[keep][order] / part[keep].max(), md.labels


@pytest.mark.parametrize("speed_rpm", [0.0, 7000.0])
def test_bearing_forces_excite_only_unbalanced_and_rigid_modes(speed_rpm):
    """docs/design.md (selectivity): forces at a bearing reach only the hub and, through it, the
    unbalanced (0,0)/(0,1) modes; balanced modes and n >= 2 modes get exactly nothing (to round-off)."""
    model = assemble_spindle(SpindleConfig(waviness=WavinessConfig(enabled=True)))
    dirs = waviness_directions(model)
    part, labels = _participation(model, rpm_to_rad_s(speed_rpm), dirs @ np.array([1.0, 0.7, 0.3]))
    for p, label in zip(part, labels):
        if "balanced" in label and "unbalanced" not in label or label.startswith(("(0,2)", "(0,3)")):
            assert p < 1e-8, (label, p)
        else:
            assert p > 1e-6, (label, p)


def test_an_impact_on_one_disk_excites_balanced_and_n_ge_2_modes_too():
    """docs/design.md (selectivity): an impact on one disk excites the balanced and n >= 2 modes as well."""
    model = assemble_spindle(SpindleConfig(stack=StackConfig(n_disks=3)))
    hp = hammer_point(model)
    b, _ = model.point_vector(hp.disk_index, hp.radius_m, 0.3)
    part, labels = _participation(model, rpm_to_rad_s(7000.0), b)
    for family in ("(0,1) balanced", "(0,0) balanced", "(0,2)", "(0,3)"):
        assert max(p for p, lab in zip(part, labels) if lab.startswith(family)) > 1e-3, family


def test_speed_change_exact_blocks_match_bdf_with_the_same_schedule(model):
    """Speed changes: the exact stepper with the speed switched between blocks equals BDF integrating the
    same piecewise-constant speed (1e-6 relative over a 30 ms impact record with two speed steps)."""
    hp = hammer_point(model)
    b, _ = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)
    n = int(0.03 * FS)
    u = half_sine_pulse(0.1, 2.5e-4, FS, n, start_s=1e-3)[:, None]
    edges, speeds = [0, n // 3, 2 * n // 3, n], [600.0, 900.0, 1200.0]
    stepper = ExactStepper(model, b[:, None], FS)
    stepper.u_last = u[0].copy()
    states = [stepper.x.copy()]
    for (k0, k1), w in zip(zip(edges[:-1], edges[1:]), speeds):
        stepper.set_speed(w)
        states.extend(stepper.step(u[max(k0, 1):k1]))
    exact = np.array(states)[:, : model.n_dof] @ b

    def schedule(t):
        k = t * FS
        return speeds[0] if k <= edges[1] - 1 else (speeds[1] if k <= edges[2] - 1 else speeds[2])

    bdf = simulate_bdf(model, schedule, b[:, None], u, FS, rtol=1e-10).displacement @ b
    assert np.linalg.norm(exact - bdf) / np.linalg.norm(exact) < 1e-6


def test_waviness_steady_state_matches_the_harmonic_solution():
    """A single forward outer-race line at constant speed: after the transient, the LDV displacement equals
    the harmonic solution Re[c (K - w^2 M + i w (G + D))^-1 F_hat e^{i w t}] (a linear solve, independent of
    time stepping). A first-order hold at 16 kHz distorts a 590 Hz sine by ~(pi f dt)^2/3 = 0.4 %; with the
    force given on a 16x finer grid the error falls below 1e-4."""
    cfg = SpindleConfig(waviness=WavinessConfig(enabled=True, lines=("outer_forward",)))
    m = assemble_spindle(cfg)
    speed = rpm_to_rad_s(7000.0)
    from hdd_spindle_sim.model.bearings import waviness_force, waviness_lines

    line = waviness_lines(m, speed)[0][0]
    w = 2 * np.pi * line.frequency_hz
    sub = 16
    t = np.arange(1, int(1.5 * FS) + 1) / FS
    t_fine = np.arange(1, len(t) * sub + 1) / (FS * sub)
    stepper = ExactStepper(m, np.eye(m.n_dof), FS)
    stepper.set_speed(speed)
    stepper.u_last = waviness_force(m, speed, [0.0])[0]
    coarse = stepper.step(waviness_force(m, speed, t_fine), substeps=sub)
    c, _ = m.point_vector(3, 0.047, 0.0)
    y = coarse[:, : m.n_dof] @ c
    # complex amplitude of the force: F(t) = Re[F_hat e^{i w t}] from two samples a quarter period apart
    f_hat = waviness_force(m, speed, [0.0])[0] - 1j * waviness_force(m, speed, [0.25 / line.frequency_hz])[0]
    z = np.linalg.solve(m.K(speed) - w**2 * m.M + 1j * w * (m.G(speed) + m.D), f_hat)
    harmonic = np.real((c @ z) * np.exp(1j * w * t))
    tail = t > 1.0
    assert np.max(np.abs(y[tail] - harmonic[tail])) < 1e-4 * np.max(np.abs(harmonic))


def test_modal_stepping_equals_the_dense_recursion(model):
    """ExactStepper (modal path, outputs only) reproduces the dense matrix recursion, the definition of the
    exact first-order-hold discretisation, to 1e-10 of the response: from a non-zero state, across calls
    with zero stretches before and after the input (closed-form free decay), a dense input (the filters),
    a speed change and 16 sub-steps per sample starting off the output grid."""
    rng = np.random.default_rng(5)
    b = _hammer(model)
    n = model.n_dof
    c_out = np.zeros((2, 2 * n))
    c_out[0, :n], c_out[1, n:] = b, b
    x0 = rng.normal(size=2 * n) * 1e-9
    pulse = half_sine_pulse(0.1, 2.5e-4, FS, 3000, start_s=0.05)[:, None]
    noise = rng.normal(size=(1500, 1)) * 0.01
    fine_pulse = half_sine_pulse(0.1, 2.5e-4, 16 * FS, 192, start_s=37 / (16 * FS))[:, None]
    dense = DenseRecursion(model, b[:, None], x0=x0)
    modal = ExactStepper(model, b[:, None], FS, x0=x0, output_matrix=c_out)
    ref, got = [], []
    for u, w, substeps in ((pulse, 700.0, 1), (noise, 700.0, 1), (np.zeros((200, 1)), 900.0, 1),
                           (fine_pulse, 900.0, 16)):
        modal.set_speed(w)
        ref.append(dense.step(w, u, substeps) @ c_out.T)
        got.append(modal.step(u, substeps))
    ref, got = np.vstack(ref), np.vstack(got)
    assert np.all(np.max(np.abs(got - ref), axis=0) < 1e-10 * np.abs(ref).max(axis=0))
    assert_allclose(modal.x, dense.x, rtol=0, atol=1e-10 * np.abs(dense.x).max())


def test_sinusoid_closed_form_equals_the_dense_recursion(model):
    """ExactStepper.step_sinusoids (the forced part of each mode in closed form, the rig's path at one speed)
    reproduces the dense matrix recursion x_(k+1) = Phi x_k + Gamma_a u_k + Gamma_b u_(k+1), the definition
    of the exact first-order-hold discretisation, on four lines into four inputs from a non-zero state and
    an input u_last off the sinusoids, across two calls and a speed change; and with no lines it is the
    free decay."""
    rng = np.random.default_rng(3)
    directions = rng.normal(size=(model.n_dof, 4))
    c_out = rng.normal(size=(3, 2 * model.n_dof))
    phasors = rng.normal(size=(4, 4)) + 1j * rng.normal(size=(4, 4))
    rates = np.array([0.21, 0.22, 0.31, 1.7])          # rad per sample: 550-4430 Hz at 16 kHz
    x0 = rng.normal(size=2 * model.n_dof) * 1e-9
    u_last = rng.normal(size=4)
    dense = DenseRecursion(model, directions, x0=x0, u_last=u_last)
    closed = ExactStepper(model, directions, FS, x0=x0, output_matrix=c_out)
    closed.u_last = u_last.copy()
    ref, got, k0 = [], [], 0
    for n, w in ((1000, 700.0), (1024, 700.0), (777, 900.0)):
        closed.set_speed(w)
        start = phasors * np.exp(1j * rates * k0)[:, None]
        u = np.real(np.exp(1j * np.outer(np.arange(n), rates)) @ start)
        ref.append(dense.step(w, u) @ c_out.T)
        got.append(closed.step_sinusoids(n, start, rates))
        k0 += n
    ref, got = np.vstack(ref), np.vstack(got)
    assert np.all(np.max(np.abs(got - ref), axis=0) < 1e-10 * np.abs(ref).max(axis=0))
    assert_allclose(closed.x, dense.x, rtol=0, atol=1e-10 * np.abs(dense.x).max())
    free = dense.step(900.0, np.zeros((500, 4))) @ c_out.T
    assert_allclose(closed.step_sinusoids(500, np.zeros((0, 4)), np.zeros(0)), free, rtol=0,
                    atol=1e-10 * np.abs(free).max())


def test_sinusoid_closed_form_follows_the_modes_the_outputs_see(model):
    """The closed form leaves out the modes whose outputs are exactly zero (a subsystem at rest, one the
    outputs do not see) and keeps one table of powers per set of modes and lines: waviness lines into the
    bearing force directions (which move only the hub-coupled modes) with the outputs at the hammer point,
    then an impact there (the disk's n >= 2 modes start to move), then the same lines at the same speed
    again, another speed and back. Every output equals the dense recursion (the definition of the exact
    first-order hold) to 1e-10: a table kept from before the impact, or from the other speed, would not."""
    b = _hammer(model)
    n = model.n_dof
    directions = np.column_stack([b, waviness_directions(model)])
    c_out = np.zeros((2, 2 * n))
    c_out[0, :n], c_out[1, n:] = b, b
    rng = np.random.default_rng(12)
    phasors = np.zeros((2, 4), dtype=complex)
    phasors[:, 1:] = (rng.normal(size=(2, 3)) + 1j * rng.normal(size=(2, 3))) * 1e-3
    rates = np.array([0.05, 0.13])
    dense = DenseRecursion(model, directions)
    closed = ExactStepper(model, directions, FS, output_matrix=c_out)
    pulse = np.zeros((64, 4))
    pulse[:, 0] = half_sine_pulse(0.1, 2.5e-4, FS, 64, start_s=1e-3)
    ref, got, k0 = [], [], 0
    for kind, n_samples, w in (("lines", 700, 700.0), ("impact", 64, 700.0), ("lines", 900, 700.0),
                               ("lines", 300, 800.0), ("lines", 500, 700.0)):
        closed.set_speed(w)
        start = phasors * np.exp(1j * rates * k0)[:, None]
        u = np.real(np.exp(1j * np.outer(np.arange(n_samples), rates)) @ start)
        if kind == "impact":
            u = u + pulse
            got.append(closed.step(u))
        else:
            got.append(closed.step_sinusoids(n_samples, start, rates))
        ref.append(dense.step(w, u) @ c_out.T)
        k0 += n_samples
    ref, got = np.vstack(ref), np.vstack(got)
    assert np.all(np.max(np.abs(got - ref), axis=0) < 1e-10 * np.abs(ref).max(axis=0))


@pytest.mark.parametrize("speed_rpm", [0.0, 7200.0])
def test_example1_hammer_record_equals_scipy_lsim(speed_rpm):
    """Example 1 (config/paper_example1.yaml), one 0.5 s hammer record at the LDV rate: every state of
    simulate_exact equals scipy.signal.lsim (an independent first-order-hold implementation, dense matrix
    exponential) to 1e-10. The model has exactly repeated eigenvalues (the balanced and n >= 2 modes of four
    identical disks: 8-fold at rest, 4-fold spinning), and the eigenbasis still serves (it is well conditioned)."""
    cfg = load_config(EXAMPLE1)
    model = assemble_spindle(cfg)
    fs = cfg.vibrometer.sample_rate_hz
    speed = rpm_to_rad_s(speed_rpm)
    lam = np.linalg.eigvals(model.state_space(speed)[0])
    lam = lam[lam.imag > 0]
    multiplicity = max(np.sum(np.abs(lam - x) < 1e-12 * np.abs(x)) for x in lam)
    assert multiplicity == (8 if speed_rpm == 0.0 else 4)
    assert modal_basis(model.state_space(speed)[0]) is not None
    b = _hammer(model)
    u = half_sine_pulse(cfg.hammer.peak_force_n, cfg.hammer.duration_s, fs, int(cfg.sweep.record_length_s * fs),
                        start_s=cfg.sweep.pre_trigger_s)
    got = simulate_exact(model, speed, b[:, None], u[:, None], fs)
    assert _relative_difference(got, _lsim_states(model, speed, b, u, fs)) < 1e-10


def test_a_dense_input_equals_scipy_lsim(model):
    """A random force at every sample (the per-mode filters run over the whole record, no free decay): every
    state equals scipy.signal.lsim to 1e-10, from a non-zero initial state."""
    rng = np.random.default_rng(11)
    b = _hammer(model)
    u = rng.normal(size=4096) * 0.01
    x0 = rng.normal(size=2 * model.n_dof) * 1e-9
    a, _ = model.state_space(900.0)
    n_state = len(a)
    _, _, ref = scipy.signal.lsim((a, input_matrix(model, b[:, None]), np.eye(n_state), np.zeros((n_state, 1))),
                                  u, np.arange(len(u)) / FS, X0=x0)
    assert _relative_difference(simulate_exact(model, 900.0, b[:, None], u[:, None], FS, x0=x0), ref) < 1e-10


def _critically_damped(model, zeta_lowest):
    """The model at rest with modal damping 0.01, the lowest mode's ratio ``zeta_lowest`` (1: critical damping,
    a double real eigenvalue with one eigenvector, a defective A)."""
    w2, modes_ = scipy.linalg.eigh(model.K0, model.M)
    zeta = np.full(len(w2), 0.01)
    zeta[0] = zeta_lowest
    damping = model.M @ modes_ @ np.diag(2.0 * zeta * np.sqrt(w2)) @ modes_.T @ model.M
    return dataclasses.replace(model, D=damping, G1=np.zeros_like(model.G1))


@pytest.mark.parametrize("zeta_lowest,modal", [(1.0, False), (1.001, True)])
def test_defective_or_nearly_defective_systems_equal_scipy_lsim(model, zeta_lowest, modal):
    """A critically damped mode makes A defective (a Jordan block): its eigenvector matrix is singular to
    round-off, the eigenbasis is refused and the stepper falls back to the dense recursion; 0.1 % above
    critical damping it is ill-conditioned (condition ~1e3) but still accepted. Either way every state
    equals scipy.signal.lsim to 1e-10."""
    m = _critically_damped(model, zeta_lowest)
    a, _ = m.state_space(0.0)
    basis = modal_basis(a)
    assert (basis is not None) == modal
    assert modal_basis(a, max_condition=np.inf).condition > (1e8 if zeta_lowest == 1.0 else 3e2)
    b = _hammer(m)
    u = half_sine_pulse(0.1, 2.5e-4, FS, 2048, start_s=1e-3)
    got = simulate_exact(m, 0.0, b[:, None], u[:, None], FS)
    assert _relative_difference(got, _lsim_states(m, 0.0, b, u, FS)) < 1e-10


@pytest.mark.parametrize("s", [1e-6 + 3e-5j, -2e-3 + 0.4j, -0.3 + 0.45j, -0.05 + 0.6j, -1.0 + 3.0j, 2.0])
def test_modal_hold_gains_equal_the_block_matrix_exponential(s):
    """foh_gains (phi_1, phi_2 in closed form, by Taylor series for |s| < 0.5) equal the first-order-hold
    blocks of the exponential of [[a h, h, 0], [0, 0, 1], [0, 0, 0]] (Franklin, Powell & Workman,
    Sec. 6.3.2) for a scalar a = s / h, to 1e-13 relative, on both sides of the series radius."""
    h = 1.0 / FS
    e = scipy.linalg.expm(np.array([[s, h, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]], dtype=complex))
    lam_d, gain_a, gain_b = foh_gains(np.array([s / h]), h)
    assert_allclose([lam_d[0], gain_a[0], gain_b[0]], [e[0, 0], e[0, 1] - e[0, 2], e[0, 2]], rtol=1e-13)


def test_power_tables_are_the_powers():
    """powers (P[64 q + r] = P[64 q] P[r]) equals exp(k exponent) computed directly, to 1e-12 relative, and
    sum_of_exponentials (blocks of 32 steps, one real product) is Re(P a) computed directly to 1e-12 of its
    largest value, for lengths below, at and above the blocks; with no exponent, zeros of n rows."""
    exponent = np.array([-1e-4 + 0.2j, 0.3j, -0.02, 1j * 1.7, 2e-5 - 0.9j])
    for n in (1, 63, 64, 65, 1000, 64 * 16 * 3 + 70):
        p = powers(exponent, n)
        direct = np.exp(np.arange(n)[:, None] * exponent[None, :])
        assert p.shape == (n, len(exponent))
        assert np.max(np.abs(p - direct)) < 1e-12 * np.abs(direct).max()
        k = np.arange(n)[:, None]
        amplitudes = np.array([[1.0, 0.5j], [2.0, -1.0], [0.3j, 0.0], [1.0 + 1.0j, 2.0], [-0.5, 0.1]])
        assert_allclose(sum_of_exponentials(exponent, amplitudes, n), np.real(direct @ amplitudes), rtol=0,
                        atol=1e-12 * np.abs(direct @ amplitudes).max())
    assert sum_of_exponentials(np.zeros(0, dtype=complex), np.zeros((0, 3)), 100).shape == (100, 3)


def test_scaled_running_sum_equals_the_plain_recursion():
    """filter_modes (a running sum scaled by e^(-j exponent), in chunks short enough not to overflow) equals the
    plain recursion z_k = e^exponent z_(k-1) + d_k, its definition, to 1e-12 of each mode's largest value:
    lightly damped, undamped, growing and so heavily damped modes (200 e-folds per step) that the chunks
    are one step long."""
    rng = np.random.default_rng(8)
    exponent = np.array([-1e-4 + 0.2j, 0.3j, 2e-4 + 2.9j, -0.5 + 1.0j, -0.02, -200.0 + 0.1j])
    drive = rng.normal(size=(3000, 6)) + 1j * rng.normal(size=(3000, 6))
    z0 = rng.normal(size=6) + 1j * rng.normal(size=6)
    for exps in (exponent[:5], exponent):      # chunks of 1024 steps, then of one step
        ref, z = [], z0[:len(exps)]
        for d in drive[:, :len(exps)]:
            z = np.exp(exps) * z + d
            ref.append(z)
        ref = np.array(ref)
        got = filter_modes(exps, drive[:, :len(exps)], z0[:len(exps)])
        assert np.all(np.abs(got - ref).max(axis=0) < 1e-12 * np.abs(ref).max(axis=0))


@pytest.mark.parametrize("speed_rpm,sizes", [(0.0, [12, 12, 10] + [2] * 16), (7200.0, [24, 10] + [4] * 8)])
def test_decoupled_blocks_are_the_independent_mode_families(speed_rpm, sizes):
    """docs/design.md (balanced and unbalanced groups): only n = 0 couples with hub axial motion and only
    n = 1 with hub rocking, so Example 1's state space splits into the hub axial + n = 0 block (5 DOFs),
    the rocking + n = 1 block (12 DOFs, two planes at rest) and one block per disk and n >= 2 family (its
    cos/sin pair, split at rest); A is exactly zero between blocks, and each block is closed."""
    model = assemble_spindle(load_config(EXAMPLE1))
    a, _ = model.state_space(rpm_to_rad_s(speed_rpm))
    blocks = decoupled_blocks(a)
    assert sorted(map(len, blocks), reverse=True) == sizes
    assert sorted(np.concatenate(blocks)) == list(range(len(a)))
    label = np.empty(len(a), dtype=int)
    for k, idx in enumerate(blocks):
        label[idx] = k
    assert np.all(a[label[:, None] != label[None, :]] == 0.0)
    n = model.n_dof
    for idx in blocks:      # a block holds both the displacement and the velocity of its DOFs
        dofs = set(idx % n)
        assert set(idx) == dofs | {d + n for d in dofs}


def test_a_ramp_keeps_few_dense_discretisations_and_steps_as_the_dense_recursion(model):
    """A ramp (32-sample blocks, each at a new speed: the dense path) over 40 speeds and back down the
    same speeds keeps at most ``DENSE_CACHE_SIZE`` dense discretisations (not one per speed), none in the
    cache of the dwelling speeds, and its response is the dense recursion's (the definition of the exact
    first-order hold, scipy's expm) to 1e-10: a speed recomputed after its eviction steps the same."""
    rng = np.random.default_rng(7)
    b = _hammer(model)
    speeds = np.concatenate([np.linspace(100.0, 900.0, 40), np.linspace(900.0, 100.0, 40)])
    u = rng.normal(size=(len(speeds), 32, 1)) * 0.01
    stepper, dense = ExactStepper(model, b[:, None], FS, cache_size=256), DenseRecursion(model, b[:, None])
    got, ref = [], []
    for w, u_block in zip(speeds, u):
        stepper.set_speed(w)
        got.append(stepper.step(u_block))
        ref.append(dense.step(w, u_block))
    assert len(stepper._dense_cache) == ExactStepper.DENSE_CACHE_SIZE == 8
    assert not any(key[0] == "dense" for key in stepper._cache)
    got, ref = np.vstack(got), np.vstack(ref)
    assert np.max(np.abs(got - ref)) < 1e-10 * np.abs(ref).max()


def test_scaled_sum_tables_grow_with_the_longest_drive(model):
    """The filter's running-sum tables are built as long as the drive asked for (a contact's few dozen
    sub-steps, not the 1024-step chunk) and rebuilt longer when a longer drive comes at the same speed:
    after an 80-sample drive, a 3000-sample one from the same state gives bit for bit what a stepper that
    saw only it gives (a table kept at 80 steps would chunk the sum differently), and both equal the dense
    recursion (the definition of the exact first-order hold) to 1e-10."""
    rng = np.random.default_rng(13)
    b = _hammer(model)
    x0 = rng.normal(size=2 * model.n_dof) * 1e-9
    u_short, u_long = rng.normal(size=(80, 1)) * 0.01, rng.normal(size=(3000, 1)) * 0.01
    seen_short = ExactStepper(model, b[:, None], FS, x0=x0)   # every mode moving: one set of tables
    seen_short.set_speed(700.0)
    seen_short.step(u_short)
    assert len(seen_short._scaled_cache) == 1 and len(next(iter(seen_short._scaled_cache.values()))[0]) == 80
    seen_short.x, seen_short.u_last = x0.copy(), np.zeros(1)
    fresh = ExactStepper(model, b[:, None], FS, x0=x0)
    fresh.set_speed(700.0)
    got = seen_short.step(u_long)
    assert np.array_equal(got, fresh.step(u_long))
    ref = DenseRecursion(model, b[:, None], x0=x0).step(700.0, u_long)
    assert np.max(np.abs(got - ref)) < 1e-10 * np.abs(ref).max()


def test_contact_substep_tables_stay_few_and_step_as_the_dense_recursion(model):
    """Dwells at 7 speeds, each a 96-sample block (its eigenbasis) and a 64-sample block on a 16x finer
    grid (the filter's scaled running-sum tables, 0.5-0.7 MB each), then back at the first two speeds:
    at most ``SCALED_CACHE_SIZE`` of those tables are kept (not one per speed), none in the cache of the
    dwelling speeds, and the response is the dense recursion's (the definition of the exact first-order
    hold, scipy's expm) to 1e-10: a speed whose tables were evicted steps the same."""
    rng = np.random.default_rng(11)
    b = _hammer(model)
    speeds = list(np.linspace(200.0, 800.0, 7)) + [200.0, 300.0]
    stepper, dense = ExactStepper(model, b[:, None], FS, cache_size=256), DenseRecursion(model, b[:, None])
    got, ref = [], []
    for w in speeds:
        stepper.set_speed(w)
        for substeps, n in ((1, 96), (16, 64 * 16)):
            u = rng.normal(size=(n, 1)) * 0.01
            got.append(stepper.step(u, substeps=substeps))
            ref.append(dense.step(w, u, substeps=substeps))
    assert len(stepper._scaled_cache) == ExactStepper.SCALED_CACHE_SIZE == 4
    assert not any(key[0] == "scaled" for key in stepper._cache)
    got, ref = np.vstack(got), np.vstack(ref)
    assert np.max(np.abs(got - ref)) < 1e-10 * np.abs(ref).max()
