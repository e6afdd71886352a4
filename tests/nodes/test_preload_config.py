"""nodes/_params.preload_config and nodes/_forkserver.preload_run_config: a node forked by the starter takes
the run's config as the starter loaded it, while the file is unchanged, and otherwise loads it itself;
nodes/_params.preload_disks and spindle_model: the model of a node that the starter forked holds the disk the
starter reduced, where it is that config's disk.

Reference: ``load_config`` of the same file and overrides (the config the node would have loaded), the
launcher's own params.yaml (rig/launcher.py ``_params``), ``assemble_spindle`` of the config from scratch
(the model the node would have assembled: every matrix equal bit for bit), and object identity for
"taken, not loaded". In-process, with rclpy nodes of a fresh context.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy not installed (run tools/setup.sh; CI has it)")
from hdd_spindle_sim.config import load_config  # noqa: E402
from hdd_spindle_sim.nodes import _params  # noqa: E402
from hdd_spindle_sim.nodes._forkserver import preload_run_config  # noqa: E402
from hdd_spindle_sim.nodes._params import RigNode, declare_config, preload_config  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "config" / "paper_example1.yaml"


@pytest.fixture(autouse=True)
def no_preloaded(monkeypatch):
    monkeypatch.setattr(_params, "_PRELOADED", {})
    monkeypatch.setattr(_params, "_PRELOADED_DISKS", {})


def _node_config(rclpy_context, path: Path, *overrides: str):
    args = ["--ros-args", "-p", f"config_file:={path}"]
    if overrides:
        args += ["-p", f"overrides:=[{', '.join(repr(o) for o in overrides)}]"]
    node = RigNode("preload_probe", context=rclpy_context, cli_args=args)
    try:
        return declare_config(node)
    finally:
        node.destroy_node()


def test_a_node_takes_the_preloaded_config_while_the_file_is_unchanged(rclpy_context, tmp_path):
    path = tmp_path / "rig.yaml"
    shutil.copy(CONFIG, path)
    assert preload_config(str(path), ["sweep.impacts_per_step=2"])
    kept = next(iter(_params._PRELOADED.values()))
    assert kept == load_config(path, ["sweep.impacts_per_step=2"]) and kept.sweep.impacts_per_step == 2
    assert _node_config(rclpy_context, path, "sweep.impacts_per_step=2") is kept
    other = _node_config(rclpy_context, path)                      # other overrides: loaded by the node
    assert other is not kept and other == load_config(path, [])
    path.write_text(CONFIG.read_text(encoding="utf-8").replace("name:", "name: changed_", 1), encoding="utf-8")
    changed = _node_config(rclpy_context, path, "sweep.impacts_per_step=2")   # the file changed since
    assert changed is not kept and changed.name.startswith("changed_")


def test_a_config_that_fails_or_warns_is_not_kept(tmp_path):
    assert not preload_config(str(tmp_path / "missing.yaml"), [])
    assert not preload_config(str(CONFIG), ["sweep.impacts_per_step=0"])       # refused: the node says so
    # a ball-bearing key under fluid bearings warns (ConfigWarning): the node must warn in its own log
    fdb = CONFIG.with_name("paper_example3_fdb.yaml")
    with pytest.warns(UserWarning):
        load_config(fdb, ["bearings.radial_stiffness_n_m=2e7"])
    assert not preload_config(str(fdb), ["bearings.radial_stiffness_n_m=2e7"])
    assert _params._PRELOADED == {}


def test_the_starter_preloads_the_config_of_the_launchers_params_file(tmp_path):
    from hdd_spindle_sim.rig.launcher import _params as write_params

    (tmp_path / "logs").mkdir()
    params = write_params(str(CONFIG), ["sweep.impacts_per_step=2"], tmp_path, 10.0)
    assert preload_run_config(["--ros-args", "--params-file", str(params)])
    ((key, config),) = _params._PRELOADED.items()
    assert key[:2] == (str(CONFIG.resolve()), ("sweep.impacts_per_step=2",))
    assert config == load_config(CONFIG, ["sweep.impacts_per_step=2"])
    assert not preload_run_config(["--ros-args", "-p", "x:=1"])                 # no params file: nothing
    assert not preload_run_config(["--ros-args", "--params-file", str(tmp_path / "none.yaml")])


def _assert_same_model(model, reference) -> None:
    for name in ("M", "D", "G1", "K0", "K2"):
        np.testing.assert_array_equal(getattr(model, name), getattr(reference, name), err_msg=name)
    assert model.dof_labels == reference.dof_labels and model.config == reference.config


def test_a_node_model_holds_the_disk_the_starter_reduced_for_its_config():
    from hdd_spindle_sim.config import FrfSettings
    from hdd_spindle_sim.model.spindle import assemble_spindle

    assert not _params.preload_disks()                                           # no config kept: no disk
    assert preload_config(str(CONFIG), [])
    assert _params.preload_disks()
    config = next(iter(_params._PRELOADED.values()))
    ((disk_config, disk),) = _params._PRELOADED_DISKS.items()
    assert disk_config == config.disk
    model = _params.spindle_model(config)
    assert model.disk is disk
    _assert_same_model(model, assemble_spindle(load_config(CONFIG, [])))
    # the analyzer's config (its FRF settings applied): the same disk, its own config in the model
    analyzed = FrfSettings.of_config(config).applied_to(config)
    assert _params.spindle_model(analyzed).disk is disk and _params.spindle_model(analyzed).config is analyzed
    # another disk (a thicker one): reduced by the node itself, as without a starter
    thick = load_config(CONFIG, ["disk.thickness_m=0.001"])
    own = _params.spindle_model(thick)
    assert own.disk is not disk and own.disk.config == thick.disk
    _assert_same_model(own, assemble_spindle(thick))
    assert not np.array_equal(own.K0, model.K0)
