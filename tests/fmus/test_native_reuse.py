"""MaggiRobotNative.fmu survives fmpy unloading its library between two instantiations."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REUSE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(sys.argv[1])
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]),
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="robot")
for k in range(3):  # one slave object, as a sweep reuses it: freeInstance unloads the library
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.terminate()
    s.freeInstance()
print("done", k + 1)
"""


def test_instantiate_again_after_free_instance(native_fmu: Path) -> None:
    """Run in a subprocess: before the library pinned itself, the second instantiate segfaulted."""
    run = subprocess.run(
        [sys.executable, "-c", REUSE, str(native_fmu)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert run.stdout.split() == ["done", "3"]
