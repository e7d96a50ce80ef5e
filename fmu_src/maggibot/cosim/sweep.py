"""Parameter sweeps of the tracking controller: many closed-loop runs, on dask or serially.

A sweep spec (TOML) fixes the robot, the manoeuvre, the controller and the distributions of
the varied values.  The design (every run's varied values) is drawn up front from the seed, so a
run's inputs (and with them its figures) do not depend on how the runs are spread over workers.
Runs are cut into chunks of a fixed size (``chunk``); a chunk is one task, which carries only its
rows of the design matrix (the runs are built where they run).  Solvers:

* ``fmu`` (default): the robot FMU (MaggiRobot.fmu, pythonfmu) driven by
  :class:`maggibot.core.control_law.TrackingController` step by step with fmpy; one FMU instance per
  worker process, reset (fmi2Reset) between runs, freed and its extracted folder removed when the
  sweep ends;
* ``batched`` (``--fast``): the compiled batched core (:mod:`maggibot.numerics.compiled`, the
  generated C model and law, built once per machine) where a C compiler exists, else the numpy
  batched solver (:func:`maggibot.numerics.batched.track`); ``compiled`` and ``numpy`` name one
  of them.  Same integration scheme as the FMU, so the figures agree to rounding.

Every row has a ``status`` (``ok`` or ``failed``) and a ``reason`` (empty when ok): a run that
cannot be simulated (parameters out of range, a refused FMU step, a diverged state, a crashed
task) is a failed row with NaN figures, never the end of the sweep.  Rows stream, in run order,
into a table (:class:`TableSink`: Parquet or CSV) written beside the target and renamed onto it
when the sweep completes; the driver holds at most a window of chunks in memory.

The spec::

    seed = 1
    runs = 100                 # (design = "grid": the grid's size; omit it)
    design = "random"          # random | grid | lhs | sobol (scipy.stats.qmc)
    chunk = 16                 # runs per task
    step = 0.01                # controller period = FMU communication step [s]
    batched_substep = 0.01     # --fast: RK4 sub-step bound [s] (default: step; the FMU's 1 ms
                               # gives the FMU's numbers to rounding, 10x slower)
    [robot]                    # the nominal robot (Params overrides)
    [manoeuvre]                # Manoeuvre fields
    [x0]                       # initial xA, yA [m], beta [rad]
    yA = 0.05
    [controller]               # Gains fields, and the controller's model:
    mismatch = 1.2             # m4 and Iz4 of the nominal robot times this ...
    [controller.model]         # ... or explicit parameter values
    [vary]                     # robot parameters, manoeuvre.<field>, x0.<xA|yA|beta>
    m4 = { dist = "uniform", low = 5.0, high = 6.5 }     # grid: add levels = 5
    Iz4 = { dist = "normal", mean = 0.154, std = 0.01 }
    "manoeuvre.vA" = { values = [0.2, 0.3] }

``random`` draws each key from its distribution (one stream, keys in sorted order); ``lhs`` and
``sobol`` (scrambled) draw points of the unit cube and map each coordinate through the key's
distribution (inverse CDF; ``values``: equal bins); ``grid`` is the product of every key's
``values`` (or ``levels`` equally spaced points of a uniform range), the first key slowest.
"""

from __future__ import annotations

import atexit
import dataclasses
import hashlib
import itertools
import math
import os
import re
import tempfile
import tomllib
from collections.abc import Generator, Iterator, Mapping, Sequence
from contextlib import suppress
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..core import control_law, model
from ..core.control_law import TORQUES, ControlError, Gains, Reference, TrackingController
from ..core.errors import MaggibotError
from ..core.params import REAL_NAMES, ParameterError, Params, mass_matrix, params_from_mapping
from ..core.variables import start_values
from ..fmus.session import FmuSession
from ..numerics import batched
from ..numerics.manoeuvre import Manoeuvre, ManoeuvreError
from ..numerics.tracking import reference_for


class SweepError(MaggibotError, ValueError):
    """A sweep spec or request that cannot run (the message names the key)."""


X0_KEYS = ("xA", "yA", "beta")
MANOEUVRE_FIELDS = tuple(f.name for f in dataclasses.fields(Manoeuvre))
#: Figures per run (see :func:`maggibot.numerics.batched.run_figures`) and their units.
FIGURES = batched.FIGURES
DESIGNS = ("random", "grid", "lhs", "sobol")
SOLVERS = ("fmu", "batched", "compiled", "numpy")
#: Most runs in one sweep (the design matrix is held in memory: 8 bytes per run and key).
MAX_RUNS = 10**8
#: The row status values.
OK, FAILED = "ok", "failed"


@dataclass(frozen=True)
class RunSpec:
    """One run, fully specified."""

    run: int
    params: dict[str, Any]
    manoeuvre: dict[str, Any]
    x0: tuple[float, float, float]
    varied: dict[str, Any]


@dataclass(frozen=True)
class Common:
    """What all runs share: the controller and the step."""

    gains: dict[str, float]
    model: dict[str, Any]
    step: float
    batched_substep: float


def _number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


