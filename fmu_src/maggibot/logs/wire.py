"""The per-sample messages packed straight into protobuf wire format (the writer's hot path).

Filling reused protobuf objects and serializing them cost about 40 us per sample (six
messages); the fields of these messages are fixed, so their bytes are packed here with one
``struct`` call per (sub)message instead, about a third of that.  Every double field is written,
zeros included (valid protobuf; ``SerializeToString`` would leave zeros out), so a message
decodes to exactly the values given.  The tests decode every packer's output with the message
classes and compare.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_D = 1  # wire type fixed64 (double)
_LEN = 2  # wire type length-delimited


def varint(n: int) -> bytes:
    """``n`` >= 0 as a protobuf varint."""
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def length_delimited(number: int, payload: bytes) -> bytes:
    """Field ``number`` (< 16) holding ``payload`` (a sub-message or a string)."""
    return bytes((number << 3 | _LEN,)) + varint(len(payload)) + payload


def timestamp_field(t_ns: int, number: int = 1) -> bytes:
    """A ``google.protobuf.Timestamp`` of ``t_ns`` [ns] >= 0 as field ``number``."""
    s, ns = divmod(t_ns, 1_000_000_000)
    body = (b"\x08" + varint(s) if s else b"") + (b"\x10" + varint(ns) if ns else b"")
    return length_delimited(number, body)


class Doubles:
    """The double fields ``numbers`` (each < 16) of a message, packed from their values in order."""

    def __init__(self, numbers: Sequence[int]) -> None:
        assert all(0 < k < 16 for k in numbers)
        self._tags = [k << 3 | _D for k in numbers]
        self._struct = struct.Struct("<" + "Bd" * len(numbers))

    def pack(self, values: Sequence[float]) -> bytes:
        return self._struct.pack(*[x for pair in zip(self._tags, values, strict=True) for x in pair])


# Vector3 {x=1, y=2, z=3} and Quaternion {x=1, y=2, z=3, w=4}: 27 and 36 bytes
_VEC_QUAT = struct.Struct("<BB BdBdBd BB BdBdBdBd")


def _vec_quat(vec_field: int, quat_field: int, t: Sequence[float], q: Sequence[float]) -> bytes:
    return _VEC_QUAT.pack(
        *(vec_field << 3 | _LEN, 27, 0x09, t[0], 0x11, t[1], 0x19, t[2]),
        *(quat_field << 3 | _LEN, 36, 0x09, q[0], 0x11, q[1], 0x19, q[2], 0x21, q[3]),
    )


def frame_transform(ts: bytes, frames: bytes, t: Sequence[float], q: Sequence[float]) -> bytes:
    """A ``foxglove.FrameTransform`` body: ``ts`` from :func:`timestamp_field`, ``frames`` the
    parent and child frame ids as :func:`length_delimited` fields 2 and 3, translation ``t`` [m]
    and rotation ``q`` (x, y, z, w)."""
    return ts + frames + _vec_quat(4, 5, t, q)


def pose_in_frame(ts: bytes, frame: bytes, t: Sequence[float], q: Sequence[float]) -> bytes:
    """A ``foxglove.PoseInFrame``: ``frame`` as :func:`length_delimited` field 2, pose (field 3)."""
    return ts + frame + length_delimited(3, _vec_quat(1, 2, t, q))
