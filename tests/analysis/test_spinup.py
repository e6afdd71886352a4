"""Tests of the streaming spin-up analysis (hdd_spindle_sim.analysis.spinup).

References: the model's damped eigenfrequencies (solve.modal.modes, by mode label) for the modes
identified in the FRFs, and the analysis' own contract that its output depends on message content
only (any arrival order gives the same FRFs, bit for bit).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from hdd_spindle_sim.analysis.spinup import TOPICS, SpinupAnalyzer
from hdd_spindle_sim.analysis.step_modes import identify_step_modes
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.modal import modes

from ._offline_rig import offline_messages, short_config

KIND = {topic: kind for kind, topic in TOPICS.items()}


def _ns(value):
    if isinstance(value, dict):
        return SimpleNamespace(**{k: _ns(v) for k, v in value.items()})
    return value


@pytest.fixture(scope="module")
def sweep():
    config = short_config(sweep__impacts_per_step=2)
    return config, [(KIND[t], _ns(m)) for t, _, m in offline_messages(config)]


def _run(config, messages):
    analyzer = SpinupAnalyzer.from_config(config)
    out = []
    for kind, msg in messages:
        out += analyzer.feed(kind, msg)
    return out + analyzer.finish()


def test_one_frf_per_step_and_every_mode_in_it_at_the_models_damped_frequency():
    """With the config's 0.5 s records (2 Hz lines), one FRF per step, and in each every visible mode
    ((0,0) to (0,3) families at least) identified by the analyzer's modal fit (analysis/step_modes.py)
    at the model's damped frequency of the same label at the step's speed, within 0.1 % (measured:
    at most 1.7e-4; with 0.05 s records the fit misses modes and is 0.3 % off)."""
    config = short_config(records_s=0.5, sweep__impacts_per_step=2)
    frfs = _run(config, [(KIND[t], _ns(m)) for t, _, m in offline_messages(config)])
    assert [f.step_index for f in frfs] == [0, 1, 2]
    assert all(f.estimate.n_averages == 2 and f.n_rejected == 0 for f in frfs)
    np.testing.assert_allclose([f.speed_rad_s for f in frfs], config.sweep.speeds_rad_s())
    model = assemble_spindle(config)
    for frf in frfs:
        sm = identify_step_modes(model, frf.step_index, frf.speed_rad_s, frf.estimate)
        assert {lab.split(" ")[0] for lab in sm.labels} >= {"(0,0)", "(0,1)", "(0,2)", "(0,3)"}, sm.labels
        assert np.all(np.isfinite(sm.frequency_hz)), (frf.step_index, sm.labels, sm.frequency_hz)
        reference = modes(model, frf.speed_rad_s)
        for label, f_identified in zip(sm.labels, sm.frequency_hz):
            error = np.min(np.abs(f_identified / reference.frequency_hz[reference.find(label)] - 1.0))
            assert error < 1e-3, (frf.step_index, label, f_identified, error)


def test_arrival_order_does_not_change_the_frfs(sweep):
    """Topics delivered one after another (status, state, ldv, force) give bit-identical FRFs."""
    config, messages = sweep
    reference = _run(config, messages)
    order = {"status": 0, "state": 1, "ldv": 2, "force": 3}
    regrouped = _run(config, sorted(messages, key=lambda km: order[km[0]]))
    assert [f.step_index for f in regrouped] == [f.step_index for f in reference]
    for a, b in zip(reference, regrouped):
        assert np.array_equal(a.estimate.H, b.estimate.H)
        assert a.speed_rad_s == b.speed_rad_s


def test_a_hit_after_a_cancel_is_dropped_whatever_the_arrival_order(sweep):
    """A sweep canceled between the two hits of step 1 (as the sweep node does it: a 'canceled' status,
    then 'canceled' heartbeats, while the simulator, running ahead, still fires the hit sent before):
    step 0 keeps 2 records, step 1 the 1 before the cancel, and no later hit counts, in the topics'
    own order and regrouped by topic alike (the live analyzer and the bag replay see different orders;
    with the data ahead of the statuses the late hit used to complete step 1)."""
    config, messages = sweep
    impacting = [i for i, (k, m) in enumerate(messages) if k == "status" and m.state == "impacting"
                 and m.step_index == 1]
    cut = impacting[1]   # the status before step 1's second hit
    t_cancel = messages[cut][1].header

    def canceled(header):
        return _ns({"header": {"stamp": {"sec": header.stamp.sec, "nanosec": header.stamp.nanosec}},
                    "step_index": 1, "n_steps": 3, "state": "canceled"})

    cancel_run = messages[:cut + 1] + [("status", canceled(t_cancel))] + [
        (k, canceled(m.header) if k == "status" else m) for k, m in messages[cut + 1:]]
    first = {"status": 0, "state": 1, "ldv": 2, "force": 3}   # the statuses ahead of the data
    last = {"ldv": 0, "force": 1, "state": 2, "status": 3}    # the data ahead (a live analyzer's view)
    for msgs in (cancel_run, sorted(cancel_run, key=lambda km: first[km[0]]),
                 sorted(cancel_run, key=lambda km: last[km[0]])):
        frfs = _run(config, msgs)
        assert [(f.step_index, f.n_records) for f in frfs] == [(0, 2), (1, 1)]


def test_bad_settings_are_refused_with_one_line():
    """Errors name the field, the value and the allowed range."""
    with pytest.raises(ConfigError, match=r"^sample_rate_hz=0: must be > 0$"):
        SpinupAnalyzer(0, 0.1, 0.0, impacts_per_step=1, trigger_level_n=0.01)
    with pytest.raises(ConfigError, match=r"^estimator='H3': must be one of 'H1', 'H2', 'Hv'$"):
        SpinupAnalyzer(1000.0, 0.1, 0.0, impacts_per_step=1, trigger_level_n=0.01, estimator="H3")
    with pytest.raises(ConfigError, match=r"^trigger_level_n=-1: must be > 0$"):
        SpinupAnalyzer(1000.0, 0.1, 0.0, impacts_per_step=1, trigger_level_n=-1)


def test_a_consumer_that_joined_mid_run_drops_the_records_it_cannot_tag(sweep):
    """A restarted analyzer gets each topic's history from where its writer matched it: here all the
    blocks, but the states and statuses only from step 1 on. Step 0's records precede every tag heard,
    so their step and speed are unknown: they are dropped and counted, not put into "step 0" with a
    later step's speed; steps 1 and 2 come out bit for bit as in the complete run."""
    config, messages = sweep
    reference = {f.step_index: f for f in _run(config, messages)}
    first_tag = next(i for i, (kind, msg) in enumerate(messages) if kind == "status" and msg.step_index == 1)
    joined = [(kind, msg) for i, (kind, msg) in enumerate(messages) if i >= first_tag or kind in ("ldv", "force")]
    analyzer = SpinupAnalyzer.from_config(config)
    frfs = [f for kind, msg in joined for f in analyzer.feed(kind, msg)] + analyzer.finish()
    assert [f.step_index for f in frfs] == [1, 2]
    assert analyzer.stream_faults()["n_records_untagged"] == config.sweep.impacts_per_step == 2
    for f in frfs:
        assert np.array_equal(f.estimate.H, reference[f.step_index].estimate.H)
        assert f.speed_rad_s == reference[f.step_index].speed_rad_s


