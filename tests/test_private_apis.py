"""The private internals of third-party libraries are used in one module per library, checked at import.

``hdd_spindle_sim/io/_mcap_ros2_private.py`` (mcap-ros2-support's CDR encoder and array readers),
``hdd_spindle_sim/nodes/_rclpy_private.py`` (rclpy's descriptor hook, a subscription handle's take, the
texts of rclpy's errors) and ``hdd_spindle_sim/nodes/_executor.py`` (rclpy's executor internals: its
tasks, guard conditions, shutdown flag and rcl's wait set). References: the pins of setup.py and tools/setup.sh (mcap-ros2-support 0.6.*,
ros-rclpy 9.1.*), read with ``packaging``; the package's source text for the rule that no other module
names those internals.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import re
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from hdd_spindle_sim.errors import DependencyError, SpindleSimError

ROOT = Path(__file__).resolve().parents[1]
# module -> (the library as the error names it, the distributions whose version it reads, the pin's
# file and pattern, what only that module may name)
SHIMS = {
    "hdd_spindle_sim.io._mcap_ros2_private": (
        "mcap-ros2-support", ("mcap-ros2-support",), ("setup.py", r'"(mcap-ros2-support[^"]*)"'),
        r"mcap_ros2\._|from mcap_ros2 import _|ARRAY_PARSERS|CdrReader|serialize_dynamic"),
    "hdd_spindle_sim.nodes._rclpy_private": (
        "rclpy", ("rclpy", "ros-rclpy"), ("tools/setup.sh", r"'(ros-rclpy\[fastrtps\][^']*)'"),
        r"_apply_descriptor|take_message|rclpy_logging_rcutils_log|for parameter\. Reason|failed to initialize rcl"),
    "hdd_spindle_sim.nodes._executor": (
        "rclpy", ("rclpy", "ros-rclpy"), ("tools/setup.sh", r"'(ros-rclpy\[fastrtps\][^']*)'"),
        r"_rclpy\.WaitSet|_sigint_gc|_tasks_lock|_executor_triggered|_callback_type|_is_shutdown"),
}
UNSUPPORTED = {"hdd_spindle_sim.io._mcap_ros2_private": ["0.7.0", "0.5.2", "1.0", "0.60.1"],
               "hdd_spindle_sim.nodes._rclpy_private": ["9.2.0", "9.0.4", "10.1.0", "9.10.0"],
               "hdd_spindle_sim.nodes._executor": ["9.2.0", "9.0.4", "10.1.0"]}


def _shim(name: str):
    pytest.importorskip({"mcap-ros2-support": "mcap_ros2"}.get(SHIMS[name][0], SHIMS[name][0]))   # the library
    return importlib.import_module(name)


def _reload_with_version(monkeypatch, module, dists, version) -> None:
    """Re-import ``module`` with the installed version of ``dists`` read as ``version``; then as it is."""
    real = importlib.metadata.version
    monkeypatch.setattr(importlib.metadata, "version", lambda dist: version if dist in dists else real(dist))
    try:
        importlib.reload(module)
    finally:
        monkeypatch.undo()
        importlib.reload(module)


def _pin(name: str) -> Requirement:
    path, pattern = SHIMS[name][2]
    (pin,) = re.findall(pattern, (ROOT / path).read_text(encoding="utf-8"))
    return Requirement(pin)


@pytest.mark.parametrize("name,version", [(n, v) for n, vs in UNSUPPORTED.items() for v in vs])
def test_import_fails_with_one_line_on_an_unsupported_version(monkeypatch, name, version):
    """The check runs when the module is imported (here: reloaded with the version it reads from the
    installed distribution's metadata replaced): one line naming the library, the version found and the
    versions supported, as an error the CLI prints without a traceback."""
    library, dists = SHIMS[name][:2]
    module = _shim(name)
    assert version not in _pin(name).specifier
    with pytest.raises(DependencyError) as caught:
        _reload_with_version(monkeypatch, module, dists, version)
    text = str(caught.value)
    assert isinstance(caught.value, SpindleSimError) and isinstance(caught.value, ImportError)
    assert "\n" not in text and text.startswith(f"{library} {version} is installed:"), text
    supported = str(_pin(name).specifier).removeprefix("==")
    assert f"supports {supported} only" in text, text


@pytest.mark.parametrize("name", SHIMS)
def test_import_passes_on_versions_the_pin_allows(monkeypatch, name):
    """The first and a later patch release of the pinned series import."""
    module = _shim(name)
    series = str(_pin(name).specifier).removeprefix("==").removesuffix(".*")
    for version in (f"{series}.0", f"{series}.9"):
        assert version in _pin(name).specifier
        _reload_with_version(monkeypatch, module, SHIMS[name][1], version)


@pytest.mark.parametrize("name", SHIMS)
def test_no_other_module_names_the_private_internals(name):
    """Every use of the library's private internals goes through its one module."""
    shim = ROOT / (name.replace(".", "/") + ".py")
    private = re.compile(SHIMS[name][3])
    sources = [p for d in ("hdd_spindle_sim", "bench", "tools", "launch") for p in (ROOT / d).rglob("*.py")]
    assert shim in sources and len(sources) > 50
    offenders = [f"{p.relative_to(ROOT)}:{n}" for p in sources if p != shim
                 for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if private.search(line)]
    assert not offenders, offenders
    assert private.search(shim.read_text(encoding="utf-8"))
