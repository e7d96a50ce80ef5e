"""The logs as the Foxglove apps read them: @mcap/core and protobufjs (``js/foxglove_read.mjs``).

A seek in the apps shows, per topic, the latest message at or before the seek time (Lichtblick's
"backfill"), and the 3D panel then draws only those: the drawn driven path must still be the
whole path driven so far, and nothing beyond it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import subprocess
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.decoder import DecoderFactory
from mcap_protobuf.schema import build_file_descriptor_set
from mcap_protobuf.writer import Writer
from scipy.spatial import cKDTree

from maggibot.cli import main

HERE = Path(__file__).resolve().parent
JS = HERE / "js"
#: Where .ci/run installs the reader's packages (``npm ci`` of JS/package-lock.json).
DEPS = HERE.parents[1] / "build" / "js"
#: Set (by .ci/run): a missing node or missing packages fail the test instead of skipping it.
REQUIRE_ENV = "MAGGIBOT_REQUIRE_FOXGLOVE_READER"
EXAMPLES = HERE.parents[1] / "examples"
#: Topics of the path drawing, and the entities of the driven path on them.
PATH_PREFIX, DRIVEN_PREFIX = "/robot/path", "driven"
#: How close [m] every pose must be to the drawn driven path (and every drawn point to the poses).
TOL = 0.006
INSTALL = "mkdir -p build/js && cp tests/logs/js/package*.json build/js/ && npm ci --prefix build/js"


def _reader_command() -> list[str]:
    """``node foxglove_read.mjs --deps ...``, or a skip saying what is missing."""
    node, npm = shutil.which("node"), shutil.which("npm")
    lock = DEPS / "package-lock.json"
    if node is None or npm is None:
        why = "node/npm not found (Debian: apt-get install nodejs npm)"
    elif not (DEPS / "node_modules" / "@mcap" / "core").is_dir():
        why = f"the JS reader's packages are not installed in {DEPS} ({INSTALL})"
    elif not lock.is_file() or lock.read_bytes() != (JS / "package-lock.json").read_bytes():
        why = f"the JS reader's packages in {DEPS} are not those of {JS}/package-lock.json ({INSTALL})"
    else:
        return [node, str(JS / "foxglove_read.mjs"), "--deps", str(DEPS / "node_modules")]
    if os.environ.get(REQUIRE_ENV):
        pytest.fail(f"{why}; {REQUIRE_ENV} is set")
    pytest.skip(why)


def foxglove_read(path: Path, seeks: Iterable[int] = (), show: Iterable[str] = ()) -> dict[str, Any]:
    """The JSON of ``foxglove_read.mjs`` for ``path``: a forward read, ``show`` topics, seeks [ns]."""
    cmd = [*_reader_command(), str(path)]
    for topic in show:
        cmd += ["--print", topic]
    for t in seeks:
        cmd += ["--seek", str(t)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    out: dict[str, Any] = json.loads(run.stdout)
    return out


def python_read(path: Path) -> tuple[Counter[str], dict[str, str], list[tuple[int, Any]]]:
    """Per-topic counts, schema names and the decoded /robot/pose (log time, message), by the mcap package."""
    counts: Counter[str] = Counter()
    schemas: dict[str, str] = {}
    poses = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema is not None
            counts[channel.topic] += 1
            schemas[channel.topic] = schema.name
            if channel.topic == "/robot/pose":
                poses.append((message.log_time, decoded))
    return counts, schemas, poses


def _time_ns(stamp: dict[str, Any] | None) -> int:
    """A Timestamp or Duration [ns]; an unset one (protobufjs: null) is 0."""
    return 0 if stamp is None else int(stamp["seconds"]) * 1_000_000_000 + int(stamp["nanos"])


def _rotate(q: dict[str, float], p: np.ndarray) -> np.ndarray:
    """Points (n, 3) rotated by the unit quaternion ``q``."""
    u = np.array([q["x"], q["y"], q["z"]])
    return p + 2.0 * np.cross(u, np.cross(u, p) + q["w"] * p)


def _segments(line: dict[str, Any]) -> np.ndarray:
    """(n, 2, 2) segments in the world's x, y [m] of a LinePrimitive of an entity in frame world."""
    pts = np.array([[p["x"], p["y"], p["z"]] for p in line["points"]], dtype=float).reshape(-1, 3)
    pose = line["pose"]
    pts = _rotate(pose["orientation"], pts) + [pose["position"][k] for k in "xyz"]
    xy = pts[:, :2]
    if line["type"] == LinePrimitive.LINE_LIST:
        return xy[: len(xy) // 2 * 2].reshape(-1, 2, 2)
    if line["type"] == LinePrimitive.LINE_LOOP and len(xy) > 2:
        xy = np.vstack([xy, xy[:1]])
    return np.stack([xy[:-1], xy[1:]], axis=1)


def drawn_driven_path(seek: dict[str, Any]) -> tuple[np.ndarray, int | None]:
    """What the 3D panel draws of the driven path after a seek: (segments (n, 2, 2) [m], newest
    log time [ns] of the /robot/path* messages shown, None if none).

    The panel clears everything on a seek and applies each shown SceneUpdate (in log time order):
    its deletions, then its entities; entities are keyed by (topic, id).
    """
    t_seek = int(seek["time"])
    entities: dict[tuple[str, str], tuple[int, dict[str, Any]]] = {}  # (log time, entity)
    newest = None
    for shown in seek["messages"]:
        topic = shown["topic"]
        if not topic.startswith(PATH_PREFIX):
            continue
        t_log = int(shown["logTime"])
        newest = max(newest or 0, t_log)
        update = shown["message"]
        for d in update["deletions"]:
            if d["type"] == 1:  # SceneEntityDeletion.ALL (of this topic)
                entities = {k: v for k, v in entities.items() if k[0] != topic}
            else:
                entities.pop((topic, d["id"]), None)
        for e in update["entities"]:
            entities[(topic, e["id"])] = (t_log, e)
    segs = [np.zeros((0, 2, 2))]
    for (topic, id_), (t_log, e) in entities.items():
        # a lifetime counts from the message's log time (Lichtblick: receive time + lifetime)
        expired = _time_ns(e["lifetime"]) and t_log + _time_ns(e["lifetime"]) < t_seek
        if not id_.startswith(DRIVEN_PREFIX) or expired:
            continue
        assert e["frame_id"] == "world", (topic, id_, e["frame_id"])
        segs += [_segments(line) for line in e["lines"]]
    return np.concatenate(segs), newest


def distances(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """The distance [m] of each point (n, 2) to the nearest of the segments (m, 2, 2); exact up
    to TOL, inf where no segment is that near."""
    a, d = segs[:, 0], segs[:, 1] - segs[:, 0]
    dd = (d * d).sum(axis=1)
    # a segment within TOL of a point has its midpoint within TOL + half its length of it
    reach = TOL + 0.5 * math.sqrt(dd.max())
    near = cKDTree(points).sparse_distance_matrix(cKDTree(a + 0.5 * d), reach, output_type="ndarray")
    i, j = near["i"], near["j"]
    p, a, d, dd = points[i], a[j], d[j], dd[j]
    s = np.clip(((p - a) * d).sum(axis=1) / np.maximum(dd, 1e-300), 0.0, 1.0)
    out = np.full(len(points), np.inf)
    np.minimum.at(out, i, np.hypot(*(a + s[:, None] * d - p).T))
    return out


def _m(d: float) -> str:
    return f"{d:.4f} m" if d < math.inf else f"more than {TOL} m"


def seek_view_problems(js: dict[str, Any], poses: Sequence[tuple[int, tuple[float, float]]]) -> list[str]:
    """What is wrong with the driven path each seek of ``js`` shows, against the poses (t [ns], (x, y))."""
    t = np.array([p[0] for p in poses])
    xy = np.array([p[1] for p in poses], dtype=float)
    problems = []
    for seek in js["seeks"]:
        t_seek = int(seek["time"])
        segs, newest = drawn_driven_path(seek)
        if newest is None:
            continue  # no path message yet: nothing drawn, nothing to check
        due = xy[t <= newest]  # the poses the newest shown path message has seen
        if not len(segs):
            # too short to draw: the robot has not left its start
            far = np.hypot(*(due - xy[0]).T) if len(due) else np.zeros(0)
            if len(far) and far.max() > TOL:
                problems.append(f"seek {t_seek}: no driven path drawn, robot {far.max():.4f} m from start")
            continue
        gap = distances(due, segs)
        if gap.max() > TOL:
            worst = int(np.argmax(gap))
            problems.append(
                f"seek {t_seek}: pose at {t[t <= newest][worst]} ns is {_m(gap.max())} from the drawn "
                f"driven path ({int((gap > TOL).sum())} of {len(due)} poses off)"
            )
        driven = xy[t <= t_seek]
        trail = np.stack([driven[:-1], driven[1:]], axis=1) if len(driven) > 1 else np.stack([driven] * 2, 1)
        ends = segs.reshape(-1, 2)
        ahead = distances(ends, trail)
        if ahead.max() > TOL:
            problems.append(
                f"seek {t_seek}: drawn point {ends[int(np.argmax(ahead))]} is {_m(ahead.max())} off "
                "the path driven so far (from the future?)"
            )
    return problems


def seek_times(path_times: Sequence[int], end: int) -> list[int]:
    """About 30 seek times [ns]: t = 0, the end, spread over the run, around 8 path updates."""
    times = {0, end, *(end * k // 5 for k in range(1, 5))}
    for i in np.linspace(1, len(path_times) - 2, 8).round().astype(int):
        tk = path_times[i]
        times |= {tk - 1, tk, tk + 5_000_000}
    return sorted(x for x in times if 0 <= x <= end)


@pytest.fixture(scope="module")
def paper_log(robot_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    _reader_command()  # skip before the run if the reader cannot run
    out = tmp_path_factory.mktemp("foxglove") / "paper.mcap"
    args = ["simulate", str(EXAMPLES / "paper.toml"), "--out", str(out), "--fmu", str(robot_fmu), "--quiet"]
    assert main(args) == 0
    return out


def test_a_paper_run_read_as_the_apps_read_it(paper_log: Path) -> None:
    """@mcap/core (CRCs validated) and protobufjs with the embedded schemas read the same messages
    as the Python reader, the poses as the same doubles, and every seek shows the whole driven path.

    One test for the one paper run: under xdist, tests of a module may run on both workers.
    """
    counts, schemas, poses = python_read(paper_log)
    with open(paper_log, "rb") as f:
        reader = make_reader(f)
        # keyframes and recent parts: seeks around both
        paths = sorted(m.log_time for _, c, m in reader.iter_messages() if c.topic.startswith("/robot/path"))
        keys = [m.log_time for _, _, m in reader.iter_messages(topics=["/robot/path"])]
        metadata = [m.name for m in reader.iter_metadata()]
        attachments = [a.name for a in reader.iter_attachments()]
    around_keys = {t + d for t in keys for d in (-1, 0, 5_000_000) if 0 <= t + d <= poses[-1][0]}
    assert len(keys) >= 5  # keyframes every 5 s of the 21.5 s run, and the last
    seeks = sorted({*seek_times(paths, poses[-1][0]), *around_keys})
    js = foxglove_read(paper_log, seeks, show=["/robot/pose"])
    assert js["versions"]["@mcap/core"] == "2.2.0"  # the version Lichtblick pins
    assert js["counts"] == dict(counts) and js["schemas"] == schemas
    assert sum(counts.values()) > 10_000
    assert (js["metadata"], js["attachments"]) == (metadata, attachments)

    shown = js["messages"]["/robot/pose"]
    assert len(shown) == len(poses)
    for got, (t_ns, want) in zip(shown, poses, strict=True):
        msg = got["message"]
        assert int(got["logTime"]) == t_ns == _time_ns(msg["timestamp"])
        assert msg["frame_id"] == want.frame_id == "world"
        p, q, o = msg["pose"]["position"], msg["pose"]["orientation"], want.pose.orientation
        assert (p["x"], p["y"], p["z"]) == (want.pose.position.x, want.pose.position.y, want.pose.position.z)
        assert (q["x"], q["y"], q["z"], q["w"]) == (o.x, o.y, o.z, o.w)

    assert len(js["seeks"]) == len(seeks) >= 30
    xy = [(t, (d.pose.position.x, d.pose.position.y)) for t, d in poses]
    assert seek_view_problems(js, xy) == []
    # the check saw the path: at the end a drawn path of the run's length, every sample covered
    segs, newest = drawn_driven_path(js["seeks"][-1])
    assert newest == poses[-1][0] and np.hypot(*(segs[:, 1] - segs[:, 0]).T).sum() > 5.0


def _hand_made_log(
    path: Path, kind: str, compression: CompressionType = CompressionType.ZSTD
) -> list[tuple[int, tuple[float, float]]]:
    """2 s at 0.3 m/s on an arc, poses at 100 Hz, /robot/path every 0.5 s holding the driven path
    so far (``whole``), only its newest part (``segments``) or also 0.1 s ahead (``ahead``)."""
    poses = []
    for k in range(201):
        a = 0.3 * k * 0.01 / 2.0  # arc of radius 2 m
        poses.append((k * 10_000_000, (2.0 * math.sin(a), 2.0 * (1.0 - math.cos(a)))))
    with open(path, "wb") as f:
        w = Writer(f, compression=compression)
        for k, (t_ns, (x, y)) in enumerate(poses):
            pose = PoseInFrame(frame_id="world")
            pose.timestamp.FromNanoseconds(t_ns)
            pose.pose.position.x, pose.pose.position.y = x, y
            pose.pose.orientation.w = 1.0
            w.write_message("/robot/pose", pose, log_time=t_ns, publish_time=t_ns)
            if k and k % 50 == 0:
                e = SceneEntity(id="driven_path", frame_id="world")
                e.timestamp.FromNanoseconds(t_ns)
                line = e.lines.add(type=LinePrimitive.LINE_STRIP, thickness=0.02)
                line.pose.position.z = 0.008
                line.pose.orientation.w = 1.0
                first, last = (k - 50 if kind == "segments" else 0), (k + 10 if kind == "ahead" else k)
                line.points.extend(Point3(x=px, y=py) for _, (px, py) in poses[first : last + 1])
                w.write_message("/robot/path", SceneUpdate(entities=[e]), log_time=t_ns, publish_time=t_ns)
        w.finish()
    return poses


def test_the_seek_check_catches_a_path_of_segments_or_from_the_future(tmp_path: Path) -> None:
    """Path messages that hold only their newest part, or points not yet driven, fail the check
    above (it is not vacuous); the whole path passes it."""
    paths = [500_000_000 * i for i in range(1, 5)]
    seeks = seek_times(paths, 2_000_000_000)
    failing = {
        "whole": set(),
        "segments": {t for t in seeks if t >= paths[1]},  # from the second path message on
        "ahead": {t for t in seeks if any(0 <= t - tp < 100_000_000 for tp in paths[:-1])},  # not at the end
    }
    for kind, expected in failing.items():
        path = tmp_path / f"{kind}.mcap"
        poses = _hand_made_log(path, kind)
        problems = seek_view_problems(foxglove_read(path, seeks), poses)
        assert {int(p.split()[1].rstrip(":")) for p in problems} == expected, (kind, problems)
        word = {"whole": "", "segments": "from the drawn driven path", "ahead": "from the future"}[kind]
        assert all(word in p for p in problems), problems


def test_the_reader_fails_loudly(tmp_path: Path) -> None:
    """A message its schema cannot decode, and a damaged chunk, fail the JS reader naming them."""
    bad = tmp_path / "bad.mcap"
    with open(bad, "wb") as f:
        w = McapWriter(f)
        w.start()
        fds = build_file_descriptor_set(PoseInFrame).SerializeToString()
        schema = w.register_schema("foxglove.PoseInFrame", "protobuf", fds)
        channel = w.register_channel("/robot/pose", "protobuf", schema)
        ok = PoseInFrame(frame_id="world").SerializeToString()
        w.add_message(channel, log_time=0, data=ok, publish_time=0)
        w.add_message(channel, log_time=1, data=b"\x0a\xff", publish_time=1)  # a string field cut short
        w.finish()
    run = subprocess.run([*_reader_command(), str(bad)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 1 and "/robot/pose at 1: cannot decode as foxglove.PoseInFrame" in run.stderr

    # a changed bit in a message of an uncompressed chunk: the records still parse, the CRC does not
    good = tmp_path / "good.mcap"
    poses = _hand_made_log(good, "whole", compression=CompressionType.NONE)
    data = good.read_bytes()
    at = data.index(struct.pack("<d", poses[100][1][0]))  # that pose's x
    bad.write_bytes(data[:at] + bytes([data[at] ^ 1]) + data[at + 1 :])
    run = subprocess.run([*_reader_command(), str(bad)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 1 and "Incorrect chunk CRC" in run.stderr, run.stderr
