"""Where a run's samples go: the MCAP log, written in this process or in a writer process.

The ``mcap`` package's writer is pure Python and costs about 5-12 us per message; at six
messages per sample that is more than the FMU's own work between two 100 Hz samples at 1 ms
steps.  :class:`ProcessSink` therefore hands the raw floats (one tuple per sample, sent in
batches through a pipe) to a forked writer process that builds the protobuf messages and
writes the file with :class:`~maggibot.logs.writer.RobotLog`, on the second core.
:class:`InProcessSink` does the same work inline (used where ``fork`` is not available).

Both write exactly the same file.  A writer process ignores SIGINT/SIGTERM (the parent decides
how the run ends); if the parent dies (SIGKILL) the writer closes the open chunk and exits
without writing the summary, leaving a file that ``maggibot inspect --salvage`` recovers.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import signal
import struct
import time
from array import array
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..core import model
from ..core.params import Params
from . import scene
from . import schema as logschema
from .live import LiveError, LiveServer
from .writer import TOPICS, LogError, RobotLog, seconds_to_ns

#: Seconds of simulation time between re-sends of the scene (so seeking shows the robot).
SCENE_PERIOD = 1.0

#: (t, M1, M2) ahead of the FMU outputs of each sample in a batch of raw doubles (native order)
_HEAD = struct.Struct("=3d")
_STATE_FIELDS = logschema.field_names("RobotState")
#: A commanded path [m] (None: none), or a function that returns it.
Commanded = Sequence[tuple[float, float]] | None | Callable[[], Sequence[tuple[float, float]] | None]
_CONTACT_FIELDS = logschema.field_names("ContactForces")


def thin(points: Sequence[tuple[float, float]], n: int) -> list[tuple[float, float]]:
    """At most about ``n`` points, keeping the first and the last."""
    if len(points) <= n:
        return list(points)
    k = math.ceil(len(points) / n)
    return [*points[:-1:k], points[-1]]


class Recorder:
    """Turns FMU outputs into the log's messages (reused message objects: the hot path)."""

    def __init__(
        self,
        log: RobotLog,
        params: Params,
        commanded: Sequence[tuple[float, float]] | None,
        time_offset_ns: int = 0,
    ) -> None:
        self.log = log
        self.p = params
        self.offset_ns = time_offset_ns
        self.frames = scene.FrameWriter(params)
        self.paths = scene.PathWriter(thin(commanded, 2000) if commanded else None)
        self.state = logschema.RobotState()
        self.torques = logschema.Torques()
        self.contact = logschema.ContactForces()
        self.energy = logschema.Energy()
        self.next_scene = -math.inf
        self.samples = 0
        self.last_t_ns: int | None = None
        self.live = log.live

    def sample(self, t: float, o: Mapping[str, float], M1: float, M2: float) -> None:
        """All per-sample topics at simulation time ``t`` [s] from the FMU outputs ``o``."""
        log, p = self.log, self.p
        t_ns = seconds_to_ns(t) + self.offset_ns
        if t_ns == self.last_t_ns:
            return
        self.last_t_ns = t_ns
        s, ns = divmod(t_ns, 1_000_000_000)
        xA, yA = o["xA"], o["yA"]
        a1d, a2d = o["alpha1_dot"], o["alpha2_dot"]
        if self.live is not None and self.live.take_joined():  # a viewer joined: all of it now
            self.paths.request_keyframe()
            self.next_scene = -math.inf
        if t >= self.next_scene:
            log.write("/robot/scene", scene.robot_scene(p, t_ns), t_ns)
            self.next_scene = t + SCENE_PERIOD
        tf, pose = self.frames.update(t_ns, xA, yA, o["beta"], o["alpha1"], o["alpha2"])
        write = log.write_serialized
        write("/tf", tf, t_ns)
        write("/robot/pose", pose, t_ns)
        st = self.state
        for f in _STATE_FIELDS:
            setattr(st, f, o[f])
        st.timestamp.seconds, st.timestamp.nanos = s, ns
        write("/robot/state", st.SerializeToString(), t_ns)
        tq = self.torques
        tq.M1, tq.M2 = M1, M2
        tq.timestamp.seconds, tq.timestamp.nanos = s, ns
        write("/robot/torques", tq.SerializeToString(), t_ns)
        cf = self.contact
        for f in _CONTACT_FIELDS:
            setattr(cf, f, o[f])
        cf.timestamp.seconds, cf.timestamp.nanos = s, ns
        write("/robot/contact_forces", cf.SerializeToString(), t_ns)
        en = self.energy
        en.E = o["E"]
        en.input_power = model.input_power(M1, M2, a1d, a2d)
        en.rolling_loss_power = model.rolling_loss_power(p, a1d, a2d)
        en.timestamp.seconds, en.timestamp.nanos = s, ns
        write("/robot/energy", en.SerializeToString(), t_ns)
        self.paths.add(xA, yA)
        for topic, data in self.paths.update(t, t_ns, xA, yA):
            write(topic, data, t_ns)
        self.samples += 1
        log.maybe_flush()

    def write_path(self, t_ns: int, xA: float, yA: float) -> None:
        """The path's last keyframe at the end of the run, ending at (xA, yA) [m]."""
        for topic, data in self.paths.finish(t_ns, xA, yA):
            self.log.write_serialized(topic, data, t_ns)


