"""The pythonfmu slave class of ``MaggiController.fmu`` (FMI 2.0 Co-Simulation).

Bundled with :mod:`maggibot.core.control_law`, :mod:`maggibot.core.model`,
:mod:`maggibot.core.params` and :mod:`maggibot.core.variables` into the FMU's resources (stdlib
and pythonfmu only); the commanded motion is the table ``reference.json`` written at build
time.  A discrete controller with sample-and-hold; its signals are the table in
:mod:`maggibot.core.control_law` (``MEASURED``, ``CONTROLLER_OUTPUTS``):

* inputs ``xA, yA, beta, alpha1_dot, alpha2_dot`` (the robot's outputs, same names);
* ``do_step(t, h)`` samples the inputs as the measurement at ``t``, runs
  :meth:`maggibot.core.control_law.TrackingController.step` with ``Ts = h`` and holds the result;
* outputs ``M1, M2`` [N.m] (the held torques, to feed the robot's inputs of the same names),
  ``xA_ref, yA_ref, beta_ref`` (the commanded pose at ``t``) and ``e_pos`` [m] (|A - A_ref| at
  ``t``); before the first step ``M1, M2`` are the feed-forward torques at the start time;
* parameters: the controller's model of the robot (the robot's parameter names: ``m4``,
  ``Iz4`` ...), the gains ``k_x, k_y, k_b, k_p, k_i`` and the torque limit ``M_max`` [N.m] of
  each wheel (the wheel-rate PI integrators hold while a torque is at the limit: no wind-up).

:data:`VARIABLES` (name, causality, unit, description) is what the builder writes into
modelDescription.xml; FMU state get/set/serialize covers the integrators.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from ..core.control_law import (
    CONTROLLER_OUTPUTS,
    DEFAULT_TORQUE_LIMIT,
    MEASURED,
    ControlError,
    Gains,
    Reference,
    TrackingController,
)
from ..core.params import DESCRIPTIONS, REAL_NAMES, UNITS, ParameterError, Params
from ..core.variables import ROLLING_CODES, params_from_values

_GAINS = ("k_x", "k_y", "k_b", "k_p", "k_i")
_GAIN_UNITS = {"k_x": "1/s", "k_y": "1/m2", "k_b": "1/m", "k_p": "1/s", "k_i": "1/s2"}
_GAIN_TEXT = {
    "k_x": "outer loop: longitudinal position gain",
    "k_y": "outer loop: lateral position gain",
    "k_b": "outer loop: heading gain",
    "k_p": "inner loop: wheel-rate proportional gain (an acceleration per rad/s)",
    "k_i": "inner loop: wheel-rate integral gain",
}
_INPUTS = MEASURED
_INPUT_UNITS = {"xA": "m", "yA": "m", "beta": "rad", "alpha1_dot": "rad/s", "alpha2_dot": "rad/s"}
_OUTPUTS = CONTROLLER_OUTPUTS
_OUTPUT_META = {
    "M1": ("N.m", "torque command for wheel 1 (right), held until the next step"),
    "M2": ("N.m", "torque command for wheel 2 (left), held until the next step"),
    "xA_ref": ("m", "commanded x of the axle midpoint A at the last step's start"),
    "yA_ref": ("m", "commanded y of the axle midpoint A at the last step's start"),
    "beta_ref": ("rad", "commanded heading at the last step's start"),
    "e_pos": ("m", "distance of the measured A from the commanded A at the last step's start"),
}

#: Every variable in registration (value-reference) order: (name, causality, unit, description).
VARIABLES: tuple[tuple[str, str, str, str], ...] = (
    *((n, "parameter", UNITS[n], f"controller's model: {DESCRIPTIONS[n]}") for n in REAL_NAMES),
    ("rolling_model", "parameter", "", "controller's model: rolling resistance 1 = smooth, 0 = paper"),
    *((n, "parameter", _GAIN_UNITS[n], f"gain {n}: {_GAIN_TEXT[n]}") for n in _GAINS),
    ("M_max", "parameter", "N.m", "torque limit of each wheel; the PI integrators hold while at the limit"),
    *((n, "input", _INPUT_UNITS[n], f"measured {n} of the robot (its output {n})") for n in _INPUTS),
    *((n, "output", *_OUTPUT_META[n]) for n in _OUTPUTS),
)  # fmt: skip


def start_values() -> dict[str, float | int]:
    """The start value of every parameter and input (outputs have none)."""
    p, g = Params(), Gains()
    out: dict[str, float | int] = {n: float(getattr(p, n)) for n in REAL_NAMES}
    out["rolling_model"] = ROLLING_CODES[p.rolling_model]
    out.update({n: float(getattr(g, n)) for n in _GAINS})
    out["M_max"] = DEFAULT_TORQUE_LIMIT
    out.update({n: 0.0 for n in _INPUTS})
    return out


class MaggiController(Fmi2Slave):
    """Tracking controller for MaggiRobot: feed-forward + Kanayama outer loop + wheel-rate PI."""

    author = "maggibot"
    description = "Tracking controller for the Giergiel & Zylski robot (MaggiRobot.fmu)"
    license = "MIT"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.modelName = "MaggiController"
        meta = {name: desc for name, _, _, desc in VARIABLES}
        for name, value in start_values().items():
            setattr(self, name, value)
        for name in _OUTPUTS:
            setattr(self, name, 0.0)
        for name, causality, _, _ in VARIABLES:
            if name == "rolling_model":
                self.register_variable(
                    Integer(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                            description=meta[name])
                )  # fmt: skip
            elif causality == "parameter":
                self.register_variable(
                    Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                         description=meta[name])
                )  # fmt: skip
            elif causality == "input":
                self.register_variable(
                    Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                         description=meta[name])
                )  # fmt: skip
            else:
                self.register_variable(
                    Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                         description=meta[name])
                )  # fmt: skip
        self._ctl: TrackingController | None = None
        self._ref: Reference | None = None
        self._t0 = 0.0
        self._refusal = ""

    def _reference(self) -> Reference:
        if self._ref is None:
            folder = Path(self.resources) if self.resources else Path(__file__).resolve().parents[2]
            data = json.loads((folder / "reference.json").read_text())
            self._ref = Reference(data["table"], data.get("info"))
        return self._ref

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._t0 = float(start_time)

    def _build(self) -> TrackingController:
        """The controller from the parameters (raises ParameterError / ControlError naming one)."""
        p = params_from_values({n: getattr(self, n) for n in (*REAL_NAMES, "rolling_model")})
        gains = Gains(**{n: float(getattr(self, n)) for n in _GAINS})
        return TrackingController(p, self._reference(), gains, torque_limit=float(self.M_max))

    def exit_initialization_mode(self) -> None:
        # Refused parameters are logged and every step is refused (as in the robot FMU): raising
        # here makes pythonfmu return fmi2Fatal, after which fmpy leaves the instance unfreed and
        # the next pythonfmu FMU loaded into the process can crash.
        try:
            self._ctl = self._build()
            self._refusal = ""
        except (ParameterError, ControlError) as exc:
            self._ctl = None
            self._refusal = f"MaggiController refused the parameters: {exc}"
            self.log(self._refusal, Fmi2Status.error)
            return
        self.M1, self.M2 = self._ctl.limit(*self._ctl.ref.feed_forward(self._ctl.p, self._t0))
        self._set_reference_outputs(self._t0)

    def _set_reference_outputs(self, t: float) -> None:
        assert self._ctl is not None
        self.xA_ref, self.yA_ref, self.beta_ref = self._ctl.ref.pose(t)
        self.e_pos = math.hypot(self.xA - self.xA_ref, self.yA - self.yA_ref)  # type: ignore[attr-defined]

    def do_step(self, current_time: float, step_size: float) -> bool:
        ctl = self._ctl
        if ctl is None:
            why = self._refusal or "do_step before fmi2ExitInitializationMode"
            self.log(f"{why}: step refused", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"communication step size {step_size} s: must be finite and > 0", Fmi2Status.error)
            return False
        meas = [float(getattr(self, n)) for n in MEASURED]
        if not all(math.isfinite(v) for v in meas):
            bad = ", ".join(f"{n}={v}" for n, v in zip(_INPUTS, meas, strict=True) if not math.isfinite(v))
            self.log(f"non-finite measurement at t={current_time} s ({bad}): step refused", Fmi2Status.error)
            return False
        ctl.Ts = step_size
        self.M1, self.M2 = ctl.step(current_time, *meas)
        self._set_reference_outputs(current_time)
        return True

    # -- FMU state: variables, start time and the PI integrators ------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        ctl = self._ctl
        return {
            "values": {name: getattr(self, name) for name, _, _, _ in VARIABLES},
            "t0": self._t0,
            "refusal": self._refusal,
            "integrators": None if ctl is None else [ctl.i1, ctl.i2, ctl.Ts],
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        for name, value in state["values"].items():
            setattr(self, name, value)
        self._t0 = float(state["t0"])
        self._refusal = str(state["refusal"])
        integrators = state["integrators"]
        if integrators is None:
            self._ctl = None
            return
        self._ctl = self._build()
        self._ctl.i1, self._ctl.i2, self._ctl.Ts = (float(v) for v in integrators)
