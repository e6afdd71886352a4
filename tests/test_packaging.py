"""The repository stands alone and installs the ROS way: declared dependencies, pinned versions,
no reference to files outside the repository.

References: the imports the package's own modules make (read with ``ast``, independent of any list
kept by hand); rosdep's key database (the keys named here exist in ros/rosdistro's rosdep/*.yaml);
the installed distributions' versions (``importlib.metadata``) against the pins in setup.py and
tools/setup.sh.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Third-party modules the package imports -> (pip distribution, rosdep key or None where rosdep has none).
RUNTIME = {
    "numpy": ("numpy", "python3-numpy"), "scipy": ("scipy", "python3-scipy"), "yaml": ("PyYAML", "python3-yaml"),
    "matplotlib": ("matplotlib", "python3-matplotlib"), "tqdm": ("tqdm", "python3-tqdm"),
    "mcap_ros2": ("mcap-ros2-support", "mcap-ros2-support"), "mcap": ("mcap", None),
    "rerun": ("rerun-sdk", None), "pyuff": ("pyuff", None),
    "dask": ("dask", None), "distributed": ("distributed", None), "SALib": ("SALib", None),
    "pyarrow": ("pyarrow", None), "zstandard": ("zstandard", None), "lz4": ("lz4", None),
}
ROS = {"rclpy", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "builtin_interfaces", "ament_index_python",
       "diagnostic_msgs", "launch", "launch_ros"}
# Pinned because the code relies on a version's details (see the comments at the pins).
PINNED = ("mcap", "mcap-ros2-support", "rerun-sdk")


def _imports(paths) -> set[str]:
    found = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {"hdd_spindle_sim", "__future__"}


def _package_xml():
    root = ET.parse(ROOT / "package.xml").getroot()
    deps = {e.text.strip() for e in root if e.tag in ("depend", "exec_depend", "build_depend", "buildtool_depend")}
    comments = (ROOT / "package.xml").read_text(encoding="utf-8")
    return deps, "\n".join(re.findall(r"<!--(.*?)-->", comments, flags=re.S))


def _setup_py_kwargs() -> dict:
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    out = {}
    for kw in call.keywords:
        try:
            out[kw.arg] = ast.literal_eval(kw.value)
        except ValueError:
            pass
    return out


def _setup_py_requirements() -> list[str]:
    kw = _setup_py_kwargs()
    return list(kw["install_requires"]) + [r for reqs in kw["extras_require"].values() for r in reqs]


def _setup_sh_deps() -> list[str]:
    text = (ROOT / "tools" / "setup.sh").read_text(encoding="utf-8")
    out = []
    for name in ("PY_DEPS", "ROS_WHEELS"):
        body = re.search(rf"^{name}=\((.*?)\)$", text, flags=re.S | re.M).group(1)
        out += [w.strip("'\"") for w in re.sub(r"#.*", "", body).split()]
    return out


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[ ]", requirement, maxsplit=1)[0].lower()


def test_every_imported_dependency_is_declared_for_rosdep_pip_and_the_setup_script():
    """A new import without its package.xml line (rosdep key, or a comment where rosdep has none),
    its setup.py requirement and its tools/setup.sh entry fails here."""
    used = _imports([*(ROOT / "hdd_spindle_sim").rglob("*.py"), *(ROOT / "launch").rglob("*.py")])
    unknown = used - set(RUNTIME) - ROS
    assert not unknown, f"imports with no entry in this test's tables: {sorted(unknown)}"
    deps, comments = _package_xml()
    pip = {_name(r) for r in _setup_py_requirements()}
    script = {_name(r) for r in _setup_sh_deps()}
    for module in sorted(used & set(RUNTIME)):
        dist, key = RUNTIME[module]
        if key is not None:
            assert key in deps, f"package.xml: no <exec_depend>{key}</exec_depend> for {module}"
        else:
            assert dist in comments, f"package.xml: {dist} (no rosdep key) is not named in a comment"
        assert dist.lower() in pip, f"setup.py: {dist} missing"
        assert dist.lower() in script, f"tools/setup.sh: {dist} missing"
    for module in sorted(used & ROS - {"launch", "launch_ros"}):
        assert module in deps, f"package.xml: no dependency on {module}"
    assert {"launch", "launch_ros"} <= deps   # the launch file's


def test_package_data_globs_match_files():
    """setup.py declared package data for a data/ directory that does not exist."""
    for package, globs in _setup_py_kwargs().get("package_data", {}).items():
        for pattern in globs:
            assert list((ROOT / package.replace(".", "/")).glob(pattern)), f"package_data {package}: {pattern}"


@pytest.mark.parametrize("dist", PINNED)
def test_installed_versions_are_the_pinned_ones(dist):
    """An upgrade of a pinned dependency fails here (and setup.py and tools/setup.sh pin it alike):
    re-check what the pin's comment says the code relies on before moving the pin."""
    from packaging.requirements import Requirement

    pins = [Requirement(r) for r in _setup_py_requirements() if _name(r) == dist]
    script = [Requirement(r) for r in _setup_sh_deps() if _name(r) == dist]
    assert len(pins) == 1 and pins[0].specifier, f"setup.py: {dist} is not pinned"
    assert [str(s.specifier) for s in script] == [str(pins[0].specifier)], f"tools/setup.sh pins {dist} otherwise"
    installed = importlib.metadata.version(dist)
    assert installed in pins[0].specifier, f"{dist} {installed} installed, tested with {pins[0].specifier}"


def test_rclpy_is_the_pinned_one():
    """nodes/_rclpy_private.py uses private rclpy internals; tools/setup.sh pins the ROS wheel it was
    written against (a system ROS install is checked by that module's version check at import)."""
    from packaging.requirements import Requirement

    (pin,) = [Requirement(r) for r in _setup_sh_deps() if _name(r) == "ros-rclpy"]
    try:
        installed = importlib.metadata.version("ros-rclpy")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("rclpy comes from a system ROS 2 install, not the PyPI wheel")
    assert installed in pin.specifier, f"ros-rclpy {installed} installed, tested with {pin.specifier}"


def test_nothing_cites_a_path_outside_the_repository():
    """The repository stands alone: no tracked file names the machine's design notes or paths
    (what a maintainer needs is in docs/)."""
    pattern = "|".join(["/wo" + "rk/", "sha" + "red/", r"(STY" + r"LE|R" + r"OS|MOD" + r"EL)\.md"])
    proc = subprocess.run(["git", "grep", "-nIE", pattern], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode == 128:
        pytest.skip(f"not a git checkout: {proc.stderr.strip()}")
    assert proc.stdout == "", proc.stdout
