"""The pythonfmu slave class of ``MaggiRobot.fmu`` (FMI 2.0 Co-Simulation).

This module is bundled, with the modules it imports relatively (model, params, variables,
integrator), into the FMU's resources; it runs inside the host's Python.  The physics is
:class:`maggibot.core.model.Dynamics`; nothing here restates an equation.

Error reporting is bounded by pythonfmu 0.7's C++ wrapper: a ``False`` from ``do_step`` becomes
fmi2Discard; every other call returns fmi2OK unless Python raises.  On an exception the wrapper
first releases the slave's Python objects (``cleanPyObject()``) and then reports fmi2Fatal, so
every later call on that instance uses freed memory and the host segfaults after a few.  So
nothing here ever raises out of an FMI callback (each body catches ``BaseException``, Ctrl-C
included; an unexpected one is logged with status fatal and the call is refused):

* the life cycle is the native FMU's state machine (instantiated -> initialization mode -> step
  mode -> terminated); a call out of order is logged (status error) and ignored, a doStep out of
  order is refused (fmi2Discard);
* a non-physical parameter or initial state is logged (status error, naming it) at
  fmi2ExitInitializationMode, which then leaves the FMU in initialization mode: set valid
  values and call it again (or fmi2Reset); every fmi2DoStep before that is refused;
* a non-finite torque, a step size that is not in (0, 1e4] s, a step needing more than 1e7
  RK4 sub-steps, a ``currentCommunicationPoint`` other than the FMU's time, a state that would
  become non-finite, or an interrupt (KeyboardInterrupt) refuses the step (fmi2Discard), with
  the state left unchanged and a logged message;
* setting a fixed parameter after initialisation is logged and ignored; Boolean and String
  calls (the FMU has no such variables) are logged and answer ``False`` / ``""``;
* an FMU state that is not one of this FMU's (foreign bytes, missing or unknown keys, a
  non-finite or non-physical value) is refused as a whole before any of it is used.

Outputs are never NaN: refused inputs are not used, and the outputs keep their last values.
The native FMU returns fmi2Error in these cases.  What stays pythonfmu's: the statuses (fmi2OK
for a refused non-step call, fmi2Discard for a refused step, never fmi2Error), the GUID (the
wrapper does not pass it to Python, so a wrong GUID is not detected), and fmi2Reset, which the
wrapper implements by constructing a fresh slave object.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from ..core.integrator import MAX_STEP_SIZE, MAX_SUBSTEPS, smooth_substeps, substeps
from ..core.model import DERIVED_NAMES, STATE_NAMES, Dynamics
from ..core.params import REAL_NAMES, ParameterError, Params
from ..core.variables import BY_NAME, VARIABLES, Variable, params_from_values

_PARAM_NAMES = (*REAL_NAMES, "rolling_model")
_CAUSALITY = {
    "input": Fmi2Causality.input,
    "parameter": Fmi2Causality.parameter,
    "output": Fmi2Causality.output,
}
_VARIABILITY = {
    "input": Fmi2Variability.continuous,
    "parameter": Fmi2Variability.fixed,
    "output": Fmi2Variability.continuous,
}


_OUTPUT_NAMES = [v.name for v in VARIABLES if v.causality == "output"]
_DERIVED_NAMES = _OUTPUT_NAMES[len(STATE_NAMES) :]
_VR_STATES = BY_NAME[STATE_NAMES[0]].vr  # outputs: the states, then the derived quantities
_VR_DERIVED = _VR_STATES + len(STATE_NAMES)
_N_VARS = len(VARIABLES)
_INPUT_VRS = [BY_NAME["M1"].vr, BY_NAME["M2"].vr]
_OUTPUT_VRS = [BY_NAME[n].vr for n in _OUTPUT_NAMES]
# slip check: index of slip_margin1, mu_req1 (then wheel 2 next) in the output list
_I_MARGIN = _OUTPUT_NAMES.index("slip_margin1")
_I_MU_REQ = _OUTPUT_NAMES.index("mu_req1")
if (
    _OUTPUT_NAMES[: len(STATE_NAMES)] != list(STATE_NAMES)
    or tuple(_DERIVED_NAMES) != DERIVED_NAMES
    or _OUTPUT_VRS != list(range(_VR_STATES, _N_VARS))
):
    raise RuntimeError(
        "the fast output path needs the outputs last in the table: states, then derived in "
        "the order of model.DERIVED_NAMES"
    )


_PINNED: set[str] = set()
#: Tag of this FMU's serialized states (a state without it is foreign and refused).
_STATE_FORMAT = "MaggiRobot FMU state 1"
_STATE_KEYS = frozenset({"format", "values", "x", "time", "mode", "refusal", "good_inputs", "slipping"})
_MODES = ("instantiated", "initialization mode", "step mode", "terminated")


def _pin_binary(resources: str | None) -> None:
    """Keep this FMU's shared library loaded for the life of the process.

    The wrapper leaves Python objects that point into its library (logger, interpreter
    state); a host that unloads the library (fmpy's freeInstance does) and then touches the
    FMU again or garbage-collects them crashes.  Re-opening the already loaded library with
    RTLD_NODELETE makes the unload a no-op.  POSIX only; elsewhere nothing changes.
    """
    flags = getattr(os, "RTLD_NOLOAD", 0) | getattr(os, "RTLD_NODELETE", 0)
    if not resources or not getattr(os, "RTLD_NODELETE", 0):
        return
    for name in ("linux64", "darwin64"):
        folder = os.path.join(os.path.dirname(os.path.abspath(resources)), "binaries", name)
        for lib in (os.path.join(folder, "MaggiRobot" + ext) for ext in (".so", ".dylib")):
            if lib not in _PINNED and os.path.isfile(lib):
                try:
                    ctypes.CDLL(lib, mode=flags)
                    _PINNED.add(lib)
                except OSError:  # not loaded from this path: nothing to pin
                    pass


class MaggiRobot(Fmi2Slave):
    """The Giergiel & Zylski two-wheeled robot: torques M1, M2 [N.m] in, motion and contact forces out."""

    author = "maggibot"
    description = (
        "Two-wheeled mobile robot of Giergiel & Zylski (Maggi's equations): wheel torques in, "
        "pose, wheel rates, contact forces and kinetic energy out"
    )
    license = "MIT"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.modelName = "MaggiRobot"
        _pin_binary(self.resources)
        self._inputs_and_parameters = [v.name for v in VARIABLES if v.causality != "output"]
        for v in VARIABLES:
            if v.causality != "output":
                setattr(self, v.name, v.start)
        self._x = [0.0] * len(STATE_NAMES)
        self._time = 0.0
        self._mode = "instantiated"
        self._refusal = ""  # why the parameters were refused at initialisation ("" = not refused)
        self._set_dynamics(Params())
        self._all: list[float] | None = None  # states + derived outputs, in vr order (None = stale)
        self._derived_list: tuple[float, ...] = ()  # the last finite derived outputs
        self._substeps = (math.nan, 1)  # (last communication step [s], its RK4 sub-steps)
        self._good_inputs = {"M1": 0.0, "M2": 0.0}  # the last finite torques [N.m]
        self._slipping = [False, False]  # wheel i's slip_margin was negative at the last check
        for v in VARIABLES:
            self._register(v)

    # -- variables ---------------------------------------------------------------------------
    def _register(self, v: Variable) -> None:
        kind = Integer if v.type == "Integer" else Real
        kw: dict[str, Any] = {
            "causality": _CAUSALITY[v.causality],
            "variability": _VARIABILITY[v.causality],
            "description": v.description,
        }
        if v.causality == "output":
            if v.name in STATE_NAMES:
                i = STATE_NAMES.index(v.name)
                kw["getter"] = lambda i=i: self._x[i]
            else:
                j = _OUTPUT_NAMES.index(v.name)
                kw["getter"] = lambda j=j: self._output_values()[j]
        elif v.causality == "input":
            kw["getter"] = lambda name=v.name: getattr(self, name)
            kw["setter"] = lambda value, name=v.name: self._set_input(name, value)
        else:
            kw["getter"] = lambda name=v.name: getattr(self, name)
            kw["setter"] = lambda value, name=v.name: self._set_parameter(name, value)
        var = kind(v.name, **kw)
        self.register_variable(var)
        if var.value_reference != v.vr:  # the contract: vr = index in maggibot.core.variables
            raise RuntimeError(f"value reference of {v.name} is {var.value_reference}, table says {v.vr}")

    def _set_input(self, name: str, value: float) -> None:
        value = float(value)
        setattr(self, name, value)
        if math.isfinite(value):
            self._good_inputs[name] = value
            self._all = None  # accelerations and contact forces feed through from the torques
        else:
            self.log(
                f"input {name}={value} N.m is not finite: the next doStep will be refused", Fmi2Status.error
            )

    def _set_parameter(self, name: str, value: float | int) -> None:
        if self._mode not in ("instantiated", "initialization mode"):
            self.log(
                f"parameter {name} is fixed: value {value} ignored; set it before "
                "fmi2ExitInitializationMode (or fmi2Reset first)",
                Fmi2Status.error,
            )
            return
        setattr(self, name, value)

    def _set_dynamics(self, p: Params) -> None:
        self._dyn = Dynamics(p)
        self._mu2 = p.mu * p.mu  # slip test: mu_req^2 > mu^2
        self._smooth = p.smooth

    def _crashed(self, call: str, exc: BaseException) -> None:
        """Log what would have raised through pythonfmu's wrapper (and killed the instance)."""
        if isinstance(exc, KeyboardInterrupt):
            self.log(f"{call}: interrupted (KeyboardInterrupt); call refused", Fmi2Status.error)
        else:
            self.log(f"{call}: internal error {type(exc).__name__}: {exc}; call refused", Fmi2Status.fatal)

    def _output_values(self) -> list[float]:
        """All outputs (states, then derived) at the current state and the last finite torques.

        Computed at most once per state and inputs: do_step, setting an input, initialisation
        and fmi2SetFMUstate mark it stale (``self._all = None``); the getters reuse it.
        """
        if self._all is None:
            try:
                values = self._dyn.output_values(self._x, self._good_inputs["M1"], self._good_inputs["M2"])
                if not math.isfinite(sum(values)):
                    raise ArithmeticError("a derived output is not finite")
            except Exception as exc:  # e.g. overflow of E for absurd initial wheel rates
                self.log(
                    f"outputs cannot be computed at this state ({exc}): previous values kept",
                    Fmi2Status.error,
                )
                values = self._derived_list or (0.0,) * len(_DERIVED_NAMES)
            self._derived_list = values
            self._all = [*self._x, *values]
        return self._all

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal, with fast paths for outputs (a master reads all of them every step)."""
        try:
            if vrs == _OUTPUT_VRS:
                return (self._all or self._output_values())[:]
            if vrs and min(vrs) >= _VR_STATES and max(vrs) < _N_VARS:
                values = self._output_values() if max(vrs) >= _VR_DERIVED else self._x
                return [values[vr - _VR_STATES] for vr in vrs]
            return [float(self._get_checked("Real", vr, 0.0)) for vr in vrs]
        except BaseException as exc:  # never raise through the wrapper (module docstring)
            self._crashed("fmi2GetReal", exc)
            return [0.0] * len(vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:
        """fmi2GetInteger."""
        try:
            return [int(self._get_checked("Integer", vr, 0)) for vr in vrs]
        except BaseException as exc:
            self._crashed("fmi2GetInteger", exc)
            return [0] * len(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """fmi2GetBoolean: there are no Boolean variables (pythonfmu's own would raise)."""
        self.log(f"fmi2GetBoolean: no Boolean variable (value references {list(vrs)[:8]})", Fmi2Status.error)
        return [False] * len(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        """fmi2GetString: there are no String variables (pythonfmu's own would raise)."""
        self.log(f"fmi2GetString: no String variable (value references {list(vrs)[:8]})", Fmi2Status.error)
        return [""] * len(vrs)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """fmi2SetBoolean: there are no Boolean variables; logged and ignored."""
        self.log(
            f"fmi2SetBoolean: no Boolean variable (value references {list(vrs)[:8]}; ignored)",
            Fmi2Status.error,
        )

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """fmi2SetString: there are no String variables; logged and ignored."""
        self.log(
            f"fmi2SetString: no String variable (value references {list(vrs)[:8]}; ignored)", Fmi2Status.error
        )

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal: inputs and (before initialisation) parameters; anything else is logged."""
        try:
            if self._mode == "terminated":
                self.log("fmi2SetReal: not allowed after fmi2Terminate (ignored)", Fmi2Status.error)
                return
            if vrs == _INPUT_VRS:  # the master's per-step call: both torques
                M1, M2 = float(values[0]), float(values[1])
                if math.isfinite(M1 + M2):
                    self.M1, self.M2 = M1, M2
                    self._good_inputs["M1"], self._good_inputs["M2"] = M1, M2
                    self._all = None
                    return
            for vr, value in zip(vrs, values, strict=False):
                v = self._settable("Real", vr)
                if v is not None:
                    if v.causality == "input":
                        self._set_input(v.name, value)
                    else:
                        self._set_parameter(v.name, float(value))
        except BaseException as exc:
            self._crashed("fmi2SetReal", exc)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """fmi2SetInteger: the Integer parameter rolling_model."""
        try:
            for vr, value in zip(vrs, values, strict=False):
                v = self._settable("Integer", vr)
                if v is not None:
                    self._set_parameter(v.name, int(value))
        except BaseException as exc:
            self._crashed("fmi2SetInteger", exc)

    # never raise through pythonfmu's wrapper (see the module docstring): wrong references are logged
    def _get_checked(self, type_: str, vr: int, default: float | int) -> float | int:
        if 0 <= vr < _N_VARS and VARIABLES[vr].type == type_:
            return self.vars[vr].getter()  # type: ignore[no-any-return]
        self.log(f"fmi2Get{type_}: value reference {vr} is not a {type_} variable", Fmi2Status.error)
        return default

    def _settable(self, type_: str, vr: int) -> Variable | None:
        v = VARIABLES[vr] if 0 <= vr < _N_VARS else None
        if v is None or v.type != type_ or v.causality == "output":
            self.log(
                f"fmi2Set{type_}: value reference {vr} is not a settable {type_} variable (ignored)",
                Fmi2Status.error,
            )
            return None
        return v

    # -- FMI life cycle ------------------------------------------------------------------------
    def _params(self) -> Params:
        return params_from_values({name: getattr(self, name) for name in _PARAM_NAMES})

    def _in_mode(self, call: str, *modes: str) -> bool:
        if self._mode in modes:
            return True
        self.log(f"{call}: not allowed in {self._mode} (ignored)", Fmi2Status.error)
        return False

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        try:
            if not self._in_mode("fmi2SetupExperiment", "instantiated"):
                return
            t0 = float(start_time)
            if not math.isfinite(t0):
                self.log(f"fmi2SetupExperiment: startTime={t0} must be finite (ignored)", Fmi2Status.error)
                return
            self._time = t0
        except BaseException as exc:
            self._crashed("fmi2SetupExperiment", exc)

    def enter_initialization_mode(self) -> None:
        try:
            if self._in_mode("fmi2EnterInitializationMode", "instantiated"):
                self._mode = "initialization mode"
        except BaseException as exc:
            self._crashed("fmi2EnterInitializationMode", exc)

    def exit_initialization_mode(self) -> None:
        try:
            if not self._in_mode("fmi2ExitInitializationMode", "initialization mode"):
                return
            problem = ""
            try:
                p = self._params()
                x0 = []
                for s in STATE_NAMES:
                    value = float(getattr(self, f"{s}_0"))
                    if not math.isfinite(value):
                        raise ParameterError(f"parameter {s}_0={value}: must be finite")
                    x0.append(value)
                for name in ("M1", "M2"):
                    if not math.isfinite(getattr(self, name)):
                        raise ParameterError(f"input {name}={getattr(self, name)} N.m: must be finite")
                self._set_dynamics(p)
            except (ValueError, ArithmeticError, TypeError) as exc:  # ParameterError is a ValueError
                problem = str(exc) or type(exc).__name__
            if problem:
                # no exception (module docstring): logged now, the FMU stays in initialization mode
                self._refusal = problem
                self.log(f"MaggiRobot refused the parameters: {problem}", Fmi2Status.error)
                return
            self._refusal = ""
            self._slipping = [False, False]
            self._x = x0
            self._all = None
            self._mode = "step mode"
        except BaseException as exc:
            self._crashed("fmi2ExitInitializationMode", exc)

    def terminate(self) -> None:
        try:
            # also after a refused initialisation: hosts (fmpy's simulate_fmu) clean up that way
            if self._in_mode("fmi2Terminate", "step mode", "initialization mode"):
                self._mode = "terminated"
        except BaseException as exc:
            self._crashed("fmi2Terminate", exc)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            M1 = self.M1  # type: ignore[attr-defined]
            M2 = self.M2  # type: ignore[attr-defined]
            t = self._time
            # one test on the hot path (a NaN fails every comparison; inf - inf is NaN too)
            if (
                self._mode != "step mode"
                or not 0.0 < step_size <= MAX_STEP_SIZE
                or not math.isfinite(M1 + M2)
                or not abs(current_time - t) <= 1e-9 * max(1.0, abs(t))
            ):
                return self._refuse_step(current_time, step_size, M1, M2)
            self._check_slip(current_time)
            x = self._x
            if self._smooth:
                acc = self._dyn.accelerations(x[5], x[6], M1, M2)
                try:
                    n = smooth_substeps(
                        step_size, (x[5], x[6]), acc, self._dyn.p.rolling_eps, self._dyn.stiffness
                    )
                except (ArithmeticError, ValueError):  # an infinite count
                    n = MAX_SUBSTEPS + 1
            elif step_size == self._substeps[0]:
                n = self._substeps[1]
            else:
                n = substeps(step_size)
                self._substeps = (step_size, n)
            if n > MAX_SUBSTEPS:
                self.log(
                    f"communication step size {step_size} s at t={current_time} s needs {n} RK4 sub-steps, "
                    f"more than {MAX_SUBSTEPS} (smooth rolling model near zero wheel rate): step refused; "
                    "use shorter steps",
                    Fmi2Status.error,
                )
                return False
            try:
                x = self._dyn.rk4(x, M1, M2, step_size, n)
            except (ArithmeticError, ValueError):  # overflow; math.cos(inf) is a ValueError
                x = [math.nan]
            if not math.isfinite(sum(x)):  # a NaN or an infinity anywhere
                self.log(
                    f"state became non-finite on [{current_time}, {current_time + step_size}] s: "
                    "step refused",
                    Fmi2Status.error,
                )
                return False
            self._x = x
            self._time = current_time + step_size
            self._all = None
            return True
        except BaseException as exc:  # KeyboardInterrupt in the host, anything unexpected
            self._crashed(f"fmi2DoStep at t={current_time} s", exc)
            return False

    def _check_slip(self, t: float) -> None:
        """Warn once per crossing when a wheel's slip_margin goes negative at time ``t`` [s].

        At the communication point (state and inputs of this doStep): the test is
        ``mu_req² > mu²`` (:meth:`Dynamics.mu_req_sq`, a fraction of the outputs' cost); the
        outputs are computed only for the message of a crossing.  Past the floor's friction the
        no-slip model no longer holds, but the outputs keep their values and the model goes
        on.  Back at slip_margin >= 0 an info line is logged.
        """
        q1, q2 = self._dyn.mu_req_sq(self._x, self._good_inputs["M1"], self._good_inputs["M2"])
        mu2 = self._mu2
        s1, s2 = q1 > mu2, q2 > mu2
        if s1 is self._slipping[0] and s2 is self._slipping[1]:
            return
        out = self._output_values()
        mu = self._dyn.p.mu
        for i, slips in ((0, s1), (1, s2)):
            if slips is self._slipping[i] or math.isnan((q1, q2)[i]):
                continue
            self._slipping[i] = slips
            need = out[_I_MU_REQ + i]
            if slips:
                self.log(
                    f"wheel {i + 1} slips at t={t:.9g} s: mu_req{i + 1}={need:.6g} exceeds the floor's "
                    f"mu={mu:.6g} (slip_margin{i + 1}={out[_I_MARGIN + i]:.6g} < 0); the no-slip model "
                    "no longer holds",
                    Fmi2Status.warning,
                )
            else:
                self.log(f"wheel {i + 1} grips again at t={t:.9g} s: mu_req{i + 1}={need:.6g} <= mu={mu:.6g}")

    def _refuse_step(self, current_time: float, step_size: float, M1: float, M2: float) -> bool:
        """Log why a doStep is refused (the first reason found) and return False (fmi2Discard)."""
        if self._refusal and self._mode == "initialization mode":
            self.log(
                f"step refused: the parameters were refused at initialisation ({self._refusal}); "
                "set valid values and call fmi2ExitInitializationMode again (or fmi2Reset)",
                Fmi2Status.error,
            )
        elif self._mode == "terminated":
            self.log("fmi2DoStep after fmi2Terminate: step refused", Fmi2Status.error)
        elif self._mode != "step mode":
            self.log("do_step before fmi2ExitInitializationMode: step refused", Fmi2Status.error)
        elif not (math.isfinite(step_size) and step_size > 0.0):
            self.log(
                f"communication step size {step_size} s at t={current_time} s: must be finite and > 0",
                Fmi2Status.error,
            )
        elif step_size > MAX_STEP_SIZE:
            self.log(
                f"communication step size {step_size} s at t={current_time} s is longer than the "
                f"maximum {MAX_STEP_SIZE:g} s: step refused",
                Fmi2Status.error,
            )
        elif not math.isfinite(M1 + M2):
            name, value = ("M1", M1) if not math.isfinite(M1) else ("M2", M2)
            self.log(
                f"input {name}={value} N.m at t={current_time} s is not finite: step refused",
                Fmi2Status.error,
            )
        else:
            self.log(
                f"currentCommunicationPoint={current_time!r} s but the FMU is at t={self._time!r} s: "
                "step refused",
                Fmi2Status.error,
            )
        return False

    # -- FMU state: everything needed to replay bit-identically --------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            return {
                "format": _STATE_FORMAT,
                "values": {name: getattr(self, name) for name in self._inputs_and_parameters},
                "x": list(self._x),
                "time": self._time,
                "mode": self._mode,
                "refusal": self._refusal,
                "good_inputs": dict(self._good_inputs),
                "slipping": list(self._slipping),
            }
        except BaseException as exc:
            self._crashed("fmi2GetFMUstate", exc)
            return {"invalid": f"fmi2GetFMUstate failed: {type(exc).__name__}"}

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        try:
            return json.dumps(state).encode("utf-8")
        except BaseException as exc:  # not ours (e.g. not JSON-serializable): refused on restore
            return json.dumps({"invalid": f"state could not be serialized: {type(exc).__name__}"}).encode()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        try:
            value = json.loads(bytes(state).decode("utf-8"))
        except BaseException as exc:  # foreign bytes: refused when the state is set
            return {"invalid": f"not a serialized MaggiRobot FMU state ({type(exc).__name__})"}
        return value if isinstance(value, dict) else {"invalid": "not a serialized MaggiRobot FMU state"}

    def _check_state(self, state: Any) -> str:
        """Why ``state`` is not one of this FMU's valid states ("" if it is)."""
        if not isinstance(state, dict):
            return "not a MaggiRobot FMU state"
        if "invalid" in state:
            return str(state["invalid"])
        if state.get("format") != _STATE_FORMAT:
            return f"not a MaggiRobot FMU state (format {str(state.get('format'))[:40]!r})"
        if set(state) != _STATE_KEYS:
            missing, unknown = sorted(_STATE_KEYS - set(state)), sorted(set(state) - _STATE_KEYS)
            return f"FMU state with missing keys {missing} / unknown keys {unknown}"
        values = state["values"]
        if not isinstance(values, dict) or set(values) != set(self._inputs_and_parameters):
            return "FMU state: 'values' must hold exactly the inputs and parameters"
        for name, value in values.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                return f"FMU state: {name}={str(value)[:40]!r} is not a number"
        if not isinstance(values["rolling_model"], int):
            return "FMU state: rolling_model must be an integer"
        x = state["x"]
        if not (
            isinstance(x, list)
            and len(x) == len(STATE_NAMES)
            and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in x)
        ):
            return f"FMU state: x must be {len(STATE_NAMES)} finite numbers"
        t = state["time"]
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            return "FMU state: time must be a finite number"
        if state["mode"] not in _MODES or not isinstance(state["refusal"], str):
            return "FMU state: unknown mode"
        good = state["good_inputs"]
        if not (
            isinstance(good, dict)
            and set(good) == {"M1", "M2"}
            and all(isinstance(v, int | float) and math.isfinite(v) for v in good.values())
        ):
            return "FMU state: good_inputs must be finite M1, M2"
        slipping = state["slipping"]
        if not (
            isinstance(slipping, list) and len(slipping) == 2 and all(isinstance(v, bool) for v in slipping)
        ):
            return "FMU state: slipping must be two booleans"
        return ""

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            problem = self._check_state(state)
            dyn = Params()
            if not problem and state["mode"] in ("step mode", "terminated"):
                saved = {name: getattr(self, name) for name in self._inputs_and_parameters}
                try:
                    for name, value in state["values"].items():
                        setattr(self, name, value)
                    dyn = self._params()
                except (ValueError, ArithmeticError) as exc:
                    problem = f"FMU state with refused parameters: {exc}"
                finally:
                    for name, value in saved.items():
                        setattr(self, name, value)
            if problem:
                self.log(f"fmi2SetFMUstate: {problem}; state refused, the FMU is unchanged", Fmi2Status.error)
                return
            for name, value in state["values"].items():
                setattr(self, name, value)
            self._x = [float(v) for v in state["x"]]
            self._time = float(state["time"])
            self._mode = state["mode"]
            self._refusal = state["refusal"]
            self._good_inputs = {k: float(v) for k, v in state["good_inputs"].items()}
            self._slipping = list(state["slipping"])
            self._set_dynamics(dyn if state["mode"] in ("step mode", "terminated") else Params())
            self._all = None
        except BaseException as exc:
            self._crashed("fmi2SetFMUstate", exc)
