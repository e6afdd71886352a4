"""Analytic receptance FRF of the model (solve/frf.py) against invariants."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import find_peaks

from hdd_spindle_sim.config import SpindleConfig
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.frf import PointSpec, frf
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import rpm_to_rad_s


@pytest.fixture(scope="module")
def model():
    return assemble_spindle(SpindleConfig())


def test_peaks_sit_on_the_damped_eigenfrequencies(model):
    """Reference: for light damping every FRF maximum lies within the half-power band of a mode,
    |f_peak - f_mode| < zeta f_mode (Ewins, Modal Testing, Sec. 2.3)."""
    speed = rpm_to_rad_s(5400.0)
    f = np.linspace(300.0, 2500.0, 44001)
    h = np.abs(frf(model, speed, f).H[0, 0])
    idx, _ = find_peaks(h)
    md = modes(model, speed, max_frequency_hz=2600.0)
    assert len(idx) >= 8
    for i in idx:
        k = np.argmin(np.abs(md.frequency_hz - f[i]))
        assert abs(f[i] - md.frequency_hz[k]) < md.damping_ratio[k] * md.frequency_hz[k], (f[i], md.labels[k])


def test_reciprocity_with_reversed_spin(model):
    """Invariant: H_ij(Omega) = H_ji(-Omega) (gyroscopic matrix changes sign with the spin; Meirovitch,
    Methods of Analytical Dynamics, Sec. 6.12), and H_ij(Omega) != H_ji(Omega) in general."""
    a = PointSpec(3, 0.047, 0.0)
    b = PointSpec(1, 0.040, 1.1)
    f = np.linspace(400.0, 1600.0, 301)
    speed = rpm_to_rad_s(9000.0)
    h_ab = frf(model, speed, f, inputs=[a], outputs=[b]).H[0, 0]
    h_ba_reversed = frf(model, -speed, f, inputs=[b], outputs=[a]).H[0, 0]
    h_ba = frf(model, speed, f, inputs=[b], outputs=[a]).H[0, 0]
    assert_allclose(h_ab, h_ba_reversed, rtol=1e-9)
    assert np.max(np.abs(h_ab - h_ba)) > 1e-3 * np.max(np.abs(h_ab))


def test_static_receptance_matches_stiffness_solution(model):
    """At 0 Hz the receptance equals c K^-1 c^T (static deflection under a unit force)."""
    c, _ = model.point_vector(3, 0.047, 0.0)
    h0 = frf(model, 0.0, [0.0]).H[0, 0, 0]
    assert_allclose(h0.real, c @ np.linalg.solve(model.K(0.0), c), rtol=1e-12)
