"""The driven path as keyframes (/robot/path) and a recent part (/robot/path/recent)."""

from __future__ import annotations

import math

import pytest
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from maggibot.logs.scene import (
    COMMANDED_ID,
    DRIVEN_ID,
    KEYFRAME_PERIOD,
    PATH_PERIOD,
    PATH_TOPIC,
    RECENT_MAX_POINTS,
    RECENT_PATH_TOPIC,
    PathWriter,
)
from maggibot.logs.writer import TOPICS

Point = tuple[float, float]


def drive(
    writer: PathWriter, t_end: float, speed: float, rate: float = 100.0
) -> list[tuple[float, str, SceneUpdate, list[Point]]]:
    """Feed a circle of radius 2 m driven at ``speed`` [m/s]; (t, topic, message, path stored so far)."""
    out = []
    n = round(t_end * rate)
    for k in range(n + 1):
        t = k / rate
        a = speed * t / 2.0
        x, y = 2.0 * math.sin(a), 2.0 - 2.0 * math.cos(a)
        writer.add(x, y)
        msgs = writer.finish(round(t * 1e9), x, y) if k == n else writer.update(t, round(t * 1e9), x, y)
        for topic, data in msgs:
            out.append((t, topic, SceneUpdate.FromString(data), [*writer.kept, *writer.recent]))
    return out


def apply(view: dict[str, dict[str, list[Point]]], topic: str, msg: SceneUpdate) -> None:
    """What the 3D panel does with a SceneUpdate: deletions first, then entities replace by id."""
    entities = view.setdefault(topic, {})
    for d in msg.deletions:
        if d.type == SceneEntityDeletion.ALL:
            entities.clear()
        else:
            entities.pop(d.id, None)
    for e in msg.entities:
        entities[e.id] = [(p.x, p.y) for line in e.lines for p in line.points]


def drawn_driven(view: dict[str, dict[str, list[Point]]]) -> list[Point]:
    """The driven path drawn: the keyframe's, then the recent part (which starts where it ends)."""
    key = view.get(PATH_TOPIC, {}).get(DRIVEN_ID, [])
    recent = view.get(RECENT_PATH_TOPIC, {}).get(DRIVEN_ID, [])
    if key and recent:
        assert recent[0] == key[-1]  # joined, no gap
        return key + recent[1:]
    return key or recent


@pytest.mark.parametrize("speed", [0.3, 3.0])
def test_every_seek_and_playback_draws_the_whole_path(speed: float) -> None:
    """After each message, both a seek (latest message per topic) and playback draw all of it."""
    commanded = [(0.01 * i, 0.0) for i in range(300)]
    msgs = drive(PathWriter(commanded), 40.0, speed)
    playback: dict[str, dict[str, list[Point]]] = {}
    latest: dict[str, SceneUpdate] = {}
    for i, (t, topic, msg, stored) in enumerate(msgs):
        apply(playback, topic, msg)
        latest[topic] = msg
        if i + 1 < len(msgs) and msgs[i + 1][0] == t:
            continue  # a keyframe and its deletion come together
        seek: dict[str, dict[str, list[Point]]] = {}
        for tp, m in latest.items():
            apply(seek, tp, m)
        assert drawn_driven(seek) == drawn_driven(playback) == (stored if len(stored) >= 2 else []), t
        assert seek[PATH_TOPIC][COMMANDED_ID] == commanded


def test_messages_stay_small() -> None:
    """Keyframes every KEYFRAME_PERIOD s (slow) or per RECENT_MAX_POINTS points (fast); bounded sizes."""
    slow = drive(PathWriter(None), 60.0, 0.3)
    keys = [t for t, topic, m, _ in slow if topic == PATH_TOPIC]
    # none at t = 0 (one point, nothing to draw)
    assert keys == pytest.approx([KEYFRAME_PERIOD * i for i in range(1, 12)] + [60.0])
    recent = [m for _, topic, m, _ in slow if topic == RECENT_PATH_TOPIC and m.entities]
    assert len(recent) == round(60.0 / PATH_PERIOD) - len(keys)  # the others were keyframes
    fast = drive(PathWriter(None, max_points=1000), 60.0, 10.0, rate=1000.0)  # 1 cm a sample
    for _, topic, m, _ in fast:
        for e in m.entities:
            n = len(e.lines[0].points)
            assert n <= (1000 if topic == PATH_TOPIC else RECENT_MAX_POINTS + 1)
    assert sum(topic == PATH_TOPIC for _, topic, _, _ in fast) > 60.0 / KEYFRAME_PERIOD + 2  # by points


def test_nothing_to_draw_sends_nothing() -> None:
    """A robot at rest without a commanded path: no empty SceneUpdate on either topic."""
    w = PathWriter(None)
    msgs = [*w.update(0.0, 0, 1.0, 2.0), *w.update(0.5, 500_000_000, 1.0, 2.0), *w.finish(10**9, 1.0, 2.0)]
    assert msgs == []


def test_both_path_topics_are_log_topics() -> None:
    assert TOPICS[PATH_TOPIC] is TOPICS[RECENT_PATH_TOPIC] is SceneUpdate
