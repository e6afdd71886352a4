"""The message codec (io/msg_codec.py): every value -> message -> value round trip through rclpy's
serialization, and the older message shapes it must read (as read_bag decodes them: the fields of
the bag's own schema only).

References: the values put in (a round trip gives them back bit for bit); the Frf.msg of main at
1d991d8 (tests/io/old_msg/Frf.msg) for the shape of an /frf from before /frf/settings, which carried
the FRF settings; the bag-level replay of such a bag is in tests/analysis/test_replay.py.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from hdd_spindle_sim.analysis.frf_estimate import FrfEstimate
from hdd_spindle_sim.analysis.spinup import StepFrf
from hdd_spindle_sim.analysis.step_modes import StepModes
from hdd_spindle_sim.config import FrfSettings
from hdd_spindle_sim.analysis.runout import NrroLine, NrroPeak, RunoutOrder, RunoutResult
from hdd_spindle_sim.io.msg_codec import (decode_frf, decode_frf_settings, decode_runout, decode_step_modes,
                                          encode_frf, encode_frf_settings, encode_runout, encode_step_modes,
                                          frf_settings_of_frf)

def _step() -> StepFrf:
    f = np.linspace(2.0, 8192.0, 4096)
    h = (1.0 / (900.0**2 - f**2 + 20j * f)) * 1e-3
    est = FrfEstimate(frequency_hz=f, H=h[None, None, :], coherence=np.linspace(0.2, 1.0, f.size)[None, None, :],
                      n_averages=2, estimator="Hv", frf_quantity="displacement", exponential_tau_s=0.0871)
    return StepFrf(step_index=7, speed_rad_s=712.5, trigger_time_s=12.345678901, estimate=est, n_records=3,
                   n_rejected=1, reasons=("double hit at 12.35 s",))


def _step_modes() -> StepModes:
    nan = math.nan
    return StepModes(step_index=4, speed_rad_s=700.0, labels=("a", "b", "c"),
                     model_frequency_hz=np.array([600.0, 650.0, 1200.0]), model_damping_ratio=np.array([0.01] * 3),
                     frequency_hz=np.array([601.0, nan, 1199.0]), damping_ratio=np.array([0.011, nan, 0.009]),
                     min_coherence=np.array([0.99, 0.5, nan]), crossing_lines=("", "outer_forward", ""),
                     exponential_tau_s=0.1)


def _assert_same_step(a: StepFrf, b: StepFrf) -> None:
    assert (a.step_index, a.speed_rad_s, a.n_records, a.n_rejected, a.reasons) == \
        (b.step_index, b.speed_rad_s, b.n_records, b.n_rejected, b.reasons)
    assert abs(a.trigger_time_s - b.trigger_time_s) <= 0.5e-9
    for name in ("frequency_hz", "H", "coherence"):
        np.testing.assert_array_equal(getattr(a.estimate, name), getattr(b.estimate, name))
    assert (a.estimate.n_averages, a.estimate.estimator, a.estimate.exponential_tau_s) == \
        (b.estimate.n_averages, b.estimate.estimator, b.estimate.exponential_tau_s)


SETTINGS = FrfSettings(record_length_s=0.25, pre_trigger_s=0.004, impacts_per_step=4, estimator="Hv",
                       hv_noise_ratio=2.5e-3, window="force_exponential", exponential_end_value=0.05,
                       force_window_s=None, modal_fit=False, visible_mode_threshold=0.02)


@pytest.fixture(scope="module")
def ros():
    pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
    from rclpy.serialization import deserialize_message, serialize_message

    import hdd_spindle_sim.msg as hmsg

    return hmsg, lambda msg: deserialize_message(serialize_message(msg), type(msg))


def test_frf_round_trip_through_rclpy(ros):
    hmsg, wire = ros
    step = _step()
    msg = wire(encode_frf(step, hmsg.Frf(), disk_index=2))
    df = step.estimate.frequency_hz[1] - step.estimate.frequency_hz[0]
    assert (msg.input_disk_index, msg.output_disk_index, msg.frequency_resolution_hz) == (2, 2, df)
    _assert_same_step(decode_frf(msg), step)


def test_runout_round_trip_through_rclpy_carries_no_nan(ros):
    """A sensor's runout goes and comes back bit for bit (the report's dict and the waveform); a line on
    a harmonic (amplitude None) is 0 with its flag on the wire and None again when read."""
    hmsg, wire = ros
    from hdd_spindle_sim.units import rad_s_to_rpm, reported_rpm, rpm_to_rad_s
    speed = float(rpm_to_rad_s(7780.0))   # back to rpm: 7779.999999999999, reported as 7780 (as the analysis gives it)
    assert float(rad_s_to_rpm(speed)) != 7780.0 and reported_rpm(speed) == 7780.0
    result = RunoutResult(
        sensor="probe_y", speed_rpm=reported_rpm(speed), revolutions=32, samples_per_revolution=256,
        rro_m=np.sin(np.arange(256) / 7.0) * 1e-7, rro_peak_to_peak_m=2e-7, rro_peak_to_peak_without_1x_m=3.1e-8,
        nrro_3sigma_m=1.7e-9, nrro_peak_to_peak_m=4.4e-9,
        orders=(RunoutOrder(1, 1.1e-7, -33.3), RunoutOrder(2, 3e-8, 151.0)),
        nrro_lines=(NrroLine("outer_backward", 567.8, 1.2e-9), NrroLine("ball_forward", 600.0, None)),
        nrro_peaks=(NrroPeak(1234.5, 3e-11),), nrro_spectrum_m=np.abs(np.cos(np.arange(4097) / 9.0)) * 1e-9,
        nrro_spectrum_resolution_hz=3.75)
    msg = wire(encode_runout(5, speed, 12.5, result, hmsg.Runout(), 2))
    assert np.all(np.isfinite(msg.line_amplitude_m)) and list(msg.line_on_harmonic) == [0, 1]
    assert (msg.sensor_index, msg.n_lines, msg.n_lines_on_harmonic, msg.n_peaks) == (2, 2, 1, 1)
    step, back = decode_runout(msg)
    assert step == 5 and back.to_dict() == result.to_dict()
    assert (back.revolutions, back.samples_per_revolution, back.nrro_peaks) == (32, 256, result.nrro_peaks)
    np.testing.assert_array_equal(back.rro_m, result.rro_m)
    np.testing.assert_array_equal(back.nrro_spectrum_m, result.nrro_spectrum_m)
    np.testing.assert_array_equal(back.nrro_spectrum_frequency_hz, 3.75 * np.arange(4097))
    assert msg.n_nrro_spectrum == 4097
    # a Runout of an older bag, before the NRRO spectrum: no spectrum, the rest as before
    old = types.SimpleNamespace(**{name: getattr(msg, name) for name in msg.get_fields_and_field_types()
                             if name not in ("nrro_spectrum_resolution_hz", "n_nrro_spectrum", "nrro_spectrum_m")})
    step, back = decode_runout(old)
    assert back.to_dict() == result.to_dict() and back.nrro_spectrum_m.size == 0
    assert back.nrro_spectrum_frequency_hz.size == 0


def test_step_modes_round_trip_carries_no_nan(ros):
    """Not identified (NaN) goes on the wire as identified = 0 and 0.0 (Foxglove's readers flag
    non-finite values) and reads back as NaN at exactly those modes."""
    hmsg, wire = ros
    msg = wire(encode_step_modes(_step_modes(), hmsg.StepModes(), 1.5))
    assert all(math.isfinite(x) for x in [*msg.frequency_hz, *msg.damping_ratio, *msg.min_coherence])
    assert (list(msg.identified), msg.n_identified, msg.n_near_crossing, msg.window_corrected) == ([1, 0, 1], 2, 1, 1)
    back = decode_step_modes(msg)
    np.testing.assert_array_equal(back.frequency_hz, [601.0, math.nan, 1199.0])
    np.testing.assert_array_equal(back.damping_ratio, [0.011, math.nan, 0.009])
    np.testing.assert_array_equal(back.min_coherence, [0.99, 0.5, 0.0])
    assert (back.labels, back.crossing_lines, back.exponential_tau_s) == \
        (("a", "b", "c"), ("", "outer_forward", ""), 0.1)


def test_step_modes_read_from_a_bag_restore_nan_where_not_identified(ros, tmp_path):
    """The bag reader (mcap_ros2's decoder) gives ``identified`` (uint8[]) as bytes, not a list:
    the modes not identified still read back as NaN, not as the 0.0 on the wire."""
    from rclpy.serialization import serialize_message

    from hdd_spindle_sim.io.bag import BagWriter, read_bag

    hmsg, _ = ros
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/frf/modes", "hdd_spindle_sim/msg/StepModes")
        bag.write("/frf/modes", serialize_message(encode_step_modes(_step_modes(), hmsg.StepModes(), 1.5)),
                  log_time_ns=1_500_000_000)
    [(_, _, msg)] = list(read_bag(tmp_path / "bag"))
    assert isinstance(msg.identified, bytes)
    back = decode_step_modes(msg)
    np.testing.assert_array_equal(back.frequency_hz, [601.0, math.nan, 1199.0])
    np.testing.assert_array_equal(back.damping_ratio, [0.011, math.nan, 0.009])


def test_frf_settings_round_trip_with_the_sentinel(ros):
    hmsg, wire = ros
    msg = wire(encode_frf_settings(SETTINGS, hmsg.FrfSettings(), 0.5))
    assert (msg.force_window_s, msg.hv_noise_ratio_m2_per_n2, msg.impacts_per_step) == (0.0, 2.5e-3, 4)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (0, 500_000_000, "rig")
    assert decode_frf_settings(msg) == SETTINGS
    explicit = FrfSettings.from_wire({"force_window_s": 0.003}, base=SETTINGS)
    assert decode_frf_settings(wire(encode_frf_settings(explicit, hmsg.FrfSettings(), 0.5))) == explicit


def _old_frf(**settings) -> types.SimpleNamespace:
    """An /frf as read_bag decodes one of an older bag: only the fields its schema had."""
    stamp = types.SimpleNamespace(sec=3, nanosec=250_000_000)
    return types.SimpleNamespace(header=types.SimpleNamespace(stamp=stamp, frame_id="rig"), speed_rad_s=500.0,
                                 step_index=2, frequency_hz=[1.0, 2.0], n_averages=3,
                                 response_real_m_per_n=[1e-6, 2e-6], input_disk_index=0,
                                 response_imag_m_per_n=[-1e-6, 0.0], output_disk_index=0, coherence=[0.9, 1.0],
                                 estimator="H2", response_quantity="", frequency_resolution_hz=1.0, **settings)


def test_an_frf_of_the_oldest_bags_counts_every_record_as_averaged():
    """Before n_records, n_rejected, rejection_reasons, exponential_tau_s: 3 records, none rejected."""
    step = decode_frf(_old_frf())
    assert (step.n_records, step.n_rejected, step.reasons, step.trigger_time_s) == (3, 0, (), 3.25)
    assert (step.estimate.exponential_tau_s, step.estimate.frf_quantity) == (None, "displacement")
    np.testing.assert_array_equal(step.estimate.H[0, 0], [1e-6 - 1e-6j, 2e-6 + 0j])


def test_settings_of_an_frf_from_before_the_settings_topic():
    """An /frf carrying the settings (bags until /frf/settings) gives them all but modal_fit and the
    visible-mode threshold, which stay the base's; an older one only its estimator."""
    base = FrfSettings(modal_fit=False, visible_mode_threshold=0.05)
    carried = _old_frf(window="force_exponential", exponential_tau_s=0.1, exponential_end_value=0.05,
                       force_window_s=0.0, hv_noise_ratio_m2_per_n2=3.0, record_length_s=0.2, pre_trigger_s=0.003,
                       impacts_per_step=3)
    assert frf_settings_of_frf(carried, base) == FrfSettings(
        record_length_s=0.2, pre_trigger_s=0.003, impacts_per_step=3, estimator="H2", hv_noise_ratio=3.0,
        window="force_exponential", exponential_end_value=0.05, force_window_s=None, modal_fit=False,
        visible_mode_threshold=0.05)
    assert frf_settings_of_frf(_old_frf(), base) == FrfSettings(estimator="H2", modal_fit=False,
                                                                 visible_mode_threshold=0.05)


def test_float_array_holds_the_values_of_any_float_array():
    """float_array (the typed array rclpy copies in one go) gives back the float64 values it was given, bit for
    bit: contiguous, strided (a column of a block), 2-D (flattened in C order), float32, a list, empty."""
    from hdd_spindle_sim.io.msg_codec import float_array

    rng = np.random.default_rng(4)
    block = rng.normal(size=(8192, 3))
    for x in (block[:, 0], np.ascontiguousarray(block[:, 1]), block, block.astype(np.float32), [0.5, -2.0],
              np.zeros(0)):
        out = float_array(x)
        assert out.typecode == "d"
        assert np.array_equal(np.frombuffer(out, dtype=np.float64), np.asarray(x, dtype=np.float64).ravel())
