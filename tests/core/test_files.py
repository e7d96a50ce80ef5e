"""maggibot.core.files: outputs only over our own regular files, atomically, under a lock."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from maggibot.core.files import OutputError, atomic_output, atomic_write, check_replaceable, output_lock


def test_refuses_what_is_not_a_regular_file_of_ours(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    target = tmp_path / "target"
    target.write_text("keep")
    link = tmp_path / "link"
    link.symlink_to(target)
    (tmp_path / "dir").mkdir()
    for path, kind in ((fifo, "a FIFO"), (link, "a symbolic link"), (tmp_path / "dir", "a directory")):
        with pytest.raises(OutputError, match=f"{path}: exists and is {kind}; refusing"):
            atomic_write(path, b"x")
    assert fifo.is_fifo() and link.is_symlink() and target.read_text() == "keep"
    with pytest.raises(OutputError, match="/dev/null: exists and is a character device"):
        check_replaceable("/dev/null")  # only looked at, never written
    with pytest.raises(OutputError, match="not a directory"):
        atomic_write(target / "x.csv", "x")
    assert not check_replaceable(tmp_path / "new") and check_replaceable(target)


def test_failure_in_the_block_keeps_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    out = tmp_path / "table.csv"
    out.write_text("old, good")
    with pytest.raises(ZeroDivisionError), atomic_output(out, "w") as fh:
        fh.write("half of a new ")
        _ = 1 / 0
    assert out.read_text() == "old, good"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
    atomic_write(out, "new")
    assert out.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_second_lock_is_refused_naming_the_holder(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    with output_lock(out) as lock:
        assert lock.read_text().startswith(f"pid {os.getpid()}:")
        with (
            pytest.raises(OutputError, match=rf"another run is writing it \(pid {os.getpid()}:"),
            output_lock(out),
        ):
            pass
    assert not lock.exists()
    with output_lock(out):  # free again
        pass
