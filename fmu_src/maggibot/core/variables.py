"""The variable contract shared by every FMU (pythonfmu and native), the Modelica package and logs.

One table, one name for one thing: name, value reference, causality, type, unit, description
and start value.  Both FMUs' modelDescription.xml are generated from it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from .model import DERIVED_NAMES, STATE_NAMES
from .params import DESCRIPTIONS, REAL_NAMES, ROLLING_MODELS, UNITS, ParameterError, Params


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    causality: str  # "input" | "parameter" | "output"
    type: str  # "Real" | "Integer"
    unit: str  # "" for dimensionless / Integer
    description: str
    start: float | int | None = None


_STATE_UNITS = {"xA": "m", "yA": "m", "beta": "rad", "alpha1": "rad", "alpha2": "rad"}
_STATE_UNITS.update({"alpha1_dot": "rad/s", "alpha2_dot": "rad/s"})
_STATE_TEXT = {
    "xA": "x of the axle midpoint A in the world frame",
    "yA": "y of the axle midpoint A in the world frame",
    "beta": "heading of the frame from the world X axis, counter-clockwise",
    "alpha1": "rotation angle of wheel 1 (right wheel)",
    "alpha2": "rotation angle of wheel 2 (left wheel)",
    "alpha1_dot": "angular velocity of wheel 1 (right), positive rolling forward",
    "alpha2_dot": "angular velocity of wheel 2 (left), positive rolling forward",
}

#: unit and description of each derived output (order: model.DERIVED_NAMES)
_DERIVED = {
    "beta_dot": ("rad/s", "yaw rate of the frame"),
    "vA": ("m/s", "forward speed of the axle midpoint A"),
    "alpha1_ddot": ("rad/s2", "angular acceleration of wheel 1 (right)"),
    "alpha2_ddot": ("rad/s2", "angular acceleration of wheel 2 (left)"),
    "T_P": ("N", "lateral contact force of the road on both wheels, along the frame's left axis"),
    "T_10": ("N", "longitudinal contact force of the road on wheel 1 (right), forward positive"),
    "T_20": ("N", "longitudinal contact force of the road on wheel 2 (left), forward positive"),
    "lambda1": ("N", "total horizontal contact force along world X (paper's lambda1)"),
    "lambda2": ("N", "total horizontal contact force along world Y (paper's lambda2)"),
    "E": ("J", "kinetic energy of frame and wheels"),
    "mu_req1": (
        "1",
        "friction coefficient wheel 1 (right) needs: |(T_10, T_P1)|/N1, lateral split T_P1 = T_P N1/(N1+N2)",
    ),
    "mu_req2": (
        "1",
        "friction coefficient wheel 2 (left) needs: |(T_20, T_P2)|/N2, lateral split T_P2 = T_P N2/(N1+N2)",
    ),
    "slip_margin1": ("1", "1 - mu_req1/mu (-mu_req1 if mu = 0): negative = wheel 1 would slip on the floor"),
    "slip_margin2": ("1", "1 - mu_req2/mu (-mu_req2 if mu = 0): negative = wheel 2 would slip on the floor"),
}


#: rolling_model Integer codes: the position in :data:`maggibot.core.params.ROLLING_MODELS`.
ROLLING_CODES: dict[str, int] = {name: code for code, name in enumerate(ROLLING_MODELS)}
ROLLING_BY_CODE: dict[int, str] = {code: name for name, code in ROLLING_CODES.items()}


def _build() -> tuple[Variable, ...]:
    p = Params()
    out: list[Variable] = []

    def add(name: str, causality: str, type_: str, unit: str, desc: str, start: float | int | None) -> None:
        out.append(Variable(name, len(out), causality, type_, unit, desc, start))

    add("M1", "input", "Real", "N.m", "driving torque on wheel 1 (right), held over a step", 0.0)
    add("M2", "input", "Real", "N.m", "driving torque on wheel 2 (left), held over a step", 0.0)
    for name in REAL_NAMES:
        if name == "rolling_eps":
            add(
                "rolling_model",
                "parameter",
                "Integer",
                "",
                "rolling resistance: 1 = smooth (default: at rest stays at rest), 0 = paper's constant N*f",
                ROLLING_CODES[p.rolling_model],
            )
        add(name, "parameter", "Real", UNITS[name], DESCRIPTIONS[name], float(getattr(p, name)))
    for s in STATE_NAMES:
        add(f"{s}_0", "parameter", "Real", _STATE_UNITS[s], f"initial value of {s}: {_STATE_TEXT[s]}", 0.0)
    for s in STATE_NAMES:
        add(s, "output", "Real", _STATE_UNITS[s], _STATE_TEXT[s], None)
    for name in DERIVED_NAMES:
        unit, desc = _DERIVED[name]
        add(name, "output", "Real", unit, desc, None)
    return tuple(out)


#: Every variable of the FMUs, in value-reference order (vr = index).
VARIABLES: tuple[Variable, ...] = _build()
BY_NAME: dict[str, Variable] = {v.name: v for v in VARIABLES}
INPUTS = tuple(v for v in VARIABLES if v.causality == "input")
PARAMETERS = tuple(v for v in VARIABLES if v.causality == "parameter")
OUTPUTS = tuple(v for v in VARIABLES if v.causality == "output")


#: Units used, as FMI 2.0 BaseUnit exponents (kg, m, s, A, K, mol, cd, rad).
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "1": {},  # dimensionless
}

#: The paper's manoeuvre as the FMUs' DefaultExperiment [s].
DEFAULT_STOP_TIME = 21.471975511965978
DEFAULT_STEP = 0.01


def start_values(p: Params, x0: Sequence[float] | None = None) -> dict[str, float | int]:
    """The FMU start values of ``p`` (every parameter; ``rolling_model`` as its Integer code) and,
    given ``x0`` (7 values in STATE_NAMES order), the initial state ``<state>_0``."""
    out: dict[str, float | int] = {}
    for name in REAL_NAMES:
        out[name] = float(getattr(p, name))
    out["rolling_model"] = ROLLING_CODES[p.rolling_model]
    if x0 is not None:
        if len(x0) != len(STATE_NAMES):
            raise ParameterError(f"x0: {len(x0)} values, need {len(STATE_NAMES)} ({', '.join(STATE_NAMES)})")
        out.update({f"{s}_0": float(v) for s, v in zip(STATE_NAMES, x0, strict=True)})
    return out


def rolling_name(code: int) -> str:
    """The rolling model of an Integer code; ParameterError naming the valid codes otherwise."""
    if isinstance(code, bool) or not isinstance(code, int) or code not in ROLLING_BY_CODE:
        valid = " or ".join(f"{c} ({n})" for c, n in ROLLING_BY_CODE.items())
        raise ParameterError(f"parameter rolling_model={code}: must be {valid}")
    return ROLLING_BY_CODE[code]


def params_from_values(values: Mapping[str, float | int]) -> Params:
    """The reverse of :func:`start_values`: Params from FMU parameter values by name (the real
    parameters and the Integer ``rolling_model``; other names, e.g. ``xA_0``, are ignored)."""
    reals = {name: float(values[name]) for name in REAL_NAMES}
    return Params(rolling_model=rolling_name(int(values["rolling_model"])), **reals)  # type: ignore[arg-type]