def test_records_shorter_than_a_block_carry_their_steps_speed_when_the_next_speed_acts_in_the_same_block():
    """0.05 s records in 1024-sample (0.0625 s) blocks, and each step's last impact followed 0.055 s later
    by the next step's speed command inside the same block (as the rig's series mode stamps it): the state
    at that block's end already shows the next ramp. Each FRF still carries the speed its step was
    commanded and settled at (reference: the config's sweep speeds, exactly; every record of a step was
    taken at it)."""
    config = short_config(records_s=0.05, sweep__impacts_per_step=2)
    assert config.sweep.record_length_s < 0.055 < config.vibrometer.block_size / config.vibrometer.sample_rate_hz
    messages = [(KIND[t], _ns(m)) for t, _, m in offline_messages(config, next_speed_after_s=0.055)]
    states = [m.speed_rad_s for kind, m in messages if kind == "state"]
    speeds = config.sweep.speeds_rad_s()
    assert any(not any(s == v for v in speeds) for s in states)    # the ramps are on the wire
    frfs = _run(config, messages)
    assert [f.step_index for f in frfs] == [0, 1, 2]
    assert all(f.n_records == 2 and f.n_rejected == 0 for f in frfs)
    assert [f.speed_rad_s for f in frfs] == speeds



def test_the_tags_held_follow_the_records_in_flight_not_the_run(monkeypatch):
    """A state comes with every block (and, from the rig's sweep, a status with every state); the analyzer
    holds only the tags the records still to be finalised need (the last at or before the first of them,
    and any after it): over 3 steps of 3 s dwells (about 190 blocks) a few, not one per block (an hour of
    Example 1 is 57,600 blocks), and the FRFs are bit for bit those of the analyzer that keeps every tag
    (reference: the same analysis with the forgetting switched off), at the config's speeds exactly."""
    config = short_config(sweep__impacts_per_step=2, sweep__settle_time_s=3.0)
    messages = [(KIND[t], _ns(m)) for t, _, m in offline_messages(config)]
    analyzer = SpinupAnalyzer.from_config(config)
    held, frfs = [], []
    for kind, msg in messages:
        frfs += analyzer.feed(kind, msg)
        held.append(max(len(analyzer._state_idx), len(analyzer._status_idx)))
    frfs += analyzer.finish()
    assert sum(kind == "state" for kind, _ in messages) > 150
    assert max(held) <= 4
    monkeypatch.setattr(SpinupAnalyzer, "_drop_tags_before", lambda self, first_trigger: None)
    reference = _run(config, messages)
    assert [f.step_index for f in frfs] == [f.step_index for f in reference] == [0, 1, 2]
    assert [f.speed_rad_s for f in frfs] == config.sweep.speeds_rad_s()
    for a, b in zip(frfs, reference):
        assert np.array_equal(a.estimate.H, b.estimate.H) and a.speed_rad_s == b.speed_rad_s
