"""``maggibot simulate --live``: a real Foxglove SDK server and a real WebSocket client on localhost."""

from __future__ import annotations

import asyncio
import base64
import json
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from maggibot.logs.live import SUBPROTOCOL
from maggibot.logs.writer import TOPICS, summarize
from maggibot_cli import spawn_simulate

websockets = pytest.importorskip("websockets")
pytest.importorskip("foxglove")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
DEADLINE = 60.0  # [s] wall time the client waits at most, for everything


def _spawn(scen: Path, out: Path, fmu: Path, *extra: str) -> subprocess.Popen[str]:
    return spawn_simulate(scen, out, fmu, *extra, "--quiet", text=True)


def _port(proc: subprocess.Popen[str]) -> int:
    """The port from the ``live: ws://127.0.0.1:PORT`` line the command prints first."""
    assert proc.stderr is not None
    line = proc.stderr.readline()
    m = re.match(r"live: ws://127\.0\.0\.1:(\d+) ", line)
    assert m, f"no live line: {line!r}"
    return int(m.group(1))


def _message_class(channel: dict[str, Any]) -> Any:
    """The class of a channel's messages, built from the schema the server advertised."""
    assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


async def _watch(port: int, proc: subprocess.Popen[str], stop_after: int) -> tuple[dict[str, Any], list[Any]]:
    """Advertised channels by topic and every (topic, log time, payload) received until the server closes.

    After ``stop_after`` poses the run gets SIGINT (Ctrl-C), while it is still going on.
    """
    received: list[tuple[str, int, bytes]] = []
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels: dict[str, Any] = {}
        while set(channels) != set(TOPICS):
            msg = json.loads(await asyncio.wait_for(ws.recv(), DEADLINE))
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        subs = {k: c["topic"] for k, c in enumerate(channels.values(), start=1)}
        by_topic = {c["topic"]: c["id"] for c in channels.values()}
        await ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [{"id": k, "channelId": by_topic[t]} for k, t in subs.items()],
                }
            )
        )
        poses = 0
        try:
            while True:
                data = await asyncio.wait_for(ws.recv(), DEADLINE)
                if isinstance(data, str):
                    continue
                assert data[0] == 0x01  # MessageData
                sub, log_time = struct.unpack_from("<IQ", data, 1)
                received.append((subs[sub], log_time, bytes(data[13:])))
                if subs[sub] == "/robot/pose":
                    poses += 1
                    if poses == stop_after:
                        proc.send_signal(signal.SIGINT)
        except websockets.ConnectionClosed:
            pass  # the run finished its file and stopped the server
    return channels, received


def test_live_run_serves_what_the_file_holds(tmp_path: Path, robot_fmu: Path) -> None:
    """The controller example at 4 x real time: a client subscribes, decodes, Ctrl-C ends the run."""
    scen = tmp_path / "live.toml"
    scen.write_text(
        (EXAMPLES / "controller.toml").read_text().replace("[simulation]", "[simulation]\nstop_time = 8.0")
    )
    out = tmp_path / "live.mcap"
    proc = _spawn(scen, out, robot_fmu, "--live", "--port", "0", "--realtime", "4")
    try:
        port = _port(proc)
        t0 = time.monotonic()
        channels, received = asyncio.run(_watch(port, proc, stop_after=150))
        assert time.monotonic() - t0 < DEADLINE
        code = proc.wait(DEADLINE)
    finally:
        proc.kill()
    assert code == 130, proc.communicate()
    s = summarize(out)
    assert s.complete and s.metadata["result"]["status"] == "interrupted"
    assert int(s.metadata["result"]["samples"]) == s.topics["/robot/pose"][1]
    # the same channels and schemas as the file
    with open(out, "rb") as f:
        reader = make_reader(f)
        summ = reader.get_summary()
        assert summ is not None
        file_schemas = {c.topic: summ.schemas[c.schema_id] for c in summ.channels.values()}
        file_msgs: dict[tuple[str, int], list[bytes]] = {}
        for _, c, m in reader.iter_messages():
            file_msgs.setdefault((c.topic, m.log_time), []).append(m.data)
    for topic, ch in channels.items():
        assert ch["schemaName"] == file_schemas[topic].name
        assert base64.b64decode(ch["schema"]) == file_schemas[topic].data
    assert channels["/robot/pose"]["schemaName"] == "foxglove.PoseInFrame"
    # what arrived live is what the file holds, decoded with the advertised schemas
    classes = {t: _message_class(c) for t, c in channels.items()}
    poses = [(t_ns, data) for topic, t_ns, data in received if topic == "/robot/pose"]
    assert len(poses) >= 150 and {topic for topic, _, _ in received} >= {"/tf", "/robot/state", "/robot/path"}
    for topic, t_ns, data in received:
        assert data in file_msgs[(topic, t_ns)]  # /log may hold two lines at one time
    file_cls = TOPICS["/robot/pose"]
    for t_ns, data in poses:
        live = classes["/robot/pose"].FromString(data)
        (mine_data,) = file_msgs[("/robot/pose", t_ns)]
        mine = file_cls.FromString(mine_data)
        assert live.timestamp.ToNanoseconds() == t_ns == mine.timestamp.ToNanoseconds()
        assert (live.pose.position.x, live.pose.position.y, live.pose.orientation.z) == (
            mine.pose.position.x,
            mine.pose.position.y,
            mine.pose.orientation.z,
        )
    # received in order and the run was stopped before its end (8 s simulated)
    times = [t for t, _ in poses]
    assert times == sorted(times) and times[-1] < 8e9