@dataclass
class Spec:
    """A parsed sweep spec."""

    seed: int = 0
    runs: int | None = None
    design: str = "random"
    chunk: int = 16
    step: float = 0.01
    batched_substep: float | None = None
    robot: dict[str, Any] = field(default_factory=dict)
    manoeuvre: dict[str, Any] = field(default_factory=dict)
    x0: dict[str, float] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    vary: dict[str, dict[str, Any]] = field(default_factory=dict)

    @classmethod
    def from_toml(cls, path: Path) -> Spec:
        try:
            data = tomllib.loads(Path(path).read_text())
        except OSError as exc:
            raise SweepError(f"{path}: cannot read: {exc.strerror}") from None
        except UnicodeDecodeError:
            raise SweepError(f"{path}: not UTF-8 text") from None
        except tomllib.TOMLDecodeError as exc:
            raise SweepError(f"{path}: not valid TOML: {exc}") from None
        return cls.from_mapping(data)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> Spec:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SweepError(f"unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(known))})")
        spec = cls(**{k: v for k, v in data.items()})
        spec.check()
        return spec

    @property
    def n_runs(self) -> int:
        """Number of runs (a grid's size, else ``runs``, default 1)."""
        if self.design == "grid":
            return math.prod(len(_grid_levels(k, d)) for k, d in self.vary.items()) if self.vary else 1
        return 1 if self.runs is None else self.runs

    def check(self) -> None:
        """Validate everything that can be checked before the first run (names the key)."""
        for name in ("seed", "chunk"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name == "seed" else 1):
                raise SweepError(f"{name}={v!r}: must be an integer >= {0 if name == 'seed' else 1}")
        r = self.runs
        if r is not None and (isinstance(r, bool) or not isinstance(r, int) or not 1 <= r <= MAX_RUNS):
            raise SweepError(f"runs={r!r}: must be an integer from 1 to {MAX_RUNS}")
        if self.design not in DESIGNS:
            raise SweepError(f"design={self.design!r}: must be one of {', '.join(DESIGNS)}")
        if not (_number(self.step) and self.step > 0):
            raise SweepError(f"step={self.step!r}: must be a number > 0 [s]")
        b = self.batched_substep
        if b is not None and not (_number(b) and b > 0):
            raise SweepError(f"batched_substep={b!r}: must be a number > 0 [s]")
        for name in ("robot", "manoeuvre", "x0", "controller", "vary"):
            if not isinstance(getattr(self, name), dict):
                raise SweepError(f"[{name}]: must be a table")
        bad = sorted(set(self.x0) - set(X0_KEYS))
        if bad:
            raise SweepError(f"x0.{bad[0]}: unknown (known: {', '.join(X0_KEYS)})")
        for k, v in self.x0.items():
            if not _number(v):
                raise SweepError(f"x0.{k}={v!r}: must be a finite number")
        bad = sorted(set(self.manoeuvre) - set(MANOEUVRE_FIELDS))
        if bad:
            raise SweepError(f"manoeuvre.{bad[0]}: unknown (known: {', '.join(MANOEUVRE_FIELDS)})")
        try:
            man = Manoeuvre(**self.manoeuvre)
        except (ManoeuvreError, TypeError, ValueError) as exc:
            raise SweepError(f"[manoeuvre]: {exc}") from None
        if self.step > man.duration / 10:
            raise SweepError(
                f"step={self.step!r}: longer than a tenth of the manoeuvre ({man.duration:.6g} s); "
                "the controller needs at least 10 samples"
            )
        gains = {f.name for f in dataclasses.fields(Gains)}
        bad = sorted(set(self.controller) - gains - {"mismatch", "model"})
        if bad:
            raise SweepError(
                f"controller.{bad[0]}: unknown (known: {', '.join(sorted(gains))}, mismatch, model)"
            )
        for key, d in self.vary.items():
            _check_vary(key, d, self.design)
        if self.design == "grid" and self.vary:
            size = self.n_runs
            if self.runs is not None and self.runs != size:
                raise SweepError(
                    f"runs={self.runs}: the grid has {size} points (omit runs with design = 'grid')"
                )
            if size > MAX_RUNS:
                raise SweepError(f"the grid has {size} points, more than {MAX_RUNS}")
        self.common()  # validates the controller

    def common(self) -> Common:
        """The controller settings of every run (validated)."""
        c = dict(self.controller)
        model_over = c.pop("model", {})
        mismatch = c.pop("mismatch", None)
        try:
            nominal = params_from_mapping(self.robot)
        except (ParameterError, TypeError, ValueError) as exc:
            raise SweepError(f"[robot]: {exc}") from None
        try:
            gains = Gains(**c)
            if mismatch is not None:
                if isinstance(mismatch, bool) or not isinstance(mismatch, int | float) or not mismatch > 0:
                    raise SweepError(f"controller.mismatch={mismatch!r}: must be a number > 0")
                nominal = nominal.replace(m4=nominal.m4 * mismatch, Iz4=nominal.Iz4 * mismatch)
            if not isinstance(model_over, dict):
                raise SweepError("[controller.model]: must be a table")
            mdl = params_from_mapping(model_over, base=nominal)
        except (ParameterError, TypeError, ValueError) as exc:
            if isinstance(exc, SweepError):
                raise
            raise SweepError(f"[controller]: {exc}") from None
        sub = self.step if self.batched_substep is None else self.batched_substep
        return Common(dataclasses.asdict(gains), mdl.as_dict(), float(self.step), float(sub))


