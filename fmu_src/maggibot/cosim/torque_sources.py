"""Torque sources: what drives the FMU in ``maggibot simulate``, one per scenario.

A scenario's ``[torques]`` table names a source by its ``type``; the run loop asks the source
for the two wheel torques at the start of every communication step and holds them over the
step (zero-order hold, as the FMU's inputs are defined)::

    source = make_source(config_table, context)   # validates every key first
    source.start(params, x0, t0)
    ...
    M1, M2 = source.torques(t, outputs)           # outputs: the FMU's outputs at t

Built in: ``feedforward`` (the inverse-dynamics torques of a :class:`Manoeuvre`, the paper's
converse problem), ``constant``, ``piecewise`` (zero-order-hold table given in the scenario)
and ``csv`` (the same from a CSV file with columns t, M1, M2).

**Extension point.**  Another module adds a source type by subclassing :class:`TorqueSource`
and registering a factory that builds it from its scenario table::

    from maggibot.cosim.torque_sources import Config, SourceContext, TorqueSource, register_source

    class MyController(TorqueSource):
        def torques(self, t, outputs):          # [s], {name: value} -> (M1, M2) [N.m]
            ...

    def build(cfg: Config, ctx: SourceContext) -> MyController:
        gain = cfg.number("gain", default=1.0, rule="positive")   # error names torques.gain
        cfg.done()                                  # rejects keys nobody asked for
        return MyController(gain)

    register_source("controller", build, "feedback controller (tracking-control issue)")

and lists its module in :data:`SOURCE_MODULES`, imported when a scenario asks for a type that
is not yet registered.  A source may also override :meth:`TorqueSource.commanded_path` (drawn
in the log next to the driven path) and :meth:`TorqueSource.default_stop_time`.

The ``outputs`` mapping holds every FMU output by its contract name (``xA``, ``beta``,
``alpha1_dot``, ``vA``, ``T_P`` ... see :mod:`maggibot.core.variables`) at time ``t``, read before the
new torques are set: the states are those at ``t``; the quantities that feed through from the
torques (accelerations, contact forces) are those of the previous step's torques.
"""

from __future__ import annotations

import csv
import importlib
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ..core.errors import MaggibotError
from ..core.params import Params
from ..numerics.manoeuvre import Manoeuvre, ManoeuvreError
from ..numerics.reference import InputError, TorqueTable


class ScenarioError(MaggibotError, ValueError):
    """A scenario that cannot run; the message names the offending key (e.g. ``torques.M1``)."""


#: Modules that register more source types; imported on demand (see the module docstring).
SOURCE_MODULES: tuple[str, ...] = ("maggibot.cosim.controller_source", "maggibot.cosim.excitation_source")


class Config:
    """A scenario table being read: typed getters that name the full key in every error.

    Call :meth:`done` after reading to reject keys that nobody asked for.
    """

    def __init__(self, data: Mapping[str, Any], prefix: str) -> None:
        if not isinstance(data, Mapping):
            raise ScenarioError(f"{prefix}: must be a table, got {type(data).__name__}")
        self.data = dict(data)
        self.prefix = prefix
        self._used: set[str] = set()

    def key(self, name: str) -> str:
        """The full dotted name of ``name`` in this table."""
        return f"{self.prefix}.{name}" if self.prefix else name

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = None) -> Any:
        """The value as parsed from TOML (marks the key as used)."""
        self._used.add(name)
        return self.data.get(name, default)

    def number(self, name: str, default: float | None = None, rule: str = "finite") -> float:
        """A real number; ``rule`` is ``finite``, ``positive`` or ``nonneg``."""
        self._used.add(name)
        if name not in self.data:
            if default is None:
                raise ScenarioError(f"{self.key(name)}: missing (a number is required)")
            return default
        return check_number(self.key(name), self.data[name], rule)

    def string(self, name: str, default: str | None = None, choices: Sequence[str] = ()) -> str:
        self._used.add(name)
        if name not in self.data:
            if default is None:
                raise ScenarioError(f"{self.key(name)}: missing (a string is required)")
            return default
        v = self.data[name]
        if not isinstance(v, str):
            raise ScenarioError(f"{self.key(name)}={v!r}: must be a string")
        if choices and v not in choices:
            raise ScenarioError(f"{self.key(name)}={v!r}: must be one of {', '.join(choices)}")
        return v

    def numbers(self, name: str) -> list[float]:
        """A non-empty array of finite real numbers (required)."""
        self._used.add(name)
        if name not in self.data:
            raise ScenarioError(f"{self.key(name)}: missing (an array of numbers is required)")
        v = self.data[name]
        if not isinstance(v, list) or not v:
            raise ScenarioError(f"{self.key(name)}: must be a non-empty array of numbers")
        return [check_number(f"{self.key(name)}[{i}]", x, "finite") for i, x in enumerate(v)]

    def table(self, name: str) -> Config:
        """A sub-table (empty if absent)."""
        self._used.add(name)
        return Config(self.data.get(name, {}), self.key(name))

    def done(self, allowed_extra: Sequence[str] = ()) -> None:
        """Raise ScenarioError naming every key that was not read."""
        unknown = sorted(set(self.data) - self._used - set(allowed_extra))
        if unknown:
            known = sorted(self._used | set(allowed_extra))
            raise ScenarioError(
                f"unknown key(s) {', '.join(self.key(k) for k in unknown)}"
                + (f" (known here: {', '.join(known)})" if known else "")
            )


