"""nodes/recorder.FrfFile and rig/supervisor.wait_for_recorded_frf: the launcher's end-of-run wait is
released by what the recorder has written, in whatever order the last step result and the last /ldv
block reach it.

Reference: the sim times fed in (the end of each /ldv block, as the recorder computes it from the
block's first sample index, length and rate) against the ``ldv_end_s`` the file lists; the wait is
called with ``timeout_s=0``, so it answers from the file alone (no timing).
"""

from __future__ import annotations

import json
import logging

import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from hdd_spindle_sim.nodes.recorder import FrfFile  # noqa: E402
from hdd_spindle_sim.rig.supervisor import wait_for_recorded_frf  # noqa: E402

FS_HZ, BLOCK = 40960.0, 20480   # 0.5 s blocks
LAST_STATUS_S = 10.5            # the sweep's last status: /ldv must be in the bag up to here


def block_end_s(k: int) -> float:
    return (k * BLOCK + BLOCK) / FS_HZ


def feed_blocks(frf: FrfFile, n: int) -> None:
    for k in range(n):
        frf.note_ldv_end(block_end_s(k))


def test_ldv_end_counts_blocks_recorded_before_the_only_step_result(tmp_path):
    """A one-step runout sweep: every /ldv block is recorded before the analyzer's /runout of the step
    (it follows the record), and no block comes after it."""
    path = tmp_path / "frf.json"
    frf = FrfFile(str(path), logging.getLogger("test"))
    feed_blocks(frf, 23)   # 23 blocks: sim time 0 to 11.5 s
    frf.note_frf("/frf", 0)
    frf.write_if_behind()   # the recorder's timer
    recorded = json.loads(path.read_text())
    assert recorded["result_step_indices"] == [0]
    assert recorded["ldv_end_s"] == pytest.approx(11.5, abs=1e-12)
    assert wait_for_recorded_frf(path, 0, 0.0, None, ldv_end_s=LAST_STATUS_S)


def test_the_wait_still_needs_the_step_result_and_the_ldv(tmp_path):
    """Neither half alone releases the wait: no step result yet, or /ldv short of the last status."""
    path = tmp_path / "frf.json"
    frf = FrfFile(str(path), logging.getLogger("test"))
    feed_blocks(frf, 23)
    frf.write_if_behind()
    assert json.loads(path.read_text())["ldv_end_s"] == pytest.approx(11.5, abs=1e-12)
    assert not wait_for_recorded_frf(path, 0, 0.0, None, ldv_end_s=LAST_STATUS_S)   # no /runout yet
    short = tmp_path / "short.json"
    frf = FrfFile(str(short), logging.getLogger("test"))
    feed_blocks(frf, 20)   # up to 10.0 s
    frf.note_frf("/frf", 0)
    assert not wait_for_recorded_frf(short, 0, 0.0, None, ldv_end_s=LAST_STATUS_S)


def test_a_run_whose_wait_runs_out_says_so_in_one_warning(tmp_path):
    """The launcher's end-of-sweep verdict stays "ok" (the report says what is missing), but a wait that
    ran out is no longer silent."""
    from hdd_spindle_sim.rig.supervisor import Supervisor

    (tmp_path / "logs").mkdir()
    frf = FrfFile(str(tmp_path / "logs" / "frf.json"), logging.getLogger("test"))
    feed_blocks(frf, 20)   # up to 10.0 s, short of the last status
    frf.note_frf("/frf", 0)
    sup = Supervisor(None, [], tmp_path, last_step=0, stall_timeout_s=0.0)
    sup.status = {"state": "done", "sim_time_s": LAST_STATUS_S}
    with pytest.warns(UserWarning, match=r"^the recorder had not written step_index 0's result and /ldv up to "
                                         r"t_sim=10\.500 s within stall_timeout_s=0"):
        assert sup.after_sweep() == ("ok", "")
    feed_blocks(frf, 21)   # now up to 10.5 s: no warning
    frf.write_if_behind()
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sup.after_sweep() == ("ok", "")


