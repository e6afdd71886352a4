"""Tests of io.export.

Reference: pyuff's own UFF 58 reader (a round trip through an independent parser of the format) and
numpy's CSV reader; the values written are an exact 1-DOF receptance.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hdd_spindle_sim.analysis.waterfall import Waterfall
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.io.export import (CSV_COLUMNS, read_uff_functions, write_frf_csv, write_frf_uff,
                                       write_waterfall_uff)

pytest.importorskip("pyuff")


def sdof(f):
    w = 2 * np.pi * f
    return 1.0 / (3.0e7 - 0.075 * w**2 + 1j * w * 20.0)


F = np.arange(0.0, 3000.0, 2.5)
H = sdof(F)
COH = np.linspace(0.2, 1.0, len(F))


@pytest.mark.parametrize("binary", [False, True])
def test_uff58_round_trip(tmp_path, binary):
    path = write_frf_uff(tmp_path / "frf.uff", F, H, coherence=COH, speed_rpm=7200.0, response_node=11,
                         reference_node=12, reference_direction=-3, binary=binary, description="top disk rim")
    frf, coh = read_uff_functions(path)
    assert (frf.function_type, coh.function_type) == (4, 6)
    assert (frf.response_node, frf.response_direction, frf.reference_node, frf.reference_direction) == (11, 3, 12, -3)
    assert frf.abscissa_unit == "Hz" and frf.ordinate_unit == "m" and frf.speed_rpm == 7200.0
    assert frf.description == "top disk rim"
    assert_allclose(frf.frequency_hz, F, rtol=1e-12, atol=1e-9)
    # ASCII UFF 58 stores 13 significant digits (E20.12): measured 5e-12 relative
    assert_allclose(frf.values, H, rtol=1e-10 if not binary else 1e-15)
    assert_allclose(coh.values, COH, rtol=1e-10)


def test_uff58_units_records(tmp_path):
    text = write_frf_uff(tmp_path / "a.uff", F, H).read_text()
    lines = text.splitlines()
    rec6 = lines[7].split()
    assert rec6[0] == "4" and "LDV" in rec6 and "HAMMER" in rec6
    assert lines[9].split()[:4] == ["18", "0", "0", "0"] and "Hz" in lines[9]      # abscissa: frequency, Hz
    assert lines[10].split()[:4] == ["8", "1", "0", "0"] and "m" in lines[10]      # numerator: displacement, m
    assert lines[11].split()[:4] == ["13", "0", "1", "0"] and "N" in lines[11]     # denominator: force, N


def test_waterfall_one_dataset_per_speed(tmp_path):
    wf = Waterfall(np.array([100.0, 200.0]), F, np.array([H, 2 * H]), np.ones((2, len(F))))
    sets = read_uff_functions(write_waterfall_uff(tmp_path / "wf.uff", wf, with_coherence=False))
    assert [s.function_type for s in sets] == [4, 4]
    assert_allclose([s.speed_rpm for s in sets], [100.0 * 60 / (2 * np.pi), 200.0 * 60 / (2 * np.pi)], rtol=1e-5)
    assert_allclose(sets[1].values, 2 * H, rtol=1e-10)


def test_csv_round_trip(tmp_path):
    path = write_frf_csv(tmp_path / "frf.csv", F, H, coherence=COH)
    assert path.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert_allclose(data[:, 0], F, rtol=0)
    assert_allclose(data[:, 1] + 1j * data[:, 2], H, rtol=0)
    assert_allclose(data[:, 3], np.abs(H), rtol=1e-15)
    assert_allclose(data[:, 4], np.degrees(np.angle(H)), rtol=1e-15)
    assert_allclose(data[:, 5], COH, rtol=0)
    no_coh = np.loadtxt(write_frf_csv(tmp_path / "b.csv", F, H), delimiter=",", skiprows=1)
    assert np.all(np.isnan(no_coh[:, 5]))


def test_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"H\.shape=\(3,\): must hold n_freq=4 values"):
        write_frf_csv(tmp_path / "x.csv", np.arange(4.0), np.ones(3))
    with pytest.raises(ConfigError, match="evenly spaced"):
        write_frf_uff(tmp_path / "x.uff", np.array([0.0, 1.0, 3.0]), np.ones(3))
    with pytest.raises(ConfigError, match="frf_quantity='force'"):
        write_frf_uff(tmp_path / "x.uff", F, H, frf_quantity="force")
    with pytest.raises(ConfigError, match="no such file"):
        read_uff_functions(tmp_path / "missing.uff")


def _runout_steps():
    """Two steps of three sensors' runout from angle-locked records built here: orders 1 and 2 and a
    line on the spectrum's grid (R = 8 revolutions, 64 angles)."""
    from hdd_spindle_sim.analysis.runout import analyze_runout
    from hdd_spindle_sim.analysis.runout_steps import StepRunout

    steps = []
    for step, spin_hz in enumerate((110.0, 120.0)):
        j = np.arange(8 * 64)
        phi, t = 2 * np.pi * j / 64, j / (64 * spin_hz)
        results = []
        for k, sensor in enumerate(("ldv_axial", "probe_x", "probe_y")):
            x = (1 + k) * 1e-7 * np.cos(phi + 0.3 * k) + 2e-8 * np.cos(2 * phi - 1.0) \
                + 5e-9 * np.cos(2 * np.pi * spin_hz * (3 + 5 / 8) * t + 0.4)
            results.append(analyze_runout(x.reshape(8, 64), spin_hz, sensor=sensor, max_order=4))
        steps.append(StepRunout(step, 2 * np.pi * spin_hz, 1.0 + step, tuple(results)))
    return steps


