"""Validation of an FMU with our variable names against the reference solver, through fmpy.

Cases: (a) the paper's manoeuvre, feed-forward torques zero-order-held at the communication
step, paper parameters; (b) seeded random piecewise-constant torque profiles with randomised,
asymmetric parameters and either rolling model.  The FMU is driven by a small co-simulation
master (:func:`run_cs`): at each communication point ``t_k`` it sets ``M(t_k)``, reads every
output, then steps to ``t_{k+1}``; the reference integrates the same zero-order-held torques
(:class:`maggibot.numerics.reference.TorqueTable`) and is evaluated at the same points.

``interface`` selects how the FMU is run: ``"cs"`` (Co-Simulation) is built in; another
interface (e.g. ``"me"`` for a Model Exchange FMU) is added with :func:`register_runner`.
"""

from __future__ import annotations

import math
import random
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES
from ..core.params import Params
from ..core.variables import OUTPUTS, PARAMETERS, ROLLING_CODES
from ..numerics.manoeuvre import Manoeuvre
from ..numerics.reference import TorqueTable, simulate


class ValidationError(MaggibotError, ValueError):
    """The FMU or the request cannot be validated (missing file, unknown interface ...)."""


#: Tolerance of the max abs error per unit of output.
TOLERANCE_BY_UNIT: dict[str, float] = {
    "m": 1e-9,
    "rad": 1e-9,
    "rad/s": 1e-9,
    "m/s": 1e-9,
    "rad/s2": 1e-8,
    "N": 1e-7,
    "J": 1e-9,
}
TOLERANCES: dict[str, float] = {v.name: TOLERANCE_BY_UNIT[v.unit] for v in OUTPUTS}
OUTPUT_NAMES: tuple[str, ...] = tuple(v.name for v in OUTPUTS)

#: A runner: (extracted FMU dir, model description, start values, times [s], M1, M2 [N.m])
#: -> {output name: values at the times}.
Runner = Callable[
    [str, object, Mapping[str, float | int], np.ndarray, np.ndarray, np.ndarray], dict[str, np.ndarray]
]


@dataclass(frozen=True)
class Case:
    """One comparison: parameters, initial state and zero-order-held torques on a time grid."""

    name: str
    params: Params
    t: np.ndarray  # communication points [s]
    M1: np.ndarray  # torque held on [t_k, t_k+1) [N.m]
    M2: np.ndarray
    x0: tuple[float, ...] = (0.0,) * len(STATE_NAMES)

    @property
    def step(self) -> float:
        return float(self.t[1] - self.t[0])

    def start_values(self) -> dict[str, float | int]:
        """FMU start values for the parameters and the initial state."""
        values: dict[str, float | int] = {}
        for name, value in self.params.as_dict().items():
            values[name] = ROLLING_CODES[str(value)] if name == "rolling_model" else float(value)
        for s, v in zip(STATE_NAMES, self.x0, strict=True):
            values[f"{s}_0"] = float(v)
        return values


@dataclass
class CaseResult:
    case: Case
    errors: dict[str, float]  # max abs error per output over the grid

    @property
    def failures(self) -> list[str]:
        return [n for n, e in self.errors.items() if not e <= TOLERANCES[n]]


@dataclass
class Report:
    fmu: Path
    interface: str
    problems: list[str]  # fmpy.validation.validate_fmu messages
    results: list[CaseResult] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems and all(not r.failures for r in self.results)

    def table(self) -> str:
        """The error table: max abs error per output (rows) and case (columns)."""
        names = [f"{r.case.name} (h={r.case.step:g} s)" for r in self.results]
        w = max(12, *(len(n) for n in names)) if names else 12
        head = (
            f"{'output':<12} {'unit':<7}" + "".join(f" {n:>{w}}" for n in names) + f" {'tolerance':>10}  ok"
        )
        lines = [head, "-" * len(head)]
        units = {v.name: v.unit for v in OUTPUTS}
        for o in OUTPUT_NAMES:
            errs = [r.errors[o] for r in self.results]
            ok = all(e <= TOLERANCES[o] for e in errs)
            lines.append(
                f"{o:<12} {units[o]:<7}"
                + "".join(f" {e:>{w}.3e}" for e in errs)
                + f" {TOLERANCES[o]:>10.0e}  {'yes' if ok else 'NO'}"
            )
        lines.append("")
        lines.append("fmpy validate: " + ("no problems" if not self.problems else "; ".join(self.problems)))
        lines.append(f"result: {'PASS' if self.ok else 'FAIL'}")
        return "\n".join(lines)


