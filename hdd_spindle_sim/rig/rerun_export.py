"""A rig bag -> the Rerun view of the spin-up test (``rig.rrd``), without a ROS graph.

:func:`bag_to_rrd` reads the rig's topics from a bag (``TOPICS``) in file order and feeds them to
:class:`~hdd_spindle_sim.rig.rerun_view.RigView`. The launcher runs it after the sweep, next to
the plots, instead of the recorder doing it live: the recorder is a paced consumer on the rig's
critical path, and the per-block layout work made it the slowest one; a recorder started on its
own (``ros2 run``) with ``rrd_path`` starts it (:func:`start_export`) on its bag when it stops. A
user runs it on any rig bag, a replayed one or an interrupted one: ``hdd-spindle-rig view BAG
--out FILE.rrd``.

Decoding: :func:`~hdd_spindle_sim.io.bag.read_bag`'s schema-driven decoder (no ROS needed; also a
bag written with older message definitions), or a faster ``decoder``: where ROS is installed the
launcher and the CLI pass rclpy's C deserializer (:mod:`hdd_spindle_sim.nodes._bag_decode`, about
12 times faster on Example 2: 2 s against 25 s for 14,000 messages).

The file is written to ``FILE.rrd.tmp`` and renamed when complete: an interrupted or failed export
leaves no half-written ``.rrd``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from ..errors import BagError, OutputError, SpindleSimError
from ..threads import SINGLE_THREAD_ENV
from .rerun_view import RigView

TOPICS = RigView.TOPICS
EXPORT_MODULE = "hdd_spindle_sim.nodes._bag_decode"   # rclpy's decoder lives in nodes/ (the layering)
MODEL_PLOTS_STDIN = "--model-plots-stdin"             # its option: the view's model plots come on stdin


def start_export(bag_path: str | os.PathLike[str], rrd_path: str | os.PathLike[str], *,
                 error_log: str | os.PathLike[str] | None = None, stdout: Any = None,
                 detach: bool = False, closed: bool = False, model_plots_stdin: bool = False) -> subprocess.Popen:
    """Start ``python -m hdd_spindle_sim.nodes._bag_decode BAG RRD`` (:func:`bag_to_rrd` with rclpy's
    decoder) in a process of its own, with one BLAS thread; its error line goes to ``error_log`` if
    given (created only on an error), else to ``stdout``. ``detach``: in a session of its own, so
    that the terminal's Ctrl-C that stopped its parent does not stop it. ``closed``: the bag's
    recorder has closed it (``bag_closed``). ``model_plots_stdin``: the view's model plots come on the
    process's stdin (:func:`send_model_plots`; computed there if the pipe closes without them)."""
    cmd = [sys.executable, "-m", EXPORT_MODULE, str(bag_path), str(rrd_path)]
    if error_log is not None:
        cmd += ["--error-log", str(error_log)]
    if closed:
        cmd += ["--closed"]
    if model_plots_stdin:
        cmd += [MODEL_PLOTS_STDIN]
    return subprocess.Popen(cmd, stdout=stdout if stdout is not None else subprocess.DEVNULL,
                            stderr=subprocess.STDOUT, start_new_session=detach,
                            stdin=subprocess.PIPE if model_plots_stdin else subprocess.DEVNULL,
                            env={**os.environ, **SINGLE_THREAD_ENV})


def send_model_plots(proc: subprocess.Popen, config: Any, model: Any, window: dict[str, Any] | None, *,
                     more: bool = False) -> None:
    """Send an export process started with ``model_plots_stdin`` the model part of its view (the
    Campbell branches and bearing lines at its view's range; ``window``: the safe window computed
    already), then close its stdin, or with ``more`` leave it open for :func:`send_step_models`;
    ``model`` None: none (the process computes them). A process that has gone (its stdin broken) is
    left to its exit code."""
    import pickle

    products = None
    if model is not None:
        try:
            from .rerun_layout import view_frames
            from .rerun_model_plots import model_plot_products

            frames = view_frames(config, model)
            products = model_plot_products(config, model, frames.rpm_range, frames.f_max_hz, window=window)
        except Exception:  # noqa: BLE001 - the export process computes them itself and reports a failure
            products = None
    _send(proc, pickle.dumps(products, protocol=pickle.HIGHEST_PROTOCOL) if products is not None or more else b"",
          close=not more)


def send_step_models(proc: subprocess.Popen, config: Any, models: Any) -> None:
    """After :func:`send_model_plots` with ``more``: send the export process each step's model modes and
    FRF peak indices (:func:`~.report.step_models`, computed for the report), for the view's FRF panels,
    then close its stdin."""
    import pickle

    steps = [(m.step_index, m.speed_rad_s, np.asarray(m.modes.frequency_hz), tuple(m.modes.labels),
              np.asarray(m.peak_indices)) for m in models]
    _send(proc, pickle.dumps((config, steps), protocol=pickle.HIGHEST_PROTOCOL), close=True)


def _send(proc: subprocess.Popen, data: bytes, *, close: bool) -> None:
    try:
        if data:
            proc.stdin.write(data)
            proc.stdin.flush()
    except (OSError, ValueError):   # the export has ended (its log says why), or was stopped and its pipe closed
        close = True
    if close:
        try:
            proc.stdin.close()
        except (OSError, ValueError):
            pass


