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
  ``Iz4`` ...) and the gains ``k_x, k_y, k_b, k_p, k_i``.

As in :mod:`maggibot.fmus.robot_slave`, nothing raises out of an FMI callback (pythonfmu 0.7's
wrapper frees the slave on an exception and the host crashes a few calls later): refused
parameters are logged at fmi2ExitInitializationMode and every doStep is then refused
(fmi2Discard); Boolean/String calls and unknown value references are logged and answered with
``False`` / ``""`` / ``0``; anything unexpected (Ctrl-C included) is logged and the call refused.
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
    MEASURED,
    ControlError,
    Gains,
    Reference,
    TrackingController,
)
from ..core.params import REAL_NAMES, UNITS, ParameterError, Params
from ..core.variables import params_from_values

_GAINS = ("k_x", "k_y", "k_b", "k_p", "k_i")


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
        self.rolling_model = 0
        self.register_variable(
            Integer("rolling_model", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                    description="controller's model: rolling resistance 0 = paper, 1 = smooth")
        )  # fmt: skip
        for name in _GAINS:
            setattr(self, name, float(getattr(g, name)))
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                     description=f"gain {name} (see maggibot.core.control_law.Gains)")
            )  # fmt: skip
        for name in MEASURED:
            setattr(self, name, 0.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                     description=f"measured {name} of the robot")
            )  # fmt: skip
        for name in CONTROLLER_OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)
            )
        self._ctl: TrackingController | None = None
        self._ref: Reference | None = None
        self._t0 = 0.0
        self._refusal = ""

    # -- never raise through pythonfmu's wrapper ----------------------------------------------
    def _crashed(self, call: str, exc: BaseException) -> None:
        what = (
            "interrupted (KeyboardInterrupt)"
            if isinstance(exc, KeyboardInterrupt)
            else (f"internal error {type(exc).__name__}: {exc}")
        )
        self.log(f"{call}: {what}; call refused", Fmi2Status.error)

    def _checked(self, call: str, kind: Any, vrs: list[int]) -> list[Any]:
        out: list[Any] = []
        for vr in vrs:
            var: Any = self.vars.get(vr)
            if isinstance(var, kind):
                out.append(var.getter())
            else:
                self.log(f"{call}: value reference {vr} is not a {kind.__name__} variable", Fmi2Status.error)
                out.append(None)
        return out

    def get_real(self, vrs: list[int]) -> list[float]:
        try:
            return [0.0 if v is None else float(v) for v in self._checked("fmi2GetReal", Real, vrs)]
        except BaseException as exc:
            self._crashed("fmi2GetReal", exc)
            return [0.0] * len(vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:
        try:
            return [0 if v is None else int(v) for v in self._checked("fmi2GetInteger", Integer, vrs)]
        except BaseException as exc:
            self._crashed("fmi2GetInteger", exc)
            return [0] * len(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        self.log("fmi2GetBoolean: the controller has no Boolean variable", Fmi2Status.error)
        return [False] * len(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        self.log("fmi2GetString: the controller has no String variable", Fmi2Status.error)
        return [""] * len(vrs)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self.log("fmi2SetBoolean: the controller has no Boolean variable (ignored)", Fmi2Status.error)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self.log("fmi2SetString: the controller has no String variable (ignored)", Fmi2Status.error)

    def _set(self, call: str, kind: Any, vrs: list[int], values: list[Any]) -> None:
        try:
            for vr, value in zip(vrs, values, strict=False):
                var: Any = self.vars.get(vr)
                if isinstance(var, kind) and var.causality != Fmi2Causality.output and var.setter is not None:
                    var.setter(value)
                else:
                    self.log(
                        f"{call}: value reference {vr} is not a settable variable (ignored)", Fmi2Status.error
                    )
        except BaseException as exc:
            self._crashed(call, exc)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set("fmi2SetReal", Real, vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set("fmi2SetInteger", Integer, vrs, values)

    def _get_fmu_state(self) -> dict[str, Any]:
        self.log("fmi2GetFMUstate: the controller does not save states", Fmi2Status.error)
        return {}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        self.log("fmi2SetFMUstate: the controller does not restore states (ignored)", Fmi2Status.error)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return b"{}"

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return {}

    def _reference(self) -> Reference:
        if self._ref is None:
            folder = Path(self.resources) if self.resources else Path(__file__).resolve().parents[2]
            data = json.loads((folder / "reference.json").read_text())
            self._ref = Reference(data["table"], data.get("info"))
        return self._ref

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        try:
            t0 = float(start_time)
            if math.isfinite(t0):
                self._t0 = t0
            else:
                self.log(f"fmi2SetupExperiment: startTime={t0} must be finite (ignored)", Fmi2Status.error)
        except BaseException as exc:
            self._crashed("fmi2SetupExperiment", exc)

    def exit_initialization_mode(self) -> None:
        try:
            try:
                p = params_from_values({n: getattr(self, n) for n in (*REAL_NAMES, "rolling_model")})
                gains = Gains(**{n: float(getattr(self, n)) for n in _GAINS})
                ctl = TrackingController(p, self._reference(), gains)
                M1, M2 = ctl.ref.feed_forward(p, self._t0)
            except (ParameterError, ControlError, ValueError, ArithmeticError, OSError, KeyError) as exc:
                # no exception through the wrapper: logged, and every doStep is refused
                self._ctl = None
                self._refusal = str(exc) or type(exc).__name__
                self.log(f"MaggiController refused the parameters: {self._refusal}", Fmi2Status.error)
                return
            self._refusal = ""
            self._ctl = ctl
            self.M1, self.M2 = M1, M2
            self._set_reference_outputs(self._t0)
        except BaseException as exc:
            self._ctl = None
            self._refusal = f"{type(exc).__name__} at initialisation"
            self._crashed("fmi2ExitInitializationMode", exc)

    def _set_reference_outputs(self, t: float) -> None:
        assert self._ctl is not None
        self.xA_ref, self.yA_ref, self.beta_ref = self._ctl.ref.pose(t)
        self.e_pos = math.hypot(self.xA - self.xA_ref, self.yA - self.yA_ref)  # type: ignore[attr-defined]

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            ctl = self._ctl
            if ctl is None:
                if self._refusal:
                    self.log(
                        f"step refused: the parameters were refused at initialisation ({self._refusal})",
                        Fmi2Status.error,
                    )
                else:
                    self.log("do_step before fmi2ExitInitializationMode: step refused", Fmi2Status.error)
                return False
            if not (math.isfinite(step_size) and step_size > 0.0):
                self.log(f"communication step size {step_size} s: must be finite and > 0", Fmi2Status.error)
                return False
            meas = [float(getattr(self, n)) for n in MEASURED]
            if not all(math.isfinite(v) for v in meas):
                self.log(f"non-finite measurement at t={current_time} s: step refused", Fmi2Status.error)
                return False
            ctl.Ts = step_size
            M1, M2 = ctl.step(current_time, *meas)
            if not (math.isfinite(M1) and math.isfinite(M2)):
                self.log(
                    f"the controller's torques are not finite at t={current_time} s: step refused",
                    Fmi2Status.error,
                )
                return False
            self.M1, self.M2 = M1, M2
            self._set_reference_outputs(current_time)
            return True
        except BaseException as exc:
            self._crashed(f"fmi2DoStep at t={current_time} s", exc)
            return False
