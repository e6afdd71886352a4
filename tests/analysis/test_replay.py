"""Tests of the offline bag replay (hdd_spindle_sim.rig.replay.analyze_bag), without ROS.

Reference: a bag written with BagWriter.write_message from SpindleSimulator blocks (the topics and
fields the nodes publish) must give exactly the FRFs that SpinupAnalyzer computes on the same
messages in memory; the live-graph comparison is in tests/nodes/test_graph.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdd_spindle_sim.rig.replay import analyze_bag
from hdd_spindle_sim.errors import BagError
from hdd_spindle_sim.io.bag import BagWriter

from ._offline_rig import short_config, write_offline_bag

@pytest.fixture(scope="module")
def offline_bag(tmp_path_factory):
    config = short_config()
    path = tmp_path_factory.mktemp("replay") / "bag"
    return path, write_offline_bag(path, config, latched=True)


def test_replay_equals_in_memory_analysis(offline_bag, tmp_path):
    """analyze_bag's FRFs equal the in-memory SpinupAnalyzer's bit for bit; outputs are written."""
    path, expected = offline_bag
    frfs = analyze_bag(path, tmp_path)
    assert [f.step_index for f in frfs] == [f.step_index for f in expected] == [0, 1, 2]
    for a, b in zip(frfs, expected):
        assert np.array_equal(a.estimate.H, b.estimate.H)
        assert np.array_equal(a.estimate.frequency_hz, b.estimate.frequency_hz)
    for name in ("report.json", "report.md", "waterfall.png", "campbell.png"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_missing_bag_is_a_one_line_bag_error(tmp_path):
    with pytest.raises(BagError, match=r"^bag path=.*: does not exist$"):
        analyze_bag(tmp_path / "nope")


def test_corrupt_bag_is_a_one_line_bag_error(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "bag_0.mcap").write_bytes(b"this is not an mcap file")
    with pytest.raises(BagError) as err:
        analyze_bag(tmp_path / "bag")
    assert "\n" not in str(err.value)


def test_foreign_bag_is_a_one_line_bag_error(tmp_path):
    """A valid bag without the rig's config text / topics is refused."""
    with BagWriter(tmp_path / "foreign") as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        bag.write_message("/clock", {"clock": {"sec": 1, "nanosec": 0}}, log_time_ns=10**9)
    with pytest.raises(BagError, match=r"^bag path=.*: no custom_data config_text .*$"):
        analyze_bag(tmp_path / "foreign")
