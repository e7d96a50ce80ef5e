"""Run a scenario through a co-simulation FMU with fmpy, step by step, into an MCAP log.

The master loop, for every communication step ``[t, t + h)``::

    outputs = FMU outputs at t            (only if the torque source reads them)
    M1, M2 = source.torques(t, outputs)   -> fmi2SetReal(M1, M2), held over the step
    log sample at t (every 1/log_rate)    -> FMU outputs with these torques
    fmi2DoStep(t, h)

The file is written as ``<out>.partial`` and renamed to ``<out>`` when the run finishes or is
interrupted (SIGINT, SIGTERM: the loop stops at the next step and the file is finished
cleanly); a failed run is finished with its error in ``/log`` and left as ``<stem>.failed.mcap``,
never under the name of a good log.  A SIGKILL leaves ``<out>.partial`` whose flushed chunks
``maggibot inspect --salvage`` recovers.
"""

from __future__ import annotations

import ctypes
import datetime as _dt
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from .. import __version__
from ..core.errors import MaggibotError
from ..core.variables import OUTPUTS, PARAMETERS, ROLLING_BY_CODE, start_values
from ..fmus.session import LEVELS, FmuError, FmuSession
from ..logs.live import LiveError
from ..logs.sink import ProcessSink, Sink, open_sink
from ..logs.writer import seconds_to_ns
from .scenario import Scenario
from .torque_sources import ScenarioError


class RunError(MaggibotError, RuntimeError):
    """A run that failed after it started (the FMU refused a step, a source returned NaN ...)."""

    def __init__(self, message: str, log_path: Path | None = None) -> None:
        super().__init__(message + (f" (log of the failed run: {log_path})" if log_path else ""))
        self.log_path = log_path


@dataclass
class RunResult:
    """What a run did."""

    path: Path | None  # the log (None: run without logging)
    status: str  # "finished" | "interrupted"
    t_end: float  # simulation time reached [s]
    steps: int
    samples: int
    wall_time: float  # [s]
    counts: dict[str, int] = field(default_factory=dict)
    final: dict[str, float] = field(default_factory=dict)  # FMU outputs at t_end
    signal: str = ""
    slips: list[str] = field(default_factory=list)  # the FMU's slip warnings (each with its time)


def default_fmu(build_dir: Path = Path("build")) -> Path:
    """``build_dir/MaggiRobot.fmu``, rebuilt when older than any module it bundles."""
    from ..fmus import build_fmu, runtime_modules

    target = Path(build_dir) / "MaggiRobot.fmu"
    pkg = Path(__file__).resolve().parent.parent
    if target.is_file():
        newest = max((pkg / rel).stat().st_mtime for rel in runtime_modules())
        builders = ("bundle.py", "robot.py", "description.py")
        newest = max(newest, *((pkg / "fmus" / n).stat().st_mtime for n in builders))
        if target.stat().st_mtime >= newest:
            return target
    return build_fmu(Path(build_dir))


def _open_fmu(path: Path) -> FmuSession:
    """The scenario's FMU, extracted, with our inputs, parameters and outputs checked by name."""
    try:
        fmu = FmuSession.open(path, logging_on=True)
    except FmuError as exc:
        raise ScenarioError(f"fmu={exc}") from None
    try:
        fmu.refs(["M1", "M2", *(v.name for v in PARAMETERS), *(v.name for v in OUTPUTS)])
    except FmuError as exc:
        fmu.close()
        raise ScenarioError(f"fmu={exc}") from None
    return fmu


def _parameter_values(fmu: FmuSession) -> dict[str, str]:
    """Every parameter as the FMU holds it (read back after initialization)."""
    out: dict[str, str] = {}
    for v in PARAMETERS:
        if v.type == "Integer":
            code = fmu.fmu.getInteger([fmu.vr[v.name]])[0]
            out[v.name] = ROLLING_BY_CODE.get(code, str(code))
        else:
            out[v.name] = repr(fmu.fmu.getReal([fmu.vr[v.name]])[0])
    return out


@contextmanager
def _stop_on_signals(enabled: bool) -> Iterator[list[str]]:
    """Turn SIGINT/SIGTERM into a request to stop (the list gets the signal's name)."""
    flag: list[str] = []
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        flag.append(signal.Signals(signum).name)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _progress(total: float, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=round(total, 6),
        unit="s",
        unit_scale=False,
        desc="simulating",
        disable=not enabled,
        delay=2.0,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]",
    )


