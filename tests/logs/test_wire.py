"""The hand-packed per-sample messages decode with the protobuf classes to exactly the values given."""

from __future__ import annotations

import math
import random

import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from maggibot.core.params import Params
from maggibot.logs import scene, wire
from maggibot.logs import schema as logschema

# 0, below and above one second, a wall-clock origin (--time-origin wall), 2**63 - 1
TIMES = [0, 1, 999_999_999, 1_000_000_000, 21_472_000_000, 1_781_234_567_890_123_456, 2**63 - 1]


@pytest.mark.parametrize("t_ns", TIMES)
def test_frames_equal_the_protobuf_messages(t_ns: int) -> None:
    p = Params()
    rng = random.Random(t_ns)
    x, y, beta, a1, a2 = (rng.uniform(-50, 50) for _ in range(5))
    tf, pose = scene.FrameWriter(p).update(t_ns, x, y, beta, a1, a2)
    assert FrameTransforms.FromString(tf) == scene.frame_transforms(p, t_ns, x, y, beta, a1, a2)
    assert PoseInFrame.FromString(pose) == scene.pose_in_frame(p, t_ns, x, y, beta)
    # zeros (a robot at rest at the origin) are written and read back as zeros
    tf, _ = scene.FrameWriter(p).update(t_ns, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert FrameTransforms.FromString(tf) == scene.frame_transforms(p, t_ns, 0.0, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("name", list(logschema.MESSAGES))
def test_own_messages_decode_to_the_values(name: str) -> None:
    fields = logschema.field_names(name)
    packer = wire.Doubles(range(2, 2 + len(fields)))
    cls = getattr(logschema, name)
    rng = random.Random(name)
    for t_ns in TIMES:
        values = [rng.choice([0.0, -0.0, 1e-300, -math.pi, rng.uniform(-1e6, 1e6)]) for _ in fields]
        msg = cls.FromString(wire.timestamp_field(t_ns) + packer.pack(values))
        assert msg.timestamp.ToNanoseconds() == t_ns
        got = [getattr(msg, f) for f in fields]
        assert got == values and [math.copysign(1, v) for v in got] == [math.copysign(1, v) for v in values]


def test_varint() -> None:
    assert [wire.varint(n) for n in (0, 1, 127, 128, 300)] == [
        b"\0",
        b"\1",
        b"\x7f",
        b"\x80\x01",
        b"\xac\x02",
    ]
