"""Tests of analysis.mode_tracking.

References: exact modal sums ``sum r / (i w - lambda) + c.c.`` with known poles (peak picking and
tracking); the model's damped eigenvalues from ``solve.modal.modes`` (labels and model frequencies
on a model waterfall); the selectivity invariant (docs/design.md) (bearing forces see no balanced or n >= 2
mode, an impact on one disk does).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis.mode_tracking import pick_peaks, track_modes, visible_modes
from hdd_spindle_sim.analysis.waterfall import Waterfall, model_waterfall
from hdd_spindle_sim.config import load_config
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.bearings import waviness_directions
from hdd_spindle_sim.model.spindle import assemble_spindle
from hdd_spindle_sim.solve.modal import modes
from hdd_spindle_sim.units import TWO_PI, rpm_to_rad_s


def modal_sum(f_hz, poles_hz_zeta, residue=1.0):
    w = TWO_PI * np.asarray(f_hz)
    h = np.zeros(len(w), complex)
    for fn, z in poles_hz_zeta:
        lam = TWO_PI * fn * (-z + 1j * np.sqrt(1 - z * z))
        h += residue / (1j * w - lam) + np.conj(residue) / (1j * w - np.conj(lam))
    return h


def test_pick_peaks_sub_bin_frequency():
    f = np.arange(0.0, 2000.0, 1.0)
    h = modal_sum(f, [(600.3, 0.005), (1200.7, 0.005)])
    pk = pick_peaks(f, h, prominence_db=10.0)
    # the |H| maximum of an isolated light mode sits at f_n sqrt(1 - 2 zeta^2) ~ f_n (5e-5 relative)
    assert_allclose(pk.frequency_hz, [600.3, 1200.7], atol=0.15)   # measured: within 0.1 bin
    assert np.all(pk.prominence_db > 30)
    assert len(pick_peaks(f, h, prominence_db=10.0, max_frequency_hz=1000).frequency_hz) == 1
    with pytest.raises(ConfigError, match="prominence_db=0"):
        pick_peaks(f, h, prominence_db=0)


def test_track_two_branches_nearest_neighbour():
    f = np.arange(300.0, 1100.0, 1.0)
    speeds = np.linspace(0.0, 1000.0, 21)
    rows = [modal_sum(f, [(500 - 0.08 * s, 0.004), (700 + 0.08 * s, 0.004)]) for s in speeds]
    wf = Waterfall(speeds, f, np.array(rows), np.ones((len(speeds), len(f))))
    tracks = track_modes(wf, max_jump_hz=10.0)
    assert len(tracks) == 2
    assert_allclose(tracks[0].frequency_hz, 500 - 0.08 * speeds, atol=0.2)
    assert_allclose(tracks[1].frequency_hz, 700 + 0.08 * speeds, atol=0.2)
    assert all(t.label == "" and np.all(np.isnan(t.model_frequency_hz)) for t in tracks)


@pytest.fixture(scope="module")
def example1():
    return assemble_spindle(load_config("config/paper_example1.yaml"))


def test_labels_and_model_frequencies_on_model_waterfall(example1):
    speeds = rpm_to_rad_s(np.arange(4000.0, 6001.0, 500.0))   # above 3500 rpm the peaks are apart
    f = np.arange(450.0, 1700.0, 0.25)
    tracks = track_modes(model_waterfall(example1, speeds, f), example1, prominence_db=3.0, max_jump_hz=30.0)
    # (0,3) backward meets (0,2) forward near 5000 rpm: one merged peak there, a one-step gap in its track
    by_label = {t.label: t for t in tracks if len(t) >= len(speeds) - 1}
    for label in ("(0,1) unbalanced backward", "(0,1) unbalanced forward", "(0,2) forward",
                  "(0,3) backward", "(0,3) forward"):
        t = by_label[label]
        ref = [modes(example1, s).frequency_hz[modes(example1, s).find(label)[0]] for s in t.speed_rad_s]
        assert_allclose(t.model_frequency_hz, ref, rtol=1e-12)
        # the |H| maximum is not the eigenfrequency where a neighbour's residue tilts the peak: measured
        # offsets up to 1.08 Hz for the (0,1) unbalanced backward mode (balanced (0,1) 40 Hz above)
        assert_allclose(t.frequency_hz, ref, atol=1.5)


def test_visibility_selectivity(example1):
    s = rpm_to_rad_s(5400.0)
    hammer = visible_modes(example1, s, max_frequency_hz=2000.0)
    assert "(0,1) balanced backward" in hammer.labels and "(0,2) forward" in hammer.labels
    bearing = visible_modes(example1, s, max_frequency_hz=8000.0, forces=waviness_directions(example1)[:, 2],
                            relative_threshold=1e-8)
    assert all(("unbalanced" in lab) or lab.split()[0] in ("axial", "rocking", "lateral") for lab in bearing.labels)
    with pytest.raises(ConfigError, match="relative_threshold=2"):
        visible_modes(example1, s, relative_threshold=2)
