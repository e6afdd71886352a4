"""The private internals of rclpy the nodes use, in one module, checked at import.

- ``Node._apply_descriptor(parameter, descriptor, check_read_only)``: where rclpy checks a parameter
  value against its descriptor (type, range, read-only) before any ``on_set`` callback, for the
  parameter services and in-process ``set_parameters`` alike. :class:`RefusalTextNode` overrides it so
  that a refusal gets the project's one-line text (nodes/_params.py).
- ``Subscription.handle.take_message(msg_type, raw)``: one message taken from a subscription as the
  executor takes it (:func:`take`, for nodes/_backlog.py).
- ``rclpy_logging_rcutils_log(severity, name, message, function, file, line)``: the rcutils call behind
  ``RcutilsLogger.log``, which first looks up its caller with ``inspect.getframeinfo`` (it reads the
  caller's source file, about a millisecond a line); :func:`log` names the caller from its frame instead
  (for the lines a node logs per sweep step).
- The text of rclpy's errors: the reason inside an ``InvalidParameterValueException`` and the rcl
  message of a failed ``rclpy.init`` (:func:`parameter_refusal_reason`, :func:`init_error_text`).

Written for rclpy 9.1 (ROS 2 Kilted; tools/setup.sh pins the PyPI wheel 9.1.*): importing this module
with another version raises :class:`~hdd_spindle_sim.errors.DependencyError`, one line naming the
version found and the versions supported, and a 9.1 whose hook has another signature fails as loudly,
rather than the refusal texts silently falling back to rclpy's. No other module of the package names
these internals (tests/nodes/test_rclpy_private.py).
"""

from __future__ import annotations

import importlib.metadata
import inspect
import os
import sys
from typing import Any

from hdd_spindle_sim.errors import require_version

LIBRARY = "rclpy"
SUPPORTED = ("9.1",)
# the distributions rclpy comes in: its own egg-info (a ROS install, and inside the PyPI wheel), the wheel
_DISTRIBUTIONS = ("rclpy", "ros-rclpy")


def installed_version() -> str | None:
    """rclpy's installed version (of whichever distribution holds it), None if none is installed."""
    for dist in _DISTRIBUTIONS:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


require_version(LIBRARY, installed_version(), SUPPORTED)

from rclpy.exceptions import InvalidHandle, InvalidParameterValueException  # noqa: E402 - after the check
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: E402
from rclpy.impl.logging_severity import LoggingSeverity  # noqa: E402
from rclpy.node import Node  # noqa: E402


def check_descriptor_hook(node_class: type = Node) -> None:
    """Fail loudly unless ``node_class._apply_descriptor(parameter, descriptor, check_read_only)`` exists."""
    hook = getattr(node_class, "_apply_descriptor", None)
    names = list(inspect.signature(hook).parameters) if callable(hook) else []
    if names[:4] != ["self", "parameter", "descriptor", "check_read_only"]:
        raise ImportError(f"rclpy: {node_class.__name__}._apply_descriptor{tuple(names[1:])} is not the "
                          f"(parameter, descriptor, check_read_only) hook nodes/_rclpy_private.py overrides "
                          f"(written for rclpy 9.1, ROS 2 Kilted)")


check_descriptor_hook()


class RefusalTextNode(Node):
    """A node that words the parameter values its descriptors refuse itself.

    Subclasses override :meth:`refusal_text`, whose text replaces rclpy's reason (which does not always
    name the field: "Wrong parameter type, expected '3' got '4'").
    """

    def _apply_descriptor(self, parameter, descriptor=None, check_read_only=True):
        result = super()._apply_descriptor(parameter, descriptor, check_read_only)
        if not result.successful:
            desc = descriptor if descriptor is not None else self.describe_parameter(parameter.name)
            result.reason = self.refusal_text(parameter, desc, check_read_only, result.reason)
        return result

    def refusal_text(self, parameter, descriptor, check_read_only: bool, reason: str) -> str:
        """The reason to give for refusing ``parameter`` under ``descriptor`` (here rclpy's own, ``reason``)."""
        return reason


def take(subscription: Any) -> Any | None:
    """Take one waiting message of ``subscription`` as rclpy's executor takes it (raw bytes for a raw
    subscription); None when none waits or the subscription was destroyed meanwhile (shutdown)."""
    try:
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
    except InvalidHandle:
        return None
    return None if taken is None else taken[0]


def log(logger: Any, severity: LoggingSeverity, message: str) -> None:
    """``logger.log(message, severity)`` without filters and without rclpy's caller lookup: the same
    rcutils call (console, /rosout, log file), with the caller's function, file and line from its frame."""
    if logger.is_enabled_for(severity):
        frame = sys._getframe(1)
        _rclpy.rclpy_logging_rcutils_log(severity, logger.name, message, frame.f_code.co_name,
                                         os.path.abspath(frame.f_code.co_filename), frame.f_lineno)


def parameter_refusal_reason(err: BaseException) -> str | None:
    """The reason inside rclpy's ``InvalidParameterValueException`` (our checks word it
    ``name=value: what is allowed``) without rclpy's wrapping around it; None for another error."""
    if isinstance(err, InvalidParameterValueException) and err.args:
        reason = str(err.args[0]).partition(" for parameter. Reason: ")[2]
        name = reason.partition("=")[0]
        if reason:
            return reason.removesuffix(f": {name}")   # rclpy appends the name once more
    return None


def init_error_text(err: BaseException) -> str:
    """rcl's message of a failed ``rclpy.init`` (e.g. a bad remap rule), without its prefix and source location."""
    return str(err).removeprefix("failed to initialize rcl: ").split(", at /")[0]