def _check_vary(key: str, d: Any, design: str = "random") -> None:
    if not isinstance(d, dict):
        raise SweepError(f"vary.{key}: must be a table like {{ dist = 'uniform', low = .., high = .. }}")
    target, _, name = key.partition(".")
    if name:
        ok = (target == "manoeuvre" and name in MANOEUVRE_FIELDS and name != "direction") or (
            target == "x0" and name in X0_KEYS
        )
    else:
        ok = key in REAL_NAMES
    if not ok:
        raise SweepError(
            f"vary.{key}: not a variable (robot parameters {', '.join(REAL_NAMES)}; "
            f"manoeuvre.<field>; x0.<{'|'.join(X0_KEYS)}>)"
        )
    if "values" in d:
        v = d["values"]
        if set(d) != {"values"} or not isinstance(v, list) or not v:
            raise SweepError(f"vary.{key}.values: must be a non-empty array (and alone)")
        for x in v:
            if not _number(x):
                raise SweepError(f"vary.{key}.values: {x!r} is not a finite number")
        return
    dist = d.get("dist")
    need = {"uniform": ("low", "high"), "normal": ("mean", "std")}
    if dist not in need:
        raise SweepError(f"vary.{key}.dist={dist!r}: must be 'uniform' or 'normal' (or give values = [...])")
    extra = sorted(set(d) - {"dist", *need[dist], "levels"})
    if extra:
        raise SweepError(f"vary.{key}.{extra[0]}: unknown for dist = {dist!r}")
    for k in need[dist]:
        if not _number(d.get(k)):
            raise SweepError(f"vary.{key}.{k}: missing or not a finite number")
    if dist == "uniform" and not d["high"] >= d["low"]:
        raise SweepError(f"vary.{key}: high must be >= low")
    if dist == "normal" and not d["std"] >= 0:
        raise SweepError(f"vary.{key}.std: must be >= 0")
    if design == "grid":
        lv = d.get("levels")
        if dist != "uniform" or isinstance(lv, bool) or not isinstance(lv, int) or lv < 1:
            raise SweepError(
                f"vary.{key}: design = 'grid' needs values = [...] or a uniform range with levels = <n >= 1>"
            )
    elif "levels" in d:
        raise SweepError(f"vary.{key}.levels: only for design = 'grid'")


def _grid_levels(key: str, d: dict[str, Any]) -> list[float]:
    if "values" in d:
        return [float(v) for v in d["values"]]
    if d.get("dist") != "uniform" or not isinstance(d.get("levels"), int):
        raise SweepError(f"vary.{key}: design = 'grid' needs values = [...] or a uniform range with levels")
    n = d["levels"]
    return (
        [float(v) for v in np.linspace(d["low"], d["high"], n)] if n > 1 else [0.5 * (d["low"] + d["high"])]
    )


def _from_unit(d: dict[str, Any], u: np.ndarray) -> np.ndarray:
    """Map points u in [0, 1) through a key's distribution (inverse CDF)."""
    if "values" in d:
        v = np.asarray(d["values"], dtype=float)
        return v[np.minimum((u * len(v)).astype(int), len(v) - 1)]
    if d["dist"] == "uniform":
        return d["low"] + u * (d["high"] - d["low"])
    from scipy.stats import norm

    return np.asarray(norm.ppf(u, loc=d["mean"], scale=d["std"]), dtype=float)


def design_matrix(spec: Spec) -> tuple[tuple[str, ...], np.ndarray]:
    """The varied keys (sorted) and every run's values, shape (runs, keys)."""
    keys = tuple(sorted(spec.vary))
    n = spec.n_runs
    if not keys:
        return keys, np.empty((n, 0))
    if spec.design == "random":  # one stream, keys in sorted order
        rng = np.random.default_rng(spec.seed)
        cols = []
        for key in keys:
            d = spec.vary[key]
            if "values" in d:
                idx = rng.integers(0, len(d["values"]), size=n)
                cols.append(np.asarray(d["values"], dtype=float)[idx])
            elif d["dist"] == "uniform":
                cols.append(rng.uniform(d["low"], d["high"], size=n))
            else:
                cols.append(rng.normal(d["mean"], d["std"], size=n))
        return keys, np.column_stack(cols)
    if spec.design == "grid":
        levels = [_grid_levels(k, spec.vary[k]) for k in keys]
        return keys, np.array(list(itertools.product(*levels)), dtype=float).reshape(n, len(keys))
    import warnings

    from scipy.stats import qmc

    if spec.design == "lhs":
        u = qmc.LatinHypercube(d=len(keys), seed=spec.seed).random(n)
    else:
        with warnings.catch_warnings():  # balance needs a power of 2; any n is a valid sample
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d=len(keys), scramble=True, seed=spec.seed).random(n)
    return keys, np.column_stack([_from_unit(spec.vary[k], u[:, j]) for j, k in enumerate(keys)])


@dataclass(frozen=True)
class Plan:
    """What every task of a sweep needs (shipped to each worker once)."""

    common: Common
    robot: dict[str, Any]
    manoeuvre: dict[str, Any]
    x0: tuple[float, float, float]
    keys: tuple[str, ...]
    solver: str


def plan_of(spec: Spec, keys: Sequence[str], solver: str) -> Plan:
    x0 = tuple(float(spec.x0.get(k, 0.0)) for k in X0_KEYS)
    return Plan(spec.common(), dict(spec.robot), dict(spec.manoeuvre), x0, tuple(keys), solver)  # type: ignore[arg-type]


