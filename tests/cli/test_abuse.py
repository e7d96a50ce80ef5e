"""The command line under abuse: one line naming the path or value, exit 2, bounded work, and no
file left under a final name (and nothing that is not ours replaced)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from maggibot.cli import main
from maggibot.core.files import output_lock


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def test_huge_requests_are_refused_with_the_size_they_need(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _refused(capsys, ["torques", "--turn-deg", "1e6"], "samples", "GB", "need 1 .. 1e+06")
    _refused(capsys, ["torques", "--dt", "1e-9"], "dt=1e-09 s: gives", "samples")
    _refused(capsys, ["paper", "--dt", "1e-9", "--out", str(tmp_path / "paper")], "samples")
    _refused(capsys, ["torques", "--param", "l2=1e200"], "parameter l2 too large: the mass matrix overflows")
    _refused(
        capsys, ["torques", "--param", "rolling_eps=1e-300"], "rolling_eps=1e-300 rad/s: must be >= 1e-4"
    )
    assert not list(tmp_path.iterdir())  # no lock file, no figure, no CSV


def _scenario(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


TINY = "[simulation]\nstop_time = 10.0\nstep = {step}\n[torques]\n{torques}\n"


def test_scenario_bounds_and_unreadable_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    const = 'type = "constant"\nM1 = 0.1\nM2 = 0.1'
    out = str(tmp_path / "o.mcap")
    s = _scenario(tmp_path, TINY.format(step="1e-300", torques=const))
    _refused(capsys, ["simulate", str(s), "--out", out], "simulation.step=1e-300", "1e+301 steps", "limit")
    s = _scenario(tmp_path, TINY.format(step="1e5", torques=const).replace("10.0", "1e7"))
    _refused(capsys, ["simulate", str(s), "--out", out], "simulation.step=100000.0", "10000 s")
    fifo = tmp_path / "torques.csv"
    os.mkfifo(fifo)  # reading it would block for ever
    for path, what in (("/dev/zero", "a character device"), (str(fifo), "a FIFO")):
        s = _scenario(tmp_path, TINY.format(step="0.01", torques=f'type = "csv"\nfile = "{path}"'))
        _refused(capsys, ["simulate", str(s), "--out", out], f"torques.file='{path}': is {what}")
    latin = tmp_path / "latin.csv"
    latin.write_bytes(b"t,M1,M2\n0,0.1,0.1 # \xe9t\xe9\n")
    s = _scenario(tmp_path, TINY.format(step="0.01", torques=f'type = "csv"\nfile = "{latin}"'))
    _refused(capsys, ["simulate", str(s), "--out", out], "not UTF-8 text (byte 0xe9 at offset 20)")
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "\xff"\n')
    _refused(capsys, ["simulate", str(bad), "--out", out], f"scenario '{bad}': not UTF-8 text")
    assert not (tmp_path / "o.mcap").exists() and not (tmp_path / "o.mcap.partial").exists()


def test_outputs_that_are_not_ours_or_not_writable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    _refused(capsys, ["torques", "--csv", str(fifo)], f"{fifo}: exists and is a FIFO")
    _refused(capsys, ["torques", "--csv", "/dev/full"], "/dev/full: exists and is a character device")
    plain = tmp_path / "plain"
    plain.write_text("x")
    _refused(capsys, ["torques", "--csv", str(plain / "t.csv")], str(plain / "t.csv"), "not a directory")
    _refused(capsys, ["paper", "--out", str(plain)], str(plain))
    assert plain.read_text() == "x" and fifo.is_fifo()
    good = tmp_path / "good.csv"
    with output_lock(good, "--csv"):
        _refused(capsys, ["torques", "--csv", str(good)], f"another run is writing it (pid {os.getpid()}")
    assert main(["torques", "--csv", str(good)]) == 0
    assert good.read_text().startswith("t,xA,") and not (tmp_path / "good.csv.lock").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo.csv", "good.csv", "plain"]
    (tmp_path / "build").mkdir()
    target = tmp_path / "build" / "MaggiRobot.fmu"
    os.mkfifo(target)
    _refused(capsys, ["build", "--out", str(tmp_path / "build")], f"{target}: exists and is a FIFO")
    assert target.is_fifo()


def test_start_times_outside_log_timestamps_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "o.mcap")
    for start, stop in (("-1.0", "1.0"), ("2e10", "2.00001e10")):
        s = _scenario(tmp_path, f"[simulation]\nstart_time = {start}\nstop_time = {stop}\nstep = 0.01\n"
                      '[torques]\ntype = "constant"\nM1 = 0.1\nM2 = 0.1\n')  # fmt: skip
        _refused(capsys, ["simulate", str(s), "--out", out], "simulation.start_time=", "unsigned 64-bit")
    assert not list(tmp_path.glob("o.*"))


def test_size_names_what_it_wrote_and_refuses_ignored_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plot = tmp_path / "plot_without_suffix"
    assert main(["size", "--plot", str(plot), "--dt", "0.05"]) == 0
    assert f"wrote {plot}\n" in capsys.readouterr().out
    assert plot.read_bytes().startswith(b"\x89PNG") and sorted(tmp_path.iterdir()) == [plot]
    scen = Path(__file__).resolve().parents[2] / "examples" / "paper.toml"
    _refused(capsys, ["size", "--scenario", str(scen), "--param", "m4=9"], "--param m4=9 would be ignored")


@pytest.fixture
def full_disk(tmp_path: Path) -> Path:
    """A 64 KiB tmpfs (root only): outputs larger than that hit ENOSPC."""
    import subprocess

    mnt = tmp_path / "tiny"
    mnt.mkdir()
    if (
        os.geteuid() != 0
        or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True
        ).returncode
    ):
        pytest.skip("a small tmpfs for the full-disk case needs root and mount")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_a_full_disk_is_one_line_and_leaves_no_file(
    full_disk: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """ENOSPC mid-write: one line naming the path, exit 2, nothing under the final name, and the
    temporary beside it removed (the disk is as it was)."""
    csv_path = full_disk / "torques.csv"
    _refused(capsys, ["torques", "--csv", str(csv_path), "--dt", "0.001"], str(csv_path), "space")
    assert not list(full_disk.iterdir())
    out = full_disk / "paper"
    _refused(capsys, ["paper", "--out", str(out), "--dt", "0.01"], str(out))
    left = [p for p in out.rglob("*") if p.is_file()]
    assert not [p for p in left if p.name.startswith(".")]  # no temporary left
    for p in left:  # what was written before the disk filled up is whole, never truncated
        data = p.read_bytes()
        assert p.suffix == ".png" and data.startswith(b"\x89PNG") and data.endswith(b"IEND\xaeB`\x82"), p


def test_a_closed_pipe_ends_quietly() -> None:
    """`maggibot torques | head -1`: no BrokenPipeError traceback, the SIGPIPE exit status."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "maggibot", "torques"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the table comes (the manoeuvre takes a while): its write fails
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141 and err == b""
