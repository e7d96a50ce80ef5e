"""``maggibot simulate --out``: never replaces what is not ours, keeps good logs, one run per output."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from maggibot.cli import main
from maggibot.core.files import output_lock
from maggibot.logs.writer import summarize

TINY = '[simulation]\nstop_time = 0.05\nstep = 0.01\n[torques]\ntype = "constant"\nM1 = 0.3\nM2 = 0.3\n'
BAD_AT_END = (
    '[simulation]\nstop_time = 0.05\nstep = 0.01\n[torques]\ntype = "piecewise"\n'
    "t = [0.0, 0.03]\nM1 = [0.3, 1e305]\nM2 = [0.3, -1e305]\n"
)


def _simulate(tmp_path: Path, fmu: Path, out: Path | str, text: str = TINY) -> int:
    scen = tmp_path / "s.toml"
    scen.write_text(text)
    return main(["simulate", str(scen), "--out", str(out), "--fmu", str(fmu), "--quiet"])


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_out_that_is_not_a_regular_file_is_refused_untouched(
    tmp_path: Path, robot_fmu: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)  # stands in for /dev/null: a node that is not ours to replace
    good = tmp_path / "good.mcap"
    good.write_bytes(b"someone's file")
    link = tmp_path / "link.mcap"
    link.symlink_to(good)
    (tmp_path / "dir.mcap").mkdir()
    for out, kind in ((fifo, "a FIFO"), (link, "a symbolic link"), (tmp_path / "dir.mcap", "a directory")):
        assert _simulate(tmp_path, robot_fmu, out) == 2
        assert f"{out}: exists and is {kind}; refusing" in _one_line(capsys.readouterr().err)
    assert fifo.is_fifo() and link.is_symlink() and good.read_bytes() == b"someone's file"
    assert (tmp_path / "dir.mcap").is_dir() and not list((tmp_path / "dir.mcap").iterdir())
    plain = tmp_path / "plain"
    plain.write_text("x")
    for out in (plain / "run.mcap", "/proc/self/cannot/run.mcap"):
        assert _simulate(tmp_path, robot_fmu, out) == 2
        assert str(out) in _one_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "dir.mcap", "fifo.mcap", "good.mcap", "link.mcap", "plain", "s.toml"
    ]  # fmt: skip


def test_failed_rerun_keeps_the_previous_good_log(
    tmp_path: Path, robot_fmu: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.mcap"
    assert _simulate(tmp_path, robot_fmu, out) == 0
    good = out.read_bytes()
    assert _simulate(tmp_path, robot_fmu, out, BAD_AT_END) == 2
    assert "run.failed.mcap" in capsys.readouterr().err
    assert out.read_bytes() == good and summarize(out).metadata["result"]["status"] == "finished"
    assert summarize(tmp_path / "run.failed.mcap").metadata["result"]["status"] == "failed"
    assert _simulate(tmp_path, robot_fmu, out) == 0  # a good rerun removes the stale failed log
    assert not (tmp_path / "run.failed.mcap").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap", "s.toml"]


def test_unfinished_log_of_a_killed_run_is_moved_aside_not_truncated(
    tmp_path: Path, robot_fmu: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.mcap"
    partial = tmp_path / "run.mcap.partial"
    partial.write_bytes(b"\x89MCAP0\r\n salvageable chunks of a killed run")
    assert _simulate(tmp_path, robot_fmu, out) == 0
    err = capsys.readouterr().err
    aside = tmp_path / "run.mcap.partial.1"
    assert f"{partial}, was moved to {aside}" in _one_line(err) and "--salvage" in err
    assert aside.read_bytes().endswith(b"of a killed run") and not partial.exists()
    assert summarize(out).complete


def test_second_run_on_one_output_is_refused_naming_the_first(
    tmp_path: Path, robot_fmu: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.mcap"
    with output_lock(out, "log"):  # the first run (this process) holds the output
        assert _simulate(tmp_path, robot_fmu, out) == 2
        line = _one_line(capsys.readouterr().err)
        assert f"another run is writing it (pid {os.getpid()}:" in line and str(out) in line
        assert not out.exists() and not (tmp_path / "run.mcap.partial").exists()
    assert _simulate(tmp_path, robot_fmu, out) == 0 and summarize(out).complete
    assert not (tmp_path / "run.mcap.lock").exists()
