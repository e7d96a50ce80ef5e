"""The tracking example as an SSP (System Structure and Parameterization 1.0) package.

``tracking.ssp`` is a zip with ``SystemStructure.ssd`` (two components, ``controller`` =
MaggiController.fmu and ``robot`` = MaggiRobotNative.fmu or MaggiRobot.fmu, wired by signal
name), ``resources/*.fmu`` and one parameter set per component, bound on that component
(``resources/controller.ssv``: the controller's, mismatched, model and gains;
``resources/robot.ssv``: the robot's parameters and initial offset), where every SSP reader
looks: libcosim reads bindings only inside ``ssd:Component``, OMSimulator applies them to the
component's parameter connectors.  The step size is in the annotations OMSimulator
(``org.openmodelica``: a weakly coupled system with a fixed-step master) and the Open Simulation
Platform (``com.opensimulationplatform``: ``osp:FixedStepAlgorithm``) read.  The XML is built
with ElementTree and :func:`validate` checks it against the SSP schemas fmpy ships.  fmpy's
master (:func:`fmpy.ssp.simulation.simulate_ssp`) does not apply SSD parameter bindings itself;
:func:`simulate` reads the SSVs and passes them.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.control_law import MEASURED, REFERENCE_OUTPUTS, TORQUES, Gains
from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES
from ..core.params import UNITS, Params
from ..core.variables import start_values

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: the prefixes readers match literally (libcosim's parser looks for "ssd:", "ssv:", "osp:" ...)
_PREFIXES = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "oms": OMS_NS, "osp": OSP_NS}
for _prefix, _uri in _PREFIXES.items():
    ET.register_namespace(_prefix, _uri)
#: robot output -> controller input, and controller output -> robot input (same names;
#: core.control_law's signal table).
TO_CONTROLLER = MEASURED
TO_ROBOT = TORQUES
CONTROLLER_EXTRA_OUTPUTS = REFERENCE_OUTPUTS
#: each component's parameter set, bound on the component
SSV_NAMES = {"controller": "resources/controller.ssv", "robot": "resources/robot.ssv"}
FMU_TYPE = "application/x-fmu-sharedlibrary"


class SSPError(MaggibotError, ValueError):
    """An SSP package that does not validate against the SSP schemas (the message says where)."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{_PREFIXES[prefix]}}}{tag}"


def _connector(parent: ET.Element, name: str, kind: str, type_: str = "Real") -> None:
    c = ET.SubElement(parent, _q("ssd", "Connector"), {"name": name, "kind": kind})
    ET.SubElement(c, _q("ssc", type_))


def _component(
    elements: ET.Element, name: str, source: str, inputs: Sequence[str], outputs: Sequence[str],
    parameters: dict[str, float | int],
) -> None:  # fmt: skip
    comp = ET.SubElement(elements, _q("ssd", "Component"), {"name": name, "type": FMU_TYPE, "source": source})
    conns = ET.SubElement(comp, _q("ssd", "Connectors"))
    for n in inputs:
        _connector(conns, n, "input")
    for n in outputs:
        _connector(conns, n, "output")
    for n, v in parameters.items():
        _connector(conns, n, "parameter", "Integer" if isinstance(v, int) else "Real")
    binding = ET.SubElement(
        ET.SubElement(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding")
    )
    binding.set("source", SSV_NAMES[name])


def _ssd(
    robot_src: str, stop_time: float, step: float, ctl: dict[str, float | int], rob: dict[str, float | int]
) -> bytes:
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": "tracking"})
    system = ET.SubElement(
        root,
        _q("ssd", "System"),
        {"name": "tracking", "description": "MaggiController tracking the paper's manoeuvre with MaggiRobot"},
    )
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    _component(
        elements, "controller", "resources/MaggiController.fmu", TO_CONTROLLER,
        (*TO_ROBOT, *CONTROLLER_EXTRA_OUTPUTS), ctl,
    )  # fmt: skip
    _component(elements, "robot", f"resources/{robot_src}", TO_ROBOT, TO_CONTROLLER, rob)
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for a, b, names in (("robot", "controller", TO_CONTROLLER), ("controller", "robot", TO_ROBOT)):
        for n in names:
            ET.SubElement(
                connections,
                _q("ssd", "Connection"),
                {"startElement": a, "startConnector": n, "endElement": b, "endConnector": n},
            )
    # OMSimulator: a weakly coupled system with its fixed-step master and step size
    ann = ET.SubElement(ET.SubElement(system, _q("ssd", "Annotations")), _q("ssc", "Annotation"))
    ann.set("type", "org.openmodelica")
    info = ET.SubElement(ET.SubElement(ann, _q("oms", "Annotations")), _q("oms", "SimulationInformation"))
    ET.SubElement(info, _q("oms", "FixedStepMaster"), {"description": "oms-ma", "stepSize": repr(step)})
    exp = ET.SubElement(
        root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(stop_time)}
    )
    anns = ET.SubElement(exp, _q("ssd", "Annotations"))
    # the Open Simulation Platform (libcosim): the master algorithm and its base step
    osp = ET.SubElement(anns, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    algorithm = ET.SubElement(osp, _q("osp", "Algorithm"))
    ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(step)})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _ssv(name: str, values: dict[str, float | int]) -> bytes:
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    for n, v in values.items():
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": n})
        if isinstance(v, int):
            ET.SubElement(p, _q("ssv", "Integer"), {"value": str(v)})
        else:
            ET.SubElement(p, _q("ssv", "Real"), {"value": repr(float(v))})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _parameter_values(
    plant: Params, model: Params, gains: Gains, x0: Sequence[float]
) -> tuple[dict[str, float | int], dict[str, float | int]]:
    """(controller's, robot's) parameter values by FMU variable name."""
    robot = start_values(plant, x0)
    ctl = start_values(model)
    ctl.update({k: float(v) for k, v in dataclasses.asdict(gains).items()})
    return ctl, robot


