"""Config loading: the paper's Table 1 values, unit conversion at the edge, and one-line errors."""

import math
import re
from pathlib import Path

import pytest

from hdd_spindle_sim.config import config_from_dict, config_to_dict, load_config
from hdd_spindle_sim.errors import ConfigError

CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_example_files_hold_table_1():
    """Reference: Yang & Chen (2002) Table 1 and Sec. 6 (number of disks, speed ranges)."""
    c1 = load_config(CONFIG / "paper_example1.yaml")
    c2 = load_config(CONFIG / "paper_example2.yaml")
    assert (c1.stack.n_disks, c2.stack.n_disks) == (4, 3)
    assert c1.bearings.radial_stiffness_n_m == 3.0e7 and c1.bearings.axial_stiffness_n_m == 2.5e7
    assert math.isclose(c1.bearings.contact_angle_rad, math.radians(23.65))
    assert c1.hub.mass_kg == 0.0229 and c1.disk.youngs_modulus_pa == 6.7e10
    assert math.isclose(c2.sweep.start_speed_rad_s, 6400 * 2 * math.pi / 60)
    assert math.isclose(c2.sweep.step_speed_rad_s, 15 * 2 * math.pi / 60)
    assert not c1.waviness.enabled and c2.waviness.enabled


def test_round_trip_through_yaml_shape():
    c = load_config(CONFIG / "paper_example2.yaml")
    assert config_from_dict(config_to_dict(c)) == c


@pytest.mark.parametrize("override,message", [
    ("disk.inner_radius_m=0.05", r"^disk.outer_radius_m=0.047: must be > disk.inner_radius_m=0.05$"),
    ("bearings.radial_stiffness_n_m=-3e7", r"^bearings.radial_stiffness_n_m=-3e\+07: must be > 0$"),
    ("bearings.contact_angle_deg=95", r"^bearings.contact_angle_deg=95: must be > 0 and < 90$"),
    ("bearings.contact_angle_deg=0", r"^bearings.contact_angle_deg=0: must be > 0 and < 90$"),
    ("bearings.axial_stiffness_n_m=stiff", r"^bearings.axial_stiffness_n_m='stiff': must be a finite number"),
    ("stack.n_disks=2.5", r"^stack.n_disks=2.5: must be a whole number"),
    ("sweep.stop_speed_rpm=20000", r"^sweep.stop_speed_rpm=20000: must be <= sweep.max_speed_rpm=15000$"),
    ("waviness.enabled=maybe", r"^waviness.enabled='maybe': must be true or false$"),
    ("waviness.bearing=middle", r"^waviness.bearing='middle': must be one of 'upper', 'lower', 'both'$"),
    ("waviness.lines=[outer_sideways]", r"^waviness.lines contains 'outer_sideways': must be one of"),
    ("hub.colour=red", r"^hub.colour: unknown key; allowed: "),
    ("rotor.mass_kg=1", r"^--set 'rotor.mass_kg=1': KEY must be SECTION.FIELD"),
    ("vibrometer.sample_rate_hz=0", r"^vibrometer.sample_rate_hz=0: must be > 0 and <= 1e\+06$"),
])
def test_bad_values_give_one_line_naming_field_and_range(override, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_config(CONFIG / "paper_example1.yaml", [override])
    assert "\n" not in str(info.value)


def test_bad_files(tmp_path):
    with pytest.raises(ConfigError, match=r"^config file '.*missing.yaml': not found$"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("disk: [1, 2\n")
    with pytest.raises(ConfigError, match=r"not valid YAML at line"):
        load_config(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match=r"the top level must be a mapping"):
        load_config(bad)
    bad.write_text("rotor: {}\n")
    with pytest.raises(ConfigError, match=r"^rotor: unknown section"):
        load_config(bad)


def test_yaml_12_floats_are_numbers(tmp_path):
    """'6.7e10' is a float in YAML 1.2 (PyYAML's YAML 1.1 reads it as a string)."""
    f = tmp_path / "c.yaml"
    f.write_text("disk:\n  youngs_modulus_pa: 7e10\n")
    assert load_config(f).disk.youngs_modulus_pa == 7e10


@pytest.mark.parametrize("override", ["stator.polar_inertia_kg_m2=" + "1" * 400, "sweep.stop_speed_rpm=-" + "9" * 320,
                                      "disk.n_elements=" + "7" * 330])
def test_an_integer_too_large_for_a_float_is_refused_in_one_line(override):
    """Found by bench/fuzz_inputs.py: YAML reads 400 digits as an int that math.isfinite and the unit
    scaling could not convert (OverflowError, a traceback). Reference: the one-line error rule."""
    key = override.split("=")[0]
    with pytest.raises(ConfigError, match=rf"^{re.escape(key)}=-?\d{{8,12}}\.\.\.\(\d+ digits\): must be a finite number"):
        load_config(CONFIG / "paper_example1.yaml", [override])


def test_an_unknown_key_with_a_newline_is_shown_on_one_line(tmp_path):
    """Found by bench/fuzz_inputs.py (2 of 10,000 generated configs): a key holding a line break made the
    'unknown key' refusal two lines. Reference: the one-line error rule."""
    bad = tmp_path / "bad.yaml"
    bad.write_text('sweep:\n  "a\\nb": 1\n"c\\nd": 2\n')
    with pytest.raises(ConfigError, match=r"^sweep\.'a\\nb': unknown key; allowed: ") as err:
        load_config(bad)
    assert "\n" not in str(err.value)
    bad.write_text('"c\\nd": 2\n')
    with pytest.raises(ConfigError, match=r"^'c\\nd': unknown section; allowed: "):
        load_config(bad)
