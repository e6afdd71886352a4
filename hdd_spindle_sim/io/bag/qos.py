"""The offered QoS profiles a rosbag2 bag records per topic (channel metadata ``offered_qos_profiles``).

rosbag2 (metadata version 9, Jazzy and later) stores each topic's offered profiles as YAML with every
duration written out; an infinite duration is ``RMW_DURATION_INFINITE`` split into seconds and
nanoseconds. :class:`Qos` holds the four policies the rig uses; the rest are written as rosbag2
writes the defaults.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

import yaml

from hdd_spindle_sim.errors import BagError

from .layout import SAFE_DUMPER, SAFE_LOADER

# rosbag2 (Jazzy and later) writes an infinite QoS duration as RMW_DURATION_INFINITE split so.
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


@dataclass(frozen=True)
class Qos:
    """The offered QoS profile recorded for a topic (rosbag2 ``offered_qos_profiles`` entry)."""

    reliability: Literal["reliable", "best_effort"] = "reliable"
    durability: Literal["volatile", "transient_local"] = "volatile"
    history: Literal["keep_last", "keep_all"] = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise BagError(f"qos.reliability={self.reliability!r}: must be 'reliable' or 'best_effort'")
        if self.durability not in ("volatile", "transient_local"):
            raise BagError(f"qos.durability={self.durability!r}: must be 'volatile' or 'transient_local'")
        if self.history not in ("keep_last", "keep_all"):
            raise BagError(f"qos.history={self.history!r}: must be 'keep_last' or 'keep_all'")
        if not isinstance(self.depth, int) or self.depth < 0:
            raise BagError(f"qos.depth={self.depth!r}: must be an int >= 0")

    def as_dict(self) -> dict[str, Any]:
        """Return the rosbag2 (metadata version 9) dictionary of this profile."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": dict(_INFINITE),
            "lifespan": dict(_INFINITE),
            "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False,
        }


#: Sample blocks, FRFs, status: reliable, volatile, depth 10.
QOS_DEFAULT = Qos()
#: Commands and latched state: reliable, transient_local, depth 1 (docs/ros_notes.md).
QOS_LATCHED = Qos(durability="transient_local", depth=1)


def qos_yaml(profiles: Iterable[Qos]) -> str:
    """Dump QoS profiles as the YAML rosbag2 stores in the channel's ``offered_qos_profiles``.

    The text depends on the profiles only: dumped once per tuple of profiles in a process (a recorder
    registers a dozen channels of two profiles, in every file of a split bag), with libyaml's emitter
    where PyYAML has it (the same text as PyYAML's own ``safe_dump``: tests/io/test_bag.py)."""
    return _qos_yaml(tuple(profiles))


@functools.lru_cache(maxsize=64)
def _qos_yaml(profiles: tuple[Qos, ...]) -> str:
    return yaml.dump([p.as_dict() for p in profiles], Dumper=SAFE_DUMPER, sort_keys=False,
                     default_flow_style=False)


def offered_qos(channel_metadata: dict[str, str]) -> Qos | None:
    """Read the first ``offered_qos_profiles`` entry of a rosbag2 channel's metadata (None where absent
    or unreadable)."""
    try:
        profiles = yaml.load(channel_metadata.get("offered_qos_profiles", ""), Loader=SAFE_LOADER) or []
        p = profiles[0]
        return Qos(reliability=p["reliability"], durability=p["durability"], history=p["history"],
                   depth=int(p["depth"]))
    except (yaml.YAMLError, AttributeError, IndexError, KeyError, TypeError, ValueError, BagError):
        return None
