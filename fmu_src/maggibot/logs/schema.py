"""The log's own protobuf messages: flat numeric series a Foxglove Plot panel addresses directly.

Every field carries the contract name of :mod:`maggibot.core.variables` (``/robot/state.xA``,
``/robot/contact_forces.T_P`` ...), so one name means one thing in the FMU, the model and the log.

**How the messages are built.**  The descriptors are constructed at run time with protobuf's
``descriptor_pb2`` from the table :data:`MESSAGES` (names, units and descriptions come from the
variable contract), and the message classes come from ``message_factory``.  No generated code
is committed and no ``protoc`` runs at build time: the fields cannot drift from the contract,
and the install needs nothing beyond the ``protobuf`` runtime that ``mcap-protobuf-support``
already requires.  The human-readable ``.proto`` (``maggibot/proto/maggibot.proto``, with units
as comments) is *generated* from the same table by :func:`proto_source`; a test keeps the
committed copy equal to it.  In the MCAP file each schema is a serialized
``FileDescriptorSet`` (schema encoding ``protobuf``), as Foxglove and
``mcap_protobuf.decoder`` expect.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

from ..core.variables import BY_NAME

PACKAGE = "maggibot"
FILE_NAME = "maggibot/robot.proto"
#: The committed, generated copy of the schema (documentation; see :func:`proto_source`).
PROTO_PATH = Path(__file__).resolve().parent.parent / "proto" / "maggibot.proto"


@dataclass(frozen=True)
class Field:
    name: str
    unit: str
    description: str


def _var(name: str) -> Field:
    v = BY_NAME[name]
    return Field(name, v.unit, v.description)


#: message name -> (doc, fields); every message also has ``timestamp`` (field 1).
MESSAGES: dict[str, tuple[str, tuple[Field, ...]]] = {
    "RobotState": (
        "Pose, speeds and wheel motion of the robot at one instant.",
        tuple(
            _var(n)
            for n in (
                "xA",
                "yA",
                "beta",
                "vA",
                "beta_dot",
                "alpha1",
                "alpha2",
                "alpha1_dot",
                "alpha2_dot",
                "alpha1_ddot",
                "alpha2_ddot",
            )
        ),
    ),
    "Torques": ("Driving torques applied over the step that starts at timestamp.", (_var("M1"), _var("M2"))),
    "ContactForces": (
        "Forces of the road on the robot (the constraint multipliers) and the friction they need.",
        # new fields go last: field numbers follow the order (never renumber)
        tuple(
            _var(n)
            for n in (
                "T_P",
                "T_10",
                "T_20",
                "lambda1",
                "lambda2",
                "mu_req1",
                "mu_req2",
                "slip_margin1",
                "slip_margin2",
            )
        ),
    ),
    "Energy": (
        "Kinetic energy and power flows.",
        (
            _var("E"),
            Field("input_power", "W", "mechanical power of both drives, M1 alpha1_dot + M2 alpha2_dot"),
            Field(
                "rolling_loss_power",
                "W",
                "power dissipated by rolling resistance, R1 alpha1_dot + R2 alpha2_dot",
            ),
        ),
    ),
}


def file_descriptor() -> descriptor_pb2.FileDescriptorProto:
    """The FileDescriptorProto of all own messages (proto3, depends on google.protobuf.Timestamp)."""
    fdp = descriptor_pb2.FileDescriptorProto(
        name=FILE_NAME,
        package=PACKAGE,
        syntax="proto3",
        dependency=[timestamp_pb2.DESCRIPTOR.name],
    )
    F = descriptor_pb2.FieldDescriptorProto
    for name, (_, flds) in MESSAGES.items():
        msg = fdp.message_type.add(name=name)
        msg.field.add(
            name="timestamp",
            number=1,
            label=F.LABEL_OPTIONAL,
            type=F.TYPE_MESSAGE,
            type_name=".google.protobuf.Timestamp",
            json_name="timestamp",
        )
        for k, f in enumerate(flds, start=2):
            msg.field.add(name=f.name, number=k, label=F.LABEL_OPTIONAL, type=F.TYPE_DOUBLE, json_name=f.name)
    return fdp


def _classes() -> dict[str, Any]:
    pool = descriptor_pool.Default()
    try:
        pool.FindFileByName(FILE_NAME)
    except KeyError:
        pool.AddSerializedFile(file_descriptor().SerializeToString())
    return {
        name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{name}"))
        for name in MESSAGES
    }


_CLASSES = _classes()
RobotState: Any = _CLASSES["RobotState"]
Torques: Any = _CLASSES["Torques"]
ContactForces: Any = _CLASSES["ContactForces"]
Energy: Any = _CLASSES["Energy"]


def field_names(message: str) -> tuple[str, ...]:
    """The numeric fields of an own message, in order (without ``timestamp``)."""
    return tuple(f.name for f in MESSAGES[message][1])


def proto_source() -> str:
    """The .proto text of the own messages, with units and descriptions as comments."""
    lines = [
        "// Generated by maggibot.logs.schema.proto_source(); do not edit by hand.",
        "// The numeric series of maggibot's MCAP logs; field names are the FMU variable names.",
        'syntax = "proto3";',
        "",
        f"package {PACKAGE};",
        "",
        'import "google/protobuf/timestamp.proto";',
    ]
    for name, (doc, flds) in MESSAGES.items():
        lines += [
            "",
            f"// {doc}",
            f"message {name} {{",
            "  // simulation time",
            "  google.protobuf.Timestamp timestamp = 1;",
        ]
        for k, f in enumerate(flds, start=2):
            unit = f" [{f.unit}]" if f.unit else ""
            lines.append(f"  // {f.description}{unit}")
            lines.append(f"  double {f.name} = {k};")
        lines.append("}")
    return "\n".join(lines) + "\n"
