"""The robot's parameter set: the paper's values as defaults, SI units, validation.

Symbols follow Giergiel & Zylski: wheels 1 and 2, frame 4.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from .errors import MaggibotError


class ParameterError(MaggibotError, ValueError):
    """A parameter value that is not physical; the message names it and the rule."""


#: Rolling-resistance models: ``paper`` is the constant N*f torque of the paper;
#: ``smooth`` opposes wheel spin, N*f*tanh(alpha_dot/rolling_eps).
ROLLING_MODELS = ("paper", "smooth")


def _meta(unit: str, description: str, rule: str) -> dict[str, str]:
    return {"unit": unit, "description": description, "rule": rule}


@dataclass(frozen=True)
class Params:
    """Parameters of the two-wheeled robot (paper's Section 3 values by default).

    The default rolling model is ``smooth``: a robot at rest with zero torque stays at rest.
    The paper's constant N*f (``rolling_model="paper"``, :data:`PAPER`) drives a robot at rest
    backwards; ``maggibot paper``, ``maggibot torques`` and the figures select it explicitly.
    """

    m1: float = field(default=1.5, metadata=_meta("kg", "mass of wheel 1", "positive"))
    m2: float = field(default=1.5, metadata=_meta("kg", "mass of wheel 2", "positive"))
    m4: float = field(default=5.67, metadata=_meta("kg", "mass of frame 4", "positive"))
    r: float = field(default=0.0825, metadata=_meta("m", "wheel radius", "positive"))
    l1: float = field(
        default=0.163, metadata=_meta("m", "half track: axle midpoint A to each wheel", "positive")
    )
    l2: float = field(
        default=0.07,
        metadata=_meta("m", "distance of the frame's centre of mass behind A", "finite"),
    )
    Iz1: float = field(
        default=0.007, metadata=_meta("kg.m2", "spin inertia of wheel 1 about its axle", "nonneg")
    )
    Iz2: float = field(
        default=0.007, metadata=_meta("kg.m2", "spin inertia of wheel 2 about its axle", "nonneg")
    )
    Ix1: float = field(default=0.003, metadata=_meta("kg.m2", "diametral inertia of wheel 1", "nonneg"))
    Ix2: float = field(default=0.003, metadata=_meta("kg.m2", "diametral inertia of wheel 2", "nonneg"))
    Iz4: float = field(
        default=0.154,
        metadata=_meta("kg.m2", "yaw inertia of frame 4 about its centre of mass", "nonneg"),
    )
    N1: float = field(default=31.25, metadata=_meta("N", "normal load on wheel 1", "positive"))
    N2: float = field(default=31.25, metadata=_meta("N", "normal load on wheel 2", "positive"))
    f1: float = field(default=0.01, metadata=_meta("m", "rolling-friction arm of wheel 1", "nonneg"))
    f2: float = field(default=0.01, metadata=_meta("m", "rolling-friction arm of wheel 2", "nonneg"))
    rolling_model: str = field(
        default="smooth",
        metadata=_meta("", "rolling resistance: 'smooth' (default) or 'paper' (constant N*f)", "choice"),
    )
    rolling_eps: float = field(
        default=0.1,
        metadata=_meta("rad/s", "smooth model: wheel rate at which tanh reaches 0.76", "positive"),
    )
    mu: float = field(
        default=0.6,
        metadata=_meta("1", "friction coefficient of the floor (slip check: slip_margin1, 2)", "nonneg"),
    )

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes: Any) -> Params:
        """A copy with some values changed (validated)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float | str]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @property
    def smooth(self) -> bool:
        return self.rolling_model == "smooth"


#: Names of the real-valued physical parameters, in declaration order.
REAL_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Params) if f.name != "rolling_model")
UNITS: dict[str, str] = {f.name: f.metadata["unit"] for f in dataclasses.fields(Params)}
DESCRIPTIONS: dict[str, str] = {f.name: f.metadata["description"] for f in dataclasses.fields(Params)}

_RULE_TEXT = {
    "positive": "must be > 0",
    "nonneg": "must be >= 0",
    "finite": "must be finite",
}


