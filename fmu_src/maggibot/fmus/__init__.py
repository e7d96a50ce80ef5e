"""``MaggiRobot.fmu``: the robot as a pythonfmu FMI 2.0 Co-Simulation FMU.

:func:`build_fmu` writes it; :mod:`maggibot.fmus.validation` checks it against the reference solver.
The slave class (:mod:`maggibot.fmus.robot_slave`) is imported only inside the FMU.
"""

from __future__ import annotations

from .bundle import BuildError, runtime_modules
from .description import MODEL_NAME, model_description
from .robot import build_fmu

__all__ = ["MODEL_NAME", "BuildError", "build_fmu", "model_description", "runtime_modules"]
