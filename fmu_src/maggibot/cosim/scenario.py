"""Scenarios for ``maggibot simulate``: a TOML file, validated completely before anything runs.

::

    name = "paper"                 # log name: build/<name>.mcap (default: the file's stem)
    fmu = "build/MaggiRobot.fmu"   # optional, relative to this file; default: maggibot builds it

    [simulation]
    start_time = 0.0               # [s]
    stop_time = 21.47              # [s]; default: the torque source's (a manoeuvre's duration)
    step = 0.001                   # communication step [s]
    log_rate = 100.0               # log samples per second [Hz]; 1/(log_rate*step) must be whole

    [parameters]                   # any Params field (SI units); the rest keep the defaults
    m4 = 5.67                      # (the paper's values, smooth rolling: at rest stays at rest)
    rolling_model = "paper"        # the paper's constant N*f instead

    [initial]                      # initial state (the FMU's *_0 parameters, without _0)
    xA = 0.0
    beta = 0.0

    [torques]                      # the torque source, see maggibot.cosim.torque_sources
    type = "feedforward"
    [torques.manoeuvre]
    vA = 0.3

    [sensors]                      # optional: what the log records, see maggibot.cosim.sensors
    rate_noise = 0.005

Unknown keys and bad values raise :class:`~maggibot.cosim.torque_sources.ScenarioError` naming the key.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..core.model import STATE_NAMES
from ..core.params import ROLLING_MODELS, ParameterError, Params
from .sensors import Sensors, parse_sensors
from .torque_sources import Config, ScenarioError, SourceContext, TorqueSource, check_number, make_source

#: The paper's manoeuvre through the FMU, the scenario ``maggibot simulate`` runs by default.
PAPER_SCENARIO = """\
# The paper's manoeuvre (Giergiel & Zylski, Section 3): start-up, straight, 90 degree left arc
# of radius 2 m, straight, braking; driven open loop by its inverse-dynamics torques.
name = "paper"

[simulation]
step = 0.001        # communication step [s]
log_rate = 100.0    # [Hz]

[torques]
type = "feedforward"

[torques.manoeuvre]
vA = 0.3            # cruise speed [m/s]
R = 2.0             # arc radius [m]
turn_deg = 90.0
direction = "left"
"""


@dataclass
class Scenario:
    """A validated scenario."""

    name: str
    params: Params
    x0: tuple[float, ...]
    start_time: float
    stop_time: float
    step: float
    log_rate: float
    source: TorqueSource
    fmu: Path | None  # None: build MaggiRobot.fmu
    text: str  # the TOML text (attached to the log)
    file: Path | None  # where it came from (None: the built-in paper scenario)
    extra_files: tuple[Path, ...] = ()  # input files to attach (a torque CSV)
    #: what the log records (default: the exact outputs)
    sensors: Sensors = dataclasses.field(default_factory=Sensors)

    @property
    def log_every(self) -> int:
        """Communication steps per log sample."""
        return round(1.0 / (self.log_rate * self.step)) if self.log_rate > 0 else 0

    @property
    def n_steps(self) -> int:
        """Communication steps from start to stop (the last one may be shorter)."""
        span = self.stop_time - self.start_time
        n = math.floor(span / self.step + 1e-9)
        return n + (1 if span - n * self.step > 1e-9 * self.step else 0)

    def with_log_rate(self, log_rate: float) -> Scenario:
        return dataclasses.replace(self, log_rate=log_rate)


def load_scenario(path: Path | None = None, fmu: Path | None = None) -> Scenario:
    """Parse and validate a scenario file (``None``: the paper's manoeuvre); ``fmu`` overrides its FMU."""
    if path is None:
        text, base, file = PAPER_SCENARIO, Path.cwd(), None
    else:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(f"scenario {str(path)!r}: cannot read: {exc.strerror}") from None
        base, file = path.resolve().parent, path
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {str(path or 'paper')!r}: not valid TOML: {exc}") from None
    return parse_scenario(data, text, base, file, fmu)


def parse_scenario(
    data: dict[str, object], text: str, base: Path, file: Path | None, fmu_override: Path | None = None
) -> Scenario:
    """Validate a parsed TOML document (see the module docstring)."""
    top = Config(data, "")
    name = top.string("name", default=file.stem if file else "paper")
    if not name or any(c in name for c in "/\\") or name.startswith("."):
        raise ScenarioError(f"name={name!r}: must be a plain file name (no '/', not starting with '.')")
    fmu: Path | None = None
    if top.has("fmu"):
        fmu = Path(top.string("fmu"))
        fmu = fmu if fmu.is_absolute() else base / fmu
    if fmu_override is not None:
        fmu = fmu_override
    if fmu is not None and not fmu.is_file():
        raise ScenarioError(f"fmu={str(fmu)!r}: no such file")

    pcfg = top.table("parameters")
    values: dict[str, float | str] = {}
    known = [f.name for f in dataclasses.fields(Params)]
    for key in list(pcfg.data):
        if key not in known:
            continue  # reported by pcfg.done()
        values[key] = pcfg.string(key, choices=ROLLING_MODELS) if key == "rolling_model" else pcfg.number(key)
    pcfg.done()
    try:
        params = Params(**values)  # type: ignore[arg-type]
    except ParameterError as exc:
        raise ScenarioError(f"parameters: {exc}") from None

    icfg = top.table("initial")
    x0 = tuple(icfg.number(s, 0.0) for s in STATE_NAMES)
    icfg.done()

    scfg = top.table("simulation")
    start = scfg.number("start_time", 0.0)
    step = scfg.number("step", 0.001, "positive")
    log_rate = scfg.number("log_rate", 100.0, "nonneg")
    stop_given = scfg.has("stop_time")
    stop = scfg.number("stop_time") if stop_given else math.nan
    scfg.done()

    source = make_source(top.table("torques"), SourceContext(params, base))
    sensors = parse_sensors(top.table("sensors"))
    top.done()

    if not stop_given:
        default = source.default_stop_time()
        if default is None:
            raise ScenarioError(
                f"simulation.stop_time: missing (torque source {source.type_name!r} has no natural end)"
            )
        stop = start + default
    if not stop > start:
        raise ScenarioError(f"simulation.stop_time={stop}: must be > start_time={start}")
    if step > stop - start:
        raise ScenarioError(f"simulation.step={step}: longer than the run ({stop - start} s)")
    if log_rate > 0:
        per = 1.0 / (log_rate * step)
        if per < 1.0 - 1e-9 or abs(per - round(per)) > 1e-6 * per:
            raise ScenarioError(
                f"simulation.log_rate={log_rate}: must be 1/(n*step) for a whole n >= 1 "
                f"(step {step} s gives at most {1.0 / step:g} Hz)"
            )
    check_number("simulation.stop_time", stop)
    extra: tuple[Path, ...] = ()
    origin = source.describe().get("origin", "")
    if source.type_name == "csv" and origin:
        extra = (Path(origin),)
    return Scenario(name, params, x0, start, stop, step, log_rate, source, fmu, text, file, extra, sensors)
