"""Building ``MaggiController.fmu``: the tracking controller as a pythonfmu FMI 2.0 CS FMU.

Like the robot FMU, the slave (:mod:`maggibot.fmus.controller_slave`) and the modules it imports
relatively are bundled into the resources (as the package ``_maggictl_runtime``), checked to
use only the standard library and pythonfmu.  The commanded motion is tabulated at build time
(``resources/reference.json``, from :func:`maggibot.numerics.tracking.reference_for`), so the runtime
needs neither numpy nor scipy.

pythonfmu's modelDescription.xml is replaced by ours (:func:`model_description`): units and
descriptions on every variable, a DefaultExperiment (the reference's duration), exact
dependencies (no output feeds through from an input: the outputs change only in doStep) and
FMU state get/set/serialize.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import xml.etree.ElementTree as ET
from pathlib import Path

from .. import __version__
from ..core.params import REAL_NAMES
from ..core.variables import UNIT_DEFINITIONS
from ..numerics.manoeuvre import Manoeuvre
from ..numerics.tracking import reference_for
from .bundle import Bundle, build_pythonfmu, co_simulation_capabilities
from .controller_slave import VARIABLES, start_values
from .description import add_log_categories, add_unit_definitions

MODEL_NAME = "MaggiController"
RUNTIME_PACKAGE = "_maggictl_runtime"
SLAVE_MODULE = "maggicontroller_fmu"
CONTROLLER = Bundle(
    "fmus/controller_slave.py", MODEL_NAME, RUNTIME_PACKAGE, SLAVE_MODULE, f"{MODEL_NAME}.fmu"
)


CO_SIMULATION = co_simulation_capabilities(MODEL_NAME)
#: The controller's sample period in the DefaultExperiment [s].
DEFAULT_STEP = 0.01
_UNITS = {**UNIT_DEFINITIONS, "1/s": {"s": -1}, "1/m": {"m": -1}, "1/m2": {"m": -2}, "1/s2": {"s": -2}}


def model_description(guid: str, vrs: dict[str, int], stop_time: float) -> bytes:
    """modelDescription.xml of MaggiController.fmu; ``vrs``: pythonfmu's value references."""
    if list(vrs) != [v[0] for v in VARIABLES]:
        raise ValueError("pythonfmu registered other variables than controller_slave.VARIABLES")
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": MODEL_NAME,
            "guid": guid,
            "description": "Tracking controller for the Giergiel & Zylski robot (MaggiRobot.fmu): "
            "feed-forward + Kanayama outer loop + wheel-rate PI with torque limit and anti-windup",
            "author": "maggibot",
            "version": __version__,
            "license": "MIT",
            "generationTool": f"maggibot {__version__} (pythonfmu)",
            "generationDateAndTime": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    ET.SubElement(root, "CoSimulation", CO_SIMULATION)
    add_unit_definitions(root, {u for _, _, u, _ in VARIABLES if u}, _UNITS)
    add_log_categories(root)
    ET.SubElement(
        root,
        "DefaultExperiment",
        {"startTime": "0.0", "stopTime": repr(float(stop_time)), "stepSize": repr(DEFAULT_STEP)},
    )
    starts = start_values()
    mvs = ET.SubElement(root, "ModelVariables")
    for name, causality, unit, desc in VARIABLES:
        attrs: dict[str, str] = {
            "name": name,
            "valueReference": str(vrs[name]),
            "description": desc,
            "causality": causality,
        }
        if causality == "parameter":
            attrs.update(variability="fixed", initial="exact")
        elif causality == "input":
            attrs["variability"] = "continuous"
        else:
            attrs.update(variability="discrete", initial="calculated")
        sv = ET.SubElement(mvs, "ScalarVariable", attrs)
        if name == "rolling_model":
            ET.SubElement(sv, "Integer", {"min": "0", "max": "1", "start": str(starts[name])})
            continue
        type_attrs: dict[str, str] = {"unit": unit}
        if name == "M_max":
            type_attrs["min"] = "0.0"
        if name in starts:
            type_attrs["start"] = repr(float(starts[name]))
        ET.SubElement(sv, "Real", type_attrs)
    index = {v[0]: k + 1 for k, v in enumerate(VARIABLES)}
    # at initialization M1, M2 are the (limited) feed-forward torques of the model at the start
    # time, e_pos compares the measured xA, yA with the commanded pose; no output feeds through
    # from an input afterwards (CS outputs change only in doStep)
    model = " ".join(
        str(index[n]) for n in sorted((*REAL_NAMES, "rolling_model", "M_max"), key=index.__getitem__)
    )
    init_deps = {"M1": model, "M2": model, "e_pos": f"{index['xA']} {index['yA']}"}
    structure = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(structure, "Outputs")
    init = ET.SubElement(structure, "InitialUnknowns")
    for name, causality, _, _ in VARIABLES:
        if causality == "output":
            ET.SubElement(outs, "Unknown", {"index": str(index[name]), "dependencies": ""})
            ET.SubElement(
                init, "Unknown", {"index": str(index[name]), "dependencies": init_deps.get(name, "")}
            )
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def build_controller_fmu(
    out_dir: Path = Path("build"), manoeuvre: Manoeuvre | None = None, dt: float = 0.005
) -> Path:
    """Build ``<out_dir>/MaggiController.fmu`` for ``manoeuvre`` (default: the paper's)."""
    man = manoeuvre or Manoeuvre()
    ref = reference_for(man, dt)
    table = {c: ref.cols[i - 1] if i else ref.t for i, c in enumerate(ref.COLUMNS)}
    info = {"manoeuvre": dataclasses.asdict(man), "dt": dt}

    def describe(md: ET.Element) -> bytes:
        vrs = {sv.attrib["name"]: int(sv.attrib["valueReference"]) for sv in md.iter("ScalarVariable")}
        return model_description(md.attrib["guid"], vrs, ref.t[-1])

    resources = {"reference.json": json.dumps({"table": table, "info": info})}
    return build_pythonfmu(CONTROLLER, out_dir, describe, resources)
