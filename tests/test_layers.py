"""Package layering (docs/design.md): imports only point downward, only nodes/ imports rclpy, only
study/ imports Dask.

``nodes -> rig -> io, analysis -> solve -> model -> config/units/errors/threads``; ``study`` (design studies)
sits beside ``rig``, above ``analysis``; ``cli`` sits on top. Checked
statically on every module's imports, and dynamically by importing every non-node module with rclpy
made unimportable (a user must be able to run the model, the analysis and bag replay without ROS).
"""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "hdd_spindle_sim"
LAYERS = {"base": 0, "model": 1, "solve": 2, "analysis": 3, "io": 3, "rig": 4, "calibrate": 4, "study": 4, "nodes": 5, "cli": 6}
BASE = {"config", "units", "errors", "threads", "__init__", "__main__"}


def _layer(module: str) -> str:
    head = module.split(".")[0]
    if head in BASE:
        return "cli" if head == "__main__" else "base"
    return head


def _imports(path: Path) -> list[str]:
    """hdd_spindle_sim submodules imported by ``path`` (relative imports resolved)."""
    rel = path.relative_to(PKG).with_suffix("")
    package = list(rel.parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.startswith("hdd_spindle_sim"):
                target = node.module[len("hdd_spindle_sim"):].lstrip(".")
            else:
                continue
            out.append(target if target else (node.names[0].name if node.names else ""))
        elif isinstance(node, ast.Import):
            out += [a.name[len("hdd_spindle_sim"):].lstrip(".") for a in node.names
                    if a.name.startswith("hdd_spindle_sim.")]
    return [t for t in out if t]


def test_imports_point_downward():
    bad = []
    for path in PKG.rglob("*.py"):
        here = _layer(".".join(path.relative_to(PKG).with_suffix("").parts))
        for target in _imports(path):
            there = _layer(target)
            if there in ("msg", "srv", "action"):
                continue  # generated interfaces, used by nodes only
            if LAYERS[there] > LAYERS[here]:
                bad.append(f"{path.relative_to(PKG)} imports {target} ({here} -> {there})")
    assert not bad, "\n".join(bad)


def test_only_nodes_import_rclpy():
    offenders = []
    for path in PKG.rglob("*.py"):
        if path.relative_to(PKG).parts[0] == "nodes":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] in ("rclpy", "rosidl_runtime_py", "launch", "launch_ros") for n in names):
                offenders.append(str(path.relative_to(PKG)))
    assert not offenders, offenders


def _top_level_imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_only_study_imports_dask():
    """The Dask engine stays in study/: the model, the analysis and the rig run without it."""
    offenders = [str(p.relative_to(PKG)) for p in PKG.rglob("*.py") if p.relative_to(PKG).parts[0] != "study"
                 and _top_level_imports(p) & {"dask", "distributed", "SALib"}]
    assert not offenders, offenders


def test_core_imports_with_rclpy_blocked():
    """Every module outside nodes/ imports in a Python where ``import rclpy`` raises."""
    def name(p: Path) -> str:
        parts = p.relative_to(PKG).with_suffix("").parts
        return ".".join(("hdd_spindle_sim",) + (parts[:-1] if parts[-1] == "__init__" else parts))

    modules = sorted({name(p) for p in PKG.rglob("*.py")
                      if p.relative_to(PKG).parts[0] != "nodes" and p.name != "__main__.py"})
    code = ("import sys, importlib\n"
            "class Block:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py'):\n"
            "            raise ImportError('rclpy blocked for this test')\n"
            "sys.meta_path.insert(0, Block())\n"
            f"for m in {modules!r}:\n"
            "    importlib.import_module(m)\n"
            "print('imported', len(sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=PKG.parent)
    assert proc.returncode == 0, proc.stderr[-2000:]