class LauncherProducts:
    """The export process's side of :func:`send_model_plots` and :func:`send_step_models`: read from
    ``stream`` (binary) in that order by a thread of its own as they come (so the launcher's writes never
    wait for the pipe), each returned once it is there; None for what the stream closed without."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self._got: list[Any] = []
        self._ready = [threading.Event(), threading.Event()]
        threading.Thread(target=self._read, name="launcher-products", daemon=True).start()

    def _read(self) -> None:
        import pickle

        for ready in self._ready:
            try:
                self._got.append(pickle.load(self.stream))
            except (EOFError, pickle.UnpicklingError, OSError):
                self._got.append(None)
            ready.set()

    def model_plots(self) -> Any:
        """:func:`~.rerun_model_plots.model_plot_products` as sent, or None."""
        self._ready[0].wait()
        return self._got[0]

    def step_models(self) -> Any:
        """``(config, [(step_index, speed_rad_s, frequency_hz, labels, peak_indices), ...])`` as sent, or None."""
        self._ready[1].wait()
        return self._got[1]


def _summary(bag_path: str | os.PathLike[str], *, complete: bool = False) -> Any:
    """The bag's summary; of a ``complete`` bag (its recorder closed it) from the files' summary
    sections, without a first pass over the data."""
    import warnings

    from ..io.bag import bag_summary, indexed_bag_summary

    summary = indexed_bag_summary(bag_path) if complete else None
    if summary is not None:
        return summary

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # a truncated bag: read_bag warns once, when it is read
        return bag_summary(bag_path)


def rig_topics(bag_path: str | os.PathLike[str], summary: Any | None = None) -> dict[str, str]:
    """The topics of :data:`TOPICS` that the bag holds messages on, with their type names (from
    ``summary``, the bag's :func:`~hdd_spindle_sim.io.bag.bag_summary`, if given)."""
    summary = summary if summary is not None else _summary(bag_path)
    present = {t: s.type_name for t, s in summary.topics.items() if t in TOPICS and s.message_count}
    if not present:
        raise BagError(f"bag path={str(bag_path)!r}: none of {', '.join(TOPICS)} in the bag")
    return present


Decoder = Callable[..., "Iterator[tuple[str, int, Any]] | None"]   # (bag, topics, *, closed=False)


def rig_messages(bag_path: str | os.PathLike[str], decoder: Decoder | None = None, *,
                 summary: Any | None = None, closed: bool = False) -> Iterator[tuple[str, int, Any]]:
    """The bag's messages on :data:`TOPICS` as ``(topic, log_time_ns, message)``, in file order:
    from ``decoder(bag, topics, closed=closed)`` if it gives them (nodes/_bag_decode: rclpy's), else
    from read_bag; ``closed``: the recorder closed the bag (read through its indexes, read_bag)."""
    from ..io.bag import read_bag

    bag = Path(bag_path)
    present = rig_topics(bag, summary)
    fast = decoder(bag, present, closed=closed) if decoder is not None else None
    return fast if fast is not None else read_bag(bag, topics=list(present), closed=closed)


def bag_to_rrd(bag_path: str | os.PathLike[str], rrd_path: str | os.PathLike[str], config: Any | None = None, *,
               progress: Callable[[float], None] | None = None, decoder: Decoder | None = None,
               bag_closed: bool = False, **view_options: Any) -> Path:
    """Write the Rerun view of the rig bag ``bag_path`` to ``rrd_path``; return that path.

    ``config`` defaults to the one stored in the bag (:func:`~hdd_spindle_sim.rig.replay.bag_config`);
    ``view_options`` go to :class:`~hdd_spindle_sim.rig.rerun_view.RigView` (``detail_s``,
    ``envelope_s``, ``frames_per_impact`` ...); ``progress(fraction)`` is called as the bag is read;
    ``decoder``: a faster message source (:func:`rig_messages`); ``bag_closed``: its recorder has
    closed the bag, so its topics and end time come from the files' summary sections instead of a
    first pass over the data, and its messages are read through the files' indexes (a bag cut short
    after a checkpoint ends in an older summary).
    Raises BagError (unreadable bag) or OutputError (the .rrd cannot be written); nothing is left
    at ``rrd_path`` or its ``.tmp`` then.
    """
    from ..io import rerun_recording as rrec
    from .replay import bag_config
    from .rerun_layout import default_blueprint, speed_axis_rpm

    bag, out = Path(bag_path), Path(rrd_path)
    if config is None:
        config = bag_config(bag)
    if not out.parent.is_dir():
        raise OutputError(f"rrd path={str(out)!r}: directory does not exist")
    tmp = out.with_name(out.name + ".tmp")
    rec = None
    try:
        rec = rrec.open_recording(tmp, blueprint=default_blueprint(speed_axis_rpm(config),
                                                                   runout=config.sweep.mode == "runout"))
        view = RigView(rec, config, **view_options)
        summary = _summary(bag, complete=bag_closed)   # the topics and the end time
        messages = rig_messages(bag, decoder, summary=summary, closed=bag_closed)
        t_end = (summary.end_time_ns or 0) / 1e9
        for topic, t_ns, msg in messages:
            view.message(topic, t_ns / 1e9, msg)
            if progress is not None and topic == "/spindle/state":
                progress(min(1.0, t_ns / 1e9 / t_end) if t_end else 0.0)
        view.close()
        rrec.close_recording(rec)
        rec = None
        os.replace(tmp, out)
    except (SpindleSimError, OSError, RuntimeError) as err:   # rerun: "File-writer thread shut down" (disk full)
        if rec is not None:
            try:
                rrec.close_recording(rec)
            except Exception:  # noqa: BLE001 - the file goes anyway
                pass
        tmp.unlink(missing_ok=True)
        if isinstance(err, BagError):
            raise
        why = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise OutputError(f"rrd path={str(out)!r}: cannot write: {why}") from None
    except BaseException:   # KeyboardInterrupt: no half-written file
        tmp.unlink(missing_ok=True)
        raise
    return out
