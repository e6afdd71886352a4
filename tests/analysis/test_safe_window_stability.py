"""The safe window's stability rule: unstable speeds, and hub modes below a log-decrement margin, are unsafe.

References: the rigid rotor written from first principles and its closed-form onset in
tests/rigid_rotor.py (Childs, Turbomachinery Rotordynamics, 1993, Sec. 3.5): for the
symmetric rigid rotor the translation's forward whirl loses its damping at ``q = c sqrt(2 k / m)``; the
speed at which its log decrement falls to a margin is found here on that independent rotor by root
finding. The ball bearings' window of the paper's Example 2 (6800-7600 rpm read off Fig. 9/10) must not
move: below the disks' critical speed the model is passive and no mode grows; above it the
Kelvin-Tait-Chetaev theorem makes the backward wave grow from the speed at which the stiffness
``K0 + Omega^2 K2`` turns singular.
"""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from rigid_rotor import RPM, closed_form_onsets, rigid_rotor_eigenvalues, symmetric_rotor

from hdd_spindle_sim.analysis import safe_window
from hdd_spindle_sim.analysis.safe_window import safe_operating_window
from hdd_spindle_sim.analysis.safe_window_batch import batch_safe_windows
from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.rig.report import _markdown, safe_window_section
from hdd_spindle_sim.solve.stability import is_passive

K, C, BETA = 1.0e6, 100.0, 0.75        # translation goes first (I_d beta < I_p: the cone never does)


@pytest.fixture(scope="module")
def rotor():
    probe = symmetric_rotor([100.0, 200.0], K, C, BETA * C)
    onset = closed_form_onsets(probe, K, C, BETA)[0]
    cfg = symmetric_rotor([100.0, 1.5 * onset / RPM], K, C, BETA * C)
    return cfg, assemble_spindle(cfg), onset


def test_unstable_speeds_leave_the_window_at_the_closed_form_onset(rotor):
    """The window ends at the onset ``q = c sqrt(2k/m)`` (to 1e-4); the range above is unsafe, 'unstable',
    named by the mode that loses its damping there."""
    cfg, model, onset = rotor
    speeds = np.linspace(300.0, 1.45 * onset / RPM, 50) * RPM
    w = safe_operating_window(model, speeds, margin_fraction=0.02)
    assert len(w.safe_ranges_rpm) == 1 and w.safe_ranges_rpm[0][0] == pytest.approx(300.0)
    assert w.safe_ranges_rpm[0][1] == pytest.approx(onset / RPM, rel=1e-4)
    (lim,) = w.stability_limits
    assert (lim.reason, lim.mode_label) == ("unstable", "lateral forward")
    assert lim.start_rpm == pytest.approx(onset / RPM, rel=1e-4) and lim.stop_rpm == pytest.approx(speeds[-1] / RPM)
    assert lim.least_log_decrement < 0 and w.crossings == [] and w.min_log_decrement == 0.0
    assert np.all((w.stability_deficit < 0) == (speeds > onset))


def test_a_log_decrement_margin_moves_the_edge_to_where_the_hub_mode_reaches_it(rotor):
    """With ``min_log_decrement = 0.3`` the window ends where the least damped hub mode's decrement is 0.3,
    found on the independent rigid rotor; the disks' own modes (decrement 2 pi 0.005 = 0.031) do not count."""
    cfg, model, onset = rotor
    margin = 0.3

    def forward_lateral_decrement(speed):
        lam = rigid_rotor_eigenvalues(cfg, speed, model.fluid.coefficients(speed))
        return float(np.min(-2 * np.pi * lam.real / lam.imag))

    edge = scipy.optimize.brentq(lambda s: forward_lateral_decrement(s) - margin, 300 * RPM, onset, xtol=1e-9)
    speeds = np.linspace(300.0, 1.45 * onset / RPM, 50) * RPM
    w = safe_operating_window(model, speeds, margin_fraction=0.02, min_log_decrement=margin)
    assert w.safe_ranges_rpm[0][1] == pytest.approx(edge / RPM, rel=1e-4)
    (lim,) = w.stability_limits
    assert lim.reason == "unstable" and lim.start_rpm == pytest.approx(edge / RPM, rel=1e-4)
    below = safe_operating_window(model, speeds[speeds < onset * 0.99], margin_fraction=0.02, min_log_decrement=margin)
    assert [lim.reason for lim in below.stability_limits] == ["log decrement below 0.3"]
    assert below.stability_limits[0].least_log_decrement == pytest.approx(
        forward_lateral_decrement(speeds[speeds < onset * 0.99][-1]), rel=1e-3)