def test_a_runout_step_is_listed_once_whatever_its_sensors_and_modes_apart(tmp_path):
    """A runout sweep publishes one /runout per sensor per step (here the LDV and two probes): the step is
    listed once among the results; /frf/modes is counted apart and only a wait with ``modes`` needs it."""
    path = tmp_path / "frf.json"
    frf = FrfFile(str(path), logging.getLogger("test"))
    feed_blocks(frf, 23)
    for step in (0, 1):
        for _sensor in range(3):
            frf.note_frf("/runout", step)
    frf.write_if_behind()
    recorded = json.loads(path.read_text())
    assert recorded["result_step_indices"] == [0, 1] and recorded["modes_step_indices"] == []
    assert wait_for_recorded_frf(path, 1, 0.0, None, ldv_end_s=LAST_STATUS_S)
    assert not wait_for_recorded_frf(path, 1, 0.0, None, modes=True, ldv_end_s=LAST_STATUS_S)
    frf.note_frf("/frf/modes", 1)
    frf.write_if_behind()
    assert wait_for_recorded_frf(path, 1, 0.0, None, modes=True, ldv_end_s=LAST_STATUS_S)


def test_step_results_are_written_at_most_every_mirror_period(tmp_path, monkeypatch):
    """A step result noted within ``MIRROR_PERIOD_S`` of the last write waits for the recorder's timer
    (``write_if_behind``), which writes it (and nothing when nothing is due); one noted later is written
    at once. The clock is the test's (``time.monotonic`` of the module replaced)."""
    from hdd_spindle_sim.nodes import recorder

    now = [100.0]
    monkeypatch.setattr(recorder.time, "monotonic", lambda: now[0])
    path = tmp_path / "frf.json"
    frf = FrfFile(str(path), logging.getLogger("test"))
    frf.note_frf("/frf", 0)                                   # the first: at once
    assert json.loads(path.read_text())["result_step_indices"] == [0]
    now[0] += 0.5 * recorder.MIRROR_PERIOD_S
    frf.note_frf("/frf/modes", 0)
    frf.note_frf("/frf", 1)
    assert json.loads(path.read_text())["modes_step_indices"] == []   # within the period: not yet
    frf.write_if_behind()
    recorded = json.loads(path.read_text())
    assert recorded["result_step_indices"] == [0, 1] and recorded["modes_step_indices"] == [0]
    path.unlink()
    frf.write_if_behind()                                     # nothing due: nothing written
    assert not path.exists()
    now[0] += 2 * recorder.MIRROR_PERIOD_S
    frf.note_frf("/frf", 2)                                   # a period after the last write: at once
    assert json.loads(path.read_text())["result_step_indices"] == [0, 1, 2]


def test_at_the_sweeps_end_each_change_is_written_at_once(tmp_path, monkeypatch):
    """Within MIRROR_PERIOD_S of the last write a new step result waits for the recorder's timer while the
    sweep runs; once a status says the sweep is ending ("analyzing": it waits for the last FRF, which the
    launcher waits on this file for), the file is written at each change, and a running state ends that.
    The recorder's clock stands still here (its module's ``time``), so "within the period" holds exactly."""
    from types import SimpleNamespace

    import hdd_spindle_sim.nodes.recorder as recorder

    monkeypatch.setattr(recorder, "time", SimpleNamespace(monotonic=lambda: 1000.0))
    path = tmp_path / "frf.json"
    frf = FrfFile(str(path), logging.getLogger("test"))
    frf.note_frf("/frf", 0)                  # the first write: the period has passed since none
    frf.note_status("impacting")
    frf.note_frf("/frf", 1)
    feed_blocks(frf, 3)
    assert json.loads(path.read_text()) == {"result_step_indices": [0], "modes_step_indices": [], "ldv_end_s": 0.0}
    frf.note_status("analyzing")             # what is due goes out now
    assert json.loads(path.read_text())["result_step_indices"] == [0, 1]
    assert json.loads(path.read_text())["ldv_end_s"] == pytest.approx(block_end_s(2), abs=1e-12)
    frf.note_frf("/frf/modes", 1)
    feed_blocks(frf, 4)
    recorded = json.loads(path.read_text())
    assert recorded["modes_step_indices"] == [1] and recorded["ldv_end_s"] == pytest.approx(block_end_s(3), abs=1e-12)
    frf.note_status("ramping")               # a new sweep runs: back to the period
    frf.note_frf("/frf", 2)
    assert json.loads(path.read_text())["result_step_indices"] == [0, 1]