def check_number(key: str, value: Any, rule: str = "finite") -> float:
    """``value`` as a float, or ScenarioError naming ``key`` and the rule."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{key}={value!r}: must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{key}={v}: must be finite")
    if rule == "positive" and not v > 0:
        raise ScenarioError(f"{key}={v}: must be > 0")
    if rule == "nonneg" and not v >= 0:
        raise ScenarioError(f"{key}={v}: must be >= 0")
    return v


@dataclass(frozen=True)
class SourceContext:
    """What a source factory may need besides its own table."""

    params: Params
    #: folder of the scenario file, for relative paths (the working directory without a file)
    base_dir: Path


class TorqueSource(ABC):
    """The wheel torques for the run loop; override :meth:`torques`, optionally the rest."""

    #: registry name of the source type (set by :func:`make_source`)
    type_name: str = ""
    #: False for sources that ignore ``outputs``: the run loop then skips reading them each step
    needs_outputs: bool = True

    def start(self, params: Params, x0: Sequence[float], t0: float) -> None:  # noqa: B027
        """Called once before the first step with the parameters, initial state and start time [s]."""

    @abstractmethod
    def torques(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        """Torques (M1, M2) [N.m] to hold over the step starting at ``t`` [s]."""

    def commanded_path(self) -> list[tuple[float, float]] | None:
        """The path (xA, yA) [m] the source means to drive, if it has one (drawn in the log)."""
        return None

    def default_stop_time(self) -> float | None:
        """The run's stop time [s] when the scenario gives none."""
        return None

    def followed_manoeuvre(self) -> Manoeuvre | None:
        """The manoeuvre the source drives (feed-forward) or tracks (controller), if any."""
        return None

    def describe(self) -> dict[str, str]:
        """Settings for the log's metadata (strings)."""
        return {"type": self.type_name}


SourceFactory = Callable[[Config, SourceContext], TorqueSource]


@dataclass(frozen=True)
class _Entry:
    factory: SourceFactory
    help: str


_REGISTRY: dict[str, _Entry] = {}


def register_source(type_name: str, factory: SourceFactory, help: str = "") -> None:
    """Make ``[torques] type = "<type_name>"`` build its source with ``factory``."""
    if not type_name.isidentifier():
        raise ValueError(f"source type name {type_name!r} must be an identifier")
    _REGISTRY[type_name] = _Entry(factory, help)


def source_types() -> dict[str, str]:
    """Registered source types and their one-line help (after importing SOURCE_MODULES)."""
    _load_modules()
    return {k: v.help for k, v in sorted(_REGISTRY.items())}


def _load_modules() -> None:
    for name in SOURCE_MODULES:
        importlib.import_module(name)


def make_source(cfg: Config, ctx: SourceContext) -> TorqueSource:
    """Build the source the ``[torques]`` table asks for; every key is validated here."""
    type_name = cfg.string("type")
    if type_name not in _REGISTRY:
        _load_modules()
    if type_name not in _REGISTRY:
        raise ScenarioError(
            f"{cfg.key('type')}={type_name!r}: unknown torque source (known: {', '.join(sorted(_REGISTRY))})"
        )
    source = _REGISTRY[type_name].factory(cfg, ctx)
    cfg.done()
    source.type_name = type_name
    return source


# ---------------------------------------------------------------------------------------------
# built-in sources


