"""Parameter sweeps of the tracking controller: many closed-loop runs, on dask or serially.

A sweep spec (TOML) fixes the robot, the manoeuvre, the controller and the distributions of
the varied values; every run is drawn up front from the seed, so a run's inputs (and with
them its figures) do not depend on how the runs are spread over workers.  Runs are cut into
chunks of a fixed size (``chunk``); a chunk is one task.  Two solvers:

* ``fmu`` (default): the robot FMU (MaggiRobot.fmu, pythonfmu) driven by
  :class:`maggibot.core.control_law.TrackingController` step by step with fmpy; one FMU instance per
  worker process, reset (fmi2Reset) between runs, freed and its extracted folder removed when the
  sweep ends;
* ``batched`` (``--fast``): :func:`maggibot.numerics.batched.track`, all runs of a chunk with the same
  manoeuvre at once.  Same integration scheme as the FMU, so the figures agree to rounding.

The spec::

    seed = 1
    runs = 100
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
    m4 = { dist = "uniform", low = 5.0, high = 6.5 }
    Iz4 = { dist = "normal", mean = 0.154, std = 0.01 }
    "manoeuvre.vA" = { values = [0.2, 0.3] }
"""

from __future__ import annotations

import atexit
import dataclasses
import hashlib
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from contextlib import suppress
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..core.control_law import TORQUES, Gains, TrackingController
from ..core.errors import MaggibotError
from ..core.params import REAL_NAMES, ParameterError, Params, params_from_mapping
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


@dataclass
class Spec:
    """A parsed sweep spec."""

    seed: int = 0
    runs: int = 1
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

    def check(self) -> None:
        for name in ("seed", "runs", "chunk"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name == "seed" else 1):
                raise SweepError(f"{name}={v!r}: must be an integer >= {0 if name == 'seed' else 1}")
        if (
            isinstance(self.step, bool)
            or not isinstance(self.step, int | float)
            or not (math.isfinite(self.step) and self.step > 0)
        ):
            raise SweepError(f"step={self.step!r}: must be a number > 0 [s]")
        b = self.batched_substep
        if b is not None and (
            isinstance(b, bool) or not isinstance(b, int | float) or not (math.isfinite(b) and b > 0)
        ):
            raise SweepError(f"batched_substep={b!r}: must be a number > 0 [s]")
        for name in ("robot", "manoeuvre", "x0", "controller", "vary"):
            if not isinstance(getattr(self, name), dict):
                raise SweepError(f"[{name}]: must be a table")
        bad = sorted(set(self.x0) - set(X0_KEYS))
        if bad:
            raise SweepError(f"x0.{bad[0]}: unknown (known: {', '.join(X0_KEYS)})")
        bad = sorted(set(self.manoeuvre) - set(MANOEUVRE_FIELDS))
        if bad:
            raise SweepError(f"manoeuvre.{bad[0]}: unknown (known: {', '.join(MANOEUVRE_FIELDS)})")
        gains = {f.name for f in dataclasses.fields(Gains)}
        bad = sorted(set(self.controller) - gains - {"mismatch", "model"})
        if bad:
            raise SweepError(
                f"controller.{bad[0]}: unknown (known: {', '.join(sorted(gains))}, mismatch, model)"
            )
        for key, d in self.vary.items():
            _check_vary(key, d)
        self.common()  # validates the controller

    def common(self) -> Common:
        """The controller settings of every run (validated)."""
        c = dict(self.controller)
        model_over = c.pop("model", {})
        mismatch = c.pop("mismatch", None)
        try:
            gains = Gains(**c)
            nominal = params_from_mapping(self.robot)
            if mismatch is not None:
                if isinstance(mismatch, bool) or not isinstance(mismatch, int | float) or not mismatch > 0:
                    raise SweepError(f"controller.mismatch={mismatch!r}: must be a number > 0")
                nominal = nominal.replace(m4=nominal.m4 * mismatch, Iz4=nominal.Iz4 * mismatch)
            mdl = params_from_mapping(model_over, base=nominal)
        except (ParameterError, TypeError, ValueError) as exc:
            if isinstance(exc, SweepError):
                raise
            raise SweepError(f"[controller]: {exc}") from None
        sub = self.step if self.batched_substep is None else self.batched_substep
        return Common(dataclasses.asdict(gains), mdl.as_dict(), float(self.step), float(sub))


