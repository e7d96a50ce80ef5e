"""Co-simulation of the controller FMU and the robot FMU with fmpy, step by step.

The master is a Gauss-Seidel loop with communication step ``h``: at ``t`` the robot's outputs
are the controller's inputs, ``controller.doStep(t, h)`` samples them and holds new torques,
those are the robot's inputs, ``robot.doStep(t, h)``.  Optionally every step is logged to MCAP
with the same topics as ``maggibot simulate`` (:class:`maggibot.logs.sink.InProcessSink`), the
commanded path being the controller's reference table.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.control_law import CONTROLLER_OUTPUTS, MEASURED, TORQUES, Gains
from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES
from ..core.params import Params
from ..core.variables import OUTPUTS, start_values
from ..fmus.session import FmuSession
from ..numerics.tracking import tracking_summary


class CosimError(MaggibotError, ValueError):
    """A co-simulation asked for with values it cannot run."""


#: The signals wired robot -> controller (same names on both sides; core.control_law's table).
WIRED = MEASURED


@dataclass
class CosimResult:
    """Samples at every communication point (SI units)."""

    t: np.ndarray
    x: np.ndarray  # (n+1, 7) robot states
    M: np.ndarray  # (n, 2) torques held over [t_k, t_k+1)
    ref: np.ndarray  # (n+1, 3) commanded xA, yA, beta
    log_path: Path | None = None

    def summary(self) -> dict[str, float]:
        """Max and RMS position error [m], final error [m], torque peaks |M| [N.m]."""
        return tracking_summary(self.x, self.M, self.ref)


def cosimulate(
    robot_fmu: Path,
    controller_fmu: Path,
    plant: Params | None = None,
    model: Params | None = None,
    gains: Gains | None = None,
    x0: Sequence[float] | None = None,
    step: float = 0.01,
    t_end: float | None = None,
    mcap: Path | None = None,
) -> CosimResult:
    """Run controller + robot FMUs to ``t_end`` (default: the controller's reference duration).

    ``plant``: the robot's parameters; ``model``: the controller's (default: the plant's);
    ``x0``: the robot's initial state (7 values, STATE_NAMES order).
    """
    plant = plant or Params()
    model = model or plant
    gains = gains or Gains()
    x0 = [0.0] * 7 if x0 is None else [float(v) for v in x0]
    if len(x0) != 7 or not all(math.isfinite(v) for v in x0):
        raise CosimError("x0 must be 7 finite numbers: " + ", ".join(STATE_NAMES))
    if not (math.isfinite(step) and step > 0):
        raise CosimError(f"step={step}: must be finite and > 0")
    with FmuSession.open(Path(robot_fmu)) as robot, FmuSession.open(Path(controller_fmu)) as ctl:
        robot.start(start_values(plant, x0))
        cv = start_values(model)
        cv.update({k: float(v) for k, v in dataclasses.asdict(gains).items()})
        ctl.start(cv)
        # the reference table is read once: for the duration and for the log's commanded path
        table = reference_table(Path(controller_fmu)) if t_end is None or mcap is not None else {}
        if t_end is None:
            t_end = float(table["t"][-1])
        n = round(t_end / step)
        robot_out = [o.name for o in OUTPUTS]
        r_vr = robot.refs(robot_out)
        w_idx = [robot_out.index(k) for k in MEASURED]
        c_in = ctl.refs(MEASURED)
        c_out = ctl.refs(CONTROLLER_OUTPUTS)
        m_in = robot.refs(TORQUES)
        s_idx = [robot_out.index(k) for k in STATE_NAMES]
        log = _Logger(Path(mcap), plant, table) if mcap is not None else None
        rf, cf = robot.fmu, ctl.fmu
        X = np.empty((n + 1, 7))
        M = np.empty((n, 2))
        R = np.empty((n + 1, 3))
        for k in range(n + 1):
            t = k * step
            o = rf.getReal(r_vr)
            X[k] = [o[i] for i in s_idx]
            cf.setReal(c_in, [o[i] for i in w_idx])
            if k == n:
                cf.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                co = cf.getReal(c_out)
                R[k] = co[2:5]
                if log is not None:
                    rf.setReal(m_in, co[0:2])
                    log.close(t, rf.getReal(r_vr), co)
                break
            cf.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            co = cf.getReal(c_out)
            M[k] = co[0:2]
            R[k] = co[2:5]
            rf.setReal(m_in, co[0:2])
            if log is not None:
                log.sample(t, rf.getReal(r_vr), co)
            rf.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        return CosimResult(np.arange(n + 1) * step, X, M, R, Path(mcap) if mcap else None)


def reference_table(controller_fmu: Path) -> dict[str, list[float]]:
    """The commanded motion inside a MaggiController.fmu: columns t [s], xA, yA [m], beta, ..."""
    with zipfile.ZipFile(controller_fmu) as z:
        table: dict[str, list[float]] = json.loads(z.read("resources/reference.json"))["table"]
    return table


def reference_duration(controller_fmu: Path) -> float:
    """Duration of the commanded motion inside a MaggiController.fmu [s]."""
    return float(reference_table(controller_fmu)["t"][-1])


class _Logger:
    """The co-simulation's MCAP log: the same topics and drawing as ``maggibot simulate``'s."""

    def __init__(self, path: Path, p: Params, table: dict[str, list[float]]) -> None:
        """``table``: the controller's reference (:func:`reference_table`), drawn as the commanded path."""
        from ..logs.sink import InProcessSink

        path.parent.mkdir(parents=True, exist_ok=True)
        commanded = list(zip(table["xA"], table["yA"], strict=True))
        self.names = [o.name for o in OUTPUTS]
        self.sink = InProcessSink(path, 1.0, p, commanded, self.names)
        self.sink.log(0, "info", "co-simulation MaggiController.fmu + MaggiRobot.fmu (fmpy, Gauss-Seidel)")

    def sample(self, t: float, o: Sequence[float], co: Sequence[float]) -> None:
        """Robot outputs ``o`` (OUTPUTS order) and controller outputs ``co`` at ``t`` [s]."""
        self.sink.sample(t, o, co[0], co[1])

    def close(self, t: float, o: Sequence[float], co: Sequence[float]) -> None:
        from ..logs.writer import seconds_to_ns

        self.sample(t, o, co)
        t_ns = seconds_to_ns(t)
        self.sink.write_path(t_ns, o[self.names.index("xA")], o[self.names.index("yA")])
        self.sink.log(t_ns, "info", "co-simulation finished")
        self.sink.finish({"status": "finished", "t_end": repr(t)})
