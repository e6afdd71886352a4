"""Tests of hdd_spindle_sim.analysis.impacts on constructed force/response streams (the
reference is the construction: where the pulses were put and what was clipped)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis import (
    accepted_records,
    cut_impact_records,
    detect_impacts,
    estimate_frf,
)
from hdd_spindle_sim.errors import ConfigError

N_REC, N_PRE = 200, 20


def pulse(n, start, width, peak):
    x = np.zeros(n)
    k = np.arange(width)
    x[start:start + width] = peak * np.sin(np.pi * (k + 0.5) / width)
    return x


def stream(starts, peaks, n=2000, width=8):
    x = np.zeros(n)
    for s, p in zip(starts, peaks):
        x += pulse(n, s, width, p)
    return x


def test_hysteresis_trigger_fires_once_per_pulse_despite_ripple():
    """Reference: construction; ripple between the re-arm and trigger levels must not re-fire."""
    x = stream([100, 600], [10.0, 10.0])
    x[104] -= 6.0  # dip to 3.8 N between two samples of ~9 N: above the 2 N re-arm level
    trig = detect_impacts(x, trigger_level_n=5.0, rearm_level_n=2.0)
    assert_allclose(trig, [np.flatnonzero(x[:300] >= 5)[0], np.flatnonzero(x[300:] >= 5)[0] + 300])
    # without hysteresis (re-arm just below the trigger) the dip fires a second time
    assert detect_impacts(x, trigger_level_n=5.0, rearm_level_n=4.99).size == 3


def test_cut_records_fixed_length_with_pretrigger():
    """Reference: construction; record = [trigger - n_pretrigger, + n_record)."""
    x = stream([100, 600, 1100], [10.0, 12.0, 8.0])
    y = np.vstack([0.1 * x, -0.2 * x])  # two response channels
    recs = cut_impact_records(x, y, trigger_level_n=2.0, n_record=N_REC, n_pretrigger=N_PRE)
    assert len(recs) == 3 and all(r.accepted and r.reason == "" for r in recs)
    for r in recs:
        assert r.force.shape == (N_REC,) and r.response.shape == (2, N_REC)
        assert r.trigger_index - r.start_index == N_PRE and r.force[N_PRE] >= 2.0 > r.force[N_PRE - 1]
        assert_allclose(r.force, x[r.start_index:r.start_index + N_REC])
    assert_allclose([r.peak_force_n for r in recs], [x[100:108].max(), x[600:608].max(), x[1100:1108].max()])
    F, Y = accepted_records(recs)
    assert F.shape == (3, N_REC) and Y.shape == (3, 2, N_REC)
    est = estimate_frf(F, Y, 1000.0)
    assert_allclose(est.H[:, 0, 1:20].real, [[0.1] * 19, [-0.2] * 19], rtol=1e-9)


def test_records_that_do_not_fit_in_the_stream_are_dropped():
    """Reference: construction; pulses too near either end cannot give a full record."""
    x = stream([5, 600, 1950], [10.0, 10.0, 10.0])
    recs = cut_impact_records(x, x, trigger_level_n=2.0, n_record=N_REC, n_pretrigger=N_PRE)
    assert [r.trigger_index for r in recs] == [int(np.flatnonzero(x[500:] >= 2)[0]) + 500]


def test_double_hit_is_flagged_and_absorbed():
    """Reference: construction; a 2nd pulse of 30 % of the first, 60 samples later, in the record."""
    x = stream([100, 160, 700], [10.0, 3.0, 10.0])
    recs = cut_impact_records(x, x, trigger_level_n=2.0, n_record=N_REC, n_pretrigger=N_PRE,
                              double_hit_fraction=0.1)
    assert len(recs) == 2  # the second hit opens no record of its own
    assert recs[0].flags == frozenset({"double_hit"})
    assert recs[0].reason.startswith("double hit: ")
    assert "double_hit_fraction=0.1" in recs[0].reason
    assert recs[1].accepted
    # a second pulse below the fraction is not a double hit
    quiet = stream([100, 160], [10.0, 0.5])
    assert cut_impact_records(quiet, quiet, trigger_level_n=2.0, n_record=N_REC,
                              n_pretrigger=N_PRE)[0].accepted
    F, _ = accepted_records(recs)
    assert F.shape == (1, N_REC)


def test_overload_and_clipping_are_flagged():
    """Reference: construction; a force beyond its range, a clipped (flat-topped) response."""
    x = stream([100, 600, 1100], [10.0, 25.0, 10.0])
    y = 1e-3 * stream([105, 605, 1105], [1.0, 1.0, 1.0], width=40)
    y[1100:1150] = np.minimum(y[1100:1150], 0.5e-3)  # ADC clipped at 0.5 mm
    recs = cut_impact_records(x, y, trigger_level_n=2.0, n_record=N_REC, n_pretrigger=N_PRE,
                              force_range_n=20.0, response_range=2e-3)
    assert recs[0].accepted
    assert recs[1].flags == frozenset({"force_overload"})
    assert "force overload: |force| 24.52 N >= force_range_n=20" in recs[1].reason
    assert recs[2].flags == frozenset({"response_clipped"})
    y_over = 5e-3 * stream([105], [1.0], width=40)
    rec = cut_impact_records(x[:400], y_over[:400], trigger_level_n=2.0, n_record=N_REC,
                             n_pretrigger=N_PRE, response_range=2e-3)[0]
    assert rec.flags == frozenset({"response_overload"})
    clipped = np.minimum(stream([100], [10.0], width=20), 9.0)
    rec = cut_impact_records(clipped, 1e-4 * stream([102], [1.0], width=30),
                             trigger_level_n=2.0, n_record=N_REC, n_pretrigger=N_PRE)[0]
    assert "force_clipped" in rec.flags


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(trigger_level_n=0.0), r"trigger_level_n=0.0: must be a finite number > 0"),
        (dict(rearm_level_n=3.0), r"rearm_level_n=3.0: must be < trigger_level_n=2.0"),
        (dict(n_pretrigger=N_REC), rf"n_pretrigger={N_REC}: must be an integer in \[0, n_record={N_REC}\)"),
        (dict(n_record=1), r"n_record=1: must be an integer >= 2"),
        (dict(double_hit_fraction=0.0), r"double_hit_fraction=0.0: must be in \(0, 1\]"),
        (dict(force_range_n=-1.0), r"force_range_n=-1.0: must be a finite number > 0 or None"),
        (dict(n_clip_samples=1), r"n_clip_samples=1: must be an integer >= 2"),
        (dict(response=np.zeros(10)), r"response.shape=\(10,\): must be \(2000,\) or \(n_out, 2000\)"),
    ],
)
def test_cut_errors(kwargs, match):
    """Reference: the error convention of docs/design.md (field=value: allowed range, one line)."""
    x = stream([100], [10.0])
    args = dict(force=x, response=x, trigger_level_n=2.0, n_record=N_REC, n_pretrigger=N_PRE)
    args.update(kwargs)
    with pytest.raises(ConfigError, match=match):
        cut_impact_records(args.pop("force"), args.pop("response"), **args)


def test_no_accepted_record_error():
    """Reference: the error convention of docs/design.md."""
    with pytest.raises(ConfigError, match=r"records: 0 of 0 accepted; need at least 1"):
        accepted_records([])
