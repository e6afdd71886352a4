"""Rerun (rerun-sdk 0.41) logging of the rig's signals and results to an ``.rrd`` file.

Every function takes the recording explicitly (``rec: rr.RecordingStream``). Time-domain data
goes on the ``sim_time`` duration timeline [s]; speed-domain plots (Campbell diagram) on the
``speed_rpm`` sequence timeline (integer rpm).

An ``.rrd`` only gets its footer when the stream is disconnected; a killed writer leaves a file
``rerun rrd verify`` rejects. :func:`open_recording` therefore registers an atexit hook that calls
:func:`close_recording`, and a SIGTERM handler that turns the signal into ``SystemExit(143)`` so the
atexit hook runs.
"""

from __future__ import annotations

import atexit
import os
import signal
import threading
import weakref
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.errors import SpindleSimError
from hdd_spindle_sim.units import rad_s_to_rpm

if TYPE_CHECKING:
    import rerun as rr

SIM_TIME = "sim_time"
SPEED_TIMELINE = "speed_rpm"

_open_recordings: "weakref.WeakSet[Any]" = weakref.WeakSet()
_closed_recordings: "weakref.WeakSet[Any]" = weakref.WeakSet()
_lock = threading.Lock()
_previous_sigterm: Any = None
_handler_installed = False
_atexit_registered = False


def _rr():
    try:
        import rerun as rr
    except ImportError as err:  # lazy optional dependency
        raise SpindleSimError(f"rerun-sdk is not installed ({err}); pip install 'rerun-sdk>=0.41'") from None
    return rr


