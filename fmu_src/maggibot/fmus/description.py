"""modelDescription.xml of the FMUs, generated from the variable table :mod:`maggibot.core.variables`.

pythonfmu writes no units, UnitDefinitions or InitialUnknowns; this writes the whole file,
so the Python FMU and the native FMU describe the same variables the same way.
"""

from __future__ import annotations

import datetime
import xml.etree.ElementTree as ET
from collections.abc import Mapping

from .. import __version__
from ..core.variables import DEFAULT_STEP, DEFAULT_STOP_TIME, UNIT_DEFINITIONS, VARIABLES

MODEL_NAME = "MaggiRobot"
DESCRIPTION = (
    "Two-wheeled mobile robot of Giergiel & Zylski (Maggi's equations): wheel torques M1, M2 in; "
    "pose, wheel rates, contact forces and kinetic energy out"
)

#: Outputs that feed through directly from the torques M1, M2 (the others depend on the state only).
FEEDTHROUGH = (
    "alpha1_ddot",
    "alpha2_ddot",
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


def _fmt(value: float | int) -> str:
    return str(value) if isinstance(value, int) else repr(float(value))


def model_description(
    guid: str,
    *,
    co_simulation: Mapping[str, str] | None = None,
    model_exchange: Mapping[str, str] | None = None,
    generation_tool: str = f"maggibot {__version__} (pythonfmu)",
) -> bytes:
    """The modelDescription.xml bytes (UTF-8) for ``guid``.

    ``co_simulation`` / ``model_exchange``: attributes of the CoSimulation / ModelExchange
    elements (at least ``modelIdentifier``); at least one must be given.
    """
    if co_simulation is None and model_exchange is None:
        raise ValueError("an FMU needs a CoSimulation or a ModelExchange interface")
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": MODEL_NAME,
            "guid": guid,
            "description": DESCRIPTION,
            "author": "maggibot",
            "version": __version__,
            "license": "MIT",
            "generationTool": generation_tool,
            "generationDateAndTime": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    if model_exchange is not None:
        ET.SubElement(root, "ModelExchange", dict(model_exchange))
    if co_simulation is not None:
        ET.SubElement(root, "CoSimulation", dict(co_simulation))
    units = ET.SubElement(root, "UnitDefinitions")
    used = {v.unit for v in VARIABLES if v.unit}
    missing = used - set(UNIT_DEFINITIONS)
    if missing:
        raise ValueError(f"units without a definition: {', '.join(sorted(missing))}")
    for name in sorted(used):
        unit = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNIT_DEFINITIONS[name].items()})
    cats = ET.SubElement(root, "LogCategories")
    for name, text in (
        ("logStatusWarning", "messages with status fmi2Warning"),
        ("logStatusDiscard", "messages with status fmi2Discard"),
        ("logStatusError", "messages with status fmi2Error"),
        ("logStatusFatal", "messages with status fmi2Fatal"),
        ("logAll", "all messages"),
    ):
        ET.SubElement(cats, "Category", {"name": name, "description": text})
    ET.SubElement(
        root,
        "DefaultExperiment",
        {"startTime": "0.0", "stopTime": _fmt(DEFAULT_STOP_TIME), "stepSize": _fmt(DEFAULT_STEP)},
    )
    mvs = ET.SubElement(root, "ModelVariables")
    for v in VARIABLES:
        attrs = {
            "name": v.name,
            "valueReference": str(v.vr),
            "description": v.description,
            "causality": v.causality,
        }
        if v.causality == "parameter":
            attrs.update(variability="fixed", initial="exact")
        else:
            attrs["variability"] = "discrete" if v.type == "Integer" else "continuous"
        sv = ET.SubElement(mvs, "ScalarVariable", attrs)
        type_attrs: dict[str, str] = {}
        if v.type == "Real":
            if not v.unit:
                raise ValueError(f"Real variable {v.name} has no unit")
            type_attrs["unit"] = v.unit
        if v.name == "rolling_model":
            type_attrs.update(min="0", max="1")
        if v.start is not None:
            type_attrs["start"] = _fmt(v.start)
        ET.SubElement(sv, v.type, type_attrs)
    index = {v.name: k + 1 for k, v in enumerate(VARIABLES)}  # 1-based, as FMI counts
    inputs = " ".join(str(index[v.name]) for v in VARIABLES if v.causality == "input")
    structure = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(structure, "Outputs")
    init = ET.SubElement(structure, "InitialUnknowns")
    for v in VARIABLES:
        if v.causality == "output":
            deps = inputs if v.name in FEEDTHROUGH else ""
            ET.SubElement(outs, "Unknown", {"index": str(index[v.name]), "dependencies": deps})
            ET.SubElement(init, "Unknown", {"index": str(index[v.name])})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
