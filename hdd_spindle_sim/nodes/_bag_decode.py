"""A rig bag decoded by rclpy's C deserializer: the fast message source of rig.rerun_export.

``python -m hdd_spindle_sim.nodes._bag_decode BAG RRD`` is the launcher's export process (the
layering keeps rclpy in nodes/, so the process that decodes with it starts here). The launcher starts
it ``--closed`` once the nodes have stopped (rig.rerun_export.start_export).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Iterator

from rclpy.serialization import deserialize_message

from ..errors import BagError, SpindleSimError
from ..io.bag import read_bag_raw
from ..rig.rerun_export import MODEL_PLOTS_STDIN, LauncherProducts, bag_to_rrd
from ._qos import message_class


def ros_messages(bag: Path, topics: dict[str, str], *, closed: bool = False) -> Iterator[tuple[str, int, Any]] | None:
    """``(topic, log_time_ns, message)`` of ``topics`` (name -> ``pkg/msg/Type``) decoded by rclpy, or
    None if the interfaces are not importable or do not decode the first message of every topic (a
    bag written with other definitions: the caller falls back to the schema-driven decoder);
    ``closed``: the recorder closed the bag (read_bag_raw reads it through its indexes)."""
    try:
        types = {topic: message_class(type_name) for topic, type_name in topics.items()}
    except (ImportError, AttributeError, ValueError):
        return None
    unchecked = set(types)
    for raw in read_bag_raw(bag, topics=list(types), closed=closed):
        if raw.topic in unchecked:
            try:
                deserialize_message(raw.data, types[raw.topic])
            except Exception:  # noqa: BLE001 - rclpy raises RMWError/RuntimeError/TypeError on a mismatch
                return None
            unchecked.discard(raw.topic)
            if not unchecked:
                break

    def messages() -> Iterator[tuple[str, int, Any]]:
        for raw in read_bag_raw(bag, topics=list(types), closed=closed):
            try:
                msg = deserialize_message(raw.data, types[raw.topic])
            except Exception as err:  # noqa: BLE001
                raise BagError(f"topic={raw.topic!r} log_time_ns={raw.log_time_ns}: cannot decode: "
                               f"{type(err).__name__}") from None
            yield raw.topic, raw.log_time_ns, msg

    return messages()


class WithoutPandas:
    """A ``sys.meta_path`` finder (the import system asks its ``find_spec`` first) that makes
    ``pandas`` unimportable in the export process (:func:`without_pandas`).

    pyarrow's pandas shim imports pandas the first time it converts a Python list (to check for
    pandas' array types): rerun's first list does it, 0.3-0.4 s of CPU and memory the export, whose
    data are numpy arrays and lists, never uses. With pandas unimportable pyarrow converts the same
    way (the .rrd is the same, ``rerun rrd compare``). ``sys.modules["pandas"] = None`` does not do
    it: pyarrow's compiled import then gets None and rerun warns and drops the time ranges.
    """

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> None:
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (left out of the .rrd export process)", name=name)
        return None


def without_pandas() -> None:
    """Make pandas unimportable in this process from now on (:class:`WithoutPandas`; once)."""
    if not any(isinstance(finder, WithoutPandas) for finder in sys.meta_path):
        sys.meta_path.insert(0, WithoutPandas())


def main(argv: list[str] | None = None) -> int:
    """``BAG RRD [--error-log FILE] [--closed] [--model-plots-stdin]``: write the Rerun view of BAG to RRD
    (the export process of the launcher and of the recorder's ``rrd_path``); an error is one line, on
    stderr or in FILE. ``--closed``: the recorder has closed the bag (``bag_to_rrd(bag_closed=True)``);
    ``--model-plots-stdin``: the view's model plots come on stdin (rig.rerun_export.send_model_plots), and
    with them each step's model modes and FRF peaks (send_step_models)."""
    args = list(sys.argv[1:] if argv is None else argv)
    closed = "--closed" in args
    if closed:
        args.remove("--closed")
    view_options = {}
    if MODEL_PLOTS_STDIN in args:   # the launcher sends the view's model plots (rig.rerun_export.send_model_plots)
        args.remove(MODEL_PLOTS_STDIN)
        sent = LauncherProducts(sys.stdin.buffer)
        view_options.update(model_plots_from=sent.model_plots, step_models_from=sent.step_models)
    error_log = None
    if len(args) == 4 and args[2] == "--error-log":
        error_log = args.pop(3)
        args.pop(2)
    if len(args) != 2:
        print("usage: python -m hdd_spindle_sim.nodes._bag_decode BAG RRD [--error-log FILE] [--closed] "
              f"[{MODEL_PLOTS_STDIN}]",
              file=sys.stderr)
        return 2
    try:
        bag_to_rrd(args[0], args[1], decoder=ros_messages, bag_closed=closed, **view_options)
    except SpindleSimError as err:
        line = f"rerun_export: error: {err}"
        if error_log is None:
            print(line, file=sys.stderr)
        else:
            try:
                Path(error_log).write_text(line + "\n", encoding="utf-8")
            except OSError:
                print(line, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    without_pandas()   # before rerun and pyarrow are imported (by bag_to_rrd)
    status = main()
    # The .rrd is complete (flushed, footer written, renamed) when main returns. The interpreter's
    # teardown (rerun's threads, the imported modules) took another 0.5 s, which the launcher waited
    # for at the end of every run: skip it.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
