"""Every conversion between the rig's result messages and the analysis values, both ways.

One pair of functions per message type:

===============  =============================  ====================================================
message          value -> message               message -> value
===============  =============================  ====================================================
``Frf``          :func:`encode_frf`             :func:`decode_frf` (``analysis.spinup.StepFrf``)
``StepModes``    :func:`encode_step_modes`      :func:`decode_step_modes` (``analysis.step_modes.StepModes``)
``FrfSettings``  :func:`encode_frf_settings`    :func:`decode_frf_settings` (``config.FrfSettings``)
``Runout``       :func:`encode_runout`          :func:`decode_runout` (``analysis.runout.RunoutResult``)
===============  =============================  ====================================================

An encoder fills a message instance passed in (e.g. ``Frf()`` of the generated
``hdd_spindle_sim.msg`` classes: this module imports no ROS) and returns it; a decoder reads any
object with the message's fields: an rclpy message, or one :func:`hdd_spindle_sim.io.bag.read_bag`
decoded. The ``float64[]`` fields get ``array.array('d')`` (:func:`float_array`), which rclpy copies
without a per-element check.

**Older bags.** A field a message type gained later is read with its old meaning where a bag's
message lacks it, here and nowhere else; each decoder says which fields. The FRF settings were
carried on every ``/frf`` until they got their own topic (:data:`SETTINGS_TOPIC`):
:func:`frf_settings_of_frf` reads them from such an ``/frf``.

Adding a message type: its ``encode_X(value, msg)`` and ``decode_X(msg)`` here (with the older
shapes its decoder must read) and its round trip in ``tests/io/test_msg_codec.py``.
"""

from __future__ import annotations

import array
from typing import TYPE_CHECKING, Any

import numpy as np

from hdd_spindle_sim.config import FrfSettings
from hdd_spindle_sim.config.frf_settings import SETTING_FIELDS, SETTINGS, message_field

if TYPE_CHECKING:
    from hdd_spindle_sim.analysis.spinup import StepFrf
    from hdd_spindle_sim.analysis.step_modes import StepModes
    from hdd_spindle_sim.analysis.runout import RunoutResult

NS = 1_000_000_000
#: The topic of the analyzer's ``FrfSettings``, published once (latched) when it starts.
SETTINGS_TOPIC = "/frf/settings"
# the FRF settings an /frf carried before SETTINGS_TOPIC existed
_SETTINGS_ON_OLD_FRF = ("record_length_s", "pre_trigger_s", "impacts_per_step", "estimator", "hv_noise_ratio",
                        "window", "exponential_end_value", "force_window_s")


def stamp(msg: Any, t_s: float) -> Any:
    """Set ``msg.header`` to sim time ``t_s`` [s] in frame ``rig``; return ``msg``."""
    ns = int(round(t_s * NS))
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // NS, ns % NS
    msg.header.frame_id = "rig"
    return msg


def float_array(x: Any) -> array.array:
    """Return a float64 array as the ``array.array('d')`` rclpy copies without a per-element check (one copy,
    from the array's buffer: through ``tobytes`` an 8192-sample block took 10x as long)."""
    out = array.array("d")
    out.frombytes(memoryview(np.ascontiguousarray(x, dtype=np.float64)).cast("B"))
    return out


def encode_frf(step: "StepFrf", msg: Any, *, disk_index: int) -> Any:
    """Fill the ``Frf`` message ``msg`` with the step FRF ``step`` (hammer and LDV on disk ``disk_index``),
    stamped with the step's first trigger; return it."""
    est = step.estimate
    h, f = est.H[0, 0], est.frequency_hz
    stamp(msg, step.trigger_time_s)
    msg.speed_rad_s, msg.step_index, msg.n_averages = step.speed_rad_s, step.step_index, est.n_averages
    msg.frequency_hz = float_array(f)
    msg.response_real_m_per_n = float_array(h.real)
    msg.response_imag_m_per_n = float_array(h.imag)
    msg.coherence = float_array(est.coherence[0, 0])
    msg.input_disk_index = msg.output_disk_index = disk_index
    msg.estimator, msg.response_quantity = est.estimator, est.frf_quantity
    msg.frequency_resolution_hz = float(f[1] - f[0]) if f.size > 1 else 0.0
    msg.n_records, msg.n_rejected = step.n_records, step.n_rejected
    msg.rejection_reasons = "\n".join(step.reasons)
    msg.exponential_tau_s = float(est.exponential_tau_s or 0.0)
    return msg


