"""Project exceptions. Each carries a one-line message naming the field, the value and what is allowed.

The CLI prints these without a traceback; ROS nodes reuse the text in ``SetParametersResult.reason``.
"""


class SpindleSimError(Exception):
    """Base class of every error a user can cause by their input."""


class ConfigError(SpindleSimError, ValueError):
    """A configuration value (YAML, ``--set``, ROS parameter) is missing, malformed or out of range."""


class BagError(SpindleSimError):
    """A bag is missing, truncated, corrupt or does not hold the topics asked for."""


class RigError(SpindleSimError):
    """The rig (ROS graph) failed: a node died or stalled, or a step could not be completed."""


class OutputError(SpindleSimError):
    """An output file or directory cannot be created or written (missing parent, a file in the way,
    read-only or full file system)."""
