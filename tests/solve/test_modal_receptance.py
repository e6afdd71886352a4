"""``modal_receptance``: the receptance by modal superposition of all states equals the direct solve.

Reference: :func:`hdd_spindle_sim.solve.frf.frf`, which solves ``(K - w^2 M + i w C) x = b`` at every
line (no eigendecomposition), for both paper examples at rest and spinning (degenerate modes at rest).
"""

import numpy as np
import pytest

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.frf import frf, hammer_point, modal_receptance, vibrometer_point


@pytest.mark.parametrize("config", ["config/paper_example1.yaml", "config/paper_example2.yaml"])
@pytest.mark.parametrize("speed_rad_s", [0.0, 700.0, 1225.0])
def test_modal_superposition_equals_the_direct_solve(config, speed_rad_s):
    model = assemble_spindle(load_config(config))
    hp, vp = hammer_point(model), vibrometer_point(model)
    b = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0]
    c = model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0]
    f = np.linspace(5.0, 3000.0, 1500)
    direct = frf(model, speed_rad_s, f).H[0, 0]
    modal = modal_receptance(model, speed_rad_s, b, c).H(f)
    assert np.max(np.abs(modal - direct) / np.abs(direct)) < 1e-9


def test_exponential_window_shifts_the_laplace_variable():
    """``H(..., exponential_tau_s=tau)`` is the receptance at ``s = i w + 1/tau``: the direct solve of
    ``(K + s C + s^2 M) x = b`` there (what an exponential window on force and response gives)."""
    model = assemble_spindle(load_config("config/paper_example2.yaml"))
    hp, vp = hammer_point(model), vibrometer_point(model)
    b = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0]
    c = model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0]
    speed, tau = 733.0, 0.08
    f = np.linspace(400.0, 1800.0, 300)
    s = 2j * np.pi * f + 1.0 / tau
    k, damp = model.K(speed), model.G(speed) + model.D
    direct = np.array([c @ np.linalg.solve(k + si * damp + si**2 * model.M, b) for si in s])
    modal = modal_receptance(model, speed, b, c).H(f, exponential_tau_s=tau)
    assert np.max(np.abs(modal - direct) / np.abs(direct)) < 1e-9