# -- the cases ----------------------------------------------------------------------------------
def _grid(t_end: float, step: float) -> np.ndarray:
    if not (math.isfinite(step) and step > 0):
        raise ValidationError(f"communication step {step} s: must be finite and > 0")
    n = round(t_end / step)
    if n < 1:
        raise ValidationError(f"communication step {step} s is longer than the run ({t_end} s)")
    return np.arange(n + 1) * step


def manoeuvre_case(step: float = 0.01, params: Params | None = None) -> Case:
    """The paper's manoeuvre: feed-forward torques sampled (zero-order hold) at ``step`` [s]."""
    p = params or Params()
    man = Manoeuvre()
    t = _grid(man.duration, step)
    tf = man.torque_function(p)
    M = np.array([tf(float(tk)) for tk in t])
    return Case("manoeuvre", p, t, M[:, 0], M[:, 1])


def random_case(seed: int, step: float = 0.01, t_end: float = 6.0) -> Case:
    """Random asymmetric parameters (+-30 % around the paper's), a random rolling model, random
    initial speeds and piecewise-constant torques switching every 0.2-1.5 s, on the ``step`` grid."""
    rng = random.Random(seed)
    base = Params()
    values: dict[str, float | str] = {}
    for name in ("m1", "m2", "m4", "r", "l1", "Iz1", "Iz2", "Ix1", "Ix2", "Iz4", "N1", "N2", "f1", "f2"):
        values[name] = float(getattr(base, name)) * rng.uniform(0.7, 1.3)
    values["l2"] = base.l2 * rng.uniform(-0.5, 1.5)
    values["rolling_model"] = rng.choice(("paper", "smooth"))
    values["rolling_eps"] = rng.uniform(0.05, 0.5)
    p = Params(**values)  # type: ignore[arg-type]
    t = _grid(t_end, step)
    R1, R2 = p.N1 * p.f1, p.N2 * p.f2
    M1 = np.empty_like(t)
    M2 = np.empty_like(t)
    k = 0
    while k < t.size:
        n = max(1, round(rng.uniform(0.2, 1.5) / step))
        M1[k : k + n] = R1 + rng.uniform(-0.4, 0.8)
        M2[k : k + n] = R2 + rng.uniform(-0.4, 0.8)
        k += n
    x0 = (
        rng.uniform(-1, 1),
        rng.uniform(-1, 1),
        rng.uniform(-math.pi, math.pi),
        0.0,
        0.0,
        rng.uniform(0.0, 4.0),
        rng.uniform(0.0, 4.0),
    )
    return Case(f"random{seed}", p, t, M1, M2, x0)


def reference_outputs(case: Case) -> dict[str, np.ndarray]:
    """The reference solver's outputs at the case's communication points."""
    table = TorqueTable.from_arrays(case.t.tolist(), case.M1.tolist(), case.M2.tolist())
    traj = simulate(case.params, table, float(case.t[-1]), case.x0, t_eval=case.t)
    return traj.outputs()


