"""Building ``MaggiRobot.fmu`` with pythonfmu, then writing our own modelDescription.xml."""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .bundle import Bundle, forgetting_staged_modules, stage_runtime
from .description import MODEL_NAME, model_description

RUNTIME_PACKAGE = "_maggirobot_runtime"
SLAVE_MODULE = "maggirobot_fmu"

CO_SIMULATION = {
    "modelIdentifier": MODEL_NAME,
    "needsExecutionTool": "true",  # the host's Python interpreter (see README)
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

ROBOT = Bundle("fmus/robot_slave.py", MODEL_NAME, RUNTIME_PACKAGE, SLAVE_MODULE, f"{MODEL_NAME}.fmu")


def build_fmu(out_dir: Path = Path("build")) -> Path:
    """Build ``<out_dir>/MaggiRobot.fmu`` (FMI 2.0 Co-Simulation) and return its path."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL_NAME}.fmu"
    with forgetting_staged_modules(ROBOT), tempfile.TemporaryDirectory(prefix="maggirobot_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        script, package = stage_runtime(stage, ROBOT)
        raw = FmuBuilder.build_FMU(script, dest=Path(tmp) / "raw", project_files=[stage / package])
        with zipfile.ZipFile(raw) as zin:
            guid = ET.fromstring(zin.read("modelDescription.xml")).attrib["guid"]
            entries = [(i, zin.read(i)) for i in zin.infolist() if i.filename != "modelDescription.xml"]
        partial = out_dir / f".{target.name}.{os.getpid()}.part"
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
            zout.writestr("modelDescription.xml", model_description(guid, co_simulation=CO_SIMULATION))
            for info, data in entries:
                zout.writestr(info.filename, data)
        os.replace(partial, target)
    return target
