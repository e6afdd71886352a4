"""Parameter declarations -> configs, validation callbacks and busy-time statistics of the nodes.

Every node reads the rig config from ``config_file`` (read-only) plus ``overrides`` (read-only,
``section.key=value`` strings as the CLI's ``--set``), so all nodes of a run share one
:class:`~hdd_spindle_sim.config.SpindleConfig`. Validation errors are the one-line ConfigError text,
reused as ``SetParametersResult.reason``.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from pathlib import Path
from contextlib import contextmanager
from typing import Any, Callable, Iterator

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher

from ..config import FrfSettings, SpindleConfig, load_config
from ..config.frf_settings import SETTING_FIELDS, allowed_text, deprecated_name, wire_range
from ..errors import ConfigError, SpindleSimError
from ._rclpy_private import RefusalTextNode

WALL = Clock(clock_type=ClockType.STEADY_TIME)   # timers that must run while sim time stands still
Check = Callable[[Any], None]   # raises ConfigError for a bad value


_TYPE_NAMES = {ParameterType.PARAMETER_BOOL: "a bool", ParameterType.PARAMETER_INTEGER: "an integer",
               ParameterType.PARAMETER_DOUBLE: "a float", ParameterType.PARAMETER_STRING: "a string",
               ParameterType.PARAMETER_STRING_ARRAY: "a list of strings"}


def refusal(name: str, value: Any, descriptor: ParameterDescriptor, check_read_only: bool = True) -> str:
    """The one-line text of a parameter value that ``descriptor`` refuses (field, value, what is allowed:
    the descriptor's ``additional_constraints`` where it says it)."""
    if check_read_only and descriptor.read_only:
        return f"{name}={value!r}: read-only (set at start-up with --ros-args -p {name}:=...)"
    if descriptor.additional_constraints:
        return f"{name}={value!r}: must be {descriptor.additional_constraints}"
    allowed = _TYPE_NAMES.get(descriptor.type, f"type {descriptor.type}")
    if descriptor.floating_point_range:
        r = descriptor.floating_point_range[0]
        allowed += f" in [{r.from_value:g}, {r.to_value:g}]"
    elif descriptor.integer_range:
        r = descriptor.integer_range[0]
        allowed += f" in [{r.from_value}, {r.to_value}]"
    return f"{name}={value!r}: must be {allowed}"


class CountingPublisher(Publisher):
    """A publisher that counts the messages it has published (``n_published``) on ``topic``."""

    def __init__(self, publisher_impl, msg_type, topic: str, *args, **kwargs) -> None:
        super().__init__(publisher_impl, msg_type, topic, *args, **kwargs)
        self.topic, self.n_published = topic, 0

    def publish(self, msg) -> None:
        super().publish(msg)
        self.n_published += 1


class RigNode(RefusalTextNode):
    """A node whose refused parameter values get the one-line ConfigError-style text (docs/design.md, errors).

    rclpy checks types, ranges and read-only before the ``on_set`` callbacks with texts that do not
    always name the field ("Wrong parameter type, expected '3' got '4'"); this rewrites them, for the
    parameter services and in-process ``set_parameters`` alike. Once the node runs
    (``log_refusals``, set by nodes/_main.run_node) each refusal is also logged; a start-up value is
    not, its refusal is the node's one error line.

    Publishers and subscriptions get no QoS-event handlers unless given some: rclpy's default gives each
    two (warnings of an incompatible QoS or type), and every executor wait adds and checks each handler
    in Python: with the simulation node's 24 of them a wait cost 2.2-3.2x the CPU it costs without
    (bench/bench_spin.py, BENCHMARKS.md). The other side of a mismatch (``ros2 topic echo``, a user's
    node with rclpy's defaults) still warns of it.
    """

    log_refusals = False

    def __init__(self, *args, **kwargs) -> None:
        self._counting: list[CountingPublisher] = []   # before rclpy creates its own publishers
        super().__init__(*args, **kwargs)

    def create_publisher(self, *args, **kwargs):
        """rclpy's ``create_publisher``, returning a :class:`CountingPublisher` (:attr:`published_counts`),
        without QoS-event handlers by default (class docstring)."""
        kwargs.setdefault("publisher_class", CountingPublisher)
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        publisher = super().create_publisher(*args, **kwargs)
        if isinstance(publisher, CountingPublisher):
            self._counting.append(publisher)
        return publisher

    def create_subscription(self, *args, **kwargs):
        """rclpy's ``create_subscription``, without QoS-event handlers by default (class docstring)."""
        kwargs.setdefault("event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)

    @property
    def published_counts(self) -> dict[str, int]:
        """Messages this node has published, per topic (its stats file's ``published``: what a recorder
        of the graph must have recorded)."""
        counts: dict[str, int] = {}
        for pub in self._counting:
            counts[pub.topic] = counts.get(pub.topic, 0) + pub.n_published
        return counts

    def refusal_text(self, parameter, descriptor, check_read_only: bool, reason: str) -> str:
        """The one-line text of a refused value (:func:`refusal`), kept as ``last_refusal``."""
        self.last_refusal = refusal(parameter.name, parameter.value, descriptor, check_read_only)
        if self.log_refusals:
            self.get_logger().error(f"refused: {self.last_refusal}")
        return self.last_refusal


def declare(node, name: str, default: Any, description: str, *, low: float | None = None,
            high: float | None = None, read_only: bool = False, constraints: str = "") -> Any:
    """Declare ``name`` with a descriptor (range, and ``constraints``: what is allowed, as refusals say
    it after "must be") and return its value."""
    kwargs: dict[str, Any] = {"description": description, "read_only": read_only,
                              "additional_constraints": constraints}
    if isinstance(default, bool):
        pass
    elif isinstance(default, int) and low is not None:
        kwargs["integer_range"] = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    elif isinstance(default, float) and low is not None:
        kwargs["floating_point_range"] = [FloatingPointRange(from_value=float(low), to_value=float(high))]
    elif isinstance(default, list):   # string arrays; [""] so rclpy infers the type (no empty arrays)
        kwargs["type"] = ParameterType.PARAMETER_STRING_ARRAY
        default = list(default) or [""]
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    descriptor = ParameterDescriptor(**kwargs)
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except (InvalidParameterValueException, InvalidParameterTypeException):   # a bad --ros-args -p value
        raise ConfigError(getattr(node, "last_refusal", "") or refusal(name, "?", descriptor, False)) from None
    if value is None:   # `-p name:=[]`: an empty array has no type, and rclpy leaves the parameter unset
        if isinstance(default, list):
            return []
        descriptor.type = Parameter.Type.from_parameter_value(default).value
        raise ConfigError(refusal(name, [], descriptor, False))
    return [v for v in value if v] if isinstance(default, list) else value


def installed_path(path: str) -> str:
    """``path`` if it exists or is absolute; else the same relative path in this package's installed
    share directory (``ros2 launch``/``ros2 run`` from any directory find ``config/paper_example1.yaml``),
    if that exists; else ``path`` (load_config then names it in its error)."""
    candidate = Path(path)
    if candidate.is_absolute() or candidate.exists():
        return path
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return path
    try:
        shared = Path(get_package_share_directory("hdd_spindle_sim")) / candidate
    except PackageNotFoundError:
        return path
    return str(shared) if shared.is_file() else path


def declare_config(node) -> SpindleConfig:
    """Declare ``config_file`` and ``overrides`` (both read-only) and load the config they name
    (a relative path: from the working directory, else from the installed package, :func:`installed_path`),
    or take it as :func:`preload_config` left it."""
    path = declare(node, "config_file", "", "rig config YAML (config/paper_example1.yaml)", read_only=True)
    overrides = declare(node, "overrides", [], "section.key=value overrides of the config", read_only=True)
    if not path:
        raise ConfigError("config_file='': must name a rig config YAML file")
    preloaded = _PRELOADED.get(_config_key(path, overrides))
    return preloaded if preloaded is not None else load_config(installed_path(path), overrides)


# (resolved path, overrides, the file's mtime and size) -> its config, loaded before the node was forked
_PRELOADED: dict[tuple, SpindleConfig] = {}


def _config_key(path: str, overrides: list[str]) -> tuple | None:
    resolved = installed_path(path)
    try:
        stat = os.stat(resolved)
    except OSError:
        return None
    return resolved, tuple(overrides), stat.st_mtime_ns, stat.st_size


def preload_config(path: str, overrides: list[str]) -> bool:
    """Load the config ``path`` + ``overrides`` for the nodes a node starter forks (nodes/_forkserver.py):
    :func:`declare_config` takes it from here while the file is unchanged (its mtime and size), instead
    of every node parsing and checking it again (30-40 ms of CPU each on a node's start-up path). A
    config that fails or warns is not kept: the node loads it and says so itself. True if kept."""
    key = _config_key(path, overrides)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            config = load_config(installed_path(path), overrides)
    except (SpindleSimError, OSError):
        return False
    if key is None or caught:
        return False
    _PRELOADED[key] = config
    return True


# DiskConfig -> its reduced disk, reduced once in the node starter for the nodes it forks
_PRELOADED_DISKS: dict = {}


def preload_disks() -> bool:
    """Reduce the disk of each config :func:`preload_config` kept, once, for the nodes a node starter
    forks from then on (``model/disk.assemble_disk``: the plate FE per harmonic and its Craig-Bampton
    reduction, eq. 14-20, nine tenths of ``assemble_spindle``): :func:`spindle_model` takes it from here
    instead of the simulator and the analyzer each reducing it again (30-40 ms of CPU each on the
    start-up path). A disk that cannot be reduced is not kept: the node reduces it and says why itself.
    True if there is one."""
    from ..model.disk import assemble_disk

    for config in _PRELOADED.values():
        if config.disk not in _PRELOADED_DISKS:
            try:
                _PRELOADED_DISKS[config.disk] = assemble_disk(config.disk)
            except Exception:  # noqa: BLE001 - not kept; the node's own assembly raises it where it is handled
                pass
    return bool(_PRELOADED_DISKS)


def spindle_model(config: SpindleConfig):
    """``assemble_spindle(config)`` (model/spindle.py, eq. 21), with the disk :func:`preload_disks`
    reduced where it is this config's disk (an equal DiskConfig: the same FE, the same numbers)."""
    from ..model.spindle import assemble_spindle

    return assemble_spindle(config, disk=_PRELOADED_DISKS.get(config.disk))


def declare_frf_settings(node, defaults: FrfSettings, warn: Callable[[str], None]) -> FrfSettings:
    """Declare one read-only parameter per FRF setting and return the settings they give.

    Each parameter is a field of :class:`~hdd_spindle_sim.config.FrfSettings`: its name, its range
    (:func:`~hdd_spindle_sim.config.frf_settings.wire_range`), its choices and unit (the
    description and ``additional_constraints``), its default that of ``defaults`` in wire form.
    A deprecated alias (``n_averages``) is declared too; given, it sets its setting and ``warn`` says
    so; given beside its setting with another value, it is refused.

    Raises
    ------
    ConfigError
        A value its setting does not allow, or an alias and its setting disagreeing (one line).
    """
    wire = defaults.wire()
    values = {}
    for f in SETTING_FIELDS:
        unit = f" [{f.metadata['unit']}]" if f.metadata["unit"] else ""
        low, high = wire_range(f) or (None, None)
        values[f.name] = declare(node, f.name, wire[f.name], f.metadata["description"] + unit, low=low, high=high,
                                 read_only=True, constraints=_constraints(f))
        for alias in f.metadata["aliases"]:
            given = node.declare_parameter(alias, None, ParameterDescriptor(
                description=f"deprecated: {f.name}", read_only=True, dynamic_typing=True)).value
            if given is None:
                continue
            warn(f"parameter {deprecated_name(alias, f.name)}")
            if values[f.name] not in (wire[f.name], given):
                raise ConfigError(f"{alias}={given!r}: a deprecated name of {f.name}={values[f.name]!r}; "
                                  f"give {f.name} only")
            values[f.name] = given
    return FrfSettings.from_wire(values)


def _constraints(f) -> str:
    kind = "" if f.metadata["choices"] or isinstance(f.default, bool) else \
        "an integer " if isinstance(f.default, int) else "a float "
    return kind + allowed_text(f)


def on_set_checks(node, checks: dict[str, Check], apply: Callable[[str, Any], None] | None = None) -> None:
    """Validate live parameter changes with ``checks`` (ConfigError text -> reason), then ``apply``."""

    def callback(params) -> SetParametersResult:
        for p in params:
            check = checks.get(p.name)
            if check is None:
                continue
            try:
                check(p.value)
            except ConfigError as err:
                if getattr(node, "log_refusals", True):
                    node.get_logger().error(f"refused: {err}")
                return SetParametersResult(successful=False, reason=str(err))
        if apply is not None:
            for p in params:
                apply(p.name, p.value)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)


def peak_rss_kb() -> int:
    """Peak resident set size of this process [kB]: VmHWM of /proc/self/status (0 where absent).

    Not ``ru_maxrss``: Linux keeps that across fork + exec, so a node would report its launcher's peak.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


class BusyClock:
    """CPU seconds a node spends in its own work, by category (``with busy("analysis"): ...``).

    CPU time of the calling thread (``time.thread_time``), so a process that waits for a core on a
    loaded machine is not charged for the wait; :meth:`write` adds the process's total CPU time
    (every thread: rclpy executor, DDS) as ``process_cpu_s``.
    """

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.busy_s: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    @contextmanager
    def __call__(self, category: str) -> Iterator[None]:
        t = time.thread_time()
        try:
            yield
        finally:
            self.busy_s[category] = self.busy_s.get(category, 0.0) + time.thread_time() - t
            self.counts[category] = self.counts.get(category, 0) + 1

    def write(self, path: str, **extra: Any) -> None:
        """Write ``{"wall_s", "busy_s", "counts", **extra}`` as JSON to ``path`` (nothing if empty)."""
        if path:
            data = {"wall_s": time.perf_counter() - self.start, "process_cpu_s": time.process_time(),
                    "max_rss_kb": peak_rss_kb(),
                    "busy_s": self.busy_s, "counts": self.counts, **extra}
            with open(path, "w", encoding="utf-8") as f:
                json.dump(data, f, indent=1)


def declare_stats_file(node) -> str:
    """Declare ``stats_file`` (read-only): where the node writes its busy times at exit ('' = nowhere)."""
    return declare(node, "stats_file", "", "JSON file for this node's busy-time statistics", read_only=True)
