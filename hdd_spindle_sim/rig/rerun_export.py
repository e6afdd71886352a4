"""A rig bag -> the Rerun view of the spin-up test (``rig.rrd``), without a ROS graph.

:func:`bag_to_rrd` reads the rig's topics from a bag (``TOPICS``) in file order and feeds them to
:class:`~hdd_spindle_sim.rig.rerun_view.RigView`. The launcher runs it after the sweep, next to
the plots, instead of the recorder doing it live: the recorder is a paced consumer on the rig's
critical path, and the per-block layout work made it the slowest one. A user runs it on any rig
bag, a replayed one or an interrupted one: ``hdd-spindle-rig view BAG --out FILE.rrd``.

Decoding: rclpy's C deserializer when the rig's interfaces are importable and decode the bag's
first message of every topic (about 12 times faster than the pure-Python CDR decoder on Example 2:
2 s against 25 s for 14,000 messages), else :func:`~hdd_spindle_sim.io.bag.read_bag`'s schema-driven
decoder (no ROS needed; also a bag written with older message definitions).

The file is written to ``FILE.rrd.tmp`` and renamed when complete: an interrupted or failed export
leaves no half-written ``.rrd``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Iterator

from ..errors import BagError, OutputError, SpindleSimError
from .rerun_view import RigView

TOPICS = RigView.TOPICS


def _ros_types(topics: dict[str, str]) -> dict[str, Any] | None:
    """The rclpy message class of every topic (``pkg/msg/Type``), or None without rclpy or the interfaces."""
    try:
        import importlib

        out = {}
        for topic, type_name in topics.items():
            pkg, _, name = type_name.split("/")
            out[topic] = getattr(importlib.import_module(f"{pkg}.msg"), name)
        return out
    except (ImportError, AttributeError, ValueError):
        return None


def _fast_messages(bag: Path, types: dict[str, Any]) -> Iterator[tuple[str, int, Any]] | None:
    """``(topic, log_time_ns, message)`` decoded by rclpy, or None if rclpy cannot decode a topic of
    the bag (its first message: definitions that differ from the installed ones)."""
    from rclpy.serialization import deserialize_message

    from ..io.bag import read_bag_raw

    unchecked = set(types)
    for raw in read_bag_raw(bag, topics=list(types)):
        if raw.topic in unchecked:
            try:
                deserialize_message(raw.data, types[raw.topic])
            except Exception:  # noqa: BLE001 - rclpy raises RMWError/RuntimeError/TypeError on a mismatch
                return None
            unchecked.discard(raw.topic)
            if not unchecked:
                break

    def messages() -> Iterator[tuple[str, int, Any]]:
        for raw in read_bag_raw(bag, topics=list(types)):
            try:
                msg = deserialize_message(raw.data, types[raw.topic])
            except Exception as err:  # noqa: BLE001
                raise BagError(f"topic={raw.topic!r} log_time_ns={raw.log_time_ns}: cannot decode: "
                               f"{type(err).__name__}") from None
            yield raw.topic, raw.log_time_ns, msg

    return messages()


def rig_messages(bag_path: str | os.PathLike[str]) -> Iterator[tuple[str, int, Any]]:
    """The bag's messages on :data:`TOPICS` as ``(topic, log_time_ns, message)``, in file order."""
    import warnings

    from ..io.bag import bag_summary, read_bag

    bag = Path(bag_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # a truncated bag: read_bag warns once, below
        summary = bag_summary(bag)
    present = {t: s.type_name for t, s in summary.topics.items() if t in TOPICS and s.message_count}
    if not present:
        raise BagError(f"bag path={str(bag)!r}: none of {', '.join(TOPICS)} in the bag")
    types = _ros_types(present)
    fast = _fast_messages(bag, types) if types is not None else None
    return fast if fast is not None else read_bag(bag, topics=list(present))


def bag_to_rrd(bag_path: str | os.PathLike[str], rrd_path: str | os.PathLike[str], config: Any | None = None, *,
               progress: Callable[[float], None] | None = None, **view_options: Any) -> Path:
    """Write the Rerun view of the rig bag ``bag_path`` to ``rrd_path``; return that path.

    ``config`` defaults to the one stored in the bag (:func:`~hdd_spindle_sim.rig.replay.bag_config`);
    ``view_options`` go to :class:`~hdd_spindle_sim.rig.rerun_view.RigView` (``detail_s``,
    ``envelope_s``, ``frames_per_impact`` ...); ``progress(fraction)`` is called as the bag is read.
    Raises BagError (unreadable bag) or OutputError (the .rrd cannot be written); nothing is left
    at ``rrd_path`` or its ``.tmp`` then.
    """
    from ..io import rerun_log as rl
    from .replay import bag_config

    bag, out = Path(bag_path), Path(rrd_path)
    if config is None:
        config = bag_config(bag)
    messages = rig_messages(bag)
    if not out.parent.is_dir():
        raise OutputError(f"rrd path={str(out)!r}: directory does not exist")
    tmp = out.with_name(out.name + ".tmp")
    rec = None
    try:
        from .rerun_view import speed_axis_rpm

        rec = rl.open_recording(tmp, blueprint=rl.default_blueprint(speed_axis_rpm(config)))
        view = RigView(rec, config, **view_options)
        t_end = None
        for topic, t_ns, msg in messages:
            view.message(topic, t_ns / 1e9, msg)
            if progress is not None and topic == "/spindle/state":
                t_end = t_end or _sim_end_s(bag)
                progress(min(1.0, t_ns / 1e9 / t_end) if t_end else 0.0)
        view.close()
        rl.close_recording(rec)
        rec = None
        os.replace(tmp, out)
    except (SpindleSimError, OSError, RuntimeError) as err:   # rerun: "File-writer thread shut down" (disk full)
        if rec is not None:
            try:
                rl.close_recording(rec)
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


def _sim_end_s(bag: Path) -> float:
    import warnings

    from ..io.bag import bag_summary

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        end = bag_summary(bag).end_time_ns
    return (end or 0) / 1e9


def main(argv: list[str] | None = None) -> int:
    """``python -m hdd_spindle_sim.rig.rerun_export BAG RRD``: the launcher's separate process."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m hdd_spindle_sim.rig.rerun_export BAG RRD", file=sys.stderr)
        return 2
    try:
        bag_to_rrd(args[0], args[1])
    except SpindleSimError as err:
        print(f"rerun_export: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
