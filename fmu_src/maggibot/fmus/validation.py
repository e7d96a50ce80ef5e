"""Validation of an FMU with our variable names against the reference solver, through fmpy.

Cases: (a) the paper's manoeuvre, feed-forward torques zero-order-held at the communication
step, paper parameters; (b) seeded random piecewise-constant torque profiles with randomised,
asymmetric parameters and either rolling model.  The FMU is driven by a small co-simulation
master (:func:`run_cs`): at each communication point ``t_k`` it sets ``M(t_k)``, reads every
output, then steps to ``t_{k+1}``; the reference integrates the same zero-order-held torques
(:class:`maggibot.numerics.reference.TorqueTable`) and is evaluated at the same points.

``interface`` selects how the FMU is run, from the table :data:`RUNNERS`: ``"cs"``
(Co-Simulation, :func:`run_cs`) or ``"me"`` (Model Exchange integrated by scipy's DOP853,
:func:`run_me`).  Every runner drives one :class:`maggibot.fmus.session.FmuSession`, reset
between cases.
"""

from __future__ import annotations

import ctypes
import math
import random
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES
from ..core.params import ROLLING_MODELS, Params
from ..core.variables import OUTPUTS, PARAMETERS, start_values
from ..numerics.manoeuvre import Manoeuvre
from ..numerics.reference import TorqueTable, simulate
from .session import FmuError, FmuSession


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
    "1": 1e-8,  # mu_req, slip_margin: N-level force errors over N ~ 30 N loads
}
TOLERANCES: dict[str, float] = {v.name: TOLERANCE_BY_UNIT[v.unit] for v in OUTPUTS}
OUTPUT_NAMES: tuple[str, ...] = tuple(v.name for v in OUTPUTS)

#: A runner's master: (session, start values, times [s], M1, M2 [N.m]) -> {output name: values
#: at the times}.  The session is opened with the runner's interface and is reset before each call.
Master = Callable[
    [FmuSession, Mapping[str, float | int], np.ndarray, np.ndarray, np.ndarray], dict[str, np.ndarray]
]


@dataclass(frozen=True)
class Runner:
    """How ``validate --interface NAME`` runs an FMU: the FMI interface and the master."""

    fmi_type: str  # "CoSimulation" | "ModelExchange"
    master: Master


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
        return start_values(self.params, self.x0)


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
    values["rolling_model"] = rng.choice(ROLLING_MODELS)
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
def _start(
    session: FmuSession, values: Mapping[str, float | int], t0: float, M0: tuple[float, float]
) -> None:
    """Set up the (reset) session at ``t0`` with the start values and the torques M0 [N.m]."""
    try:
        session.refs(["M1", "M2", *OUTPUT_NAMES, *values])
    except FmuError:
        missing = [n for n in ("M1", "M2", *OUTPUT_NAMES, *values) if n not in session.vr]
        raise ValidationError(f"the FMU lacks the variables: {', '.join(missing)}") from None
    session.start(values, start_time=t0, inputs={"M1": M0[0], "M2": M0[1]})


def run_cs(
    session: FmuSession,
    start_values: Mapping[str, float | int],
    t: np.ndarray,
    M1: np.ndarray,
    M2: np.ndarray,
) -> dict[str, np.ndarray]:
    """Run a Co-Simulation FMU over ``t``: set M(t_k), read the outputs, step to t_{k+1}."""
    _start(session, start_values, float(t[0]), (float(M1[0]), float(M2[0])))
    fmu = session.fmu
    out_vrs = session.refs(OUTPUT_NAMES)
    in_vrs = session.refs(("M1", "M2"))
    rows = np.empty((t.size, len(out_vrs)))
    for k in range(t.size):
        fmu.setReal(in_vrs, [float(M1[k]), float(M2[k])])
        rows[k] = fmu.getReal(out_vrs)
        if k + 1 < t.size:
            fmu.doStep(currentCommunicationPoint=float(t[k]), communicationStepSize=float(t[k + 1] - t[k]))
    return {n: rows[:, i] for i, n in enumerate(OUTPUT_NAMES)}


def run_me(
    session: FmuSession,
    start_values: Mapping[str, float | int],
    t: np.ndarray,
    M1: np.ndarray,
    M2: np.ndarray,
) -> dict[str, np.ndarray]:
    """A Model Exchange master: scipy's DOP853 at rtol = atol = 1e-12 over ``fmi2GetDerivatives``,
    restarting at every communication point ``t_k``, where the torques change (an event:
    ``fmi2EnterEventMode``, set M(t_k), ``fmi2NewDiscreteStates``).  The outputs are read at each
    ``t_k`` after the torques are set, as :func:`run_cs` does."""
    from scipy.integrate import solve_ivp

    _start(session, start_values, float(t[0]), (float(M1[0]), float(M2[0])))
    fmu = session.fmu
    nx = session.md.numberOfContinuousStates
    in_vrs = session.refs(("M1", "M2"))
    out_vrs = session.refs(OUTPUT_NAMES)
    xb = np.zeros(nx)
    dxb = np.zeros(nx)
    px = xb.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    pdx = dxb.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def set_inputs(k: int) -> None:
        fmu.setReal(in_vrs, [float(M1[k]), float(M2[k])])
        while fmu.newDiscreteStates()[0]:  # newDiscreteStatesNeeded
            pass

    def rhs(time: float, x: np.ndarray) -> np.ndarray:
        fmu.setTime(time)
        xb[:] = x
        fmu.setContinuousStates(px, nx)
        fmu.getDerivatives(pdx, nx)
        return dxb.copy()

    rows = np.empty((len(t), len(out_vrs)))
    fmu.getContinuousStates(px, nx)
    x = xb.copy()
    for k in range(len(t)):
        if k > 0:
            fmu.enterEventMode()
        set_inputs(k)
        fmu.enterContinuousTimeMode()
        fmu.setTime(float(t[k]))
        xb[:] = x
        fmu.setContinuousStates(px, nx)
        rows[k] = fmu.getReal(out_vrs)
        if k + 1 < len(t):
            sol = solve_ivp(rhs, (float(t[k]), float(t[k + 1])), x, method="DOP853", rtol=1e-12, atol=1e-12)
            if not sol.success:
                raise ValidationError(f"ME integration failed on [{t[k]}, {t[k + 1]}]: {sol.message}")
            x = sol.y[:, -1]
    return {n: rows[:, i] for i, n in enumerate(OUTPUT_NAMES)}