def decode_frf(msg: Any) -> "StepFrf":
    """Return the :class:`~hdd_spindle_sim.analysis.spinup.StepFrf` of an ``Frf`` message.

    Older bags: without ``n_records``/``n_rejected``/``rejection_reasons`` every record counts as
    averaged; without ``exponential_tau_s`` there was no window; an empty ``response_quantity`` is
    displacement.
    """
    from hdd_spindle_sim.analysis.frf_estimate import FrfEstimate
    from hdd_spindle_sim.analysis.spinup import StepFrf, stamp_ns

    h = np.asarray(msg.response_real_m_per_n) + 1j * np.asarray(msg.response_imag_m_per_n)
    tau = float(getattr(msg, "exponential_tau_s", 0.0))
    est = FrfEstimate(frequency_hz=np.asarray(msg.frequency_hz, dtype=float), H=h[None, None, :],
                      coherence=np.asarray(msg.coherence, dtype=float)[None, None, :],
                      n_averages=int(msg.n_averages), estimator=str(msg.estimator),
                      frf_quantity=str(msg.response_quantity) or "displacement",
                      exponential_tau_s=tau if tau > 0 else None)
    reasons = str(getattr(msg, "rejection_reasons", ""))
    n_rejected = int(getattr(msg, "n_rejected", 0))
    return StepFrf(step_index=int(msg.step_index), speed_rad_s=float(msg.speed_rad_s),
                   trigger_time_s=stamp_ns(msg) / 1e9, estimate=est,
                   n_records=int(getattr(msg, "n_records", 0)) or int(msg.n_averages) + n_rejected,
                   n_rejected=n_rejected, reasons=tuple(reasons.split("\n")) if reasons else ())


def encode_runout(step_index: int, speed_rad_s: float, t_s: float, result: "RunoutResult", msg: Any,
                  sensor_index: int) -> Any:
    """Fill the ``Runout`` message ``msg`` with one sensor's runout of step ``step_index`` at
    ``speed_rad_s``, stamped ``t_s`` (the record's last sample); return it. A line on a harmonic
    (amplitude None) goes as 0 with its ``line_on_harmonic`` flag set (no NaN on the wire)."""
    stamp(msg, t_s)
    msg.speed_rad_s, msg.step_index, msg.sensor_index, msg.sensor = speed_rad_s, step_index, sensor_index, result.sensor
    msg.rro_m = float_array(result.rro_m)
    msg.revolutions, msg.samples_per_revolution = result.revolutions, result.samples_per_revolution
    msg.order_amplitude_m = float_array([o.amplitude_m for o in result.orders])
    msg.order_phase_deg = float_array([o.phase_deg for o in result.orders])
    lines = result.nrro_lines
    msg.n_lines, msg.line_names = len(lines), [ln.name for ln in lines]
    msg.n_lines_on_harmonic = sum(ln.amplitude_m is None for ln in lines)
    msg.line_frequency_hz = float_array([ln.frequency_hz for ln in lines])
    msg.line_amplitude_m = float_array([0.0 if ln.amplitude_m is None else ln.amplitude_m for ln in lines])
    msg.line_on_harmonic = [int(ln.amplitude_m is None) for ln in lines]
    msg.n_peaks = len(result.nrro_peaks)
    msg.peak_frequency_hz = float_array([p.frequency_hz for p in result.nrro_peaks])
    msg.peak_amplitude_m = float_array([p.amplitude_m for p in result.nrro_peaks])
    msg.rro_peak_to_peak_m, msg.rro_peak_to_peak_without_1x_m = result.rro_peak_to_peak_m, \
        result.rro_peak_to_peak_without_1x_m
    msg.nrro_3sigma_m, msg.nrro_peak_to_peak_m = result.nrro_3sigma_m, result.nrro_peak_to_peak_m
    msg.nrro_spectrum_resolution_hz = result.nrro_spectrum_resolution_hz
    msg.n_nrro_spectrum, msg.nrro_spectrum_m = len(result.nrro_spectrum_m), float_array(result.nrro_spectrum_m)
    return msg


def decode_runout(msg: Any) -> tuple[int, "RunoutResult"]:
    """The step index and :class:`~hdd_spindle_sim.analysis.runout.RunoutResult` of a ``Runout`` message
    (``speed_rpm`` from its ``speed_rad_s``, as the analysis gives it).

    Older bags: without ``nrro_spectrum_m`` the result has no NRRO spectrum (empty, resolution 0).
    """
    from hdd_spindle_sim.analysis.runout import NrroLine, NrroPeak, RunoutOrder, RunoutResult
    from hdd_spindle_sim.units import reported_rpm

    orders = tuple(RunoutOrder(k + 1, float(a), float(p))
                   for k, (a, p) in enumerate(zip(msg.order_amplitude_m, msg.order_phase_deg)))
    lines = tuple(NrroLine(str(n), float(f), None if on else float(a)) for n, f, a, on in
                  zip(msg.line_names, msg.line_frequency_hz, msg.line_amplitude_m, [int(v) for v in msg.line_on_harmonic]))
    peaks = tuple(NrroPeak(float(f), float(a)) for f, a in zip(msg.peak_frequency_hz, msg.peak_amplitude_m))
    return int(msg.step_index), RunoutResult(
        sensor=str(msg.sensor), speed_rpm=reported_rpm(float(msg.speed_rad_s)),
        revolutions=int(msg.revolutions), samples_per_revolution=int(msg.samples_per_revolution),
        rro_m=np.asarray(msg.rro_m, dtype=float), rro_peak_to_peak_m=float(msg.rro_peak_to_peak_m),
        rro_peak_to_peak_without_1x_m=float(msg.rro_peak_to_peak_without_1x_m),
        nrro_3sigma_m=float(msg.nrro_3sigma_m), nrro_peak_to_peak_m=float(msg.nrro_peak_to_peak_m),
        orders=orders, nrro_lines=lines, nrro_peaks=peaks,
        nrro_spectrum_m=np.asarray(getattr(msg, "nrro_spectrum_m", ()), dtype=float),
        nrro_spectrum_resolution_hz=float(getattr(msg, "nrro_spectrum_resolution_hz", 0.0)))


