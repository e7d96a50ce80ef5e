"""Co-simulation of the controller FMU and the robot FMU with fmpy, step by step.

The master is a Gauss-Seidel loop with communication step ``h``: at ``t`` the robot's outputs
are the controller's inputs, ``controller.doStep(t, h)`` samples them and holds new torques,
those are the robot's inputs, ``robot.doStep(t, h)``.  Optionally every step is logged to MCAP
(``/robot/pose``, ``/tf``, ``/robot/state``, ``/robot/torques``, ``/robot/path`` with the driven
and the commanded path, ``/log``) with :class:`maggibot.logs.writer.RobotLog`.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.control_law import Gains
from ..core.model import STATE_NAMES
from ..core.params import REAL_NAMES, Params
from ..core.variables import OUTPUTS, ROLLING_CODES
from ..numerics.tracking import tracking_summary

#: Controller FMU outputs.
CONTROLLER_OUTPUTS = ("M1", "M2", "xA_ref", "yA_ref", "beta_ref", "e_pos")
#: The signals wired robot -> controller (same names on both sides).
WIRED = ("xA", "yA", "beta", "alpha1_dot", "alpha2_dot")


class _Slave:
    def __init__(self, path: Path, instance: str) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.unzipdir = extract(str(path))
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance,
        )

    def start(self, values: dict[str, float | int]) -> None:
        f = self.fmu
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        reals = {k: v for k, v in values.items() if self.types[k] == "Real"}
        ints = {k: v for k, v in values.items() if self.types[k] == "Integer"}
        f.setReal([self.vr[k] for k in reals], [float(v) for v in reals.values()])
        if ints:
            f.setInteger([self.vr[k] for k in ints], [int(v) for v in ints.values()])
        f.exitInitializationMode()

    def close(self) -> None:
        try:
            self.fmu.terminate()
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


def _param_values(p: Params) -> dict[str, float | int]:
    out: dict[str, float | int] = {n: float(getattr(p, n)) for n in REAL_NAMES}
    out["rolling_model"] = ROLLING_CODES[p.rolling_model]
    return out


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
        raise ValueError("x0 must be 7 finite numbers: " + ", ".join(STATE_NAMES))
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step={step}: must be finite and > 0")
    robot = _Slave(Path(robot_fmu), "robot")
    ctl = _Slave(Path(controller_fmu), "controller")
    log: Any = None
    try:
        rv = _param_values(plant)
        rv.update({f"{s}_0": v for s, v in zip(STATE_NAMES, x0, strict=True)})
        robot.start(rv)
        cv = _param_values(model)
        cv.update({k: float(v) for k, v in dataclasses.asdict(gains).items()})
        ctl.start(cv)
        if t_end is None:
            t_end = _reference_duration(Path(controller_fmu))
        n = round(t_end / step)
        robot_out = [o.name for o in OUTPUTS]
        r_vr = [robot.vr[k] for k in robot_out]
        w_idx = [robot_out.index(k) for k in WIRED]
        c_in = [ctl.vr[k] for k in WIRED]
        c_out = [ctl.vr[k] for k in CONTROLLER_OUTPUTS]
        m_in = [robot.vr["M1"], robot.vr["M2"]]
        s_idx = [robot_out.index(k) for k in STATE_NAMES]
        if mcap is not None:
            log = _Logger(Path(mcap), plant)
        X = np.empty((n + 1, 7))
        M = np.empty((n, 2))
        R = np.empty((n + 1, 3))
        for k in range(n + 1):
            t = k * step
            o = robot.fmu.getReal(r_vr)
            X[k] = [o[i] for i in s_idx]
            ctl.fmu.setReal(c_in, [o[i] for i in w_idx])
            if k == n:
                ctl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                R[k] = ctl.fmu.getReal(c_out)[2:5]
                break
            ctl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            co = ctl.fmu.getReal(c_out)
            M[k] = co[0:2]
            R[k] = co[2:5]
            robot.fmu.setReal(m_in, co[0:2])
            if log is not None:
                log.sample(t, dict(zip(robot_out, robot.fmu.getReal(r_vr), strict=True)), co)
            robot.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        if log is not None:
            log.close(n * step, X[-1], R)
        return CosimResult(np.arange(n + 1) * step, X, M, R, Path(mcap) if mcap else None)
    finally:
        robot.close()
        ctl.close()


def _reference_duration(controller_fmu: Path) -> float:
    import json
    import zipfile

    with zipfile.ZipFile(controller_fmu) as z:
        data = json.loads(z.read("resources/reference.json"))
    return float(data["table"]["t"][-1])


class _Logger:
    """MCAP writer for the co-simulation (robot topics plus both paths)."""

    def __init__(self, path: Path, p: Params) -> None:
        from ..logs.writer import RobotLog

        path.parent.mkdir(parents=True, exist_ok=True)
        self.log = RobotLog(path)
        self.p = p
        self.driven: list[tuple[float, float]] = []
        self.commanded: list[tuple[float, float]] = []
        self.log.log(0, "info", "co-simulation MaggiController.fmu + MaggiRobot.fmu (fmpy, Gauss-Seidel)")

    def sample(self, t: float, o: dict[str, float], co: Sequence[float]) -> None:
        from ..logs import scene
        from ..logs import schema as logschema
        from ..logs.writer import seconds_to_ns

        t_ns = seconds_to_ns(t)
        log, p = self.log, self.p
        log.write(
            "/tf",
            scene.frame_transforms(p, t_ns, o["xA"], o["yA"], o["beta"], o["alpha1"], o["alpha2"]),
            t_ns,
        )
        log.write("/robot/pose", scene.pose_in_frame(p, t_ns, o["xA"], o["yA"], o["beta"]), t_ns)
        st = logschema.RobotState(**{f: o[f] for f in logschema.field_names("RobotState")})
        st.timestamp.FromNanoseconds(t_ns)
        log.write("/robot/state", st, t_ns)
        tq = logschema.Torques(M1=co[0], M2=co[1])
        tq.timestamp.FromNanoseconds(t_ns)
        log.write("/robot/torques", tq, t_ns)
        self.driven.append((o["xA"], o["yA"]))
        self.commanded.append((co[2], co[3]))
        if len(self.driven) % 50 == 1:
            log.write("/robot/path", scene.path_update(t_ns, self.driven[::5], self.commanded[::5]), t_ns)
        log.maybe_flush()

    def close(self, t: float, x: np.ndarray, R: np.ndarray) -> None:
        from ..logs import scene
        from ..logs.writer import seconds_to_ns

        t_ns = seconds_to_ns(t)
        self.driven.append((float(x[0]), float(x[1])))
        commanded = [(float(a), float(b)) for a, b in R[::5, :2]]
        self.log.write("/robot/path", scene.path_update(t_ns, self.driven[::5], commanded), t_ns)
        self.log.log(t_ns, "info", "co-simulation finished")
        self.log.finish()