def build_runs(plan: Plan, first: int, values: np.ndarray) -> tuple[list[RunSpec], dict[int, str]]:
    """The runs of one block of design rows, and the reasons of those that cannot run."""
    runs: list[RunSpec] = []
    failed: dict[int, str] = {}
    for j, row in enumerate(values):
        i = first + j
        params = dict(plan.robot)
        man = dict(plan.manoeuvre)
        x0 = dict(zip(X0_KEYS, plan.x0, strict=True))
        varied = {k: float(v) for k, v in zip(plan.keys, row, strict=True)}
        for key, value in varied.items():
            target, _, name = key.partition(".")
            if not name:
                params[key] = value
            elif target == "manoeuvre":
                man[name] = value
            else:
                x0[name] = value
        try:
            params_from_mapping(params)
            Manoeuvre(**man)
        except (ParameterError, ManoeuvreError, TypeError, ValueError) as exc:
            failed[i] = f"run {i} ({', '.join(f'{k}={v:.6g}' for k, v in varied.items())}): {exc}"
            continue
        runs.append(RunSpec(i, params, man, (x0["xA"], x0["yA"], x0["beta"]), varied))
    return runs, failed


def draw_runs(spec: Spec) -> list[RunSpec]:
    """Every run's inputs that can run (see :func:`build_runs` for the others)."""
    keys, values = design_matrix(spec)
    return build_runs(plan_of(spec, keys, "fmu"), 0, values)[0]


# -------------------------------------------------------------------------------------------
# runners (module-level, picklable; executed in the worker processes)


@lru_cache(maxsize=8)
def _reference(man: Manoeuvre) -> Reference:
    """The manoeuvre's reference, from the user cache when it was made before (making one
    needs scipy's integrator: ~0.3 s of imports before the first run)."""
    import json

    from ..numerics import compiled, manoeuvre, tracking
    from ..numerics.tracking import REFERENCE_DT

    h = hashlib.sha256(json.dumps([dataclasses.asdict(man), REFERENCE_DT], sort_keys=True).encode())
    for mod in (manoeuvre, tracking, control_law, model):
        h.update(Path(str(mod.__file__)).read_bytes())
    path = compiled.cache_dir() / "references" / f"{h.hexdigest()[:24]}.json"
    try:
        data = json.loads(path.read_text())
        return Reference(data["table"], data["info"])
    except (OSError, ValueError, KeyError, TypeError, ControlError):
        pass
    ref = reference_for(man)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".ref-", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump(
                {"table": dict(zip(Reference.COLUMNS, [ref.t, *ref.cols], strict=True)), "info": ref.info}, fh
            )
        os.replace(tmp, path)
    except OSError:
        pass  # no cache: the next sweep makes it again
    return ref


def _x0_state(x0: Sequence[float]) -> list[float]:
    return [x0[0], x0[1], x0[2], 0.0, 0.0, 0.0, 0.0]


class _RobotFmu:
    """One fmpy instance of MaggiRobot.fmu in this process, reset (fmi2Reset) between runs."""

    def __init__(self, data: bytes) -> None:
        from ..core.model import STATE_NAMES

        self.session = FmuSession.open(data)
        self.out_vrs = self.session.refs(STATE_NAMES)
        self.in_vrs = self.session.refs(TORQUES)
        self.mu_vrs = self.session.refs(["mu_req1", "mu_req2"])

    def run(self, p: Params, x0: Sequence[float], ctl: TrackingController, n: int) -> dict[str, Any]:
        session, H = self.session, ctl.Ts
        session.reset()
        session.start(start_values(p, x0))
        s, out_vrs, in_vrs, mu_vrs = session.fmu, self.out_vrs, self.in_vrs, self.mu_vrs
        X = np.empty((n + 1, 1, 7))
        M = np.empty((n, 1, 2))
        mu = np.empty((n, 1, 2))
        refs = np.empty((n + 1, 3))
        ctl.reset()
        for k in range(n + 1):
            t = k * H
            x = s.getReal(out_vrs)
            X[k, 0] = x
            refs[k] = ctl.ref.pose(t)
            if k == n:
                break
            M1, M2 = ctl.step(t, x[0], x[1], x[2], x[5], x[6])
            M[k, 0] = (M1, M2)
            s.setReal(in_vrs, [M1, M2])
            mu[k, 0] = s.getReal(mu_vrs)  # the FMU's friction need at x_k with the new torques
            s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        return {k: float(v[0]) for k, v in batched.run_figures(np.arange(n + 1) * H, X, M, refs, mu).items()}


#: This process's robot FMU sessions, by hash of the FMU's bytes (closed by close_fmus()).
_FMUS: dict[str, _RobotFmu] = {}
atexit.register(lambda: close_fmus())  # a process ending without close_fmus() cleans up too


def _fmu_from_bytes(data: bytes) -> _RobotFmu:
    key = hashlib.sha256(data).hexdigest()[:16]
    if key not in _FMUS:
        _FMUS[key] = _RobotFmu(data)
    return _FMUS[key]


def close_fmus() -> int:
    """Free this process's robot FMU instances and remove their extracted folders; how many."""
    n = len(_FMUS)
    while _FMUS:
        _FMUS.popitem()[1].session.close()
    return n