class InProcessSink:
    """The log written inline; ``values`` of :meth:`sample` are the FMU outputs in ``names`` order.

    ``time_offset_ns`` is added to every timestamp (0: log time = simulation time); ``live``: serve
    every message on a :class:`~maggibot.logs.live.LiveServer` at this port too (None: no server).
    """

    def __init__(
        self,
        path: Path,
        flush_interval: float,
        params: Params,
        commanded: Commanded,
        names: Sequence[str],
        time_offset_ns: int = 0,
        live: int | None = None,
    ) -> None:
        if callable(commanded):
            commanded = commanded()
        self.live_server: LiveServer | None = LiveServer(TOPICS, live) if live is not None else None
        try:
            self.robot_log = RobotLog(path, flush_interval=flush_interval)
        except BaseException:
            if self.live_server is not None:
                self.live_server.close()
            raise
        self.robot_log.live = self.live_server
        self.offset_ns = time_offset_ns
        self.recorder = Recorder(self.robot_log, params, commanded, time_offset_ns)
        self.names = list(names)

    @property
    def live_port(self) -> int | None:
        """The port the live server listens on (None: no server)."""
        return self.live_server.port if self.live_server is not None else None

    def sample(self, t: float, values: Sequence[float], M1: float, M2: float) -> None:
        self.recorder.sample(t, dict(zip(self.names, values, strict=True)), M1, M2)

    def write_path(self, t_ns: int, x: float, y: float) -> None:
        self.recorder.write_path(t_ns + self.offset_ns, x, y)

    def log(self, t_ns: int, level: str, text: str, name: str = "maggibot") -> None:
        self.robot_log.log(t_ns + self.offset_ns, level, text, name)

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self.robot_log.metadata(name, data)

    def attach(self, name: str, data: bytes, media_type: str, t_ns: int = 0) -> None:
        self.robot_log.attach(name, data, media_type, t_ns + self.offset_ns)

    def flush(self) -> None:
        self.robot_log.flush()

    def finish(self, result: Mapping[str, str] | None = None) -> tuple[dict[str, int], int]:
        """Write ``result`` as metadata (with the samples logged), the summary; stop the live server.

        Returns (messages per topic, samples).
        """
        try:
            if result is not None:
                self.robot_log.metadata("result", {**result, "samples": str(self.recorder.samples)})
            self.robot_log.finish()
        finally:
            if self.live_server is not None:
                self.live_server.close()
                self.live_server = None
        return self.robot_log.counts, self.recorder.samples


