"""Reading a Rerun .rrd back in the tests: ``rerun rrd verify`` and rerun-sdk's chunk reader."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
RERUN_CLI = shutil.which("rerun", path=os.path.dirname(sys.executable)) or shutil.which("rerun")
ENV = dict(os.environ, RERUN_ANALYTICS="0",
           PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))


def verify(path: Path) -> subprocess.CompletedProcess:
    """``rerun rrd verify PATH`` (skips the test without the rerun CLI)."""
    if RERUN_CLI is None:
        pytest.skip("rerun CLI not found beside the interpreter or on PATH")
    return subprocess.run([RERUN_CLI, "rrd", "verify", str(path)], capture_output=True, text=True,
                          env=ENV, timeout=120)


def read(path: Path) -> dict[str, list]:
    """``{entity_path: [record batch, ...]}`` of the recording in ``path``, via rerun-sdk's reader."""
    import rerun as rr

    out: dict[str, list] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


def series(batches: list) -> tuple[np.ndarray, np.ndarray]:
    """``(sim_time [s], value)`` of a scalar series, sorted by time."""
    t, v = [], []
    for b in batches:
        if "sim_time" in b.schema.names and "Scalars:scalars" in b.schema.names:
            t.append(b.column("sim_time").cast("int64").to_numpy() / 1e9)
            v.append(np.array([x[0] for x in b.column("Scalars:scalars").to_pylist()]))
    t, v = np.concatenate(t), np.concatenate(v)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]