def test_busy_port_is_one_line(tmp_path: Path, robot_fmu: Path) -> None:
    """A port someone else listens on: one line, exit 2, no traceback, no file."""
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        proc = _spawn(
            EXAMPLES / "constant_torque.toml", tmp_path / "b.mcap", robot_fmu, "--live", "--port", str(port)
        )
        _, err = proc.communicate(timeout=DEADLINE)
    assert proc.returncode == 2 and err.count("\n") == 1 and f"port {port}" in err and "in use" in err, err
    assert not list(tmp_path.iterdir())


def test_live_needs_a_logged_run(tmp_path: Path, robot_fmu: Path) -> None:
    scen = tmp_path / "nolog.toml"
    scen.write_text(
        (EXAMPLES / "constant_torque.toml").read_text().replace("log_rate = 50.0", "log_rate = 0")
    )
    proc = _spawn(scen, tmp_path / "n.mcap", robot_fmu, "--live", "--port", "0")
    _, err = proc.communicate(timeout=DEADLINE)
    assert proc.returncode == 2 and "log_rate" in err and err.count("\n") == 1


def test_missing_sdk_is_one_line(tmp_path: Path, robot_fmu: Path) -> None:
    """Without the Foxglove SDK (its import made to fail): one line naming the extra, exit 2."""
    code = (
        "import sys; sys.modules['foxglove'] = None; from maggibot.cli import main; "
        f"sys.exit(main(['simulate', {str(EXAMPLES / 'constant_torque.toml')!r}, '--out', "
        f"{str(tmp_path / 'x.mcap')!r}, '--fmu', {str(robot_fmu)!r}, '--live', '--quiet']))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=DEADLINE)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "maggibot[live]" in r.stderr, r.stderr
    assert not list(tmp_path.iterdir())


async def _join_late(port: int, proc: subprocess.Popen[str], after_s: float) -> tuple[int, list[Any]]:
    """Subscribe to /robot/pose, then to the path topics once the run is past ``after_s`` [s].

    Returns the pose log time [ns] at which the path topics were subscribed and every
    (topic, log time, payload) on them until the first /robot/path message.
    """
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
        channels: dict[str, int] = {}
        while set(channels) != set(TOPICS):
            msg = json.loads(await asyncio.wait_for(ws.recv(), DEADLINE))
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c["id"] for c in msg["channels"]})
        subs = {1: "/robot/pose", 2: "/robot/path", 3: "/robot/path/recent"}

        async def subscribe(*ids: int) -> None:
            req = [{"id": k, "channelId": channels[subs[k]]} for k in ids]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))

        await subscribe(1)
        t_sub, got = None, []
        while True:
            data = await asyncio.wait_for(ws.recv(), DEADLINE)
            if isinstance(data, str):
                continue
            sub, log_time = struct.unpack_from("<IQ", data, 1)
            if subs[sub] == "/robot/pose" and t_sub is None and log_time >= after_s * 1e9:
                t_sub = log_time
                await subscribe(2, 3)
            elif subs[sub] != "/robot/pose":
                got.append((subs[sub], log_time, bytes(data[13:])))
                if subs[sub] == "/robot/path":
                    proc.send_signal(signal.SIGINT)
                    assert t_sub is not None
                    return t_sub, got


def test_a_viewer_joining_late_gets_the_whole_path_at_once(tmp_path: Path, robot_fmu: Path) -> None:
    """A client subscribing at t = 6.5 s gets a keyframe with the path from the start at once,
    not at the next regular keyframe (10 s)."""
    scen = tmp_path / "late.toml"
    scen.write_text(
        (EXAMPLES / "controller.toml").read_text().replace("[simulation]", "[simulation]\nstop_time = 12.0")
    )
    out = tmp_path / "late.mcap"
    proc = _spawn(scen, out, robot_fmu, "--live", "--port", "0", "--realtime", "2")
    try:
        port = _port(proc)
        t_sub, got = asyncio.run(_join_late(port, proc, after_s=6.5))
        code = proc.wait(DEADLINE)
    finally:
        proc.kill()
    assert code == 130, proc.communicate()
    topic, t_key, data = got[-1]
    assert topic == "/robot/path" and t_sub <= t_key <= t_sub + 0.6e9 and t_key < 9e9, (t_sub, t_key)
    key = TOPICS["/robot/path"].FromString(data)
    driven = next(e for e in key.entities if e.id == "driven_path").lines[0].points
    with open(out, "rb") as f:
        poses = {
            m.log_time: TOPICS["/robot/pose"].FromString(m.data).pose.position
            for _, c, m in make_reader(f).iter_messages(topics=["/robot/pose"])
        }
    start, now = poses[min(poses)], poses[t_key]
    assert (driven[0].x, driven[0].y) == (start.x, start.y)  # from the start of the run
    assert (driven[-1].x, driven[-1].y) == (now.x, now.y)  # to where the robot is
    with open(out, "rb") as f:  # and the file holds that keyframe too
        assert data in [m.data for _, c, m in make_reader(f).iter_messages(topics=["/robot/path"])]
