"""MCAP logs of simulation runs for Foxglove: the writer, the summary and the salvage.

Topics (schema encoding ``protobuf``, each schema a ``FileDescriptorSet``):

=========================  ===========================  ===========================================
topic                      schema                       content
=========================  ===========================  ===========================================
``/tf``                    foxglove.FrameTransforms     world -> base_link -> wheel_1, wheel_2
``/robot/pose``            foxglove.PoseInFrame         base_link in world
``/robot/state``           maggibot.RobotState          xA, yA, beta, vA, beta_dot, wheel motion
``/robot/torques``         maggibot.Torques             M1, M2 (held from the timestamp on)
``/robot/contact_forces``  maggibot.ContactForces       T_P, T_10, T_20, lambda1, lambda2, mu_req1,
                                                        mu_req2, slip_margin1, slip_margin2
``/robot/energy``          maggibot.Energy              E, input_power, rolling_loss_power
``/robot/scene``           foxglove.SceneUpdate         the robot's drawing, re-sent periodically
``/robot/path``            foxglove.SceneUpdate         keyframes: the whole driven path, commanded path
``/robot/path/recent``     foxglove.SceneUpdate         the driven path since the last keyframe
``/log``                   foxglove.Log                 start, finish, warnings, FMU messages
=========================  ===========================  ===========================================

Every message's log time, publish time and own ``timestamp`` are the simulation time [ns].
Chunks are zstd-compressed; :meth:`RobotLog.maybe_flush` closes the open chunk and flushes the
file every ``flush_interval`` seconds of wall time, so a killed writer leaves complete chunks
that :func:`salvage` copies into a valid file.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from .. import __version__
from ..core.errors import MaggibotError
from ..core.files import atomic_output
from . import schema as logschema

#: topic -> message class, in registration order.
TOPICS: dict[str, Any] = {
    "/tf": FrameTransforms,
    "/robot/pose": PoseInFrame,
    "/robot/state": logschema.RobotState,
    "/robot/torques": logschema.Torques,
    "/robot/contact_forces": logschema.ContactForces,
    "/robot/energy": logschema.Energy,
    "/robot/scene": SceneUpdate,
    "/robot/path": SceneUpdate,
    "/robot/path/recent": SceneUpdate,
    "/log": Log,
}
#: Topics written once per log sample.
SAMPLE_TOPICS = (
    "/tf",
    "/robot/pose",
    "/robot/state",
    "/robot/torques",
    "/robot/contact_forces",
    "/robot/energy",
)

LEVELS = {
    "debug": Log.DEBUG,
    "info": Log.INFO,
    "warning": Log.WARNING,
    "error": Log.ERROR,
    "fatal": Log.FATAL,
}


class LogError(MaggibotError):
    """An MCAP file that cannot be read or salvaged (the message says why)."""


def seconds_to_ns(t: float) -> int:
    """Simulation time [s] as an MCAP timestamp [ns] (rounded, so k*h maps exactly)."""
    return round(t * 1e9)


class RobotLog:
    """Writes one run's MCAP file; every message gets log time = publish time = ``t_ns``."""

    def __init__(
        self,
        path: Path,
        flush_interval: float = 1.0,
        chunk_size: int = 1 << 20,
        compression: CompressionType = CompressionType.ZSTD,
    ) -> None:
        self.path = Path(path)
        self.flush_interval = flush_interval
        self._stream: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 (closed in finish)
        # the data-section CRC lets a reader find damage outside the chunks too (metadata, attachments)
        self._w = Writer(self._stream, chunk_size=chunk_size, compression=compression, enable_data_crcs=True)
        self._w.start(profile="", library=f"maggibot {__version__}")
        self._channels: dict[str, int] = {}
        self._seq: Counter[str] = Counter()
        schema_ids: dict[str, int] = {}
        for topic, cls in TOPICS.items():
            name = cls.DESCRIPTOR.full_name
            if name not in schema_ids:
                fds = build_file_descriptor_set(cls)
                schema_ids[name] = self._w.register_schema(name, "protobuf", fds.SerializeToString())
            self._channels[topic] = self._w.register_channel(topic, "protobuf", schema_ids[name])
        self._last_flush = time.monotonic()
        self.flushes = 0
        self.finished = False
        #: a :class:`~maggibot.logs.live.LiveServer` that gets every message too (``--live``)
        self.live: Any = None

    def write(self, topic: str, msg: Any, t_ns: int) -> None:
        """One protobuf message on ``topic`` at simulation time ``t_ns``."""
        self.write_serialized(topic, msg.SerializeToString(), t_ns)

    def write_serialized(self, topic: str, data: bytes, t_ns: int) -> None:
        """An already serialized message of ``topic``'s schema at ``t_ns``."""
        seq = self._seq[topic]
        self._seq[topic] = seq + 1
        self._w.add_message(self._channels[topic], t_ns, data, t_ns, seq)
        if self.live is not None:
            self.live.write(topic, data, t_ns)

    def log(self, t_ns: int, level: str, text: str, name: str = "maggibot") -> None:
        """A ``/log`` line (level: debug, info, warning, error, fatal)."""
        msg = Log(level=LEVELS[level], message=text, name=name)
        msg.timestamp.FromNanoseconds(t_ns)
        self.write("/log", msg, t_ns)

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._w.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def attach(self, name: str, data: bytes, media_type: str, t_ns: int = 0) -> None:
        self._w.add_attachment(time.time_ns(), t_ns, name, media_type, data)

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL of this process)."""
        self._w.flush()
        self._last_flush = time.monotonic()
        self.flushes += 1

    def maybe_flush(self) -> None:
        """:meth:`flush` if ``flush_interval`` seconds of wall time passed since the last one."""
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return dict(self._seq)

    def finish(self) -> None:
        """Write the summary and footer and close the file."""
        if not self.finished:
            self._w.finish()
            self._stream.close()
            self.finished = True


# ---------------------------------------------------------------------------------------------
# reading: summary and salvage


@dataclass
class Summary:
    """What ``maggibot inspect`` prints."""

    path: Path
    complete: bool  # has a summary section (finished cleanly)
    topics: dict[str, tuple[str, int]] = field(default_factory=dict)  # topic -> (schema, count)
    start_ns: int = 0
    end_ns: int = 0
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[tuple[str, str, int]] = field(default_factory=list)  # name, media type, bytes
    problem: str = ""  # why reading stopped early (unfinished file)
    damaged: list[tuple[int, int, str]] = field(default_factory=list)  # chunks: start, end [ns], why

    def status(self) -> str:
        """``complete``, ``DAMAGED: ...`` or ``UNFINISHED: ...``."""
        if self.damaged:
            return f"DAMAGED: {describe_damage(self.damaged)}" + (f"; {self.problem}" if self.problem else "")
        if "CRC" in self.problem:
            return f"DAMAGED: {self.problem}"
        return "complete" if self.complete else "UNFINISHED: " + self.problem

    @property
    def is_damaged(self) -> bool:
        """A CRC or decompression check failed somewhere in the file."""
        return self.status().startswith("DAMAGED")

    @property
    def message_count(self) -> int:
        return sum(n for _, n in self.topics.values())

    def format(self) -> str:
        dur = (self.end_ns - self.start_ns) * 1e-9 if self.message_count else 0.0
        lines = [
            f"file:      {self.path} ({self.path.stat().st_size} bytes)",
            f"status:    {self.status()}",
            f"messages:  {self.message_count}",
            f"time:      {self.start_ns * 1e-9:.6f} .. {self.end_ns * 1e-9:.6f} s (duration {dur:.6f} s)",
            "topics:",
        ]
        width = max((len(t) for t in self.topics), default=0)
        for topic, (schema, n) in sorted(self.topics.items()):
            lines.append(f"  {topic:<{width}}  {n:>8}  {schema}")
        for name, data in self.metadata.items():
            lines.append(f"metadata {name}:")
            lines += [f"  {k} = {v}" for k, v in data.items()]
        lines.append("attachments:" if self.attachments else "attachments: none")
        lines += [f"  {n}  ({mt}, {size} bytes)" for n, mt, size in self.attachments]
        if not self.complete or self.damaged:
            lines.append(f"salvage with: maggibot inspect {self.path} --salvage FIXED.mcap")
        return "\n".join(lines)


#: The first bytes of every MCAP file.
MAGIC = b"\x89MCAP0\r\n"


def describe_damage(damaged: list[tuple[int, int, str]]) -> str:
    """One line: how many chunks are damaged and their time ranges."""
    parts = [f"t={a * 1e-9:.6f}..{b * 1e-9:.6f} s ({why})" for a, b, why in damaged[:5]]
    more = f" and {len(damaged) - 5} more" if len(damaged) > 5 else ""
    return f"{len(damaged)} damaged chunk(s) skipped: {'; '.join(parts)}{more}"


def _open(path: Path) -> IO[bytes]:
    """``path`` opened for reading; LogError if it cannot be read or is not an MCAP file."""
    try:
        f = open(path, "rb")  # noqa: SIM115 (returned)
    except OSError as exc:
        raise LogError(f"{path}: cannot open: {exc.strerror}") from None
    try:
        head = f.read(len(MAGIC))
    except OSError as exc:
        f.close()
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None
    if head != MAGIC:
        f.close()
        raise LogError(f"{path}: not an MCAP file (it starts with {head!r}, not {MAGIC!r})")
    f.seek(0)
    return f


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


def _records(
    f: IO[bytes], problem: list[str], damaged: list[tuple[int, int, str]] | None = None
) -> Iterator[Any]:
    """Records of a possibly truncated or damaged file, in file order.

    Every chunk is decompressed and its CRC checked; a damaged chunk is skipped and noted in
    ``damaged`` (its time range and why).  Reading stops at the first damage outside a chunk
    (noted in ``problem``).
    """
    try:
        for rec in StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=True).records:
            if isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except Exception as exc:  # CRC mismatch, zstd errors, a cut record
                    if damaged is not None:
                        damaged.append((rec.message_start_time, rec.message_end_time, _reason(exc)))
                    continue
                yield from inner
            else:
                yield rec
    except CRCValidationError as exc:
        if not isinstance(exc.record, DataEnd):
            problem.append(_reason(exc))
        elif not damaged:  # else the damaged chunks explain it
            problem.append("data section CRC mismatch: a record outside the chunks is damaged")
    except (McapError, EOFError, ValueError, OSError, Exception) as exc:  # zstd errors are plain
        problem.append(_reason(exc))


def summarize(path: Path) -> Summary:
    """The file's summary, after checking every chunk; for an unfinished or damaged file, what
    its readable records hold.  LogError for a file that is not MCAP."""
    path = Path(path)
    with _open(path) as f:
        problem: list[str] = []
        damaged: list[tuple[int, int, str]] = []
        out = Summary(path, False)
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        counts2: Counter[int] = Counter()
        times: list[int] = []
        for rec in _records(f, problem, damaged):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, "?"))
            elif isinstance(rec, Message):
                counts2[rec.channel_id] += 1
                if not times:
                    times = [rec.log_time, rec.log_time]
                times[0] = min(times[0], rec.log_time)
                times[1] = max(times[1], rec.log_time)
            elif isinstance(rec, Metadata):
                out.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Attachment):
                out.attachments.append((rec.name, rec.media_type, len(rec.data)))
    if not damaged and not problem:
        with _open(path) as f:
            try:
                reader = make_reader(f)
                summ = reader.get_summary()
                if summ is not None and summ.statistics is not None:
                    full = Summary(path, True)
                    counts = summ.statistics.channel_message_counts
                    for cid, ch in summ.channels.items():
                        full.topics[ch.topic] = (summ.schemas[ch.schema_id].name, counts.get(cid, 0))
                    full.start_ns = summ.statistics.message_start_time
                    full.end_ns = summ.statistics.message_end_time
                    for m in reader.iter_metadata():
                        full.metadata[m.name] = dict(m.metadata)
                    for a in reader.iter_attachments():
                        full.attachments.append((a.name, a.media_type, len(a.data)))
                    return full
            except Exception as exc:  # a damaged summary section: fall back to what the body holds
                problem.append(f"summary section unreadable ({_reason(exc)})")
    for cid, (topic, schema) in channels.items():
        out.topics[topic] = (schema, counts2.get(cid, 0))
    if times:
        out.start_ns, out.end_ns = times
    out.damaged = damaged
    out.problem = (
        problem[0] if problem else "" if damaged else "no summary section (the writer did not finish)"
    )
    return out


def salvage(src: Path, dst: Path) -> Summary:
    """Copy every readable record of a (possibly truncated) MCAP file into a valid file ``dst``.

    Messages of chunks that were completely written and pass their CRC survive; a half-written
    or damaged chunk is dropped (never copied with a fresh CRC).  A metadata record ``salvage``
    notes the source, the skipped chunks and why reading stopped.
    """
    src, dst = Path(src), Path(dst)
    if src.resolve() == dst.resolve():
        raise LogError("--salvage: the output must be a different file than the input")
    problem: list[str] = []
    damaged: list[tuple[int, int, str]] = []
    with _open(src) as f, atomic_output(dst, "wb", "--salvage output") as out:
        w = Writer(out, compression=CompressionType.ZSTD, enable_data_crcs=True)
        w.start(profile="", library=f"maggibot {__version__} (salvaged)")
        schema_map: dict[int, int] = {}
        channel_map: dict[int, int] = {}
        n = 0
        for rec in _records(f, problem, damaged):
            if isinstance(rec, Schema) and rec.id not in schema_map:
                schema_map[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel) and rec.id not in channel_map:
                channel_map[rec.id] = w.register_channel(
                    rec.topic, rec.message_encoding, schema_map.get(rec.schema_id, 0), dict(rec.metadata)
                )
            elif isinstance(rec, Message) and rec.channel_id in channel_map:
                w.add_message(
                    channel_map[rec.channel_id], rec.log_time, rec.data, rec.publish_time, rec.sequence
                )
                n += 1
            elif isinstance(rec, Metadata):
                w.add_metadata(rec.name, dict(rec.metadata))
            elif isinstance(rec, Attachment):
                w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
        w.add_metadata(
            "salvage",
            {
                "source": str(src),
                "messages": str(n),
                "stopped_at": problem[0] if problem else "end of file",
                "skipped_chunks": describe_damage(damaged) if damaged else "none",
                "salvaged_by": f"maggibot {__version__}",
            },
        )
        w.finish()
    return summarize(dst)
