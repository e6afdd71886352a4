"""Ball-bearing spindles above the disks' critical speed: the simulator refuses them in one line.

Reference (independent of the refusal's Cholesky test): at the critical speed a backward travelling
wave stands still in the ground frame (Iwan & Moeller, J. Appl. Mech. 43, 1976; Mote, J. Franklin
Inst. 1970): the model's eigenvalue nearest zero goes to zero there, from the state matrix's spectrum.
The stiffness-based critical speed must sit where that happens.
"""

import numpy as np
import pytest

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.rig.simulator import SpindleSimulator
from hdd_spindle_sim.solve.stability import critical_speed_rad_s
from hdd_spindle_sim.units import rad_s_to_rpm, rpm_to_rad_s

EXAMPLE2 = "config/paper_example2.yaml"


def _least_eigenvalue(model, speed_rad_s: float) -> float:
    return float(np.min(np.abs(np.linalg.eigvals(model.state_space(speed_rad_s)[0]))))


def test_the_critical_speed_is_where_a_backward_wave_stands_still():
    model = assemble_spindle(load_config(EXAMPLE2, []))
    w_c = critical_speed_rad_s(model)
    assert 1e3 < w_c < 1e4   # Example 2's disks: about 31,600 rpm, far above the drive's speeds
    # the least |lambda| falls to zero at w_c: 2 % below it, it is a small fraction of its value at half speed
    assert _least_eigenvalue(model, 0.98 * w_c) < 0.2 * _least_eigenvalue(model, 0.5 * w_c)
    assert _least_eigenvalue(model, (1 - 1e-6) * w_c) < 1e-2 * _least_eigenvalue(model, 0.5 * w_c)
    # and the stiffness is positive definite just below, not just above
    np.linalg.cholesky(model.K0 + (0.999 * w_c) ** 2 * model.K2)
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(model.K0 + (1.001 * w_c) ** 2 * model.K2)


def test_a_sweep_planned_above_the_critical_speed_is_refused_in_one_line():
    over = ["sweep.stop_speed_rpm=40000", "sweep.max_speed_rpm=45000"]
    with pytest.raises(ConfigError) as err:
        SpindleSimulator(load_config(EXAMPLE2, over))
    text = str(err.value)
    assert "\n" not in text and text.startswith("sweep.stop_speed_rpm=40000: must be below the disks' critical speed")
    limit = rad_s_to_rpm(critical_speed_rad_s(assemble_spindle(load_config(EXAMPLE2, []))))
    assert f"{limit:.0f} rpm" in text


def test_a_command_above_the_critical_speed_is_refused_and_one_below_it_is_taken():
    sim = SpindleSimulator(load_config(EXAMPLE2, ["sweep.max_speed_rpm=45000"]))
    sim.command_speed(rpm_to_rad_s(30000.0))
    assert sim.target_speed_rad_s == pytest.approx(rpm_to_rad_s(30000.0))
    with pytest.raises(ConfigError, match=r"^target_speed_rpm=35000: must be below the disks' critical speed"):
        sim.command_speed(rpm_to_rad_s(35000.0))
    assert sim.target_speed_rad_s == pytest.approx(rpm_to_rad_s(30000.0))   # the refused command changed nothing


def test_fluid_bearings_are_not_refused_by_the_ball_bearing_rule():
    cfg = load_config("config/paper_example3_fdb.yaml", [])
    SpindleSimulator(cfg)   # its table ends at 15000 rpm; the fdb path holds growing modes instead


def test_the_rig_cli_refuses_such_a_sweep_before_starting_a_node(tmp_path, capsys):
    from hdd_spindle_sim.cli import main

    out = tmp_path / "run"
    code = main(["run", EXAMPLE2, "--set", "sweep.stop_speed_rpm=40000", "--set", "sweep.max_speed_rpm=45000",
                 "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "sweep.stop_speed_rpm=40000: must be below the disks' critical speed" in err[0]
    assert not out.exists()   # nothing half-written
