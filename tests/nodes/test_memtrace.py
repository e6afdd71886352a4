"""The nodes' allocation tracing (nodes/_memtrace.py): off by default; asked for, the snapshots it dumps
show what was allocated between them, at the line that allocated it (reference: the bytes the test
itself allocates there)."""

from __future__ import annotations

import tracemalloc

import pytest

from hdd_spindle_sim.nodes import _memtrace


@pytest.fixture
def no_tracing():
    was = tracemalloc.is_tracing()
    yield
    if not was:
        tracemalloc.stop()


def test_off_unless_asked_for(tmp_path, monkeypatch, no_tracing):
    monkeypatch.delenv(_memtrace.VARIABLE, raising=False)
    if tracemalloc.is_tracing():
        pytest.skip("tracemalloc already on in this process (python -X tracemalloc)")
    _memtrace.start()
    _memtrace.dump("node", "built")
    assert not tracemalloc.is_tracing()
    assert list(tmp_path.iterdir()) == []


def test_snapshots_show_what_grew_between_them(tmp_path, monkeypatch, no_tracing):
    monkeypatch.setenv(_memtrace.VARIABLE, str(tmp_path / "trace"))
    _memtrace.start()
    _memtrace.dump("node", "built")
    held = [bytearray(1 << 20) for _ in range(3)]   # 3 MiB held between the snapshots
    _memtrace.dump("node", "end")
    tracemalloc.stop()
    built = tracemalloc.Snapshot.load(str(tmp_path / "trace" / "node.built.tracemalloc"))
    end = tracemalloc.Snapshot.load(str(tmp_path / "trace" / "node.end.tracemalloc"))
    top = end.compare_to(built, "lineno")[0]
    assert top.traceback[0].filename == __file__
    assert top.size_diff == pytest.approx(3 << 20, rel=0.01)
    assert len(held) == 3
