"""``maggibot simulate --out``: never replaces what is not ours, keeps good logs, one run per output."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from maggibot.cli import main
from maggibot.core.files import output_lock
from maggibot.logs.writer import summarize
from maggibot_cli import spawn_simulate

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


def _spawn(tmp_path: Path, fmu: Path, text: str, out: Path) -> subprocess.Popen[bytes]:
    scen = tmp_path / "long.toml"
    scen.write_text(text)
    return spawn_simulate(scen, out, fmu, "--quiet")


def _wait_for_bytes(path: Path, proc: subprocess.Popen[bytes], size: int = 2000) -> None:
    for _ in range(1200):
        if path.exists() and path.stat().st_size >= size:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"{path} did not grow")


def test_sighup_ends_the_run_like_sigterm(tmp_path: Path, robot_fmu: Path) -> None:
    long = '[simulation]\nstop_time = 600.0\nstep = 0.001\n[torques]\ntype = "constant"\nM1 = 0.3\nM2 = 0.3\n'
    out = tmp_path / "hup.mcap"
    proc = _spawn(tmp_path, robot_fmu, long, out)
    _wait_for_bytes(out.with_name(out.name + ".partial"), proc, 30_000)
    proc.send_signal(signal.SIGHUP)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGHUP, err
    assert b"interrupted by SIGHUP" in err and summarize(out).metadata["result"]["status"] == "interrupted"


def test_a_second_signal_cuts_a_long_step_short(tmp_path: Path, robot_fmu: Path) -> None:
    """One 8000 s step is 3.2e6 RK4 sub-steps (about a minute): the second SIGTERM ends it."""
    huge = (
        "[simulation]\nstop_time = 16000.0\nstep = 8000.0\nlog_rate = 0.000125\n"
        '[parameters]\nrolling_model = "paper"\n'  # the smooth model would refuse the step (sub-step bound)
        '[torques]\ntype = "constant"\nM1 = 0.3\nM2 = 0.3\n'
    )
    out = tmp_path / "slow.mcap"
    proc = _spawn(tmp_path, robot_fmu, huge, out)
    _wait_for_bytes(out.with_name(out.name + ".partial"), proc)
    time.sleep(0.5)  # inside the first doStep now
    proc.send_signal(signal.SIGTERM)
    time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)  # a bound, not a timing: the step alone takes far longer
    assert proc.returncode == 143, err
    s = summarize(out)
    assert (
        s.complete
        and s.metadata["result"]["status"] == "interrupted"
        and s.metadata["result"]["t_end"] == "0.0"
    )


def test_no_log_says_so(tmp_path: Path, robot_fmu: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = TINY.replace("step = 0.01\n", "step = 0.01\nlog_rate = 0.0\n")
    scen = tmp_path / "s.toml"
    scen.write_text(text)
    assert main(["simulate", str(scen), "--out", str(tmp_path / "x.mcap"), "--fmu", str(robot_fmu)]) == 0
    out = capsys.readouterr().out
    assert "ran without a log (log_rate = 0): finished" in out and "None" not in out
    assert not (tmp_path / "x.mcap").exists()