class ConstantSource(TorqueSource):
    """The same torques all the time."""

    needs_outputs = False

    def __init__(self, M1: float, M2: float) -> None:
        self.M1, self.M2 = M1, M2

    def torques(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        return self.M1, self.M2

    def describe(self) -> dict[str, str]:
        return {"type": self.type_name, "M1": repr(self.M1), "M2": repr(self.M2)}


class TableSource(TorqueSource):
    """Piecewise-constant torques: ``M[i]`` from ``t[i]`` to ``t[i+1]`` (the last one holds).

    Before the first time the first value holds.
    """

    needs_outputs = False

    def __init__(self, table: TorqueTable, origin: str = "table") -> None:
        self.table = table
        self.origin = origin

    def torques(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        return self.table(t)

    def default_stop_time(self) -> float | None:
        return self.table.t[-1] if len(self.table.t) > 1 else None

    def describe(self) -> dict[str, str]:
        return {"type": self.type_name, "rows": str(len(self.table.t)), "origin": self.origin}


class FeedforwardSource(TorqueSource):
    """The inverse-dynamics torques of a manoeuvre (the converse problem), open loop.

    The torques are evaluated at each step's start and held; the manoeuvre starts at the run's
    start time and its commanded path at the initial pose (xA_0, yA_0, beta_0).
    """

    needs_outputs = False

    def __init__(self, manoeuvre: Manoeuvre, params: Params) -> None:
        self.manoeuvre = manoeuvre
        self.params = params
        self._fn = manoeuvre.torque_function(params)
        self._pose0 = (0.0, 0.0, 0.0)
        self._t0 = 0.0

    def start(self, params: Params, x0: Sequence[float], t0: float) -> None:
        self._pose0 = (float(x0[0]), float(x0[1]), float(x0[2]))
        self._t0 = t0

    def torques(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        M: tuple[float, float] = self._fn(t - self._t0)
        return M

    def followed_manoeuvre(self) -> Manoeuvre:
        return self.manoeuvre

    def default_stop_time(self) -> float:
        return self.manoeuvre.duration

    def commanded_path(self) -> list[tuple[float, float]]:
        s = self.manoeuvre.sample(self.params, dt=0.05)
        x0, y0, b0 = self._pose0
        c, sn = math.cos(b0), math.sin(b0)
        return [
            (x0 + c * float(x) - sn * float(y), y0 + sn * float(x) + c * float(y))
            for x, y in zip(s["xA"], s["yA"], strict=True)
        ]

    def describe(self) -> dict[str, str]:
        out = {"type": self.type_name}
        out.update({f.name: repr(getattr(self.manoeuvre, f.name)) for f in fields(Manoeuvre)})
        return out


def manoeuvre_from_config(cfg: Config) -> Manoeuvre:
    """A Manoeuvre from a table with any of its fields (SI units, angles in degrees)."""
    values: dict[str, Any] = {}
    for f in fields(Manoeuvre):
        if not cfg.has(f.name):
            continue
        if f.name == "direction":
            values[f.name] = cfg.string(f.name, choices=("left", "right"))
        else:
            values[f.name] = cfg.number(f.name)
    cfg.done()
    try:
        return Manoeuvre(**values)
    except ManoeuvreError as exc:
        raise ScenarioError(f"{cfg.prefix}: {exc}") from None


def _feedforward(cfg: Config, ctx: SourceContext) -> TorqueSource:
    return FeedforwardSource(manoeuvre_from_config(cfg.table("manoeuvre")), ctx.params)


def _constant(cfg: Config, ctx: SourceContext) -> TorqueSource:
    return ConstantSource(cfg.number("M1"), cfg.number("M2"))


def _table(key: str, t: list[float], M1: list[float], M2: list[float], origin: str) -> TableSource:
    if not (len(t) == len(M1) == len(M2)):
        raise ScenarioError(
            f"{key}: t, M1 and M2 must have equal length (got {len(t)}, {len(M1)}, {len(M2)})"
        )
    try:
        return TableSource(TorqueTable.from_arrays(t, M1, M2), origin)
    except InputError as exc:
        raise ScenarioError(f"{key}: {exc}") from None


def _piecewise(cfg: Config, ctx: SourceContext) -> TorqueSource:
    return _table(cfg.prefix, cfg.numbers("t"), cfg.numbers("M1"), cfg.numbers("M2"), "scenario")


def read_torque_csv(path: Path, key: str = "torques.file") -> tuple[list[float], list[float], list[float]]:
    """Columns t [s], M1, M2 [N.m] of a CSV file with a header row (other columns ignored)."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{key}={str(path)!r}: cannot read: {exc.strerror}") from None
    rows = list(csv.reader(line for line in text.splitlines() if line.strip() and not line.startswith("#")))
    if not rows:
        raise ScenarioError(f"{key}={str(path)!r}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("t", "M1", "M2") if c not in header]
    if missing:
        raise ScenarioError(f"{key}={str(path)!r}: missing column(s) {', '.join(missing)} in the header")
    idx = [header.index(c) for c in ("t", "M1", "M2")]
    cols: tuple[list[float], list[float], list[float]] = ([], [], [])
    for n, row in enumerate(rows[1:], start=2):
        for col, i in zip(cols, idx, strict=True):
            try:
                v = float(row[i])
            except (ValueError, IndexError):
                raise ScenarioError(
                    f"{key}={str(path)!r}: line {n}: column {header[i]} is not a number"
                ) from None
            if not math.isfinite(v):
                raise ScenarioError(f"{key}={str(path)!r}: line {n}: column {header[i]} is not finite")
            col.append(v)
    if not cols[0]:
        raise ScenarioError(f"{key}={str(path)!r}: no data rows")
    return cols


def _csv(cfg: Config, ctx: SourceContext) -> TorqueSource:
    name = cfg.string("file")
    path = Path(name) if Path(name).is_absolute() else ctx.base_dir / name
    t, M1, M2 = read_torque_csv(path, cfg.key("file"))
    return _table(cfg.key("file"), t, M1, M2, str(path))


register_source("feedforward", _feedforward, "inverse-dynamics torques of a manoeuvre ([torques.manoeuvre])")
register_source("constant", _constant, "constant torques M1, M2 [N.m]")
register_source("piecewise", _piecewise, "zero-order-hold table: arrays t [s], M1, M2 [N.m]")
register_source("csv", _csv, "zero-order-hold table from a CSV file with columns t, M1, M2")