#: The ways of running an FMU, by ``validate --interface`` name.
RUNNERS: dict[str, Runner] = {
    "cs": Runner("CoSimulation", run_cs),  # the FMU's own fmi2DoStep
    "me": Runner("ModelExchange", run_me),  # scipy DOP853 over fmi2GetDerivatives
}


def manoeuvre_zoh(step: float = 0.01) -> tuple[np.ndarray, np.ndarray, Any]:
    """The paper's manoeuvre, feed-forward torques held over ``step`` [s]: (t, M [n, 2], reference)."""
    p = Params()
    man = Manoeuvre()
    f = man.torque_function(p)
    T = man.duration
    n = max(1, math.ceil(T / step - 1e-9))
    te = np.array([min(k * step, T) for k in range(n + 1)])
    M = np.array([f(float(t)) for t in te[:-1]])
    ref = simulate(
        p, TorqueTable.from_arrays(te[:-1].tolist(), M[:, 0].tolist(), M[:, 1].tolist()), T, t_eval=te
    )
    return te, M, ref


def me_manoeuvre_error(
    fmu: Path, rtol: float, step: float = 0.01, zoh: tuple[Any, Any, Any] | None = None
) -> float:
    """Max position error [m] of the FMU's Model Exchange run by fmpy's CVode at ``rtol`` over the
    manoeuvre against the reference solver.  Inputs are piecewise constant (a repeated time at each
    change), so fmpy handles every change as an event."""
    from fmpy import simulate_fmu

    te, M, ref = zoh if zoh is not None else manoeuvre_zoh(step)
    rows = []
    for k in range(len(te) - 1):
        rows += [(te[k], M[k, 0], M[k, 1]), (te[k + 1], M[k, 0], M[k, 1])]
    sig = np.array(rows, dtype=[("time", float), ("M1", float), ("M2", float)])
    r = simulate_fmu(
        str(fmu),
        fmi_type="ModelExchange",
        stop_time=float(te[-1]),
        output_interval=float(te[1] - te[0]),
        solver="CVode",
        relative_tolerance=rtol,
        input=sig,
        output=["xA", "yA"],
    )
    idx = np.searchsorted(r["time"], te + 1e-9, side="right") - 1  # last sample at each grid time
    if not np.allclose(r["time"][idx], te, atol=1e-9):
        raise RuntimeError("fmpy did not report the communication points")
    return max(float(np.max(np.abs(r[n][idx] - ref[n]))) for n in ("xA", "yA"))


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
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise ValidationError(f"no FMU at {fmu_path}")
    if interface not in RUNNERS:
        raise ValidationError(f"interface {interface!r}: known are {', '.join(RUNNERS)}")
    if not zipfile.is_zipfile(fmu_path):
        raise ValidationError(f"{fmu_path} is not an FMU (not a zip archive)")
    try:
        md = read_model_description(str(fmu_path))
    except Exception as exc:  # fmpy raises assorted errors for a broken modelDescription.xml
        raise ValidationError(f"{fmu_path.name}: cannot read modelDescription.xml ({exc})") from None
    problems = [str(p) for p in validate_fmu(str(fmu_path))]
    runner = RUNNERS[interface]
    if (md.coSimulation if runner.fmi_type == "CoSimulation" else md.modelExchange) is None:
        kind = "Co-Simulation" if runner.fmi_type == "CoSimulation" else "Model Exchange"
        raise ValidationError(f"{fmu_path.name} has no {kind} interface")
    have = {v.name for v in md.modelVariables}
    known_params = [v.name for v in PARAMETERS]
    missing = sorted(set(known_params) - have)
    if missing:
        raise ValidationError(f"{fmu_path.name} lacks the parameters: {', '.join(missing)}")
    report = Report(fmu_path, interface, problems)
    try:
        session = FmuSession.open(fmu_path, fmi_type=runner.fmi_type)
    except FmuError as exc:
        raise ValidationError(str(exc)) from None
    with session:
        for case in cases if cases is not None else default_cases(step, n_random, seed):
            session.reset()
            try:
                out = runner.master(session, case.start_values(), case.t, case.M1, case.M2)
            except ValidationError:
                raise
            except Exception as exc:  # fmpy's FMICallException: the FMU refused a call
                fmu_text = session.message_text()
                raise ValidationError(
                    f"{fmu_path.name}, case {case.name}: {exc}" + (f" [FMU: {fmu_text}]" if fmu_text else "")
                ) from None
            report.results.append(CaseResult(case, compare(out, reference_outputs(case))))
    return report