def _schema_dir() -> Path:
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).resolve().parent / "schema"


def validate(ssp: Path) -> list[str]:
    """Problems of the package's SSD and SSVs against the SSP 1.0 schemas fmpy ships ([] = valid)."""
    from lxml import etree

    problems: list[str] = []
    schemas = {
        "SystemStructureDescription.xsd": ["SystemStructure.ssd"],
        "SystemStructureParameterValues.xsd": sorted(SSV_NAMES.values()),
    }
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        for xsd, members in schemas.items():
            schema = etree.XMLSchema(file=str(_schema_dir() / xsd))
            for member in members:
                if member not in names:
                    problems.append(f"{member}: missing")
                    continue
                doc = etree.fromstring(z.read(member))
                if not schema.validate(doc):
                    problems += [f"{member}:{e.line}: {e.message}" for e in schema.error_log]
    return problems


def build_ssp(
    out: Path,
    robot_fmu: Path,
    controller_fmu: Path,
    plant: Params | None = None,
    model: Params | None = None,
    gains: Gains | None = None,
    x0: Sequence[float] = (0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0),
    stop_time: float | None = None,
    step: float = 0.01,
) -> Path:
    """Write the SSP package ``out`` and return it.  Units of the parameters: see ``UNITS``."""
    plant = plant or Params()
    model = model or plant
    x0 = [float(v) for v in x0]
    if len(x0) != 7 or not all(math.isfinite(v) for v in x0):
        raise SSPError("x0 must be 7 finite numbers: " + ", ".join(STATE_NAMES))
    if stop_time is None:
        from .closed_loop import reference_duration

        stop_time = reference_duration(Path(controller_fmu))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    robot_fmu = Path(robot_fmu)
    ctl, rob = _parameter_values(plant, model, gains or Gains(), x0)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(robot_fmu.name, stop_time, step, ctl, rob))
        z.writestr(SSV_NAMES["controller"], _ssv("controller", ctl))
        z.writestr(SSV_NAMES["robot"], _ssv("robot", rob))
        z.write(controller_fmu, "resources/MaggiController.fmu")
        z.write(robot_fmu, f"resources/{robot_fmu.name}")
    problems = validate(out)
    if problems:
        raise SSPError(f"{out} does not validate against the SSP schemas: {problems[0]}")
    return out


def build_tracking_ssp(out_dir: Path) -> tuple[Path, str]:
    """``out_dir/tracking.ssp``: the controller (20 % mismatched model) tracking the paper's
    manoeuvre with the robot 5 cm off; the robot is the native FMU where a C compiler is, else
    the pythonfmu one.  Returns (path, the robot FMU's file name)."""
    import tempfile

    from ..core.control_law import mismatched
    from ..fmus.controller import build_controller_fmu

    with tempfile.TemporaryDirectory(prefix="maggibot_ssp_") as tmp:
        try:
            from ..fmus.native import build_native_fmu

            robot = build_native_fmu(Path(tmp))
        except MaggibotError:
            from ..fmus import build_fmu

            robot = build_fmu(Path(tmp))
        ctl = build_controller_fmu(Path(tmp))
        plant = Params()
        out = build_ssp(Path(out_dir) / "tracking.ssp", robot, ctl, plant, mismatched(plant))
    return out, robot.name


def default_experiment(ssp: Path) -> tuple[float, float]:
    """(stop time [s], step [s]) of the package, as a tool reads them from its annotations."""
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    exp = root.find(_q("ssd", "DefaultExperiment"))
    algo = root.find(f".//{_q('osp', 'FixedStepAlgorithm')}")
    if exp is None or algo is None:
        raise SSPError(f"{ssp}: no DefaultExperiment with an osp:FixedStepAlgorithm step")
    return float(exp.get("stopTime", "1.0")), float(algo.get("baseStepSize", "nan"))


def simulate(ssp: Path, step: float | None = None, stop_time: float | None = None) -> Any:
    """Run the package with fmpy's SSP master and its components' parameter sets; the
    structured array of connector values per step (``controller.e_pos`` is the position
    error [m]).  ``step``, ``stop_time``: default the package's."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, read_ssv

    pkg_stop, pkg_step = default_experiment(ssp)
    params = ParameterSet(name="tracking")
    for component, resource in SSV_NAMES.items():
        for par in read_ssv(str(ssp), resource=resource).parameters:
            par.name = f"{component}.{par.name}"  # fmpy's master matches <component>.<variable>
            params.parameters.append(par)
    return simulate_ssp(
        str(ssp),
        stop_time=pkg_stop if stop_time is None else stop_time,
        step_size=pkg_step if step is None else step,
        parameter_set=params,
    )


def summary(res: Any) -> dict[str, float]:
    """Max, RMS and final position error [m] and torque peaks [N.m] of an SSP run."""
    e = np.asarray(res["controller.e_pos"])
    return {
        "e_max": float(e.max()),
        "e_rms": float(np.sqrt(np.mean(e**2))),
        "e_final": float(e[-1]),
        "M1_peak": float(np.abs(res["controller.M1"]).max()),
        "M2_peak": float(np.abs(res["controller.M2"]).max()),
    }


__all__ = [
    "UNITS",
    "SSPError",
    "build_ssp",
    "build_tracking_ssp",
    "default_experiment",
    "simulate",
    "summary",
    "validate",
]
