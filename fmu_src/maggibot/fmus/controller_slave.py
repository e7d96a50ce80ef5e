"""The pythonfmu slave class of ``MaggiController.fmu`` (FMI 2.0 Co-Simulation).

Bundled with :mod:`maggibot.core.control_law`, :mod:`maggibot.core.model` and
:mod:`maggibot.core.params` into the FMU's resources (stdlib and pythonfmu only); the
commanded motion is the table
``reference.json`` written at build time.  A discrete controller with sample-and-hold:

* inputs ``xA, yA, beta, alpha1_dot, alpha2_dot`` (the robot's outputs, same names);
* ``do_step(t, h)`` samples the inputs as the measurement at ``t``, runs
  :meth:`maggibot.core.control_law.TrackingController.step` with ``Ts = h`` and holds the result;
* outputs ``M1, M2`` [N.m] (the held torques, to feed the robot's inputs of the same names),
  ``xA_ref, yA_ref, beta_ref`` (the commanded pose at ``t``) and ``e_pos`` [m] (|A - A_ref| at
  ``t``); before the first step ``M1, M2`` are the feed-forward torques at the start time;
* parameters: the controller's model of the robot (the robot's parameter names: ``m4``,
  ``Iz4`` ...) and the gains ``k_x, k_y, k_b, k_p, k_i``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from ..core.control_law import ControlError, Gains, Reference, TrackingController
from ..core.params import REAL_NAMES, UNITS, ParameterError, Params

_GAINS = ("k_x", "k_y", "k_b", "k_p", "k_i")
_INPUTS = ("xA", "yA", "beta", "alpha1_dot", "alpha2_dot")
_OUTPUTS = ("M1", "M2", "xA_ref", "yA_ref", "beta_ref", "e_pos")
_ROLLING = ("paper", "smooth")


class MaggiController(Fmi2Slave):
    """Tracking controller for MaggiRobot: feed-forward + Kanayama outer loop + wheel-rate PI."""

    author = "maggibot"
    description = "Tracking controller for the Giergiel & Zylski robot (MaggiRobot.fmu)"
    license = "MIT"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.modelName = "MaggiController"
        p, g = Params(), Gains()
        for name in REAL_NAMES:
            setattr(self, name, float(getattr(p, name)))
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                     description=f"controller's model: {name} [{UNITS[name]}]")
            )  # fmt: skip
        self.rolling_model = _ROLLING.index(p.rolling_model)
        self.register_variable(
            Integer("rolling_model", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                    description="controller's model: rolling resistance 1 = smooth (default), 0 = paper")
        )  # fmt: skip
        for name in _GAINS:
            setattr(self, name, float(getattr(g, name)))
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                     description=f"gain {name} (see maggibot.core.control_law.Gains)")
            )  # fmt: skip
        for name in _INPUTS:
            setattr(self, name, 0.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                     description=f"measured {name} of the robot")
            )  # fmt: skip
        for name in _OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)
            )
        self._ctl: TrackingController | None = None
        self._ref: Reference | None = None
        self._t0 = 0.0

    def _reference(self) -> Reference:
        if self._ref is None:
            folder = Path(self.resources) if self.resources else Path(__file__).resolve().parents[2]
            data = json.loads((folder / "reference.json").read_text())
            self._ref = Reference(data["table"], data.get("info"))
        return self._ref

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._t0 = float(start_time)

    def exit_initialization_mode(self) -> None:
        try:
            code = int(self.rolling_model)
            if code not in (0, 1):
                raise ParameterError(f"parameter rolling_model={code}: must be 0 (paper) or 1 (smooth)")
            values = {n: float(getattr(self, n)) for n in REAL_NAMES}
            p = Params(rolling_model=_ROLLING[code], **values)
            gains = Gains(**{n: float(getattr(self, n)) for n in _GAINS})
            self._ctl = TrackingController(p, self._reference(), gains)
        except (ParameterError, ControlError) as exc:
            self.log(f"MaggiController refused the parameters: {exc}", Fmi2Status.error)
            raise
        self.M1, self.M2 = self._ctl.ref.feed_forward(p, self._t0)
        self._set_reference_outputs(self._t0)

    def _set_reference_outputs(self, t: float) -> None:
        assert self._ctl is not None
        self.xA_ref, self.yA_ref, self.beta_ref = self._ctl.ref.pose(t)
        self.e_pos = math.hypot(self.xA - self.xA_ref, self.yA - self.yA_ref)  # type: ignore[attr-defined]

    def do_step(self, current_time: float, step_size: float) -> bool:
        ctl = self._ctl
        if ctl is None:
            self.log("do_step before fmi2ExitInitializationMode: step refused", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"communication step size {step_size} s: must be finite and > 0", Fmi2Status.error)
            return False
        meas = [float(getattr(self, n)) for n in _INPUTS]
        if not all(math.isfinite(v) for v in meas):
            self.log(f"non-finite measurement at t={current_time} s: step refused", Fmi2Status.error)
            return False
        ctl.Ts = step_size
        self.M1, self.M2 = ctl.step(current_time, *meas)
        self._set_reference_outputs(current_time)
        return True
