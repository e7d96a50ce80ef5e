"""The robot drawn for Foxglove's 3D panel: frames, body, wheels, castor and paths.

Frames (REP-103/105, metres, z up): ``world`` (the road, z = 0 on the ground) ->
``base_link`` (axle midpoint A at axle height r, x forward, y left) -> ``wheel_1`` (RIGHT wheel,
at y = -l1) and ``wheel_2`` (LEFT wheel, at y = +l1), each turned about its y axis (the axle) by
alpha1, alpha2 (positive rolls forward).

The drawing uses the model's dimensions: wheel radius r, half track l1, the frame's centre of
mass l2 behind A (red dot), and the castor wheel 3 at the paper's l = 0.217 m behind A (the
paper gives no other dimension; the castor's radius and the plate's thickness are drawn, not
modelled: wheel 3 has no mass in the model).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

from ..core.params import Params

WORLD = "world"
BASE = "base_link"
WHEEL_FRAMES = ("wheel_1", "wheel_2")

#: Paper's l: distance from A back to the castor wheel 3 [m] (drawing only).
CASTOR_DISTANCE = 0.217
CASTOR_RADIUS = 0.025  # [m], drawn
WHEEL_WIDTH = 0.03  # [m], drawn
PLATE_THICKNESS = 0.03  # [m], drawn

_BODY = Color(r=0.20, g=0.42, b=0.75, a=1.0)
_TYRE = Color(r=0.12, g=0.12, b=0.12, a=1.0)
_SPOKE = Color(r=1.00, g=0.55, b=0.05, a=1.0)
_CASTOR = Color(r=0.55, g=0.55, b=0.55, a=1.0)
_COM = Color(r=0.90, g=0.10, b=0.10, a=1.0)
_TEXT = Color(r=1.0, g=1.0, b=1.0, a=1.0)
_DRIVEN = Color(r=0.10, g=0.80, b=0.25, a=1.0)
_COMMANDED = Color(r=0.95, g=0.85, b=0.20, a=1.0)
#: Paths on the ground: the driven one as a band, the commanded one narrower.  Lichtblick draws
#: scene lines as transparent without depth writes, so which of two overlapping lines is on top
#: depends on the camera, not on their heights: with the commanded line the wider one, the
#: driven path vanished under it in the layout's camera.  Now whichever is on top, the driven
#: band shows (around a thin commanded line, or over it).  The heights (6 mm apart) still keep
#: depth-testing viewers from flickering.  The points carry no z (the height is the line's
#: pose; proto3 leaves the zeros out).
DRIVEN_HEIGHT, DRIVEN_WIDTH = 0.008, 0.02  # [m]
COMMANDED_HEIGHT, COMMANDED_WIDTH = 0.002, 0.012  # [m]

PATH_TOPIC = "/robot/path"
RECENT_PATH_TOPIC = "/robot/path/recent"
DRIVEN_ID, COMMANDED_ID = "driven_path", "commanded_path"
#: Seconds of simulation time between updates of the driven path.
PATH_PERIOD = 0.5
#: Seconds of simulation time between keyframes (the whole path on ``/robot/path``).
KEYFRAME_PERIOD = 5.0
#: A keyframe comes sooner once the recent part holds this many points (bounds its messages).
RECENT_MAX_POINTS = 500
#: Least distance between stored points of the driven path [m].
PATH_RESOLUTION = 0.005


def yaw_quaternion(angle: float) -> Quaternion:
    """Rotation by ``angle`` [rad] about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * angle), w=math.cos(0.5 * angle))


def pitch_quaternion(angle: float) -> Quaternion:
    """Rotation by ``angle`` [rad] about y (a wheel's spin about its axle)."""
    return Quaternion(x=0.0, y=math.sin(0.5 * angle), z=0.0, w=math.cos(0.5 * angle))


def _ts(msg: object, t_ns: int) -> None:
    msg.timestamp.FromNanoseconds(t_ns)  # type: ignore[attr-defined]


