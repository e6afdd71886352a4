"""Tests of analysis.modal_fit.

References: (1) an exact pole-residue FRF with known poles (the fit must return them to round-off);
(2) records simulated by ``rig.simulator.SpindleSimulator`` (exact discretisation, LDV noise floor
1e-11 m on) at 5400 rpm, whose true poles are the model's damped eigenvalues from
``solve.modal.modes``; (3) the exact exponential-window pole shift ``lambda_w = lambda - 1/tau``.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis import ImpactWindow, estimate_frf
from hdd_spindle_sim.analysis.modal_fit import fit_poles
from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.rig.simulator import SpindleSimulator
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import TWO_PI, rpm_to_rad_s

SPEED_RPM = 5400.0


def pole(fn, zeta):
    return TWO_PI * fn * (-zeta + 1j * np.sqrt(1 - zeta**2))


def pole_residue(f, poles, residues):
    w = TWO_PI * f
    return sum(r / (1j * w - p) + np.conj(r) / (1j * w - np.conj(p)) for p, r in zip(poles, residues))


def test_exact_two_mode_frf_recovers_poles():
    f = np.arange(0.0, 1500.0, 1.0)
    poles = [pole(700.0, 0.005), pole(706.0, 0.008), pole(1000.0, 0.01)]
    h = pole_residue(f, poles, [1e-3, -2e-3j, 5e-3])
    fit = fit_poles(f, h, band_hz=(680.0, 730.0), n_modes=2)
    # not round-off: the out-of-band poles are only approximately the straight-line residual a + b w;
    # measured pole error 5e-6 relative (damping ratios within 0.05 %)
    assert_allclose(fit.pole_rad_s, poles[:2], rtol=2e-5)
    assert_allclose(fit.damping_ratio, [0.005, 0.008], rtol=2e-3)
    assert fit.relative_rms_error < 1e-4


@pytest.fixture(scope="module")
def simulated():
    """Two 1-s impact records at 5400 rpm (Example 1): 1 Hz lines, responses decayed to < 1e-8."""
    cfg = load_config("config/paper_example1.yaml")
    sim = SpindleSimulator(cfg)
    speed = rpm_to_rad_s(SPEED_RPM)
    sim.command_speed(speed, ramp_rate_rad_s2=1e9)
    sim.advance(32)
    n = int(round(1.0 * sim.sample_rate_hz))
    force, disp = [], []
    for _ in range(2):
        sim.trigger_impact()
        block = sim.advance(n)
        force.append(block.force_n)
        disp.append(block.displacement_m)
    assert cfg.vibrometer.noise_floor_m > 0
    return sim, speed, np.array(force), np.array(disp)


@pytest.mark.parametrize("label", ["(0,1) unbalanced backward", "(0,2) backward", "(0,1) unbalanced forward",
                                   "(0,3) backward", "(0,2) forward", "(0,3) forward"])
def test_simulated_records_match_model_eigenvalues(simulated, label):
    sim, speed, force, disp = simulated
    est = estimate_frf(force, disp, sim.sample_rate_hz)
    md = modes(sim.model, speed)
    k = md.find(label)[0]
    f_model, zeta_model = md.frequency_hz[k], md.damping_ratio[k]
    fit = fit_poles(est.frequency_hz, est.H[0, 0], band_hz=(f_model - 8.0, f_model + 8.0))
    bin_hz = est.frequency_hz[1]
    assert len(fit) == 1
    # brief: frequency within a bin, damping within 10 %; measured: < 0.06 Hz and < 1.5 %
    assert abs(fit.frequency_hz[0] - f_model) < 0.1 * bin_hz
    assert abs(fit.damping_ratio[0] / zeta_model - 1) < 0.05


def test_close_pair_resolved_with_two_poles(simulated):
    """(0,0) unbalanced and balanced, 5.2 Hz apart (peaks B1/B2 of the paper's Fig. 7)."""
    sim, speed, force, disp = simulated
    est = estimate_frf(force, disp, sim.sample_rate_hz)
    md = modes(sim.model, speed)
    ref = [md.frequency_hz[md.find(lab)[0]] for lab in ("(0,0) unbalanced", "(0,0) balanced")]
    fit = fit_poles(est.frequency_hz, est.H[0, 0], band_hz=(ref[0] - 6.0, ref[1] + 6.0), n_modes=2)
    assert_allclose(fit.frequency_hz, ref, atol=0.1)


def test_exponential_window_is_undone(simulated):
    sim, speed, force, disp = simulated
    tau = 0.1                                                 # adds 1/(tau w) ~ 0.0028 at 575 Hz
    est = estimate_frf(force, disp, sim.sample_rate_hz, window=ImpactWindow(exponential_tau_s=tau))
    md = modes(sim.model, speed)
    k = md.find("(0,3) forward")[0]
    band = (md.frequency_hz[k] - 10.0, md.frequency_hz[k] + 10.0)
    raw = fit_poles(est.frequency_hz, est.H[0, 0], band_hz=band)
    fixed = fit_poles(est.frequency_hz, est.H[0, 0], band_hz=band, exponential_tau_s=est.exponential_tau_s)
    assert raw.damping_ratio[0] > 1.1 * md.damping_ratio[k]
    assert_allclose(fixed.damping_ratio[0], md.damping_ratio[k], rtol=0.02)
    assert_allclose(fixed.frequency_hz[0], md.frequency_hz[k], atol=0.05)


def test_errors():
    f = np.arange(10.0)
    with pytest.raises(ConfigError, match=r"band_hz=\(5, 3\)"):
        fit_poles(f, np.ones(10), band_hz=(5, 3))
    with pytest.raises(ConfigError, match=r"holds 3 lines; need >= 5"):
        fit_poles(f, np.ones(10), band_hz=(1, 3))
    with pytest.raises(ConfigError, match="n_modes=0"):
        fit_poles(f, np.ones(10), band_hz=(1, 8), n_modes=0)
    with pytest.raises(ConfigError, match=r"H\.shape=\(9,\)"):
        fit_poles(f, np.ones(9), band_hz=(1, 8))


def test_bands_fitted_together_equal_each_band_alone():
    """fit_bands: one stack of least-squares problems per pass, padded to the largest band. Reference:
    the exact pole-residue FRF's poles (as in the first test), and each band fitted alone; a band's fit
    must not depend on the others (their line counts, mode counts, iteration counts), so the stacked
    answer equals the lone one to round-off. A band with too few lines gets its ConfigError in place."""
    from hdd_spindle_sim.analysis.modal_fit import fit_bands

    f = np.arange(0.0, 3000.0, 0.5)
    poles = [pole(700.0, 0.005), pole(706.0, 0.008), pole(1000.0, 0.01), pole(1800.0, 0.003), pole(2500.0, 0.02)]
    h = pole_residue(f, poles, [1e-3, -2e-3j, 5e-3, 1e-3 + 1e-3j, 4e-3])
    weights = 0.5 + 0.5 * np.cos(f / 37.0) ** 2
    bands = [(680.0, 730.0), (2440.0, 2560.0), (990.0, 1010.0), (1800.0, 1801.0), (1790.0, 1810.0)]
    n_modes = [2, 1, 1, 1, 1]
    got = fit_bands(f, h, bands, n_modes, weights=weights, exponential_tau_s=None)
    assert isinstance(got[3], ConfigError) and "holds 3 lines; need >= 5" in str(got[3])
    for k in (0, 1, 2, 4):
        alone = fit_bands(f, h, [bands[k]], [n_modes[k]], weights=weights)[0]
        assert_allclose(got[k].pole_rad_s, alone.pole_rad_s, rtol=1e-12)
        assert_allclose(got[k].residue_m_per_n_s, alone.residue_m_per_n_s, rtol=1e-9)
        assert got[k].relative_rms_error == pytest.approx(alone.relative_rms_error, rel=1e-6, abs=1e-15)
    truth = {0: poles[:2], 1: [poles[4]], 2: [poles[2]], 4: [poles[3]]}
    for k, ref in truth.items():   # out-of-band poles make the straight-line residual approximate: 2e-5
        assert_allclose(got[k].pole_rad_s, ref, rtol=2e-5)


def test_bands_rank_deficient_and_not_finite():
    """Two poles asked of a band holding one exact mode (a rank-deficient Levy problem, answered as
    np.linalg.lstsq answers it: the minimum-norm solution) still return that mode; an FRF of NaN in a
    band gives no line there (ConfigError), not a failure of the others."""
    from hdd_spindle_sim.analysis.modal_fit import fit_bands

    f = np.arange(0.0, 2000.0, 1.0)
    p0 = pole(1000.0, 0.01)
    h = pole_residue(f, [p0], [5e-3])
    h[(f > 1500) & (f < 1600)] = np.nan
    got = fit_bands(f, h, [(950.0, 1050.0), (1510.0, 1590.0)], [2, 1])
    assert isinstance(got[1], ConfigError)
    near = got[0].pole_rad_s[np.argmin(np.abs(got[0].pole_rad_s - p0))]
    assert abs(near / p0 - 1) < 1e-4