def _check_vary(key: str, d: Any) -> None:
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
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise SweepError(f"vary.{key}.values: {x!r} is not a finite number")
        return
    dist = d.get("dist")
    need = {"uniform": ("low", "high"), "normal": ("mean", "std")}
    if dist not in need:
        raise SweepError(f"vary.{key}.dist={dist!r}: must be 'uniform' or 'normal' (or give values = [...])")
    extra = sorted(set(d) - {"dist", *need[dist]})
    if extra:
        raise SweepError(f"vary.{key}.{extra[0]}: unknown for dist = {dist!r}")
    for k in need[dist]:
        x = d.get(k)
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise SweepError(f"vary.{key}.{k}: missing or not a finite number")
    if dist == "uniform" and not d["high"] >= d["low"]:
        raise SweepError(f"vary.{key}: high must be >= low")
    if dist == "normal" and not d["std"] >= 0:
        raise SweepError(f"vary.{key}.std: must be >= 0")


def draw_runs(spec: Spec) -> list[RunSpec]:
    """Every run's inputs, drawn from the seed (keys in sorted order, one stream)."""
    rng = np.random.default_rng(spec.seed)
    draws: dict[str, list[float]] = {}
    for key in sorted(spec.vary):
        d = spec.vary[key]
        if "values" in d:
            idx = rng.integers(0, len(d["values"]), size=spec.runs)
            draws[key] = [float(d["values"][i]) for i in idx]
        elif d["dist"] == "uniform":
            draws[key] = [float(v) for v in rng.uniform(d["low"], d["high"], size=spec.runs)]
        else:
            draws[key] = [float(v) for v in rng.normal(d["mean"], d["std"], size=spec.runs)]
    runs = []
    for i in range(spec.runs):
        params = dict(spec.robot)
        man = dict(spec.manoeuvre)
        x0 = {k: float(spec.x0.get(k, 0.0)) for k in X0_KEYS}
        varied = {k: v[i] for k, v in draws.items()}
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
        except (ParameterError, ManoeuvreError, TypeError) as exc:
            raise SweepError(
                f"run {i} ({', '.join(f'{k}={v:.6g}' for k, v in varied.items())}): {exc}"
            ) from None
        runs.append(RunSpec(i, params, man, (x0["xA"], x0["yA"], x0["beta"]), varied))
    return runs


def chunks(runs: Sequence[RunSpec], size: int) -> list[list[RunSpec]]:
    return [list(runs[i : i + size]) for i in range(0, len(runs), size)]


# -------------------------------------------------------------------------------------------
# runners (module-level, picklable; executed in the worker processes)


@lru_cache(maxsize=8)
def _reference(man: Manoeuvre) -> Any:
    return reference_for(man)


def _x0_state(x0: Sequence[float]) -> list[float]:
    return [x0[0], x0[1], x0[2], 0.0, 0.0, 0.0, 0.0]


def run_batched(runs: list[RunSpec], common: Common) -> list[dict[str, Any]]:
    """A chunk with the batched solver: runs grouped by manoeuvre, each group at once."""
    mdl = Params(**common.model)
    gains = Gains(**common.gains)
    groups: dict[tuple[Any, ...], list[RunSpec]] = {}
    for r in runs:
        groups.setdefault(tuple(sorted(r.manoeuvre.items())), []).append(r)
    out: dict[int, dict[str, Any]] = {}
    for key, group in groups.items():
        ref = _reference(Manoeuvre(**dict(key)))
        params = [params_from_mapping(r.params) for r in group]
        x0 = np.array([_x0_state(r.x0) for r in group])
        figs = batched.track(params, mdl, ref, gains, common.step, x0=x0, max_substep=common.batched_substep)
        for j, r in enumerate(group):
            out[r.run] = {"run": r.run, **r.varied, **{k: float(v[j]) for k, v in figs.items()}}
    return [out[r.run] for r in runs]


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
# execution


