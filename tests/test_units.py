"""Speeds written out in rpm (units.reported_rpm): the sweep's commanded rpm come back exactly.

Reference: the config file's own numbers (Example 2's sweep, 6400 to 7800 rpm in 15-rpm steps, read from
the YAML text, not through the config loader), and the tolerance's definition (a written speed is within
1e-12 relative of the exact conversion).
"""

import math
from pathlib import Path

import yaml
from hypothesis import given
from hypothesis import strategies as st

from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.units import REPORTED_RPM_RTOL, rad_s_to_rpm, reported_rpm, rpm_to_rad_s

EXAMPLE2 = Path(__file__).resolve().parents[1] / "config" / "paper_example2.yaml"


def test_the_sweep_speeds_of_example2_are_written_as_commanded():
    """Every step speed of the rig (formed in rad/s as the sweep forms it) is written as the rpm the YAML
    commands; the plain conversion misses some of them by an ulp or two (e.g. 7779.999999999999)."""
    sweep = yaml.safe_load(EXAMPLE2.read_text())["sweep"]
    start, step = float(sweep["start_speed_rpm"]), float(sweep["step_speed_rpm"])
    speeds = load_config(EXAMPLE2).sweep.speeds_rad_s()
    commanded = [start + k * step for k in range(len(speeds))]
    assert len(speeds) == 94 and commanded[-1] <= float(sweep["stop_speed_rpm"]) < commanded[-1] + step
    assert [reported_rpm(s) for s in speeds] == commanded
    plain = [float(rad_s_to_rpm(s)) for s in speeds]
    assert sum(p != c for p, c in zip(plain, commanded)) > 10
    assert max(abs(p / c - 1) for p, c in zip(plain, commanded)) < 1e-15


@given(st.integers(min_value=1, max_value=10**10 - 1), st.integers(min_value=-6, max_value=2))
def test_a_decimal_rpm_of_up_to_10_digits_survives_the_round_trip(mantissa, exponent):
    rpm = float(f"{mantissa}e{exponent}")
    assert reported_rpm(rpm_to_rad_s(rpm)) == rpm


@given(st.floats(min_value=-1e7, max_value=1e7, allow_nan=False))
def test_no_speed_moves_by_more_than_the_tolerance(speed_rad_s):
    exact = float(rad_s_to_rpm(speed_rad_s))
    assert abs(reported_rpm(speed_rad_s) - exact) <= REPORTED_RPM_RTOL * abs(exact)
    assert math.isnan(reported_rpm(float("nan"))) and reported_rpm(0.0) == 0.0
