"""``MaggiRobot.fmu``: the robot as a pythonfmu FMI 2.0 Co-Simulation FMU.

:func:`build_fmu` writes it; :mod:`maggibot.validation` checks it against the reference solver.
The slave class (:mod:`maggibot.fmu.slave`) is imported only inside the FMU.
"""

from __future__ import annotations

from .build import BuildError, build_fmu, runtime_modules
from .description import MODEL_NAME, model_description

__all__ = ["MODEL_NAME", "BuildError", "build_fmu", "model_description", "runtime_modules"]