def _run_metadata(sc: Scenario, fmu: FmuSession, wall_start: str, time_offset_ns: int = 0) -> dict[str, str]:
    md = fmu.md
    solver = "inside the co-simulation FMU"
    if md.modelName == "MaggiRobot" and "pythonfmu" in (md.generationTool or ""):
        from ..core.integrator import MAX_SUBSTEP

        solver = f"inside the FMU: classical RK4, equal sub-steps of at most {MAX_SUBSTEP} s"
    out = {
        "maggibot_version": __version__,
        "scenario": sc.name,
        "scenario_file": str(sc.file) if sc.file else "(built-in paper scenario)",
        "fmu_file": fmu.source,
        "fmu_name": md.modelName,
        "fmu_guid": md.guid,
        "fmu_generation_tool": md.generationTool or "",
        "fmi_version": md.fmiVersion,
        "solver": solver,
        "master": "fmpy FMU2Slave, fixed communication step, torques held over each step (zero-order hold)",
        "communication_step": repr(sc.step),
        "log_rate": repr(sc.log_rate),
        "start_time": repr(sc.start_time),
        "stop_time": repr(sc.stop_time),
        "wall_clock_start": wall_start,
        "left_wheel": "wheel 2 (alpha2, M2, frame wheel_2, y = +l1) is the LEFT wheel; wheel 1 the right",
        "frames": "world -> base_link (axle midpoint A at height r, x forward, z up) -> wheel_1, wheel_2",
        "time": "log time = publish time = message timestamp = simulation time"
        + (f" + {time_offset_ns} ns (the wall-clock start, --time-origin wall)" if time_offset_ns else ""),
    }
    out.update({f"torques.{k}": v for k, v in sc.source.describe().items()})
    return out


