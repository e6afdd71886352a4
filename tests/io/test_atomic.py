"""Atomic output (io/atomic.py): a failed write leaves nothing behind and comes out as one OutputError line.

Reference: the README's rule for bad input and output paths (one line naming the path, nothing
half-written left behind); the kernel's own refusals (ENOTDIR below a regular file, ENOENT/EACCES in
/proc, which even root cannot create files in) are the independent judge of "cannot be written".
"""

from __future__ import annotations

import errno

import pytest

from hdd_spindle_sim.errors import OutputError
from hdd_spindle_sim.io.atomic import atomic_path, check_output_dir, unwritable_dir_reason


def test_a_failing_writer_leaves_neither_file_nor_the_directories_it_made(tmp_path):
    target = tmp_path / "a" / "b" / "out.csv"
    with pytest.raises(OutputError, match=r"^output file '.*out\.csv': cannot be written: No space left on device$"):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert list(tmp_path.iterdir()) == []


def test_a_failing_writer_keeps_the_old_file_and_directories_that_were_there(tmp_path):
    (tmp_path / "a").mkdir()
    target = tmp_path / "a" / "out.csv"
    target.write_text("old")
    with pytest.raises(ValueError):
        with atomic_path(target) as tmp:
            tmp.write_text("new")
            raise ValueError("writer bug")
    assert target.read_text() == "old" and [p.name for p in (tmp_path / "a").iterdir()] == ["out.csv"]


def test_an_uncreatable_target_is_one_line(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match=r"^output file '.*/file/x\.png': cannot be created: '.*/file' is not a directory$"):
        with atomic_path(tmp_path / "file" / "x.png"):
            pass
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_writability_is_probed_not_guessed(tmp_path):
    """/proc passes os.access(W_OK) for root but refuses a new file; the probe leaves nothing behind."""
    assert unwritable_dir_reason(tmp_path / "new" / "dir") is None
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OutputError, match=r"^out='/proc/nope': not writable: .*'/proc'"):
        check_output_dir("/proc/nope", "out")
    (tmp_path / "file").write_text("x")
    assert unwritable_dir_reason(tmp_path / "file" / "d") == f"{str(tmp_path / 'file')!r} is not a directory"