def _writer_main(commands: Any, results: Any, parent_ends: tuple[Any, ...], args: tuple[Any, ...]) -> None:
    """The writer process: run an InProcessSink on the parent's commands."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    for end in parent_ends:  # else the parent's death would not reach recv() as EOF
        end.close()
    sink: InProcessSink | None = None
    try:
        try:
            sink = InProcessSink(*args)
        except LiveError as exc:
            results.send(("live_error", str(exc)))
            return
        results.send(("ready", sink.live_port))
        while True:
            try:
                cmd = commands.recv()
            except EOFError:  # the parent is gone without finishing: keep what arrived, unfinished
                sink.robot_log.flush()
                return
            op = cmd[0]
            if op == "samples":  # raw doubles: t, M1, M2, outputs; t, M1, M2, outputs; ...
                raw = array("d")
                raw.frombytes(cmd[1])
                flat = raw.tolist()
                stride = 3 + len(sink.names)
                for i in range(0, len(flat), stride):
                    sink.sample(flat[i], flat[i + 3 : i + stride], flat[i + 1], flat[i + 2])
            elif op == "finish":
                results.send(("ok", *sink.finish(*cmd[1:])))
                return
            else:
                getattr(sink, op)(*cmd[1:])
    except BaseException as exc:
        results.send(("error", f"{type(exc).__name__}: {exc}"))


class ProcessSink:
    """The log written by a forked writer process; same interface as :class:`InProcessSink`."""

    def __init__(
        self,
        path: Path,
        flush_interval: float,
        params: Params,
        commanded: Commanded,
        names: Sequence[str],
        time_offset_ns: int = 0,
        live: int | None = None,
        batch: int = 64,
        timeout: float = 60.0,
    ) -> None:
        self.path = path
        ctx = mp.get_context("fork")
        cmd_recv, self._cmd = ctx.Pipe(duplex=False)
        self._res, res_send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(
            target=_writer_main,
            args=(
                cmd_recv,
                res_send,
                (self._cmd, self._res),
                (path, flush_interval, params, commanded, names, time_offset_ns, live),
            ),
            name="maggibot-log-writer",
            daemon=True,
        )
        self._proc.start()
        cmd_recv.close()
        res_send.close()
        if not self._res.poll(timeout):  # the writer opened the file (and started the live server)
            self.kill()
            raise LogError(f"log writer: did not start within {timeout} s")
        reply = self._res.recv()
        if reply[0] != "ready":
            self._proc.join(timeout)
            raise (LiveError if reply[0] == "live_error" else LogError)(
                reply[1] if reply[0] == "live_error" else f"log writer: {reply[1]}"
            )
        #: the port of the live server (None: no server)
        self.live_port: int | None = reply[1]
        # samples as raw doubles: no pickling of floats in the simulating process
        self._batch = bytearray()
        self._batched = 0
        self._batch_size = batch
        # samples wait at most this long in the parent (a SIGKILL loses them)
        # (live: soon, a viewer watches)
        self._max_delay = min(0.02 if live is not None else 0.1, flush_interval / 2)
        self._last_send = time.monotonic()

    @staticmethod
    def available() -> bool:
        """Whether this platform can fork a writer process."""
        return "fork" in mp.get_all_start_methods()

    def _send(self, cmd: tuple[Any, ...]) -> None:
        if self._res.poll():
            self._fail()
        try:
            self._cmd.send(cmd)
        except (BrokenPipeError, OSError):
            self._fail()

    def _fail(self) -> None:
        reply: Any = None
        try:
            if self._res.poll():
                reply = self._res.recv()
        except (EOFError, OSError):  # the pipe closed without a word: the process died
            reply = None
        if not reply or not reply[1]:
            self._proc.join(1.0)
            code = self._proc.exitcode
            how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
            reply = ("error", f"the log writer process died ({how}); the log so far is in {self.path}")
        raise LogError(f"log writer: {reply[1]}")

    def _send_batch(self) -> None:
        if self._batched:
            self._send(("samples", bytes(self._batch)))
            self._batch.clear()
            self._batched = 0
        self._last_send = time.monotonic()

    def sample(self, t: float, values: Sequence[float], M1: float, M2: float) -> None:
        """Queue one sample; ``values`` may be a ctypes double array (copied here, reusable after)."""
        batch = self._batch
        batch += _HEAD.pack(t, M1, M2)
        batch += values if isinstance(values, ctypes.Array) else array("d", values)
        self._batched += 1
        if self._batched >= self._batch_size or time.monotonic() - self._last_send > self._max_delay:
            self._send_batch()

    def _op(self, *cmd: Any) -> None:
        self._send_batch()
        self._send(cmd)

    def write_path(self, t_ns: int, x: float, y: float) -> None:
        self._op("write_path", t_ns, x, y)

    def log(self, t_ns: int, level: str, text: str, name: str = "maggibot") -> None:
        self._op("log", t_ns, level, text, name)

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._op("metadata", name, dict(data))

    def attach(self, name: str, data: bytes, media_type: str, t_ns: int = 0) -> None:
        self._op("attach", name, data, media_type, t_ns)

    def flush(self) -> None:
        self._op("flush")

    def finish(
        self, result: Mapping[str, str] | None = None, timeout: float = 300.0
    ) -> tuple[dict[str, int], int]:
        """Hand over the rest, have ``result`` and the summary written (see :meth:`InProcessSink.finish`).

        Returns (messages per topic, samples).
        """
        self._op("finish", None if result is None else dict(result))
        if not self._res.poll(timeout):
            self._proc.kill()
            raise LogError(f"log writer: no answer within {timeout} s")
        reply = self._res.recv()
        self._proc.join(timeout)
        self._cmd.close()
        self._res.close()
        if reply[0] != "ok":
            raise LogError(f"log writer: {reply[1]}")
        return reply[1], reply[2]

    def kill(self) -> None:
        """Stop the writer at once (the file stays as the last flush left it)."""
        if self._proc.is_alive():
            self._proc.kill()
        self._proc.join(5)


Sink = InProcessSink | ProcessSink


def open_sink(
    path: Path,
    flush_interval: float,
    params: Params,
    commanded: Commanded,
    names: Sequence[str],
    process: bool = True,
    time_offset_ns: int = 0,
    live: int | None = None,
) -> Sink:
    """A :class:`ProcessSink` where fork exists and ``process`` is set, else an :class:`InProcessSink`.

    ``commanded``: the commanded path [m], or a function that returns it (called where the log is
    written: in the writer process, computing the path costs the simulating process nothing).
    """
    if process and ProcessSink.available():
        return ProcessSink(path, flush_interval, params, commanded, names, time_offset_ns, live)
    return InProcessSink(path, flush_interval, params, commanded, names, time_offset_ns, live)