def test_runout_spectra_round_trip_through_pyuff(tmp_path):
    """Per step and sensor, the NRRO spectrum (real) and the RRO orders (complex A e^{i psi} at k f_spin)
    read back by pyuff as written: function type 12, Hz over m, the sensor's DOF, the speed as z."""
    from hdd_spindle_sim.io.export import SENSOR_DOFS, write_runout_uff

    steps = _runout_steps()
    sets = read_uff_functions(write_runout_uff(tmp_path / "runout.uff", steps[::-1]))
    assert len(sets) == 2 * 2 * 3 and {s.function_type for s in sets} == {12}
    for step in steps:
        for r in step.results:
            nrro, rro = sets[:2]
            sets = sets[2:]
            assert nrro.description == f"NRRO spectrum {r.sensor} step {step.step_index}"
            assert rro.description == f"RRO orders {r.sensor} step {step.step_index}"
            for s in (nrro, rro):
                assert (s.response_node, s.response_direction) == SENSOR_DOFS[r.sensor]
                assert (s.reference_node, s.reference_direction) == (0, 0)
                assert (s.abscissa_unit, s.ordinate_unit) == ("Hz", "m")
                assert s.speed_rpm == pytest.approx(r.speed_rpm, rel=1e-5)   # E13.5
            spin_hz = r.speed_rpm / 60.0
            # record 7's start and spacing have 6 digits (E13.5): 1e-5 of the frequency at most
            assert_allclose(nrro.frequency_hz, np.arange(8 * 64 // 2 + 1) * spin_hz / 8, rtol=1e-5, atol=1e-9)
            assert_allclose(nrro.values, r.nrro_spectrum_m, rtol=1e-10, atol=1e-25)   # E20.12
            assert nrro.values[int(round(3.625 * 8))] == pytest.approx(5e-9, rel=1e-9)   # the line, on the grid
            assert_allclose(rro.frequency_hz, spin_hz * np.arange(1, 5), rtol=1e-5)
            k = ("ldv_axial", "probe_x", "probe_y").index(r.sensor)
            want = np.array([(1 + k) * 1e-7 * np.exp(0.3j * k), 2e-8 * np.exp(-1j), 0, 0])
            assert_allclose(rro.values, want, rtol=0, atol=1e-18)


def test_runout_spectra_units_records(tmp_path):
    from hdd_spindle_sim.io.export import write_runout_uff

    lines = write_runout_uff(tmp_path / "r.uff", _runout_steps()[:1]).read_text().splitlines()
    rec6 = lines[7].split()
    assert rec6[0] == "12" and "ldv_axial" in rec6 and "NONE" in rec6                 # spectrum, LDV, no reference
    assert lines[9].split()[:4] == ["18", "0", "0", "0"] and "Hz" in lines[9]       # abscissa: frequency, Hz
    assert lines[10].split()[:4] == ["8", "1", "0", "0"] and "m" in lines[10]       # ordinate: displacement, m
    assert lines[11].split()[0] == "0"                                             # no denominator
    with pytest.raises(ConfigError, match="steps: hold no runout spectrum"):
        write_runout_uff(tmp_path / "none.uff", [])


def test_nrro_spectrum_csv_reads_back_bit_for_bit(tmp_path):
    import csv

    from hdd_spindle_sim.io.export import write_nrro_spectrum_csv

    step = _runout_steps()[1]
    with open(write_nrro_spectrum_csv(tmp_path / "s.csv", step), newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["frequency_hz", "ldv_axial_nrro_m", "probe_x_nrro_m", "probe_y_nrro_m"]
    data = np.array(rows[1:], dtype=float)
    assert np.array_equal(data[:, 0], step.results[0].nrro_spectrum_frequency_hz)
    for k, r in enumerate(step.results):
        assert np.array_equal(data[:, 1 + k], r.nrro_spectrum_m)
    assert data[int(round(3.625 * 8)), 1] == pytest.approx(5e-9, rel=1e-9)   # the line on the grid