def run_fmu(runs: list[RunSpec], common: Common, fmu_bytes: bytes) -> list[dict[str, Any]]:
    """A chunk through the robot FMU (one instance per process, reset between runs; free it with
    :func:`close_fmus`) and the float controller."""
    fmu = _fmu_from_bytes(fmu_bytes)
    mdl = Params(**common.model)
    gains = Gains(**common.gains)
    rows = []
    for r in runs:
        man = Manoeuvre(**r.manoeuvre)
        ref = _reference(man)
        ctl = TrackingController(mdl, ref, gains, common.step)
        n = round(ref.duration / common.step)
        figs = fmu.run(params_from_mapping(r.params), _x0_state(r.x0), ctl, n)
        rows.append({"run": r.run, **r.varied, **figs})
    return rows


# -------------------------------------------------------------------------------------------
# one task: a block of design rows -> a block of rows (columns as lists), failures per run


def _columns(plan: Plan) -> list[str]:
    return ["run", *plan.keys, *FIGURES, "status", "reason"]


def _failed_row(plan: Plan, i: int, row: np.ndarray, reason: str) -> dict[str, Any]:
    return {
        "run": i,
        **{k: float(v) for k, v in zip(plan.keys, row, strict=True)},
        **dict.fromkeys(FIGURES, math.nan),
        "status": FAILED,
        "reason": reason,
    }


def _finish(row: dict[str, Any]) -> dict[str, Any]:
    reason = row.pop("_failed", "")
    if not reason and not all(math.isfinite(row[k]) for k in FIGURES):
        reason = "figures not finite (the run diverged)"
    if reason:
        row.update(dict.fromkeys(FIGURES, math.nan))
    row["status"] = FAILED if reason else OK
    row["reason"] = reason
    return row


def run_chunk(
    plan: Plan, first: int, values: np.ndarray, fmu_bytes: bytes | None = None
) -> dict[str, list[Any]]:
    """Run one block of design rows; returns the rows as columns (every run is a row)."""
    if plan.solver != "fmu":
        return _batched_chunk(plan, first, values)
    runs, failed = build_runs(plan, first, values)
    done: dict[int, dict[str, Any]] = {
        i: _failed_row(plan, i, values[i - first], reason) for i, reason in failed.items()
    }
    assert fmu_bytes is not None
    for r in runs:  # one run at a time: a run that cannot be simulated is its own row
        try:
            done[r.run] = _finish(run_fmu([r], plan.common, fmu_bytes)[0])
        except (MaggibotError, ArithmeticError, ValueError, RuntimeError, OSError) as exc:
            reason = f"run {r.run}: {type(exc).__name__}: {exc}".replace("\n", " ")
            done[r.run] = _failed_row(plan, r.run, values[r.run - first], reason)
    cols = _columns(plan)
    ordered = [done[i] for i in range(first, first + len(values))]
    return {c: [row[c] for row in ordered] for c in cols}


def _valid_params(real: dict[str, np.ndarray]) -> np.ndarray:
    """Which rows of parameter columns pass the rules of :class:`Params` (its fields' ``rule``
    metadata and the mass-matrix check of :func:`maggibot.core.params.validate`), at once."""
    from types import SimpleNamespace

    ok = np.ones(len(next(iter(real.values()))), dtype=bool)
    with np.errstate(all="ignore"):
        for f in dataclasses.fields(Params):
            rule = f.metadata["rule"]
            if rule == "choice":
                continue
            v = real[f.name]
            ok &= np.isfinite(v)
            if rule == "positive":
                ok &= v > 0.0
            elif rule == "nonneg":
                ok &= v >= 0.0
            if "min" in f.metadata:
                ok &= v >= float(f.metadata["min"])
        (a, b), (_, d) = mass_matrix(SimpleNamespace(**real))  # type: ignore[arg-type]
        det = a * d - b * b
        ok &= (a > 0.0) & (det > 0.0) & np.isfinite(det)
    return ok