def frame_transforms(
    p: Params, t_ns: int, xA: float, yA: float, beta: float, alpha1: float, alpha2: float
) -> FrameTransforms:
    """``/tf``: world -> base_link -> wheel_1, wheel_2 at one instant."""
    msg = FrameTransforms()
    tf = msg.transforms.add()
    _ts(tf, t_ns)
    tf.parent_frame_id = WORLD
    tf.child_frame_id = BASE
    tf.translation.x, tf.translation.y, tf.translation.z = xA, yA, p.r
    tf.rotation.CopyFrom(yaw_quaternion(beta))
    for child, y, angle in ((WHEEL_FRAMES[0], -p.l1, alpha1), (WHEEL_FRAMES[1], p.l1, alpha2)):
        w: FrameTransform = msg.transforms.add()
        _ts(w, t_ns)
        w.parent_frame_id = BASE
        w.child_frame_id = child
        w.translation.y = y
        w.rotation.CopyFrom(pitch_quaternion(angle))
    return msg


def pose_in_frame(p: Params, t_ns: int, xA: float, yA: float, beta: float) -> PoseInFrame:
    """``/robot/pose``: base_link's pose in ``world``."""
    msg = PoseInFrame(frame_id=WORLD)
    _ts(msg, t_ns)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = xA, yA, p.r
    msg.pose.orientation.CopyFrom(yaw_quaternion(beta))
    return msg


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q: Quaternion | None = None) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=q or Quaternion(w=1.0))


def _entity(t_ns: int, frame: str, id_: str) -> SceneEntity:
    e = SceneEntity(frame_id=frame, id=id_, frame_locked=True)
    _ts(e, t_ns)
    return e


def robot_scene(p: Params, t_ns: int) -> SceneUpdate:
    """``/robot/scene``: body, castor and two wheels with a spoke each, to the model's dimensions."""
    msg = SceneUpdate()
    body = _entity(t_ns, BASE, "body")
    rear = CASTOR_DISTANCE + CASTOR_RADIUS + 0.02
    front = 0.06
    width = max(2.0 * p.l1 - WHEEL_WIDTH - 0.02, 0.2 * p.l1)
    body.cubes.append(
        CubePrimitive(
            pose=_pose(x=0.5 * (front - rear)),
            size=Vector3(x=front + rear, y=width, z=PLATE_THICKNESS),
            color=_BODY,
        )
    )
    body.spheres.append(
        SpherePrimitive(
            pose=_pose(x=-p.l2, z=0.5 * PLATE_THICKNESS), size=Vector3(x=0.03, y=0.03, z=0.03), color=_COM
        )
    )
    stem = max(p.r - CASTOR_RADIUS, 0.0)
    body.cylinders.append(
        CylinderPrimitive(
            pose=_pose(x=-CASTOR_DISTANCE, z=-0.5 * stem),
            size=Vector3(x=0.012, y=0.012, z=stem),
            bottom_scale=1.0,
            top_scale=1.0,
            color=_CASTOR,
        )
    )
    body.spheres.append(
        SpherePrimitive(
            pose=_pose(x=-CASTOR_DISTANCE, z=-p.r + CASTOR_RADIUS),
            size=Vector3(x=2 * CASTOR_RADIUS, y=2 * CASTOR_RADIUS, z=2 * CASTOR_RADIUS),
            color=_CASTOR,
        )
    )
    msg.entities.append(body)
    axle = Quaternion(x=math.sin(math.pi / 4), y=0.0, z=0.0, w=math.cos(math.pi / 4))  # cylinder z -> y
    for frame, label in zip(WHEEL_FRAMES, ("wheel 1 (right)", "wheel 2 (left)"), strict=True):
        w = _entity(t_ns, frame, frame)
        w.cylinders.append(
            CylinderPrimitive(
                pose=_pose(q=axle),
                size=Vector3(x=2 * p.r, y=2 * p.r, z=WHEEL_WIDTH),
                bottom_scale=1.0,
                top_scale=1.0,
                color=_TYRE,
            )
        )
        w.cubes.append(
            CubePrimitive(
                pose=_pose(x=0.475 * p.r),
                size=Vector3(x=0.95 * p.r, y=WHEEL_WIDTH + 0.004, z=0.2 * p.r),
                color=_SPOKE,
            )
        )
        msg.entities.append(w)
        text = _entity(t_ns, BASE, f"{frame}_label")
        side = -1.0 if frame == WHEEL_FRAMES[0] else 1.0
        # outside the wheel and low, clear of the base_link frame label at A
        text.texts.append(
            TextPrimitive(
                pose=_pose(y=side * (p.l1 + WHEEL_WIDTH + 0.06), z=-0.5 * p.r),
                billboard=True,
                font_size=12.0,
                scale_invariant=True,
                color=_TEXT,
                text=label,
            )
        )
        msg.entities.append(text)
    return msg


