"""Message schemas for rosbag2-compatible MCAP: ``ros2msg`` schema text and RIHS01 type hashes.

rosbag2 stores, for every topic type, the ``.msg`` text of the type followed, for each (recursive)
dependency, by a line of 80 ``=``, a line ``MSG: pkg/Type`` and that type's text. It also stores
the type's RIHS01 hash (REP-2011): ``"RIHS01_" + sha256(json)`` over the type description with
default values removed, where the JSON is written with separators ``(", ", ": ")`` and the
referenced types are sorted by name (rosidl_generator_type_description ``calculate_type_hash``).

No ROS install is needed: our own ``.msg`` files are read from ``msg_defs/msg`` (source tree or
colcon install), and the few standard types we use are embedded here.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from hdd_spindle_sim.errors import BagError

PACKAGE = "hdd_spindle_sim"

#: The separator line rosbag2 puts between concatenated definitions.
SEPARATOR = "=" * 80

# Upstream definitions (std_msgs 5.5, builtin_interfaces 2.3, rosgraph_msgs 2.3, diagnostic_msgs 5.5),
# comments stripped.
STANDARD_MSGS: dict[str, str] = {
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/msg/Duration": "int32 sec\nuint32 nanosec\n",
    "rosgraph_msgs/msg/Clock": "builtin_interfaces/Time clock\n",
    # diagnostic_msgs 5.5 (/diagnostics)
    "diagnostic_msgs/msg/DiagnosticArray": "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n",
    "diagnostic_msgs/msg/DiagnosticStatus": "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\n"
                                            "string name\nstring message\nstring hardware_id\n"
                                            "diagnostic_msgs/KeyValue[] values\n",
    "diagnostic_msgs/msg/KeyValue": "string key\nstring value\n",
}

# FieldType ids (type_description_interfaces/msg/FieldType.msg).
_FIELD_TYPE_IDS = {
    "nested": 1, "int8": 2, "uint8": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7,
    "int64": 8, "uint64": 9, "float32": 10, "float64": 11, "char": 13, "wchar": 14, "bool": 15,
    "byte": 16, "string": 17, "wstring": 18, "bounded_string": 21, "bounded_wstring": 22,
}
_ARRAY_OFFSET = 48
_BOUNDED_SEQUENCE_OFFSET = 96
_UNBOUNDED_SEQUENCE_OFFSET = 144
# rosidl_adapter maps the .msg aliases: char -> uint8, byte -> octet.
_ALIASES = {"char": "uint8"}
_PRIMITIVES = set(_FIELD_TYPE_IDS) - {"nested", "bounded_string", "bounded_wstring", "wchar"}

_FIELD_RE = re.compile(
    r"^(?P<type>[A-Za-z_][\w/]*)(?:<=(?P<strcap>\d+))?(?P<array>\[(?:<=)?\d*\])?\s+"
    r"(?P<name>[A-Za-z_]\w*)(?P<rest>.*)$"
)


def normalize_type_name(type_name: str) -> str:
    """Return the ``pkg/msg/Type`` form of ``pkg/Type`` or ``pkg/msg/Type``."""
    parts = type_name.strip("/").split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg":
        return "/".join(parts)
    raise BagError(f"type_name={type_name!r}: expected 'pkg/msg/Type'")


def _short(type_name: str) -> str:
    pkg, _, name = normalize_type_name(type_name).split("/")
    return f"{pkg}/{name}"


def msg_search_dirs(package: str = PACKAGE) -> list[Path]:
    """List the directories that may hold ``package``'s ``.msg`` files, most specific first.

    Order: ``$HDD_SPINDLE_SIM_MSG_DIR``; the source tree's ``msg_defs/msg``; for every prefix in
    ``$AMENT_PREFIX_PATH`` and ``sys.prefix``: ``share/<package>/msg_defs/msg``,
    ``share/<package>/msg_defs`` and ``share/<package>/msg`` (colcon install).
    """
    dirs: list[Path] = []
    env = os.environ.get("HDD_SPINDLE_SIM_MSG_DIR")
    if env and package == PACKAGE:
        dirs.append(Path(env))
    if package == PACKAGE:
        dirs.append(Path(__file__).resolve().parents[2] / "msg_defs" / "msg")
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        share = Path(prefix) / "share" / package
        dirs += [share / "msg_defs" / "msg", share / "msg_defs", share / "msg"]
    return dirs


def find_msg_file(type_name: str) -> Path | None:
    """Return the ``.msg`` file of ``pkg/msg/Type`` from :func:`msg_search_dirs`, or None."""
    pkg, _, name = normalize_type_name(type_name).split("/")
    for directory in msg_search_dirs(pkg):
        candidate = directory / f"{name}.msg"
        if candidate.is_file():
            return candidate
    return None


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """Return the ``.msg`` text of one type (no dependencies).

    Standard types come from :data:`STANDARD_MSGS`; others from :func:`find_msg_file`.
    """
    full = normalize_type_name(type_name)
    if full in STANDARD_MSGS:
        return STANDARD_MSGS[full]
    path = find_msg_file(full)
    if path is None:
        raise BagError(f"type_name={full!r}: no .msg file found (searched msg_defs/msg and share/)")
    return path.read_text(encoding="utf-8")


@dataclass(frozen=True)
class Field:
    """One field of a message: ``type_name`` is a primitive or a ``pkg/msg/Type``."""

    name: str
    type_name: str
    string_capacity: int  # 0 = unbounded
    array: str  # "" scalar, "[]" unbounded sequence, "[N]" array, "[<=N]" bounded sequence


def parse_fields(text: str, package: str) -> list[Field]:
    """Parse the fields of a ``.msg`` text (constants are skipped: they are not fields)."""
    fields = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        match = _FIELD_RE.match(line)
        if match is None:
            raise BagError(f"line={raw.strip()!r}: not a .msg field in package {package!r}")
        if match["rest"].lstrip().startswith("="):
            continue  # a constant
        type_name = _ALIASES.get(match["type"], match["type"])
        if type_name not in _PRIMITIVES:
            if type_name == "Header":
                type_name = "std_msgs/Header"
            elif "/" not in type_name:
                type_name = f"{package}/{type_name}"
            type_name = normalize_type_name(type_name)
        fields.append(Field(match["name"], type_name, int(match["strcap"] or 0), match["array"] or ""))
    return fields


def dependencies(type_name: str) -> list[str]:
    """List the nested types ``type_name`` depends on, recursively, in first-use order."""
    full = normalize_type_name(type_name)
    seen: list[str] = []

    def visit(name: str) -> None:
        pkg = name.split("/")[0]
        for field in parse_fields(msg_text(name), pkg):
            if "/" in field.type_name and field.type_name not in seen:
                seen.append(field.type_name)
                visit(field.type_name)

    visit(full)
    return seen


@functools.lru_cache(maxsize=None)
def schema_text(type_name: str) -> str:
    """Build the rosbag2 ``ros2msg`` schema text of ``type_name`` (with its dependencies).

    Examples
    --------
    >>> print(schema_text("rosgraph_msgs/msg/Clock"))  # doctest: +NORMALIZE_WHITESPACE
    builtin_interfaces/Time clock
    ================================================================================
    MSG: builtin_interfaces/Time
    int32 sec
    uint32 nanosec
    """
    full = normalize_type_name(type_name)
    parts = [msg_text(full).rstrip("\n") + "\n"]
    for dep in dependencies(full):
        parts.append(f"{SEPARATOR}\nMSG: {_short(dep)}\n{msg_text(dep).rstrip(chr(10))}\n")
    return "".join(parts)


def _field_type(field: Field) -> dict:
    if "/" in field.type_name:
        base, nested = _FIELD_TYPE_IDS["nested"], field.type_name
    elif field.type_name in ("string", "wstring") and field.string_capacity:
        base, nested = _FIELD_TYPE_IDS[f"bounded_{field.type_name}"], ""
    else:
        base, nested = _FIELD_TYPE_IDS[field.type_name], ""
    capacity = 0
    if field.array == "[]":
        base += _UNBOUNDED_SEQUENCE_OFFSET
    elif field.array.startswith("[<="):
        base += _BOUNDED_SEQUENCE_OFFSET
        capacity = int(field.array[3:-1])
    elif field.array:
        base += _ARRAY_OFFSET
        capacity = int(field.array[1:-1])
    return {
        "type_id": base,
        "capacity": capacity,
        "string_capacity": field.string_capacity,
        "nested_type_name": nested,
    }


def _individual_description(type_name: str) -> dict:
    pkg = type_name.split("/")[0]
    return {
        "type_name": type_name,
        "fields": [
            {"name": f.name, "type": _field_type(f)} for f in parse_fields(msg_text(type_name), pkg)
        ],
    }


def type_description(type_name: str) -> dict:
    """Build the hashable type description (``TypeDescription`` without default values)."""
    full = normalize_type_name(type_name)
    return {
        "type_description": _individual_description(full),
        "referenced_type_descriptions": [
            _individual_description(dep) for dep in sorted(dependencies(full))
        ],
    }


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """Compute the RIHS01 type hash of ``type_name`` (REP-2011), e.g. ``"RIHS01_f49f..."``.

    Notes
    -----
    Default values are excluded from the hash (rosidl's ``calculate_type_hash`` deletes them), so
    a type description without them hashes the same. Checked against the hashes in the installed
    ``share/*/msg/*.json`` of the ROS wheels and against rosidl's own generator
    (tests/io/test_bag.py).
    """
    text = json.dumps(
        type_description(type_name),
        skipkeys=False,
        ensure_ascii=True,
        allow_nan=False,
        indent=None,
        separators=(", ", ": "),
        sort_keys=False,
    )
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def installed_type_hash(type_name: str) -> str | None:
    """Return the hash rosidl generated for ``type_name`` (``share/pkg/msg/Type.json``), or None."""
    full = normalize_type_name(type_name)
    pkg, _, name = full.split("/")
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        path = Path(prefix) / "share" / pkg / "msg" / f"{name}.json"
        if path.is_file():
            try:
                hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
                return next(h["hash_string"] for h in hashes if h["type_name"] == full)
            except (OSError, ValueError, KeyError, StopIteration):
                return None
    return None
