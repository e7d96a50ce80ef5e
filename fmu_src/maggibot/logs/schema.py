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
    """One double field of an own message; ``number`` is its protobuf field number (the wire
    format: never renumber or reuse one; a new field takes the next free number)."""

    number: int
    name: str
    unit: str
    description: str


def _var(number: int, name: str) -> Field:
    v = BY_NAME[name]
    return Field(number, name, v.unit, v.description)


#: Field number of ``timestamp`` in every message.
TIMESTAMP_NUMBER = 1

#: message name -> (doc, fields); every message also has ``timestamp`` (field 1).
MESSAGES: dict[str, tuple[str, tuple[Field, ...]]] = {
    "RobotState": (
        "Pose, speeds and wheel motion of the robot at one instant.",
        (
            _var(2, "xA"),
            _var(3, "yA"),
            _var(4, "beta"),
            _var(5, "vA"),
            _var(6, "beta_dot"),
            _var(7, "alpha1"),
            _var(8, "alpha2"),
            _var(9, "alpha1_dot"),
            _var(10, "alpha2_dot"),
            _var(11, "alpha1_ddot"),
            _var(12, "alpha2_ddot"),
        ),
    ),
    "Torques": (
        "Driving torques applied over the step that starts at timestamp.",
        (_var(2, "M1"), _var(3, "M2")),
    ),
    "ContactForces": (
        "Forces of the road on the robot (the constraint multipliers) and the friction they need.",
        (
            _var(2, "T_P"),
            _var(3, "T_10"),
            _var(4, "T_20"),
            _var(5, "lambda1"),
            _var(6, "lambda2"),
            _var(7, "mu_req1"),
            _var(8, "mu_req2"),
            _var(9, "slip_margin1"),
            _var(10, "slip_margin2"),
        ),
    ),
    "Energy": (
        "Kinetic energy and power flows.",
        (
            _var(2, "E"),
            Field(3, "input_power", "W", "mechanical power of both drives, M1 alpha1_dot + M2 alpha2_dot"),
            Field(
                4,
                "rolling_loss_power",
                "W",
                "power dissipated by rolling resistance, R1 alpha1_dot + R2 alpha2_dot",
            ),
        ),
    ),
}


def _check_numbers() -> None:
    for name, (_, flds) in MESSAGES.items():
        numbers = [TIMESTAMP_NUMBER, *(f.number for f in flds)]
        if len(set(numbers)) != len(numbers) or min(numbers) < 1:
            raise ValueError(f"log schema {name}: field numbers {numbers} must be distinct and >= 1")


_check_numbers()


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
            number=TIMESTAMP_NUMBER,
            label=F.LABEL_OPTIONAL,
            type=F.TYPE_MESSAGE,
            type_name=".google.protobuf.Timestamp",
            json_name="timestamp",
        )
        for f in flds:
            msg.field.add(
                name=f.name, number=f.number, label=F.LABEL_OPTIONAL, type=F.TYPE_DOUBLE, json_name=f.name
            )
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
            f"  google.protobuf.Timestamp timestamp = {TIMESTAMP_NUMBER};",
        ]
        for f in flds:
            unit = f" [{f.unit}]" if f.unit else ""
            lines.append(f"  // {f.description}{unit}")
            lines.append(f"  double {f.name} = {f.number};")
        lines.append("}")
    return "\n".join(lines) + "\n"
