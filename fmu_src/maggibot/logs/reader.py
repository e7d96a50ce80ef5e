"""Read numeric series back from a run's MCAP log (the topics of :mod:`maggibot.logs.writer`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from .writer import LogError

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class Series:
    """Fields of some topics, one list per ``topic.field``, with each topic's times [s]."""

    times: dict[str, list[float]] = field(default_factory=dict)
    values: dict[str, list[float]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)


def is_mcap(path: Path) -> bool:
    """True if the file starts with the MCAP magic."""
    try:
        with open(path, "rb") as f:
            return f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return False


def read_series(path: Path, wanted: dict[str, tuple[str, ...]]) -> Series:
    """The fields ``wanted[topic]`` of every message on those topics, in log-time order.

    Times are the messages' log times [s].  A missing topic or field, or a damaged file, raises
    :class:`LogError` naming it.
    """
    path = Path(path)
    out = Series()
    for topic, names in wanted.items():
        out.times[topic] = []
        for n in names:
            out.values[f"{topic}.{n}"] = []
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for m in reader.iter_metadata():
                out.metadata[m.name] = dict(m.metadata)
            for _schema, channel, message, decoded in reader.iter_decoded_messages(topics=list(wanted)):
                topic = channel.topic
                out.times[topic].append(message.log_time * 1e-9)
                for n in wanted[topic]:
                    try:
                        v = getattr(decoded, n)
                    except AttributeError:
                        raise LogError(f"{path}: topic {topic} has no field {n!r}") from None
                    out.values[f"{topic}.{n}"].append(float(v))
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None
    except LogError:
        raise
    except Exception as exc:  # mcap and zstd raise assorted types on damaged files
        raise LogError(f"{path}: not a readable MCAP log ({type(exc).__name__}: {exc})") from None
    empty = [t for t, ts in out.times.items() if not ts]
    if empty:
        raise LogError(f"{path}: no messages on {', '.join(empty)}")
    return out