def validate(p: Params) -> None:
    """Raise ParameterError naming the first non-physical value of ``p``."""
    for f in dataclasses.fields(p):
        value = getattr(p, f.name)
        rule = f.metadata["rule"]
        if rule == "choice":
            if value not in ROLLING_MODELS:
                raise ParameterError(
                    f"parameter {f.name}={value!r}: must be one of {', '.join(ROLLING_MODELS)}"
                )
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"parameter {f.name}={value!r}: must be a real number")
        v = float(value)
        if not math.isfinite(v):
            raise ParameterError(f"parameter {f.name}={v}: must be finite")
        unit = "" if f.metadata["unit"] == "1" else f" {f.metadata['unit']}"  # "1": dimensionless
        if rule == "positive" and not v > 0.0:
            raise ParameterError(f"parameter {f.name}={v}{unit}: must be > 0")
        if rule == "nonneg" and not v >= 0.0:
            raise ParameterError(f"parameter {f.name}={v}{unit}: must be >= 0")
    # With the rules above the mass matrix is positive definite by construction; the check
    # guards against rounding in extreme values (e.g. 1e-300 masses) and future rule changes.
    for i, (load, arm) in enumerate(((p.N1, p.f1), (p.N2, p.f2)), start=1):
        if not math.isfinite(load * arm):
            raise ParameterError(f"rolling torque N{i}*f{i} = {load * arm} N.m: parameters too large")
    try:
        (a, b), (_, d) = mass_matrix(p)
    except OverflowError:  # float ** raises where * gives inf (e.g. l2=1e200)
        raise ParameterError("parameters too large: the mass matrix overflows") from None
    if not (a > 0.0 and a * d - b * b > 0.0 and math.isfinite(a * d - b * b)):
        raise ParameterError(f"mass matrix [[{a:.6g}, {b:.6g}], [{b:.6g}, {d:.6g}]] is not positive definite")


def mass_matrix(p: Params) -> tuple[tuple[float, float], tuple[float, float]]:
    """The constant 2x2 mass matrix of the Maggi equations in (alpha1, alpha2) [kg.m2]."""
    m = p.m1 + p.m2 + p.m4
    Jb = (p.m1 + p.m2) * p.l1**2 + p.m4 * p.l2**2 + p.Iz4 + p.Ix1 + p.Ix2
    k = p.r / 2.0
    g = p.r / (2.0 * p.l1)
    d = (p.m1 - p.m2) * p.l1 * k * g  # = (m1 - m2) r^2 / 4
    common = m * k * k
    yaw = Jb * g * g
    return ((common + 2.0 * d + yaw + p.Iz1, common - yaw), (common - yaw, common - 2.0 * d + yaw + p.Iz2))


def yaw_inertia(p: Params) -> float:
    """Jb: yaw inertia about A of frame and wheels, wheel spin excluded [kg.m2]."""
    return (p.m1 + p.m2) * p.l1**2 + p.m4 * p.l2**2 + p.Iz4 + p.Ix1 + p.Ix2


def params_from_mapping(values: dict[str, Any], base: Params | None = None) -> Params:
    """Build a Params from ``{name: value}``, rejecting unknown names by name."""
    known = {f.name for f in dataclasses.fields(Params)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(
            f"unknown parameter(s): {', '.join(unknown)} (known: {', '.join(sorted(known))})"
        )
    return dataclasses.replace(base or Params(), **values)


def parse_assignment(text: str) -> tuple[str, float | str]:
    """Parse ``NAME=VALUE`` from the command line."""
    if "=" not in text:
        raise ParameterError(f"expected NAME=VALUE, got {text!r}")
    name, raw = (s.strip() for s in text.split("=", 1))
    if name == "rolling_model":
        return name, raw
    try:
        return name, float(raw)
    except ValueError:
        raise ParameterError(f"parameter {name}: {raw!r} is not a number") from None


#: The paper's robot exactly as published: its values and its constant N*f rolling resistance.
PAPER = Params(rolling_model="paper")
