"""Protobuf field numbers are pinned in the schema table, not taken from positions."""

from __future__ import annotations

import dataclasses

from maggibot.logs import schema


def test_descriptors_use_the_pinned_numbers() -> None:
    for name, (_, fields) in schema.MESSAGES.items():
        desc = getattr(schema, name).DESCRIPTOR
        assert desc.fields_by_name["timestamp"].number == schema.TIMESTAMP_NUMBER
        assert {f.name: f.number for f in fields} == {
            f.name: f.number for f in desc.fields if f.name != "timestamp"
        }


def test_reordering_the_table_keeps_the_wire_format(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    before = schema.file_descriptor()
    flipped = {k: (doc, tuple(reversed(flds))) for k, (doc, flds) in schema.MESSAGES.items()}
    monkeypatch.setattr(schema, "MESSAGES", flipped)
    after = schema.file_descriptor()
    for m0, m1 in zip(before.message_type, after.message_type, strict=True):
        assert {f.name: f.number for f in m0.field} == {f.name: f.number for f in m1.field}


def test_a_clashing_number_is_refused(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    doc, flds = schema.MESSAGES["Torques"]
    clash = (flds[0], dataclasses.replace(flds[1], number=flds[0].number))
    monkeypatch.setattr(schema, "MESSAGES", {**schema.MESSAGES, "Torques": (doc, clash)})
    try:
        schema._check_numbers()
    except ValueError as exc:
        assert "Torques" in str(exc)
    else:
        raise AssertionError("a clashing field number was accepted")
