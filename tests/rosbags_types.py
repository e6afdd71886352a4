"""A rosbags typestore with our interfaces registered from msg_defs/msg/*.msg (an independent reader of our
bags: rosbags parses the .msg text itself)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def typestore():
    """The Kilted (or latest) rosbags typestore plus every hdd_spindle_sim message type."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_KILTED) if hasattr(Stores, "ROS2_KILTED") else get_typestore(Stores.LATEST)
    add = {}
    for path in sorted((ROOT / "msg_defs" / "msg").glob("*.msg")):
        add.update(get_types_from_msg(path.read_text(), f"hdd_spindle_sim/msg/{path.stem}"))
    store.register(add)
    return store
