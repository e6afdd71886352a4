"""The config package's section registry and its one parser of numbers typed as text.

References: the section registry is :class:`SpindleConfig`'s field list (the package docstring's rule
for adding a section: one dataclass, one field); the parser's accepted texts are Python's own
``float``/``int`` literals, and its error lines the README's rule (one line naming the option, the
text and what is allowed).
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pytest

from hdd_spindle_sim.config import (SECTION_CLASSES, SpindleConfig, config_to_dict, parse_number, parse_rpm,
                                    parse_rpm_range)
from hdd_spindle_sim.config.fields import _Checked, _param
from hdd_spindle_sim.config.sections import section_classes
from hdd_spindle_sim.errors import ConfigError


def test_registry_is_the_whole_configs_sections_in_field_order():
    assert list(SECTION_CLASSES) == ["disk", "stack", "hub", "stator", "bearings", "waviness", "hammer",
                                     "vibrometer", "sweep", "frf", "unbalance", "disk_runout", "hub_runout", "probe",
                                     "disk_flutter"]
    assert list(config_to_dict(SpindleConfig())) == ["name", "seed", *SECTION_CLASSES]
    assert all(cls.SECTION == name for name, cls in SECTION_CLASSES.items())


@dataclass(frozen=True)
class _RunoutConfig(_Checked):
    SECTION = "runout"
    amplitude_m: float = _param(1e-6, ge=0.0, le=1e-3)


def test_a_section_is_one_dataclass_and_one_field():
    """A whole config with one more field gets one more section, checked by its own range."""
    cls = dataclasses.make_dataclass("Rig", [("runout", _RunoutConfig, field(default_factory=_RunoutConfig))],
                                     bases=(SpindleConfig,), frozen=True)
    assert list(section_classes(cls))[-1] == "runout"
    with pytest.raises(ConfigError, match=r"^runout.amplitude_m=0.01: must be >= 0 and <= 0.001$"):
        _RunoutConfig(amplitude_m=0.01)


def test_a_section_named_apart_from_its_field_is_refused():
    cls = dataclasses.make_dataclass("Rig", [("eccentricity", _RunoutConfig, field(default_factory=_RunoutConfig))],
                                     bases=(SpindleConfig,), frozen=True)
    with pytest.raises(TypeError, match=r"^Rig.eccentricity: its class _RunoutConfig has SECTION='runout'$"):
        section_classes(cls)


@pytest.mark.parametrize("text,kwargs,value", [
    ("2.5", {}, 2.5), (" 1e3 ", {"gt": 0}, 1000.0), ("0", {"ge": 0}, 0.0), ("100000", {"gt": 0, "le": 100000}, 100000),
    ("7", {"whole": True, "ge": 1}, 7), ("-3.5", {}, -3.5),
])
def test_numbers_parse_as_python_reads_them(text, kwargs, value):
    got = parse_number(text, "--x", **kwargs)
    assert got == value and type(got) is (int if kwargs.get("whole") else float)


@pytest.mark.parametrize("text,kwargs,message", [
    ("abc", {}, "--x='abc': must be a number"),
    ("nan", {}, "--x='nan': must be a finite number"),
    ("inf", {"gt": 0}, "--x='inf': must be > 0"),
    ("0", {"gt": 0}, "--x='0': must be > 0"),
    ("x", {"gt": 0}, "--x='x': must be a number > 0"),
    ("2.5", {"whole": True, "gt": 0, "le": 10}, "--x='2.5': must be a whole number > 0 and <= 10"),
    ("11", {"whole": True, "gt": 0, "le": 10}, "--x='11': must be > 0 and <= 10"),
    ("-1", {"ge": 0}, "--x='-1': must be >= 0"),
    ("233", {"whole": True, "ge": 0, "le": 232, "allowed": "a whole number in 0..232"},
     "--x='233': must be a whole number in 0..232"),
    ("x1", {"whole": True, "ge": 0, "le": 232, "allowed": "a whole number in 0..232"},
     "--x='x1': must be a whole number in 0..232"),
    ("2\u00b2", {"whole": True, "ge": 0}, "--x='2\u00b2': must be a whole number >= 0"),   # str.isdigit says yes
])
def test_bad_numbers_give_one_line_naming_option_text_and_range(text, kwargs, message):
    with pytest.raises(ConfigError) as info:
        parse_number(text, "--x", **kwargs)
    assert str(info.value) == message


def test_speeds_and_speed_ranges():
    """Reference: the grid START + k STEP, the stop included when it lands on the grid."""
    assert parse_rpm("6400") == 6400.0
    assert np.array_equal(parse_rpm_range("6400:6445:15"), [6400.0, 6415.0, 6430.0, 6445.0])
    assert np.array_equal(parse_rpm_range("0:10:4"), [0.0, 4.0, 8.0])
    for text, message in (("-5", "--rpm='-5': must be a number of rev/min >= 0"),
                          ("fast", "--rpm='fast': must be a number of rev/min >= 0"),
                          ("0:100", "--rpm='0:100': must be START:STOP:STEP in rev/min, e.g. 0:11700:100"),
                          ("10:0:1", "--rpm='10:0:1': must have STEP > 0 and STOP >= START"),
                          ("0:1e6:1", "--rpm='0:1e6:1': gives 1e+06 speeds; at most 100000 are allowed")):
        with pytest.raises(ConfigError) as info:
            parse_rpm_range(text) if ":" in text else parse_rpm(text)
        assert str(info.value) == message