def encode_step_modes(sm: "StepModes", msg: Any, t_s: float) -> Any:
    """Fill the ``StepModes`` message ``msg`` with ``sm``, stamped ``t_s`` [s]; return it.

    A NaN (a mode not identified, a mode without a fit band) goes on the wire as 0, with
    ``identified`` 0 for a mode not identified: Foxglove's readers and plots flag non-finite values.
    """
    stamp(msg, t_s)
    msg.speed_rad_s, msg.step_index, msg.n_modes = sm.speed_rad_s, sm.step_index, len(sm)
    msg.model_frequency_hz = float_array(sm.model_frequency_hz)
    msg.model_damping_ratio = float_array(sm.model_damping_ratio)
    found = np.isfinite(sm.frequency_hz)

    def finite(x, where=True):
        x = np.asarray(x, dtype=float)
        return float_array(np.where(where & np.isfinite(x), x, 0.0))

    msg.frequency_hz, msg.damping_ratio = finite(sm.frequency_hz, found), finite(sm.damping_ratio, found)
    msg.min_coherence = finite(sm.min_coherence)
    msg.identified = found.astype(np.uint8).tolist()
    msg.n_identified = int(np.count_nonzero(found))
    msg.n_near_crossing = int(np.count_nonzero(sm.near_crossing))
    msg.window_corrected = int(sm.exponential_tau_s is not None)
    msg.exponential_tau_s = float(sm.exponential_tau_s or 0.0)
    msg.labels, msg.crossing_lines = list(sm.labels), list(sm.crossing_lines)
    return msg


def decode_step_modes(msg: Any) -> "StepModes":
    """Return the :class:`~hdd_spindle_sim.analysis.step_modes.StepModes` of a ``StepModes`` message,
    NaN again where ``identified`` is 0. Older bags: without ``identified`` the message carries the
    NaN itself."""
    from hdd_spindle_sim.analysis.step_modes import StepModes

    tau = float(msg.exponential_tau_s)
    flags = getattr(msg, "identified", ())
    # mcap_ros2's decoder gives a uint8[] as bytes, rclpy as a sequence of ints
    identified = (np.frombuffer(flags, dtype=np.uint8) if isinstance(flags, (bytes, bytearray, memoryview))
                  else np.asarray(flags, dtype=np.uint8)).astype(bool)

    def values(x):
        x = np.asarray(x, dtype=float)
        return np.where(identified, x, np.nan) if identified.shape == x.shape else x

    return StepModes(step_index=int(msg.step_index), speed_rad_s=float(msg.speed_rad_s), labels=tuple(msg.labels),
                     model_frequency_hz=np.asarray(msg.model_frequency_hz, dtype=float),
                     model_damping_ratio=np.asarray(msg.model_damping_ratio, dtype=float),
                     frequency_hz=values(msg.frequency_hz), damping_ratio=values(msg.damping_ratio),
                     min_coherence=np.asarray(msg.min_coherence, dtype=float),
                     crossing_lines=tuple(msg.crossing_lines), exponential_tau_s=tau if tau > 0 else None)


def encode_frf_settings(settings: FrfSettings, msg: Any, t_s: float) -> Any:
    """Fill the ``FrfSettings`` message ``msg``, one field per setting in its wire form, stamped ``t_s``
    [s]; return it."""
    stamp(msg, t_s)
    wire = settings.wire()
    for f in SETTING_FIELDS:
        setattr(msg, message_field(f), wire[f.name])
    return msg


def _settings_from(msg: Any, names: tuple[str, ...], base: FrfSettings) -> FrfSettings:
    return FrfSettings.from_wire({name: getattr(msg, message_field(SETTINGS[name])) for name in names}, base=base)


def decode_frf_settings(msg: Any) -> FrfSettings:
    """Return the :class:`~hdd_spindle_sim.config.FrfSettings` of an ``FrfSettings`` message."""
    return _settings_from(msg, tuple(SETTINGS), FrfSettings())


def frf_settings_of_frf(msg: Any, base: FrfSettings) -> FrfSettings:
    """Return the FRF settings an ``Frf`` message of an older bag carries, over ``base`` for the rest.

    An ``Frf`` from before :data:`SETTINGS_TOPIC` carries every setting but ``modal_fit`` and
    ``visible_mode_threshold``; one from before that (no ``window``), and one of today, only its
    ``estimator``.
    """
    names = _SETTINGS_ON_OLD_FRF if getattr(msg, "window", "") else ("estimator",)
    return _settings_from(msg, names, base)