def default_blueprint() -> Any:
    """Return the default layout: LDV/force time series, FRF, waterfall tensor, Campbell lines."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="/ldv", name="LDV displacement [m]"),
                rrb.TimeSeriesView(origin="/force", name="Hammer force [N]"),
                rrb.TimeSeriesView(origin="/spindle", name="Spindle state"),
            ),
            rrb.Horizontal(
                rrb.BarChartView(origin="/frf", name="FRF |H| [dB re 1 m/N]"),
                rrb.TensorView(origin="/waterfall", name="Waterfall [dB]"),
                rrb.TimeSeriesView(origin="/campbell", name="Campbell [Hz] vs speed [rpm]"),
            ),
        ),
        collapse_panels=True,
    )


def open_recording(
    path: str | os.PathLike[str],
    application_id: str = "hdd_spindle_sim",
    recording_id: str | None = None,
    *,
    blueprint: Any | None = "default",
    handle_sigterm: bool = True,
) -> "rr.RecordingStream":
    """Create a recording that streams to the ``.rrd`` file ``path``.

    ``rec.save`` is called before anything is logged. An atexit hook closes every open recording,
    so the file gets its footer. With ``handle_sigterm`` (main thread only) SIGTERM runs the
    previous handler, or raises ``SystemExit(143)`` so that the hook runs.
    """
    rr = _rr()
    path = Path(path)
    if not path.parent.is_dir() or not os.access(path.parent, os.W_OK):
        raise SpindleSimError(f"rrd path={str(path)!r}: directory does not exist or is not writable")
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    if blueprint == "default":
        blueprint = default_blueprint()
    rec.save(path, default_blueprint=blueprint)
    global _atexit_registered
    with _lock:
        _open_recordings.add(rec)
        if not _atexit_registered:
            atexit.register(_close_all)
            _atexit_registered = True
    if handle_sigterm:
        _install_sigterm_handler()
    return rec


def close_recording(rec: "rr.RecordingStream") -> None:
    """Flush and disconnect ``rec`` so its ``.rrd`` gets a footer. Idempotent.

    ``rec`` counts as closed only once the disconnect has returned, so a close interrupted by
    SIGTERM (which raises SystemExit, see :func:`_on_sigterm`) is finished by the atexit hook.
    """
    with _lock:
        if rec in _closed_recordings:
            return
    rec.flush()
    rec.disconnect()
    with _lock:
        _open_recordings.discard(rec)
        _closed_recordings.add(rec)


def _close_all() -> None:
    """Close every open recording (the atexit hook; never called from a signal handler)."""
    with _lock:
        recordings = list(_open_recordings)
    for rec in recordings:
        try:
            close_recording(rec)
        except Exception:  # noqa: BLE001 - best effort while exiting
            pass


def _on_sigterm(signum: int, frame: Any) -> None:
    """SIGTERM: hand over to the previous handler, or exit with ``128 + signum``.

    The handler takes no lock and does no I/O: it runs between two bytecodes of the main thread,
    which may be inside :func:`open_recording` or :func:`close_recording` holding ``_lock``
    (a non-reentrant lock: taking it here would deadlock) or inside a flush. The recordings are
    closed by the atexit hook once the SystemExit has unwound the main thread.
    """
    previous = _previous_sigterm
    if callable(previous):
        previous(signum, frame)
    else:
        raise SystemExit(128 + signum)


def _install_sigterm_handler() -> None:
    global _handler_installed, _previous_sigterm
    if _handler_installed or threading.current_thread() is not threading.main_thread():
        return
    _handler_installed = True
    previous = signal.getsignal(signal.SIGTERM)
    if previous == signal.SIG_IGN:   # the process ignores SIGTERM: keep it so
        return
    _previous_sigterm = previous
    signal.signal(signal.SIGTERM, _on_sigterm)


def log_samples(
    rec: "rr.RecordingStream",
    entity_path: str,
    t0_s: float,
    sample_rate_hz: float,
    values: npt.ArrayLike,
) -> None:
    """Log a block of uniformly sampled scalars in one ``send_columns`` call.

    Sample ``k`` is at ``t0_s + k / sample_rate_hz`` [s] on the ``sim_time`` timeline.
    ``values`` : (n,) array, in the unit the entity path names (e.g. ``/ldv/displacement_m``).
    """
    rr = _rr()
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 1:
        raise SpindleSimError(f"values.shape={values.shape}: expected (n,)")
    if not sample_rate_hz > 0:
        raise SpindleSimError(f"sample_rate_hz={sample_rate_hz!r}: must be > 0")
    if values.size == 0:
        return
    times_s = t0_s + np.arange(values.size) / sample_rate_hz
    rec.send_columns(
        entity_path,
        indexes=[rr.TimeColumn(SIM_TIME, duration=times_s)],
        columns=rr.Scalars.columns(scalars=values),
    )


def log_scalar(rec: "rr.RecordingStream", entity_path: str, time_s: float, value: float) -> None:
    """Log one scalar at ``time_s`` [s] on the ``sim_time`` timeline."""
    rr = _rr()
    rec.set_time(SIM_TIME, duration=float(time_s))
    rec.log(entity_path, rr.Scalars(float(value)))


def magnitude_db(H: npt.ArrayLike) -> np.ndarray:
    """Return ``20 log10 |H|`` [dB re 1 unit of H]; zeros map to -400 dB instead of -inf."""
    mag = np.abs(np.asarray(H))
    return 20.0 * np.log10(np.maximum(mag, 1e-20))


def log_frf(
    rec: "rr.RecordingStream",
    entity_path: str,
    speed_rad_s: float,
    frequency_hz: npt.ArrayLike,
    H: npt.ArrayLike,
    coherence: npt.ArrayLike | None = None,
    *,
    time_s: float | None = None,
) -> None:
    """Log one FRF: ``|H|`` in dB (re 1 m/N) and coherence as bar charts over ``frequency_hz``.

    Logged at ``time_s`` on ``sim_time`` (the speed step's time) when given, and at the speed
    on the ``speed_rpm`` timeline; ``<path>/speed_rad_s`` holds the speed itself.
    """
    rr = _rr()
    frequency_hz = np.asarray(frequency_hz, dtype=np.float64)
    H = np.asarray(H)
    if H.shape != frequency_hz.shape or H.ndim != 1:
        raise SpindleSimError(f"H.shape={H.shape}: expected frequency_hz.shape={frequency_hz.shape}")
    if time_s is not None:
        rec.set_time(SIM_TIME, duration=float(time_s))
    rec.set_time(SPEED_TIMELINE, sequence=int(round(float(rad_s_to_rpm(speed_rad_s)))))
    rec.log(f"{entity_path}/magnitude_db", rr.BarChart(magnitude_db(H), abscissa=frequency_hz))
    if coherence is not None:
        coherence = np.asarray(coherence, dtype=np.float64)
        if coherence.shape != frequency_hz.shape:
            raise SpindleSimError(f"coherence.shape={coherence.shape}: expected {frequency_hz.shape}")
        rec.log(f"{entity_path}/coherence", rr.BarChart(coherence, abscissa=frequency_hz))
    rec.log(f"{entity_path}/speed_rad_s", rr.Scalars(float(speed_rad_s)))
    rec.reset_time()


def log_waterfall(
    rec: "rr.RecordingStream",
    entity_path: str,
    speeds_rad_s: npt.ArrayLike,
    frequency_hz: npt.ArrayLike,
    magnitude: npt.ArrayLike,
) -> None:
    """Log a waterfall (static): ``magnitude`` (n_speed, n_freq) as a dB tensor and as an image.

    The axes are logged beside it as ``<path>/speeds_rad_s`` and ``<path>/frequency_hz`` text.
    """
    rr = _rr()
    speeds_rad_s = np.asarray(speeds_rad_s, dtype=np.float64)
    frequency_hz = np.asarray(frequency_hz, dtype=np.float64)
    magnitude = np.asarray(magnitude)
    expected = (speeds_rad_s.size, frequency_hz.size)
    if magnitude.shape != expected:
        raise SpindleSimError(f"magnitude.shape={magnitude.shape}: expected (n_speed, n_freq)={expected}")
    db = magnitude_db(magnitude).astype(np.float32)
    rec.log(f"{entity_path}/tensor", rr.Tensor(db, dim_names=["speed", "frequency"]), static=True)
    rec.log(f"{entity_path}/image", rr.DepthImage(db - db.min()), static=True)
    axes = (
        f"speed [rad/s]: {speeds_rad_s[0]:.6g} .. {speeds_rad_s[-1]:.6g} ({speeds_rad_s.size} rows)\n"
        f"frequency [Hz]: {frequency_hz[0]:.6g} .. {frequency_hz[-1]:.6g} ({frequency_hz.size} columns)"
        if speeds_rad_s.size and frequency_hz.size
        else "empty"
    )
    rec.log(f"{entity_path}/axes", rr.TextDocument(axes), static=True)


def log_campbell(
    rec: "rr.RecordingStream",
    entity_path: str,
    speeds_rad_s: npt.ArrayLike,
    freq_hz: npt.ArrayLike,
    labels: list[str] | None = None,
) -> None:
    """Log a Campbell diagram: one series line per mode over the ``speed_rpm`` timeline.

    ``freq_hz`` : (n_speed, n_modes) natural frequencies [Hz]; ``labels`` name the modes
    (e.g. ``"(0,1)"``, ``"(1,1)B"``), default ``mode_<j>``.
    """
    rr = _rr()
    speeds_rad_s = np.asarray(speeds_rad_s, dtype=np.float64)
    freq_hz = np.asarray(freq_hz, dtype=np.float64)
    if freq_hz.ndim != 2 or freq_hz.shape[0] != speeds_rad_s.size:
        raise SpindleSimError(f"freq_hz.shape={freq_hz.shape}: expected (n_speed={speeds_rad_s.size}, n_modes)")
    n_modes = freq_hz.shape[1]
    if labels is None:
        labels = [f"mode_{j}" for j in range(n_modes)]
    if len(labels) != n_modes:
        raise SpindleSimError(f"len(labels)={len(labels)}: expected n_modes={n_modes}")
    speed_rpm = np.rint(np.asarray(rad_s_to_rpm(speeds_rad_s))).astype(np.int64)
    for j, label in enumerate(labels):
        path = f"{entity_path}/{_entity_name(label)}"
        rec.log(path, rr.SeriesLines(names=label), static=True)
        rec.send_columns(
            path,
            indexes=[rr.TimeColumn(SPEED_TIMELINE, sequence=speed_rpm)],
            columns=rr.Scalars.columns(scalars=freq_hz[:, j]),
        )


def _entity_name(label: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in label).strip("_") or "mode"