def _batched_chunk(plan: Plan, first: int, values: np.ndarray) -> dict[str, list[Any]]:
    """A block with a batched solver, column-wise: the runs are never built one by one."""
    from ..numerics import compiled

    m = len(values)
    cols = {k: values[:, j] for j, k in enumerate(plan.keys)}
    reason = [""] * m
    figs = {k: np.full(m, math.nan) for k in FIGURES}

    def fail(i: int, why: str) -> None:
        varied = ", ".join(f"{k}={cols[k][i]:.6g}" for k in plan.keys)
        reason[i] = f"run {first + i} ({varied}): {why}" if varied else f"run {first + i}: {why}"

    base = params_from_mapping(plan.robot)
    real = {n: np.full(m, float(getattr(base, n))) for n in REAL_NAMES}
    x0 = np.zeros((m, 7))
    x0[:, :3] = plan.x0
    man_keys = [k for k in plan.keys if k.startswith("manoeuvre.")]
    for k in plan.keys:
        if "." not in k:
            real[k] = cols[k]
        elif k.startswith("x0."):
            x0[:, X0_KEYS.index(k[3:])] = cols[k]
    ok = _valid_params(real)
    for i in np.flatnonzero(~ok):
        try:
            Params(**{n: float(real[n][i]) for n in REAL_NAMES}, rolling_model=base.rolling_model)
            ok[i] = True  # the column check was stricter than Params: trust Params
        except ParameterError as exc:
            fail(int(i), str(exc))
    if man_keys:
        mv = np.column_stack([cols[k] for k in man_keys])
        uniq, group_of = np.unique(mv, axis=0, return_inverse=True)
        group_of = group_of.reshape(-1)
    else:
        uniq, group_of = np.empty((1, 0)), np.zeros(m, dtype=int)
    mdl = Params(**plan.common.model)
    gains = Gains(**plan.common.gains)
    c = plan.common
    for g, row in enumerate(uniq):
        idx = np.flatnonzero((group_of == g) & ok)
        if not idx.size:
            continue
        try:
            man = Manoeuvre(
                **{**plan.manoeuvre, **{k[10:]: float(v) for k, v in zip(man_keys, row, strict=True)}}
            )
            ref = _reference(man)
            if plan.solver == "compiled":
                P = np.empty((idx.size, compiled.NCOL))
                for j, n in enumerate(compiled.PARAM_ORDER):
                    P[:, j] = real[n][idx]
                P[:, -1] = 1.0 if base.rolling_model == "smooth" else 0.0
                out, status = compiled.track(P, mdl, ref, gains, c.step, x0[idx], c.batched_substep)
            else:
                params = [
                    Params(**{n: float(real[n][i]) for n in REAL_NAMES}, rolling_model=base.rolling_model)
                    for i in idx
                ]
                with np.errstate(all="ignore"):
                    out = batched.track(
                        params, mdl, ref, gains, c.step, x0=x0[idx], max_substep=c.batched_substep
                    )
                status = np.zeros(idx.size, dtype=int)
        except (MaggibotError, ArithmeticError, ValueError) as exc:
            for run_index in idx.tolist():
                fail(run_index, f"{type(exc).__name__}: {exc}".replace("\n", " "))
            continue
        for k in FIGURES:
            figs[k][idx] = out[k]
        finite = np.all([np.isfinite(out[k]) for k in FIGURES], axis=0)
        for j in np.flatnonzero((status != 0) | ~finite).tolist():
            when = f"after t={int(status[j]) * c.step:.6g} s " if status[j] else ""
            fail(int(idx[j]), f"state or figures not finite {when}(the run diverged)")
    bad = np.array([bool(r) for r in reason], dtype=bool)
    block: dict[str, list[Any]] = {"run": list(range(first, first + m))}
    block.update({k: cols[k].tolist() for k in plan.keys})
    for k in FIGURES:
        figs[k][bad] = math.nan
        block[k] = figs[k].tolist()
    block["status"] = [FAILED if r else OK for r in reason]
    block["reason"] = reason
    return block


def failed_block(plan: Plan, first: int, values: np.ndarray, reason: str) -> dict[str, list[Any]]:
    """A whole block of failed rows (a task that could not run at all)."""
    rows = [_failed_row(plan, first + j, row, reason) for j, row in enumerate(values)]
    return {c: [r[c] for r in rows] for c in _columns(plan)}


# -------------------------------------------------------------------------------------------
# execution

_ADDRESS = re.compile(r"^([a-z][a-z0-9+.-]*://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):[0-9]{1,5}$")


def check_scheduler(address: str) -> None:
    """Refuse what cannot be a dask scheduler address (before any run)."""
    if not _ADDRESS.match(address):
        raise SweepError(f"--scheduler {address!r}: not an address like tcp://host:8786")


def check_fmu(path: Path) -> None:
    """Refuse a ``--fmu`` that is not a co-simulation FMU of the robot (before any run)."""
    from fmpy import read_model_description

    if not Path(path).is_file():
        raise SweepError(f"--fmu {path}: no such file")
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises anything from zipfile, lxml and its own checks
        raise SweepError(f"--fmu {path}: not an FMU ({type(exc).__name__}: {exc})") from None
    if md.coSimulation is None:
        raise SweepError(f"--fmu {path}: has no co-simulation interface")
    names = {v.name for v in md.modelVariables}
    missing = sorted({"M1", "M2", "xA", "yA", "beta", "alpha1", "alpha2", "alpha1_dot", "alpha2_dot"} - names)
    if missing:
        raise SweepError(f"--fmu {path}: not the robot FMU (no variable {', '.join(missing)})")


def resolve_solver(solver: str) -> str:
    """``batched`` -> ``compiled`` where the compiled core builds here, else ``numpy``."""
    if solver not in SOLVERS:
        raise SweepError(f"solver={solver!r}: must be one of {', '.join(SOLVERS)}")
    if solver in ("batched", "compiled"):
        from ..numerics import compiled

        if compiled.available():
            return "compiled"
        if solver == "compiled":
            raise SweepError(f"the compiled core is not available: {compiled.unavailable_reason()}")
        return "numpy"
    return solver


@dataclass
class Sweep:
    """A prepared sweep: validated, solver resolved, FMU read; :meth:`blocks` runs it."""

    spec: Spec
    solver: str
    keys: tuple[str, ...]
    values: np.ndarray
    plan: Plan
    fmu_bytes: bytes | None = None

    @property
    def runs(self) -> int:
        return len(self.values)

    @property
    def columns(self) -> list[str]:
        return _columns(self.plan)

    def tasks(self) -> Iterator[tuple[int, np.ndarray]]:
        c = self.spec.chunk
        for first in range(0, self.runs, c):
            yield first, self.values[first : first + c]

    def blocks(
        self, workers: int = 0, scheduler: str | None = None, progress: bool = False
    ) -> Generator[dict[str, list[Any]], None, None]:
        """The row blocks in run order (serial when ``workers == 0`` and no scheduler)."""
        from tqdm import tqdm

        bar = tqdm(total=self.runs, unit="run", disable=not progress, desc=f"sweep ({self.solver})")
        try:
            if workers == 0 and scheduler is None:
                try:
                    for first, vals in self.tasks():
                        block = run_chunk(self.plan, first, vals, self.fmu_bytes)
                        bar.update(len(vals))
                        yield block
                finally:
                    if self.solver == "fmu":
                        close_fmus()  # this process's FMU instance and its extracted folder
            else:
                yield from _dask_blocks(self, workers, scheduler, bar)
        finally:
            bar.close()


