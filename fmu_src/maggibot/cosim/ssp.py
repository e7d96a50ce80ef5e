"""The tracking example as an SSP (System Structure and Parameterization 1.0) package.

``tracking.ssp`` is a zip with ``SystemStructure.ssd`` (two components, ``controller`` =
MaggiController.fmu and ``robot`` = MaggiRobotNative.fmu or MaggiRobot.fmu, wired by signal
name), ``resources/*.fmu`` and the parameter set ``resources/tracking.ssv`` (the robot's
parameters and initial offset, the controller's mismatched model), bound to the system in the
SSD.  fmpy's master (:func:`fmpy.ssp.simulation.simulate_ssp`) does not apply SSD parameter
bindings itself; :func:`simulate` reads the SSV and passes it.  OMSimulator applies them.
"""

from __future__ import annotations

import dataclasses
import math
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from ..core.control_law import MEASURED, REFERENCE_OUTPUTS, TORQUES, Gains
from ..core.model import STATE_NAMES
from ..core.params import UNITS, Params
from ..core.variables import start_values

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: robot output -> controller input, and controller output -> robot input (same names;
#: core.control_law's signal table).
TO_CONTROLLER = MEASURED
TO_ROBOT = TORQUES
CONTROLLER_EXTRA_OUTPUTS = REFERENCE_OUTPUTS
SSV_NAME = "resources/tracking.ssv"
FMU_TYPE = "application/x-fmu-sharedlibrary"


def _connector(name: str, kind: str) -> str:
    return f'        <ssd:Connector name="{name}" kind="{kind}"><ssc:Real/></ssd:Connector>'


def _connection(a: str, b: str, name: str) -> str:
    return (
        f'      <ssd:Connection startElement="{a}" startConnector="{name}" '
        f'endElement="{b}" endConnector="{name}"/>'
    )


def _ssd(robot_src: str, stop_time: float, step: float) -> str:
    ctl_conn = [_connector(n, "input") for n in TO_CONTROLLER]
    ctl_conn += [_connector(n, "output") for n in (*TO_ROBOT, *CONTROLLER_EXTRA_OUTPUTS)]
    rob_conn = [_connector(n, "input") for n in TO_ROBOT] + [_connector(n, "output") for n in TO_CONTROLLER]
    conns = [_connection("robot", "controller", n) for n in TO_CONTROLLER]
    conns += [_connection("controller", "robot", n) for n in TO_ROBOT]
    nl = "\n"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" xmlns:ssc="{SSC_NS}" version="1.0" name="tracking">
  <ssd:System name="tracking" description="MaggiController tracking the paper's manoeuvre with MaggiRobot">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="{SSV_NAME}"/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="controller" type="{FMU_TYPE}" source="resources/MaggiController.fmu">
        <ssd:Connectors>
{nl.join(ctl_conn)}
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="robot" type="{FMU_TYPE}" source="resources/{robot_src}">
        <ssd:Connectors>
{nl.join(rob_conn)}
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
{nl.join(conns)}
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_time!r}">
    <ssd:Annotations>
      <ssc:Annotation type="org.maggibot.step"><step value="{step!r}"/></ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def _parameters(prefix: str, values: dict[str, float | int]) -> list[str]:
    out = []
    for name, v in values.items():
        if isinstance(v, int):
            out.append(
                f'    <ssv:Parameter name="{prefix}.{name}"><ssv:Integer value="{v}"/></ssv:Parameter>'
            )
        else:
            out.append(f'    <ssv:Parameter name="{prefix}.{name}"><ssv:Real value="{v!r}"/></ssv:Parameter>')
    return out


def _ssv(plant: Params, model: Params, gains: Gains, x0: Sequence[float]) -> str:
    robot = start_values(plant, x0)
    ctl = start_values(model)
    ctl.update({k: float(v) for k, v in dataclasses.asdict(gains).items()})
    lines = _parameters("controller", ctl) + _parameters("robot", robot)
    nl = "\n"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="{SSV_NS}" version="1.0" name={quoteattr("tracking")}>
  <ssv:Parameters>
{nl.join(lines)}
  </ssv:Parameters>
</ssv:ParameterSet>
"""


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
        raise ValueError("x0 must be 7 finite numbers: " + ", ".join(STATE_NAMES))
    if stop_time is None:
        from .closed_loop import reference_duration

        stop_time = reference_duration(Path(controller_fmu))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    robot_fmu = Path(robot_fmu)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(robot_fmu.name, stop_time, step))
        z.writestr(SSV_NAME, _ssv(plant, model, gains or Gains(), x0))
        z.write(controller_fmu, "resources/MaggiController.fmu")
        z.write(robot_fmu, f"resources/{robot_fmu.name}")
    return out


def simulate(ssp: Path, step: float = 0.01, stop_time: float | None = None) -> Any:
    """Run the package with fmpy's SSP master and its own parameter set; the structured array
    of connector values per step (``controller.e_pos`` is the position error [m])."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv

    if stop_time is None:
        import xml.etree.ElementTree as ET

        with zipfile.ZipFile(ssp) as z:
            root = ET.fromstring(z.read("SystemStructure.ssd"))
        exp = root.find(f"{{{SSD_NS}}}DefaultExperiment")
        stop_time = float(exp.get("stopTime")) if exp is not None else 1.0  # type: ignore[arg-type]
    params = read_ssv(str(ssp), resource=SSV_NAME)
    return simulate_ssp(str(ssp), stop_time=stop_time, step_size=step, parameter_set=params)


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


__all__ = ["UNITS", "build_ssp", "simulate", "summary"]