def run_scenario(
    sc: Scenario,
    out: Path | None,
    *,
    progress: bool = False,
    flush_interval: float = 1.0,
    build_dir: Path = Path("build"),
    handle_signals: bool = True,
    on_start: Callable[[Path], None] | None = None,
    log_process: bool = True,
    live: int | None = None,
    on_live: Callable[[int], None] | None = None,
    realtime: float = 0.0,
    time_origin: str = "sim",
) -> RunResult:
    """Run ``sc`` through its FMU; log to ``out`` (``None`` or log_rate 0: no log, same loop).

    ``log_process``: write the log in a forked writer process (see :mod:`maggibot.logs.sink`).
    ``live``: also serve the log over the Foxglove WebSocket protocol on this port of 127.0.0.1
    (0: any free port); ``on_live`` gets the port once the server listens.  ``realtime``: pace the
    run at this multiple of real time (0: as fast as possible).  ``time_origin``: ``"sim"`` (log
    time = simulation time) or ``"wall"`` (plus the run's wall-clock start, Unix epoch).
    """
    if not (math.isfinite(realtime) and realtime >= 0):
        raise ScenarioError(f"--realtime {realtime}: must be a number >= 0 (0: as fast as possible)")
    if time_origin not in ("sim", "wall"):
        raise ScenarioError(f"--time-origin {time_origin!r}: must be 'sim' or 'wall'")
    if live is not None and (out is None or sc.log_rate <= 0):
        raise ScenarioError("--live: the run must be logged (simulation.log_rate > 0)")
    fmu_path = sc.fmu if sc.fmu is not None else default_fmu(build_dir)
    fmu = _open_fmu(fmu_path)
    slips: list[str] = []  # the FMU's slip warnings, each with its time
    logging = out is not None and sc.log_rate > 0
    log: Sink | None = None
    partial: Path | None = None
    wall0 = time.perf_counter()
    t = sc.start_time
    pace_origin: float | None = None
    try:
        fmu.start(start_values(sc.params, sc.x0), start_time=sc.start_time, stop_time=sc.stop_time)
        source = sc.source
        source.start(sc.params, sc.x0, sc.start_time)
        if logging:
            assert out is not None
            out.parent.mkdir(parents=True, exist_ok=True)
            failed = _failed_name(out)
            for old in (out, failed):
                if old.exists():
                    old.unlink()  # a failed or interrupted rerun must not leave the old log as its result
            partial = out.with_name(out.name + ".partial")
            names = [v.name for v in OUTPUTS]
            commanded = source.commanded_path  # called in the writer process
            wall_start = _dt.datetime.now(_dt.UTC)
            offset_ns = time.time_ns() if time_origin == "wall" else 0
            pace_origin = time.perf_counter()  # paced from here: with "wall", log time = wall time
            log = open_sink(
                partial, flush_interval, sc.params, commanded, names, log_process, offset_ns, live
            )
            if on_start is not None:
                on_start(partial)
            if on_live is not None and log.live_port is not None:
                on_live(log.live_port)
            start_ns = seconds_to_ns(sc.start_time)
            log.metadata("run", _run_metadata(sc, fmu, wall_start.isoformat(timespec="seconds"), offset_ns))
            log.metadata("parameters", _parameter_values(fmu))
            log.metadata("sensors", sc.sensors.describe())
            log.attach("modelDescription.xml", fmu.model_description_xml, "application/xml", start_ns)
            log.attach(
                sc.file.name if sc.file else f"{sc.name}.toml", sc.text.encode(), "application/toml", start_ns
            )
            for extra in sc.extra_files:
                log.attach(extra.name, extra.read_bytes(), "text/csv", start_ns)
            log.log(
                start_ns,
                "info",
                f"start: scenario {sc.name!r}, FMU {fmu.md.modelName} ({fmu_path.name}), "
                f"{sc.start_time} .. {sc.stop_time} s, step {sc.step} s, torques {source.type_name}",
            )
            log.flush()
        result = _loop(sc, fmu, source, log, progress, handle_signals, realtime, pace_origin, slips)
        t = result.t_end
    except BaseException as exc:
        t = getattr(exc, "maggibot_time", t)
        fmu_text = fmu.message_text()
        message = f"run failed at t={t:.6g} s: {exc}" + (f" [FMU: {fmu_text}]" if fmu_text else "")
        failed_path: Path | None = None
        if log is not None and partial is not None:
            try:
                t_ns = seconds_to_ns(t)
                _drain(fmu, log, t_ns, slips)
                log.log(t_ns, "error", message)
                log.finish({"status": "failed", "error": message, "t_end": repr(t)})
                failed_path = _failed_name(partial.with_name(partial.name.removesuffix(".partial")))
                os.replace(partial, failed_path)
            except Exception:
                failed_path = partial
                if isinstance(log, ProcessSink):
                    log.kill()
        fmu.close()
        if isinstance(exc, KeyboardInterrupt | SystemExit):
            raise
        if isinstance(exc, ScenarioError | LiveError):
            raise
        raise RunError(message, failed_path) from exc
    fmu.close()
    result.slips = slips
    result.wall_time = time.perf_counter() - wall0
    if log is not None and partial is not None and out is not None:
        t_ns = seconds_to_ns(result.t_end)
        if result.status == "interrupted":
            log.log(t_ns, "warning", f"interrupted by {result.signal} at t={result.t_end:.6g} s")
        log.log(
            t_ns,
            "info",
            f"finish: {result.status} at t={result.t_end:.6g} s after {result.steps} steps, "
            f"{result.wall_time:.3f} s wall time",
        )
        result.counts, result.samples = log.finish(
            {
                "status": result.status,
                "t_end": repr(result.t_end),
                "steps": str(result.steps),
                "wall_time_s": f"{result.wall_time:.3f}",
            }  # the sink adds "samples": the count it logged
        )
        os.replace(partial, out)
        result.path = out
    return result


def _failed_name(out: Path) -> Path:
    return out.with_name(out.stem + ".failed" + (out.suffix or ".mcap"))


def _drain(fmu: FmuSession, log: Sink | None, t_ns: int, slips: list[str] | None = None) -> None:
    """Move the FMU's messages into the log; collect its slip warnings into ``slips``."""
    if slips is not None:
        slips += [text for status, _, text in fmu.messages if status == 1 and " slips at t=" in text]
    if log is not None:
        for status, category, text in fmu.messages:
            log.log(
                t_ns, LEVELS.get(status, "info"), f"[{category}] {text}" if category else text, name="fmu"
            )
    fmu.messages.clear()