def prepare(
    spec: Spec,
    solver: str = "fmu",
    fmu_path: Path | None = None,
    design: tuple[Sequence[str], np.ndarray] | None = None,
) -> Sweep:
    """Validate the request and resolve what the runs need; no run yet.  ``design``: explicit
    (keys, values) instead of the spec's (e.g. a sensitivity design)."""
    solver = resolve_solver(solver)
    keys, values = design if design is not None else design_matrix(spec)
    fmu_bytes = None
    if solver == "fmu":
        if fmu_path is None:
            from .run import default_fmu

            fmu_path = default_fmu()
        check_fmu(Path(fmu_path))
        try:
            fmu_bytes = Path(fmu_path).read_bytes()
        except OSError as exc:
            raise SweepError(f"--fmu {fmu_path}: cannot read: {exc.strerror}") from None
    return Sweep(
        spec, solver, tuple(keys), np.asarray(values, dtype=float), plan_of(spec, keys, solver), fmu_bytes
    )


def rows_of(block: dict[str, list[Any]]) -> list[dict[str, Any]]:
    cols = list(block)
    return [dict(zip(cols, vals, strict=True)) for vals in zip(*block.values(), strict=True)]


def run_sweep(
    spec: Spec,
    solver: str = "fmu",
    workers: int = 2,
    scheduler: str | None = None,
    fmu_path: Path | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every run of ``spec``; rows in run order (in memory: for big sweeps stream
    :meth:`Sweep.blocks` into a :class:`TableSink`).  ``workers=0`` runs serially in this
    process without dask; otherwise a dask LocalCluster of ``workers`` processes (one thread
    each), or the existing cluster at ``scheduler``."""
    if scheduler is not None:
        check_scheduler(scheduler)
    sw = prepare(spec, solver, fmu_path)
    rows: list[dict[str, Any]] = []
    for block in sw.blocks(workers, scheduler, progress):
        rows.extend(rows_of(block))
    return rows


def check_against_fmu(
    spec: Spec,
    rows: list[dict[str, Any]],
    k: int,
    fmu_path: Path | None = None,
    design: tuple[Sequence[str], np.ndarray] | None = None,
) -> float:
    """Run the first ``k`` runs of ``spec`` (or of ``design``) through the FMU loop (serially,
    here) and return the largest relative difference of their figures from ``rows`` (e.g. a
    ``--fast`` sweep); runs that failed in either are left out."""
    if k < 1:
        raise SweepError(f"--check {k}: must be >= 1")
    sw = prepare(spec, "fmu", fmu_path, design)
    sw.values = sw.values[:k]
    by_run = {r["run"]: r for r in rows}
    worst = 0.0
    for block in sw.blocks():
        for r in rows_of(block):
            other = by_run.get(r["run"])
            if other is None or r["status"] != OK or other.get("status", OK) != OK:
                continue
            for name in FIGURES:
                worst = max(worst, abs(other[name] - r[name]) / max(abs(r[name]), 1e-300))
    return worst


def _dask_blocks(sw: Sweep, workers: int, scheduler: str | None, bar: Any) -> Iterator[dict[str, list[Any]]]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise SweepError(
            "dask is not installed: pip install 'maggibot[sweep]' (or use --workers 0)"
        ) from None
    cluster = None
    if scheduler is None:
        if workers < 1:
            raise SweepError(f"--workers {workers}: must be >= 0")
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    else:
        check_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    try:
        if sw.solver == "compiled":  # build (or find) the core once here; local workers share the cache
            from ..numerics import compiled

            compiled.build()
        n_workers = max(1, len(client.scheduler_info().get("workers", {})) or workers)
        window = 4 * n_workers  # chunks in flight or waiting for their predecessors: bounded memory
        plan = client.scatter(sw.plan, broadcast=True, hash=False)
        fmu = client.scatter(sw.fmu_bytes, broadcast=True, hash=False) if sw.fmu_bytes is not None else None
        tasks = list(sw.tasks())
        token = hashlib.sha256(os.urandom(8)).hexdigest()[:12]
        index: dict[Any, int] = {}
        pending: dict[int, dict[str, list[Any]]] = {}
        ac = as_completed()
        next_submit = next_write = 0

        def submit() -> None:
            nonlocal next_submit
            while next_submit < len(tasks) and next_submit - next_write < window:
                first, vals = tasks[next_submit]
                fut = client.submit(
                    run_chunk, plan, first, vals, fmu, pure=False, key=f"sweep-{token}-{next_submit}"
                )
                index[fut.key] = next_submit
                ac.add(fut)
                next_submit += 1

        submit()
        for fut in ac:
            i = index.pop(fut.key)
            first, vals = tasks[i]
            try:
                pending[i] = fut.result()
            except Exception as exc:  # a worker died or the task raised: its runs fail, the sweep goes on
                pending[i] = failed_block(sw.plan, first, vals, f"task failed: {type(exc).__name__}: {exc}")
            fut.release()
            bar.update(len(vals))
            while next_write in pending:
                yield pending.pop(next_write)
                next_write += 1
            submit()
    finally:
        if sw.solver == "fmu":
            with suppress(Exception):  # best effort: a lost worker cleans up at exit (atexit)
                client.run(close_fmus)
        client.close()
        if cluster is not None:
            cluster.close()


# -------------------------------------------------------------------------------------------
# output


class TableSink:
    """Rows to Parquet (``.parquet``) or CSV (``.csv``), streamed into a private temporary
    file beside ``path`` and renamed onto it by :meth:`commit`; :meth:`abort` keeps what was
    written as ``<stem>.partial<suffix>`` (a complete, readable table of the rows so far).
    The path is checked when the sink is made, so a bad ``--out`` fails before the first run."""

    ROW_GROUP = 8192

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if self.path.suffix not in (".parquet", ".csv"):
            raise SweepError(f"--out {path}: must end in .parquet or .csv")
        if self.path.suffix == ".parquet":
            import importlib.util

            if importlib.util.find_spec("pyarrow") is None:  # imported at the first row group
                raise SweepError("pyarrow is not installed: pip install 'maggibot[sweep]' or write .csv")
        if self.path.exists() and not self.path.is_file():
            raise SweepError(f"--out {path}: exists and is not a regular file")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        except OSError as exc:
            raise SweepError(f"--out {path}: cannot write there: {exc.strerror}") from None
        os.close(fd)
        self.tmp = Path(tmp)
        self.rows = 0
        self._writer: Any = None
        self._fh: Any = None
        self._buffer: list[dict[str, list[Any]]] = []
        self._buffered = 0

    def write(self, block: dict[str, list[Any]]) -> None:
        """Append a block of rows (columns as lists)."""
        n = len(block["run"])
        self.rows += n
        if self.path.suffix == ".csv":
            self._write_csv(block)
            return
        self._buffer.append(block)
        self._buffered += n
        if self._buffered >= self.ROW_GROUP:
            self._flush()

    def _write_csv(self, block: dict[str, list[Any]]) -> None:
        import csv

        if self._fh is None:
            self._fh = self.tmp.open("w", newline="")
            self._csv = csv.writer(self._fh)
            self._csv.writerow(list(block))
        for vals in zip(*block.values(), strict=True):
            self._csv.writerow([repr(v) if isinstance(v, float) else v for v in vals])
        self._fh.flush()

    def _flush(self) -> None:
        if not self._buffer:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = list(self._buffer[0])
        merged = {c: [v for b in self._buffer for v in b[c]] for c in cols}
        if self._writer is None:

            def kind(c: str) -> Any:
                text = c in ("status", "reason")
                return pa.int64() if c == "run" else pa.string() if text else pa.float64()

            self._schema = pa.schema([(c, kind(c)) for c in cols])
            self._writer = pq.ParquetWriter(self.tmp, self._schema)
        self._writer.write_table(pa.table(merged, schema=self._schema))
        self._buffer, self._buffered = [], 0

    def _close(self) -> None:
        if self.path.suffix == ".parquet":
            self._flush()
            if self._writer is not None:
                self._writer.close()
                self._writer = None
        elif self._fh is not None:
            self._fh.close()
            self._fh = None

    def commit(self) -> Path:
        """Finish the table and move it onto the target."""
        if self.rows == 0:
            self.discard()
            raise SweepError("no rows to write")
        self._close()
        self._publishable()
        os.replace(self.tmp, self.path)
        return self.path

    def _publishable(self) -> None:
        """The temporary was made private (0600); the table gets the usual mode (umask)."""
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(self.tmp, 0o666 & ~mask)

    def abort(self) -> Path | None:
        """Keep the rows written so far as ``<stem>.partial<suffix>`` (None if there were none)."""
        try:
            self._close()
        except Exception:  # the writer itself failed: nothing readable to keep
            self.discard()
            return None
        if self.rows == 0:
            self.discard()
            return None
        partial = self.path.with_name(f"{self.path.stem}.partial{self.path.suffix}")
        self._publishable()
        os.replace(self.tmp, partial)
        return partial

    def discard(self) -> None:
        self._buffer = []
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        if self.tmp.exists():
            self.tmp.unlink()


@dataclass
class Summary:
    """Counts and extremes over streamed blocks."""

    runs: int = 0
    failed: int = 0
    first_failure: str = ""
    worst_e_max: tuple[float, int] = (-math.inf, -1)
    torque_peak: float = -math.inf
    first_rows: list[dict[str, Any]] = field(default_factory=list)
    keep: int = 0

    def add(self, block: dict[str, list[Any]]) -> None:
        for j, run in enumerate(block["run"]):
            self.runs += 1
            if block["status"][j] != OK:
                self.failed += 1
                self.first_failure = self.first_failure or block["reason"][j]
                continue
            if block["e_max"][j] > self.worst_e_max[0]:
                self.worst_e_max = (block["e_max"][j], run)
            self.torque_peak = max(self.torque_peak, block["M1_peak"][j], block["M2_peak"][j])
        if len(self.first_rows) < self.keep:
            self.first_rows.extend(rows_of(block)[: self.keep - len(self.first_rows)])


def write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rows (dicts with equal keys) to Parquet (``.parquet``) or CSV (``.csv``), atomically."""
    if not rows:
        raise SweepError("no rows to write")
    sink = TableSink(path)
    try:
        sink.write({c: [r[c] for r in rows] for c in rows[0]})
        sink.commit()
    except BaseException:
        sink.discard()
        raise
