"""Building ``MaggiRobot.fmu`` with pythonfmu, then writing our own modelDescription.xml."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from .bundle import Bundle, build_pythonfmu, co_simulation_capabilities
from .description import MODEL_NAME, model_description

RUNTIME_PACKAGE = "_maggirobot_runtime"
SLAVE_MODULE = "maggirobot_fmu"

CO_SIMULATION = co_simulation_capabilities(MODEL_NAME)

ROBOT = Bundle("fmus/robot_slave.py", MODEL_NAME, RUNTIME_PACKAGE, SLAVE_MODULE, f"{MODEL_NAME}.fmu")


def build_fmu(out_dir: Path = Path("build")) -> Path:
    """Build ``<out_dir>/MaggiRobot.fmu`` (FMI 2.0 Co-Simulation) and return its path."""

    def describe(md: ET.Element) -> bytes:
        return model_description(md.attrib["guid"], co_simulation=CO_SIMULATION)

    return build_pythonfmu(ROBOT, out_dir, describe)