def _output_reader(slave: Any, vrs: list[int]) -> Callable[[], Any]:
    """The FMU outputs ``vrs`` as one reused ctypes double array (valid until the next call).

    fmpy's ``getReal`` builds two ctypes arrays and a list per call; a log sample reads 17
    outputs, so the arrays are made once here.  Falls back to ``getReal`` for other slaves.
    """
    get = getattr(slave, "fmi2GetReal", None)
    component = getattr(slave, "component", None)
    if get is None or component is None:
        return lambda: slave.getReal(vrs)
    n = len(vrs)
    refs = (ctypes.c_uint * n)(*vrs)
    values = (ctypes.c_double * n)()

    def read() -> Any:
        get(component, refs, n, values)  # fmpy raises on an error status
        return values

    return read


def _loop(
    sc: Scenario,
    fmu: FmuSession,
    source: Any,
    log: Sink | None,
    progress: bool,
    handle_signals: bool,
    realtime: float = 0.0,
    pace_origin: float | None = None,
    slips: list[str] | None = None,
) -> RunResult:
    s = fmu.fmu
    out_names = [v.name for v in OUTPUTS]
    out_vrs = [fmu.vr[n] for n in out_names]
    m_vrs = [fmu.vr["M1"], fmu.vr["M2"]]
    get_real, set_real, do_step = s.getReal, s.setReal, s.doStep
    read_outputs = _output_reader(s, out_vrs)
    needs = source.needs_outputs
    n = sc.n_steps
    h, t0, stop = sc.step, sc.start_time, sc.stop_time
    every = sc.log_every if log is not None else 0
    empty: dict[str, float] = {}
    measure = sc.sensors.measurer(out_names)  # what the log records
    bar = _progress(stop - t0, progress)
    bar_every = max(1, n // 200)
    status, sig = "finished", ""
    # pacing: at every log sample (without a log every 10 ms of simulation time) the wall clock
    # catches up with t / realtime
    pace_every = (every or max(1, round(0.01 / h))) if realtime > 0 else 0
    pace0 = pace_origin if pace_origin is not None else time.perf_counter()
    t = t0
    k = 0
    try:
        with _stop_on_signals(handle_signals) as stop_flag:
            while k < n:
                t = t0 + k * h
                if pace_every and k % pace_every == 0:
                    ahead = (t - t0) / realtime - (time.perf_counter() - pace0)
                    if ahead > 0:
                        time.sleep(ahead)
                outs = dict(zip(out_names, get_real(out_vrs), strict=True)) if needs else empty
                M1, M2 = source.torques(t, outs)
                if not (math.isfinite(M1) and math.isfinite(M2)):
                    raise RunError(f"torque source {source.type_name!r} returned M1={M1}, M2={M2} at t={t} s")
                set_real(m_vrs, [M1, M2])
                if log is not None and k % every == 0:
                    log.sample(t, measure(read_outputs()), M1, M2)
                if fmu.messages:
                    _drain(fmu, log, seconds_to_ns(t), slips)
                h_k = h if k < n - 1 else stop - t
                do_step(t, h_k)
                if fmu.messages:  # e.g. a slip warning: it is about the state at t
                    _drain(fmu, log, seconds_to_ns(t), slips)
                k += 1
                if k % bar_every == 0:
                    bar.update(round(t + h_k - t0 - bar.n, 6))
                if stop_flag:
                    status, sig = "interrupted", stop_flag[0]
                    break
            t = stop if k == n else t0 + k * h
            outs = dict(zip(out_names, get_real(out_vrs), strict=True))
            if log is not None:
                M1, M2 = source.torques(t, outs)
                if math.isfinite(M1) and math.isfinite(M2):
                    set_real(m_vrs, [M1, M2])
                    values = get_real(out_vrs)
                    outs = dict(zip(out_names, values, strict=True))
                    log.sample(t, measure(values), M1, M2)
                log.write_path(seconds_to_ns(t), outs["xA"], outs["yA"])
                _drain(fmu, log, seconds_to_ns(t), slips)
    except BaseException as exc:
        exc.maggibot_time = t  # type: ignore[attr-defined]  # where the run stopped [s]
        bar.close()
        raise
    bar.update(round(t - t0 - bar.n, 6))
    bar.close()
    return RunResult(None, status, t, k, 0, 0.0, final=outs, signal=sig)