def _line(
    t_ns: int, id_: str, points: Sequence[tuple[float, float]], color: Color, z: float, width: float
) -> SceneEntity:
    """A line strip through ``points`` [m] on the ground, lifted by ``z`` [m], ``width`` [m] wide."""
    e = _entity(t_ns, WORLD, id_)
    line = LinePrimitive(
        type=LinePrimitive.LINE_STRIP, pose=_pose(z=z), thickness=width, scale_invariant=False, color=color
    )
    line.points.extend(Point3(x=x, y=y) for x, y in points)
    e.lines.append(line)
    return e


def _set_stamp(stamp: Any, t_ns: int) -> None:
    stamp.seconds, stamp.nanos = divmod(t_ns, 1_000_000_000)


class FrameWriter:
    """``/tf`` and ``/robot/pose`` for a run, as reused messages (the per-sample hot path).

    Same content as :func:`frame_transforms` and :func:`pose_in_frame`, without building new
    message objects every sample.
    """

    def __init__(self, p: Params) -> None:
        self.tf = frame_transforms(p, 0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.pose = pose_in_frame(p, 0, 0.0, 0.0, 0.0)
        self._base, self._w1, self._w2 = self.tf.transforms

    def update(
        self, t_ns: int, xA: float, yA: float, beta: float, alpha1: float, alpha2: float
    ) -> tuple[bytes, bytes]:
        """Serialized (FrameTransforms, PoseInFrame) at ``t_ns``."""
        s, ns = divmod(t_ns, 1_000_000_000)
        b, w1, w2 = self._base, self._w1, self._w2
        for m in (b.timestamp, w1.timestamp, w2.timestamp, self.pose.timestamp):
            m.seconds = s
            m.nanos = ns
        qz, qw = math.sin(0.5 * beta), math.cos(0.5 * beta)
        tr, q = b.translation, b.rotation
        tr.x = xA
        tr.y = yA
        q.z = qz
        q.w = qw
        q = w1.rotation
        q.y = math.sin(0.5 * alpha1)
        q.w = math.cos(0.5 * alpha1)
        q = w2.rotation
        q.y = math.sin(0.5 * alpha2)
        q.w = math.cos(0.5 * alpha2)
        pose = self.pose.pose
        pose.position.x = xA
        pose.position.y = yA
        pose.orientation.z = qz
        pose.orientation.w = qw
        return self.tf.SerializeToString(), self.pose.SerializeToString()


class PathWriter:
    """The driven path of a run in pieces that a seek in the apps still draws whole.

    After a seek the apps draw only the latest message of each topic, and re-sending the whole
    path every update makes the file grow with the square of the run's length.  So the driven
    path is split in two topics that together always hold all of it:

    * ``/robot/path``: a keyframe, the whole driven path up to its time, with the commanded path;
      every :data:`KEYFRAME_PERIOD` s (sooner once the recent part has
      :data:`RECENT_MAX_POINTS` points) and at the end of the run;
    * ``/robot/path/recent``: the driven path from the last keyframe's end to now, every
      :data:`PATH_PERIOD` s; at a keyframe it deletes its entity (the keyframe holds it now).

    Points closer than :data:`PATH_RESOLUTION` to the last stored one are not stored; past
    ``max_points`` every other point of the keyframe's part is dropped (its ends kept).
    """

    def __init__(self, commanded: Sequence[tuple[float, float]] | None, max_points: int = 4000) -> None:
        self.max_points = max_points
        self.kept: list[tuple[float, float]] = []  # up to the last keyframe
        self.recent: list[tuple[float, float]] = []  # since the last keyframe
        self.commanded = (
            _line(0, COMMANDED_ID, commanded, _COMMANDED, COMMANDED_HEIGHT, COMMANDED_WIDTH)
            if commanded and len(commanded) >= 2
            else None
        )
        self.next_update = -math.inf
        self.next_keyframe = -math.inf
        self._recent_drawn = False

    def request_keyframe(self) -> None:
        """Make the next :meth:`update` a keyframe (e.g. a viewer just joined a live run)."""
        self.next_update = self.next_keyframe = -math.inf

    def _last(self) -> tuple[float, float] | None:
        if self.recent:
            return self.recent[-1]
        return self.kept[-1] if self.kept else None

    def add(self, x: float, y: float) -> None:
        """Store the point (x, y) [m] if it is PATH_RESOLUTION or more from the last stored one."""
        last = self._last()
        if last is None or (x - last[0]) ** 2 + (y - last[1]) ** 2 >= PATH_RESOLUTION**2:
            self.recent.append((x, y))

    def update(self, t: float, t_ns: int, x: float, y: float) -> list[tuple[str, bytes]]:
        """The (topic, serialized SceneUpdate) messages due at ``t`` [s], the path ending at (x, y).

        ``t_ns``: their timestamp [ns].  Nothing is due before the next update time, and nothing
        is sent while there is nothing to draw (no path of one point and no commanded path).
        """
        if t < self.next_update:
            return []
        return self._messages(t, t_ns, x, y, final=False)

    def finish(self, t_ns: int, x: float, y: float) -> list[tuple[str, bytes]]:
        """The last keyframe, at the end of the run [ns], the path ending at (x, y) [m]."""
        return self._messages(t_ns * 1e-9, t_ns, x, y, final=True)

    def _messages(self, t: float, t_ns: int, x: float, y: float, final: bool) -> list[tuple[str, bytes]]:
        self.next_update = t + PATH_PERIOD
        if self._last() != (x, y):
            self.recent.append((x, y))  # every update's end point is kept exactly
        out: list[tuple[str, bytes]] = []
        if final or t >= self.next_keyframe or len(self.recent) >= RECENT_MAX_POINTS:
            self.next_keyframe = t + KEYFRAME_PERIOD
            self.kept.extend(self.recent)
            self.recent.clear()
            if len(self.kept) > self.max_points:
                self.kept = [*self.kept[:-1:2], self.kept[-1]]
            key = SceneUpdate()
            if len(self.kept) >= 2:
                key.entities.append(_line(t_ns, DRIVEN_ID, self.kept, _DRIVEN, DRIVEN_HEIGHT, DRIVEN_WIDTH))
            if self.commanded is not None:
                _set_stamp(self.commanded.timestamp, t_ns)
                key.entities.append(self.commanded)
            if key.entities:
                out.append((PATH_TOPIC, key.SerializeToString()))
            if self._recent_drawn:
                gone = SceneUpdate()
                d = gone.deletions.add(type=SceneEntityDeletion.MATCHING_ID, id=DRIVEN_ID)
                _set_stamp(d.timestamp, t_ns)
                out.append((RECENT_PATH_TOPIC, gone.SerializeToString()))
                self._recent_drawn = False
        else:
            points = self.kept[-1:] + self.recent
            if len(points) >= 2:
                msg = SceneUpdate()
                msg.entities.append(_line(t_ns, DRIVEN_ID, points, _DRIVEN, DRIVEN_HEIGHT, DRIVEN_WIDTH))
                out.append((RECENT_PATH_TOPIC, msg.SerializeToString()))
                self._recent_drawn = True
        return out