# -- running an FMU -----------------------------------------------------------------------------
def variable_refs(md: Any, start_values: Mapping[str, float | int]) -> tuple[dict[str, int], dict[str, str]]:
    """Value references and types by name; refuses an FMU lacking our inputs, outputs or parameters."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    missing = [n for n in ("M1", "M2", *OUTPUT_NAMES, *start_values) if n not in vr]
    if missing:
        raise ValidationError(f"the FMU lacks the variables: {', '.join(missing)}")
    return vr, types


def initialize(
    fmu: Any,
    vr: Mapping[str, int],
    types: Mapping[str, str],
    start_values: Mapping[str, float | int],
    t0: float,
    M0: tuple[float, float],
) -> None:
    """Set up an instantiated FMU (CS or ME) at ``t0`` with the start values and torques M0 [N.m]."""
    fmu.setupExperiment(startTime=t0)
    fmu.enterInitializationMode()
    for name, value in start_values.items():
        if types[name] == "Integer":
            fmu.setInteger([vr[name]], [int(value)])
        else:
            fmu.setReal([vr[name]], [float(value)])
    fmu.setReal([vr["M1"], vr["M2"]], list(M0))
    fmu.exitInitializationMode()


def run_cs(
    unzipdir: str,
    md: object,
    start_values: Mapping[str, float | int],
    t: np.ndarray,
    M1: np.ndarray,
    M2: np.ndarray,
) -> dict[str, np.ndarray]:
    """Run a Co-Simulation FMU over ``t``: set M(t_k), read the outputs, step to t_{k+1}."""
    from fmpy.fmi2 import FMU2Slave

    mdx = md  # fmpy.model_description.ModelDescription
    vr, types = variable_refs(mdx, start_values)
    out_vrs = [vr[n] for n in OUTPUT_NAMES]
    in_vrs = [vr["M1"], vr["M2"]]
    fmu = FMU2Slave(
        guid=mdx.guid,  # type: ignore[attr-defined]
        unzipDirectory=unzipdir,
        modelIdentifier=mdx.coSimulation.modelIdentifier,  # type: ignore[attr-defined]
        instanceName="validation",
    )
    fmu.instantiate()
    try:
        initialize(fmu, vr, types, start_values, float(t[0]), (float(M1[0]), float(M2[0])))
        rows = np.empty((t.size, len(out_vrs)))
        for k in range(t.size):
            fmu.setReal(in_vrs, [float(M1[k]), float(M2[k])])
            rows[k] = fmu.getReal(out_vrs)
            if k + 1 < t.size:
                fmu.doStep(
                    currentCommunicationPoint=float(t[k]), communicationStepSize=float(t[k + 1] - t[k])
                )
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return {n: rows[:, i] for i, n in enumerate(OUTPUT_NAMES)}


_RUNNERS: dict[str, Runner] = {"cs": run_cs}


def register_runner(interface: str, runner: Runner) -> None:
    """Add a way of running an FMU (e.g. ``"me"``: Model Exchange with an integrator)."""
    _RUNNERS[interface] = runner


def compare(outputs: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Max abs error per output; NaN anywhere counts as an infinite error."""
    errors = {}
    for n in OUTPUT_NAMES:
        d = np.abs(np.asarray(outputs[n]) - np.asarray(reference[n]))
        errors[n] = float(np.max(d)) if np.all(np.isfinite(d)) else math.inf
    return errors


def default_cases(step: float = 0.01, n_random: int = 3, seed: int = 1) -> list[Case]:
    """The manoeuvre and ``n_random`` random profiles (seeds seed, seed+1, ...) at ``step``."""
    return [manoeuvre_case(step), *(random_case(seed + i, step) for i in range(n_random))]


def validate(
    fmu_path: Path | str,
    interface: str = "cs",
    cases: Sequence[Case] | None = None,
    *,
    step: float = 0.01,
    n_random: int = 3,
    seed: int = 1,
) -> Report:
    """Check an FMU: fmpy's static validation, then every case against the reference solver."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.validation import validate_fmu

    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise ValidationError(f"no FMU at {fmu_path}")
    if interface not in _RUNNERS:
        raise ValidationError(f"interface {interface!r}: known are {', '.join(sorted(_RUNNERS))}")
    if not zipfile.is_zipfile(fmu_path):
        raise ValidationError(f"{fmu_path} is not an FMU (not a zip archive)")
    try:
        md = read_model_description(str(fmu_path))
    except Exception as exc:  # fmpy raises assorted errors for a broken modelDescription.xml
        raise ValidationError(f"{fmu_path.name}: cannot read modelDescription.xml ({exc})") from None
    problems = [str(p) for p in validate_fmu(str(fmu_path))]
    if interface == "cs" and md.coSimulation is None:
        raise ValidationError(f"{fmu_path.name} has no Co-Simulation interface")
    if interface == "me" and md.modelExchange is None:
        raise ValidationError(f"{fmu_path.name} has no Model Exchange interface")
    have = {v.name for v in md.modelVariables}
    known_params = [v.name for v in PARAMETERS]
    missing = sorted(set(known_params) - have)
    if missing:
        raise ValidationError(f"{fmu_path.name} lacks the parameters: {', '.join(missing)}")
    report = Report(fmu_path, interface, problems)
    tmp = tempfile.mkdtemp(prefix="maggibot_validate_")
    try:
        unzipdir = extract(str(fmu_path), unzipdir=tmp)
        for case in cases if cases is not None else default_cases(step, n_random, seed):
            try:
                out = _RUNNERS[interface](unzipdir, md, case.start_values(), case.t, case.M1, case.M2)
            except FMICallException as exc:  # a refused step: the run is incomplete, never compared
                raise ValidationError(
                    f"{fmu_path.name}: case {case.name!r}: the FMU refused a call ({exc}); the run is "
                    "incomplete, nothing compared"
                ) from None
            short = [n for n in OUTPUT_NAMES if len(out.get(n, ())) != case.t.size]
            if short:
                raise ValidationError(
                    f"{fmu_path.name}: case {case.name!r}: the run returned {len(out.get(short[0], ()))} of "
                    f"{case.t.size} samples of {short[0]}: truncated"
                )
            report.results.append(CaseResult(case, compare(out, reference_outputs(case))))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return report
