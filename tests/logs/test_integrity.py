"""Log integrity: damaged chunks are found (by time range), reported, and never salvaged."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader

from maggibot.cli import main
from maggibot.core.files import OutputError
from maggibot.logs.writer import RobotLog, salvage, summarize


def _log(path: Path, chunks: int = 4, per_chunk: int = 50) -> list[tuple[int, int]]:
    """A real log of ``chunks`` flushed chunks of /log lines; returns each chunk's time range [ns]."""
    log = RobotLog(path)
    ranges = []
    for c in range(chunks):
        t0 = c * per_chunk * 10_000_000
        for k in range(per_chunk):
            log.log(t0 + k * 10_000_000, "info", f"line {c}.{k} " + "x" * (k % 7))
        ranges.append((t0, t0 + (per_chunk - 1) * 10_000_000))
        log.flush()
    log.finish()
    return ranges


def _damage_chunk(path: Path, index: int) -> None:
    with open(path, "rb") as f:
        chunk = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)[index]  # type: ignore[union-attr]
    raw = bytearray(path.read_bytes())
    raw[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0x5A  # inside the compressed records
    path.write_bytes(bytes(raw))


def test_a_damaged_chunk_is_reported_by_time_and_skipped_in_salvage(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "run.mcap"
    ranges = _log(path)
    good = summarize(path)
    assert good.complete and not good.damaged and good.message_count == 200
    _damage_chunk(path, 2)
    s = summarize(path)  # the footer and summary are intact: this must not be called complete
    assert not s.complete and len(s.damaged) == 1
    start, end, why = s.damaged[0]
    assert (start, end) == ranges[2] and why
    assert s.status().startswith("DAMAGED: 1 damaged chunk(s) skipped: t=1.000000..1.490000 s")
    assert main(["inspect", str(path)]) == 1
    assert "status:    DAMAGED" in capsys.readouterr().out
    fixed = tmp_path / "fixed.mcap"
    assert main(["inspect", str(path), "--salvage", str(fixed)]) == 0
    assert "1 damaged chunk(s) skipped: t=1.000000..1.490000 s" in capsys.readouterr().err
    after = summarize(fixed)
    assert after.complete and not after.damaged and after.message_count == 150
    assert "t=1.000000..1.490000 s" in after.metadata["salvage"]["skipped_chunks"]
    with open(fixed, "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages()]
    assert not [t for t in times if ranges[2][0] <= t <= ranges[2][1]]  # nothing of the damaged chunk


def test_salvage_output_that_is_not_ours_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _log(path, chunks=1)
    other = tmp_path / "someone_else.txt"
    other.write_text("keep")
    link = tmp_path / "link.mcap"
    link.symlink_to(other)
    with pytest.raises(OutputError, match="exists and is a symbolic link"):
        salvage(path, link)
    assert link.is_symlink() and other.read_text() == "keep"


def test_a_dead_writer_process_is_named(tmp_path: Path) -> None:
    from maggibot.core.params import Params
    from maggibot.core.variables import OUTPUTS
    from maggibot.logs.sink import ProcessSink
    from maggibot.logs.writer import LogError

    sink = ProcessSink(tmp_path / "x.mcap.partial", 1.0, Params(), None, [v.name for v in OUTPUTS])
    sink.log(0, "info", "hello")
    sink.kill()
    with pytest.raises(LogError, match=r"the log writer process died \(signal 9\); the log so far is in"):
        for _ in range(1000):  # the first sends may still fit into the pipe
            sink.log(0, "info", "x" * 1000)


def test_damage_outside_the_chunks_is_found_by_the_data_crc(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    log = RobotLog(path)
    log.metadata("run", {"scenario": "a value that will be damaged"})
    log.log(0, "info", "hello")
    log.finish()
    raw = bytearray(path.read_bytes())
    i = raw.index(b"a value that will be damaged")
    raw[i] ^= 0x01  # 'a' -> '`': still a readable record, only the CRC knows
    path.write_bytes(bytes(raw))
    s = summarize(path)
    assert s.is_damaged and s.status().startswith("DAMAGED: data section CRC mismatch")
    assert main(["inspect", str(path)]) == 1