def _task_function(
    solver: str, fmu_bytes: bytes | None
) -> Callable[[list[RunSpec], Common], list[dict[str, Any]]]:
    if solver == "batched":
        return run_batched
    if fmu_bytes is None:
        raise SweepError("the fmu solver needs the robot FMU")
    from functools import partial

    return partial(run_fmu, fmu_bytes=fmu_bytes)


def run_sweep(
    spec: Spec,
    solver: str = "fmu",
    workers: int = 2,
    scheduler: str | None = None,
    fmu_path: Path | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every run of ``spec``; rows sorted by run.  ``workers=0`` runs serially in this
    process without dask; otherwise a dask LocalCluster of ``workers`` processes (one thread
    each), or the existing cluster at ``scheduler``."""
    if solver not in ("fmu", "batched"):
        raise SweepError(f"solver={solver!r}: must be 'fmu' or 'batched'")
    runs = draw_runs(spec)
    common = spec.common()
    parts = chunks(runs, spec.chunk)
    fmu_bytes = None
    if solver == "fmu":
        if fmu_path is None:
            from .run import default_fmu

            fmu_path = default_fmu()
        try:
            fmu_bytes = Path(fmu_path).read_bytes()
        except OSError as exc:
            raise SweepError(f"--fmu {fmu_path}: cannot read: {exc.strerror}") from None
    rows: list[dict[str, Any]] = []
    from tqdm import tqdm

    bar = tqdm(total=len(runs), unit="run", disable=not progress, desc=f"sweep ({solver})")
    if workers == 0 and scheduler is None:
        fn = _task_function(solver, fmu_bytes)
        try:
            for part in parts:
                rows.extend(fn(part, common))
                bar.update(len(part))
        finally:
            close_fmus()
    else:
        rows = _run_dask(parts, common, solver, fmu_bytes, workers, scheduler, bar)
    bar.close()
    return sorted(rows, key=lambda r: r["run"])


def check_against_fmu(spec: Spec, rows: list[dict[str, Any]], k: int, fmu_path: Path | None = None) -> float:
    """Run the first ``k`` runs of ``spec`` through the FMU loop (serially, here) and return the
    largest relative difference of their figures from ``rows`` (e.g. a ``--fast`` sweep)."""
    if k < 1:
        raise SweepError(f"--check {k}: must be >= 1")
    runs = draw_runs(spec)[:k]
    if fmu_path is None:
        from .run import default_fmu

        fmu_path = default_fmu()
    try:
        ref = run_fmu(runs, spec.common(), Path(fmu_path).read_bytes())
    finally:
        close_fmus()
    by_run = {r["run"]: r for r in rows}
    worst = 0.0
    for r in ref:
        other = by_run[r["run"]]
        for name in FIGURES:
            worst = max(worst, abs(other[name] - r[name]) / max(abs(r[name]), 1e-300))
    return worst


def _run_dask(
    parts: list[list[RunSpec]],
    common: Common,
    solver: str,
    fmu_bytes: bytes | None,
    workers: int,
    scheduler: str | None,
    bar: Any,
) -> list[dict[str, Any]]:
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
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    rows: list[dict[str, Any]] = []
    try:
        if solver == "fmu":
            data = client.scatter(fmu_bytes, broadcast=True)
            futures = [client.submit(run_fmu, part, common, data, pure=False) for part in parts]
        else:
            futures = [client.submit(run_batched, part, common, pure=False) for part in parts]
        for fut in as_completed(futures):
            res = fut.result()
            rows.extend(res)
            bar.update(len(res))
    finally:
        if solver == "fmu":
            with suppress(Exception):  # best effort: a lost worker cleans up at exit (atexit)
                client.run(close_fmus)
        client.close()
        if cluster is not None:
            cluster.close()
    return rows


def write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rows to Parquet (``.parquet``) or CSV (anything else)."""
    if not rows:
        raise SweepError("no rows to write")
    columns = list(rows[0])
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise SweepError(
                "pyarrow is not installed: pip install 'maggibot[sweep]' or write .csv"
            ) from None
        table = pa.table({c: [r[c] for r in rows] for c in columns})
        pq.write_table(table, path)
        return
    import csv

    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([repr(r[c]) if isinstance(r[c], float) else r[c] for c in columns])
