"""Property-based: every invalid live value of a node parameter is refused with one line naming the
field, the value and the allowed range; the node keeps running and nothing is written.

Reference: the parameter descriptors the nodes declare (ranges, types, read-only) and the
SimulationNode / SweepNode checks (sample_rate_hz is start-up only). In-process nodes, set with
``set_parameters`` (the code path the ROS parameter services use). Start-up values (--ros-args -p)
are checked on real processes at the end.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from hypothesis import given, settings, strategies as st  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from _faultrig import CONFIG  # noqa: E402

ANY = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                st.text(max_size=6), st.booleans())


def _is_float(v):
    return isinstance(v, float)


VALID = {   # node -> parameter -> whether a live value is valid
    "sim": {"noise_floor_m": lambda v: _is_float(v) and 0.0 <= v <= 1e-3,
            "sample_rate_hz": lambda v: _is_float(v) and v == 16384.0,
            "waviness_on": lambda v: isinstance(v, bool),
            "max_blocks_ahead": lambda v: False, "command_lead_blocks": lambda v: False,
            "publish_clock": lambda v: False, "config_file": lambda v: False},
    "sweep": {"stall_timeout_s": lambda v: _is_float(v) and 0.1 <= v <= 3600.0,
              "wait_for_subscribers": lambda v: False, "autostart": lambda v: False},
}


@pytest.fixture(scope="module")
def nodes(tmp_path_factory):
    from hdd_spindle_sim.nodes.simulation import SimulationNode
    from hdd_spindle_sim.nodes.sweep import SweepNode

    out = tmp_path_factory.mktemp("params")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    args = ["--ros-args", "-p", f"config_file:={CONFIG}", "-p", f"stats_file:={out / 'stats.json'}"]
    sim = SimulationNode(context=context, cli_args=args)
    sweep = SweepNode(context=context, cli_args=args + ["-p", "autostart:=false",
                                                         "-p", f"status_file:={out / 'status.json'}"])
    yield {"sim": sim, "sweep": sweep}, out
    sim.destroy_node()
    sweep.destroy_node()
    rclpy.try_shutdown(context=context)


@settings(max_examples=300, deadline=None)
@given(which=st.sampled_from([(n, p) for n, ps in VALID.items() for p in ps]), value=ANY)
def test_invalid_parameter_values_are_refused_with_one_line(nodes, which, value):
    nodes_, out = nodes
    node_name, name = which
    node = nodes_[node_name]
    before = node.get_parameter(name).value
    result = node.set_parameters([Parameter(name, value=value)])[0]
    valid = VALID[node_name][name](value)
    assert result.successful == valid, (name, value, result.reason)
    if not valid:
        reason = result.reason
        field = reason.split("=")[0]   # "noise_floor_m" or the config path "vibrometer.sample_rate_hz"
        assert "\n" not in reason and (field == name or field.endswith(f".{name}")), reason
        assert "must be" in reason or "read-only" in reason or "read at start-up only" in reason, reason
        after = node.get_parameter(name).value
        assert after == before or (isinstance(before, float) and math.isnan(before) and math.isnan(after))
    assert node.get_parameter("config_file").value == str(CONFIG)   # still up and answering
    assert list(out.iterdir()) == []                                 # nothing written


@pytest.mark.parametrize("node,param,value,expect", [
    ("simulation", "noise_floor_m", "5.0", "noise_floor_m=5.0: must be a float in [0, 0.001]"),
    ("sweep", "stall_timeout_s", "abc", "stall_timeout_s='abc': must be a float in [0.1, 3600]"),
    ("recorder", "flush_interval_s", "-1.0", "flush_interval_s=-1.0: must be a float in [0, 60]"),
    ("recorder", "chunk_size_bytes", "100", "chunk_size_bytes=100: must be an integer in [4096, 1073741824]"),
    ("recorder", "compression", "gzip", "compression='gzip': must be one of zstd, lz4, none"),
    ("recorder", "max_bag_duration_s", "-1.0", "max_bag_duration_s=-1.0: must be a float in [0, 1e+09]"),
    ("recorder", "rrd_path", "view.txt", "rrd_path='view.txt': must end in .rrd (or be '' for none)"),
])
def test_bad_start_up_values_exit_2_with_one_line(tmp_path, node, param, value, expect):
    """A bad ``--ros-args -p`` value at start: exit code 2, the one line on stdout, nothing written."""
    proc = subprocess.run([sys.executable, "-m", f"hdd_spindle_sim.nodes.{node}", "--ros-args", "-p",
                           f"config_file:={CONFIG}", "-p", f"bag_path:={tmp_path / 'bag'}", "-p", f"{param}:={value}"],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 2 and f"{'spindle_sim' if node == 'simulation' else node}: error: {expect}" \
        in proc.stdout, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stdout + proc.stderr
    assert list(tmp_path.iterdir()) == []