def test_config_margin_reaches_the_report(rotor):
    """``bearings.fdb.min_log_decrement`` is the window's default margin, and report.json / report.md show
    the unsafe ranges with their reason and mode (no bearing lines with fluid bearings)."""
    cfg, _, onset = rotor
    top = 1.45 * onset / RPM
    cfg = cfg.replace(sweep=cfg.sweep.__class__(start_speed_rad_s=300 * RPM, stop_speed_rad_s=top * RPM,
                                                 step_speed_rad_s=100 * RPM, max_speed_rad_s=1.5 * top * RPM),
                      bearings=cfg.bearings.__class__(**{**cfg.bearings.__dict__, "fdb": cfg.bearings.fdb.__class__(
                          **{**cfg.bearings.fdb.__dict__, "min_log_decrement": 0.3})}))
    section = safe_window_section(cfg, assemble_spindle(cfg))
    assert section["lines"] == [] and section["min_log_decrement"] == 0.3
    assert [lim["reason"] for lim in section["stability_limits"]] == ["unstable"]
    report = {"config_name": "x", "exit_status": "ok", "message": "", "n_steps": 0, "n_steps_planned": 0, "seed": 0,
              "safe_window": section, "steps": []}
    text = _markdown(report)
    assert "No bearing defect lines (fluid-dynamic bearings)" in text
    assert "| unstable | rocking forward |" in text     # the rocking mode reaches 0.3 first


def test_ball_bearings_below_the_critical_speed_are_passive_and_keep_their_window(monkeypatch):
    """Example 2 on ball bearings over the study's grid (6000-8500 rpm, 10 rpm): the model is passive
    (``K(Omega)`` symmetric positive definite, ``D`` symmetric positive semi-definite, ``G1`` skew), so the
    window does not solve the stability rule. The invariant: a passive model has no growing mode, so the
    full rule, solved here at every grid speed, finds every least damping ratio positive, takes nothing
    out and gives the same window, field for field; the batched path gives it too."""
    cfg = load_config("config/paper_example2.yaml")
    model = assemble_spindle(cfg)
    speeds = np.arange(6000.0, 8501.0, 10.0) * RPM
    assert is_passive(model, speeds) and math.isclose(cfg.bearings.min_log_decrement, 0.0)
    w = safe_operating_window(model, speeds, margin_fraction=0.02, mode_nodes=8)
    assert w.stability_limits == [] and w.stability_deficit.size == 0 and w.min_log_decrement == 0.0
    monkeypatch.setattr(safe_window, "is_passive", lambda *args: False)       # force the full rule
    full = safe_operating_window(model, speeds, margin_fraction=0.02, mode_nodes=8)
    assert full.stability_limits == [] and full.stability_deficit.shape == speeds.shape
    assert np.all(full.stability_deficit > 0.0)
    assert full.safe_ranges_rpm == w.safe_ranges_rpm and full.crossings == w.crossings
    np.testing.assert_array_equal(full.clearance_hz, w.clearance_hz)
    inside = [any(a <= r <= b for a, b in w.safe_ranges_rpm) for r in speeds / RPM]
    assert inside == list(w.clearance_hz >= 0) and 1 < sum(inside) < len(inside)
    (batched,) = batch_safe_windows([model], speeds, margin_fraction=0.02, mode_nodes=8)
    assert batched.stability_deficit.size == 0 and len(batched.safe_ranges_rpm) == len(w.safe_ranges_rpm)
    np.testing.assert_allclose(np.ravel(batched.safe_ranges_rpm), np.ravel(w.safe_ranges_rpm), rtol=1e-9)


def test_ball_bearings_above_the_critical_speed_are_not_passive_and_the_rule_finds_the_growing_wave():
    """Above the disks' critical speed the centrifugal term makes ``K(Omega) = K0 + Omega^2 K2`` indefinite;
    with damping on every coordinate (``D`` positive definite here) a gyroscopic system with an indefinite
    stiffness is unstable (Kelvin-Tait-Chetaev). Reference: the critical speed from the stiffness alone,
    the least ``Omega`` with ``det(K0 + Omega^2 K2) = 0`` (generalised eigenproblem ``K0 x = -s K2 x``,
    ``s = Omega^2``), independent of the state matrix's eigenvalues that the rule solves. The model is not
    passive on a grid across it, and the rule's unstable range starts there (to 1e-9), in the single and
    the batched window alike."""
    model = assemble_spindle(load_config("config/paper_example2.yaml"))
    assert np.linalg.eigvalsh(model.D)[0] > 0.0
    s = scipy.linalg.eigvals(model.K0, -model.K2)
    s = np.real(s[np.isfinite(s) & (np.abs(np.imag(s)) <= 1e-9 * np.abs(s)) & (np.real(s) > 0)])
    critical = float(np.sqrt(s.min()))
    assert 20000 * RPM < critical < 40000 * RPM
    speeds = np.linspace(20000.0, 40000.0, 41) * RPM
    assert is_passive(model, speeds[speeds < critical]) and not is_passive(model, speeds)
    single = safe_operating_window(model, speeds, margin_fraction=0.02)
    (batched,) = batch_safe_windows([model], speeds, margin_fraction=0.02)
    for w in (single, batched):
        (lim,) = w.stability_limits
        assert lim.reason == "unstable" and lim.least_log_decrement < 0
        assert lim.start_rpm == pytest.approx(critical / RPM, rel=1e-9)
        assert lim.stop_rpm == pytest.approx(40000.0, rel=1e-12)
        assert w.safe_ranges_rpm[-1][1] == pytest.approx(critical / RPM, rel=1e-9)
    assert batched.safe_ranges_rpm == single.safe_ranges_rpm
