"""Run a scenario through a co-simulation FMU with fmpy, step by step, into an MCAP log.

The master loop, for every communication step ``[t, t + h)``::

    outputs = FMU outputs at t            (only if the torque source reads them)
    M1, M2 = source.torques(t, outputs)   -> fmi2SetReal(M1, M2), held over the step
    log sample at t (every 1/log_rate)    -> FMU outputs with these torques
    fmi2DoStep(t, h)

The file is written as ``<out>.partial`` and renamed to ``<out>`` when the run finishes or is
interrupted (SIGINT, SIGTERM: the loop stops at the next step and the file is finished
cleanly); a failed run is finished with its error in ``/log`` and left as ``<stem>.failed.mcap``,
never under the name of a good log (a previous good ``<out>`` stays).  A SIGKILL leaves
``<out>.partial`` whose flushed chunks ``maggibot inspect --salvage`` recovers; the next run on
that output moves it aside to ``<out>.partial.N`` and says so.  The run holds an exclusive lock
on ``<out>.lock`` (:func:`maggibot.core.files.output_lock`): a second run on the same output is
refused at once.  Nothing but a regular file of ours is ever replaced (``--out /dev/null`` is
refused).
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import shutil
import signal
import threading
import time
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from ctypes import byref
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from .. import __version__
from ..core.errors import MaggibotError
from ..core.files import OutputError, check_replaceable, ensure_parent, output_lock
from ..core.model import STATE_NAMES
from ..core.variables import OUTPUTS, PARAMETERS, ROLLING_CODES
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
    notes: list[str] = field(default_factory=list)  # what the run did besides the log (moved files)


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


class _Fmu:
    """An instantiated co-simulation FMU with our variables resolved by name."""

    def __init__(self, path: Path, instance: str = "robot") -> None:
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        try:
            md = read_model_description(str(path))
        except Exception as exc:
            raise ScenarioError(f"fmu={str(path)!r}: not a readable FMU: {exc}") from None
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise ScenarioError(f"fmu={str(path)!r}: needs an FMI 2.0 Co-Simulation FMU")
        by_name = {v.name: v for v in md.modelVariables}
        need = ["M1", "M2", *(v.name for v in PARAMETERS), *(v.name for v in OUTPUTS)]
        missing = [n for n in need if n not in by_name]
        if missing:
            raise ScenarioError(f"fmu={str(path)!r}: lacks variable(s) {', '.join(missing)}")
        self.md = md
        self.path = path
        self.vr = {n: by_name[n].valueReference for n in need}
        with zipfile.ZipFile(path) as z:
            self.model_description_xml = z.read("modelDescription.xml")
        self.unzipdir = extract(str(path))
        self.messages: list[tuple[int, str, str]] = []

        def logger(env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
            self.messages.append(
                (status, (category or b"").decode(errors="replace"), message.decode(errors="replace"))
            )

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))
        except Exception:  # the proxy only formats printf arguments; plain messages still arrive
            pass
        self._callbacks = cb
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance,
        )
        self.instantiated = False

    def start(self, sc: Scenario) -> None:
        s = self.slave
        s.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.instantiated = True
        s.setupExperiment(startTime=sc.start_time, stopTime=sc.stop_time)
        s.enterInitializationMode()
        reals: dict[str, float] = {}
        for v in PARAMETERS:
            if v.name == "rolling_model":
                s.setInteger([self.vr[v.name]], [ROLLING_CODES[sc.params.rolling_model]])
            elif v.name.endswith("_0") and v.name[:-2] in STATE_NAMES:
                reals[v.name] = sc.x0[STATE_NAMES.index(v.name[:-2])]
            else:
                reals[v.name] = float(getattr(sc.params, v.name))
        s.setReal([self.vr[n] for n in reals], list(reals.values()))
        s.exitInitializationMode()

    def parameter_values(self) -> dict[str, str]:
        """Every parameter as the FMU holds it (read back after initialization)."""
        out: dict[str, str] = {}
        for v in PARAMETERS:
            if v.type == "Integer":
                code = self.slave.getInteger([self.vr[v.name]])[0]
                names = {c: n for n, c in ROLLING_CODES.items()}
                out[v.name] = names.get(code, str(code))
            else:
                out[v.name] = repr(self.slave.getReal([self.vr[v.name]])[0])
        return out

    def close(self) -> None:
        try:
            if self.instantiated:
                with suppress(Exception):
                    self.slave.terminate()
                self.slave.freeInstance()
        finally:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


@contextmanager
def _stop_on_signals(enabled: bool) -> Iterator[list[str]]:
    """Turn SIGINT/SIGTERM/SIGHUP into a request to stop (the list gets the signal's name).

    A second signal raises KeyboardInterrupt at once: inside MaggiRobot.fmu's doStep that
    refuses the step (the run ends as failed, its log kept); a native step is bounded anyway.
    """
    flag: list[str] = []
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        flag.append(signal.Signals(signum).name)
        if len(flag) > 1:
            raise KeyboardInterrupt(f"{flag[-1]} again while stopping")

    sigs = [signal.SIGINT, signal.SIGTERM, *([signal.SIGHUP] if hasattr(signal, "SIGHUP") else [])]
    old = {s: signal.signal(s, handler) for s in sigs}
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


_LEVEL = {0: "info", 1: "warning", 2: "warning", 3: "error", 4: "fatal", 5: "info"}


def _run_metadata(sc: Scenario, fmu: _Fmu, wall_start: str) -> dict[str, str]:
    md = fmu.md
    solver = "inside the co-simulation FMU"
    if md.modelName == "MaggiRobot" and "pythonfmu" in (md.generationTool or ""):
        from ..core.integrator import MAX_SUBSTEP

        solver = f"inside the FMU: classical RK4, equal sub-steps of at most {MAX_SUBSTEP} s"
    out = {
        "maggibot_version": __version__,
        "scenario": sc.name,
        "scenario_file": str(sc.file) if sc.file else "(built-in paper scenario)",
        "fmu_file": str(fmu.path),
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
        "time": "log time = publish time = message timestamp = simulation time",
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
) -> RunResult:
    """Run ``sc`` through its FMU; log to ``out`` (``None`` or log_rate 0: no log, same loop).

    ``log_process``: write the log in a forked writer process (see :mod:`maggibot.logs.sink`).
    Raises OutputError (before the FMU starts) for an output that must not or cannot be written,
    or that another run holds.
    """
    if out is None or sc.log_rate <= 0:
        return _run(sc, None, [], progress, flush_interval, build_dir, handle_signals, on_start, log_process)
    out = Path(out)
    partial = out.with_name(out.name + ".partial")
    for path in (out, _failed_name(out), partial):
        check_replaceable(path, "log")
    ensure_parent(out, "log")
    with output_lock(out, "log"):
        notes = _set_aside(partial)
        try:
            fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            raise OutputError(f"log {partial}: cannot create it: {exc.strerror}") from None
        os.close(fd)
        try:
            return _run(
                sc, out, notes, progress, flush_interval, build_dir, handle_signals, on_start, log_process
            )
        except RunError as exc:
            if not notes:
                raise
            err = RunError(f"{exc}; {' '.join(notes)}")
            err.log_path = exc.log_path
            raise err from exc.__cause__
        finally:
            with suppress(OSError):  # the run ended before the log was opened: no empty file
                if os.stat(partial).st_size == 0:
                    os.unlink(partial)


def _set_aside(partial: Path) -> list[str]:
    """Move the unfinished log of an earlier (killed) run out of the way; the note says where."""
    if not partial.exists():
        return []
    for k in range(1, 10_000):
        aside = partial.with_name(f"{partial.name}.{k}")
        if not os.path.lexists(aside):
            os.rename(partial, aside)
            return [
                f"the unfinished log of an earlier run, {partial}, was moved to {aside} "
                f"(recover it with: maggibot inspect {aside} --salvage FIXED.mcap)"
            ]
    raise OutputError(f"log {partial}: exists, and {partial}.1 .. .9999 too; remove old ones")


def _run(
    sc: Scenario,
    out: Path | None,
    notes: list[str],
    progress: bool,
    flush_interval: float,
    build_dir: Path,
    handle_signals: bool,
    on_start: Callable[[Path], None] | None,
    log_process: bool,
) -> RunResult:
    fmu_path = sc.fmu if sc.fmu is not None else default_fmu(build_dir)
    fmu = _Fmu(fmu_path)
    logging = out is not None and sc.log_rate > 0
    log: Sink | None = None
    partial: Path | None = None
    wall0 = time.perf_counter()
    t = sc.start_time
    try:
        fmu.start(sc)
        source = sc.source
        source.start(sc.params, sc.x0, sc.start_time)
        if logging:
            assert out is not None
            partial = out.with_name(out.name + ".partial")  # created, empty, by run_scenario
            names = [v.name for v in OUTPUTS]
            commanded = source.commanded_path()
            log = open_sink(partial, flush_interval, sc.params, commanded, names, process=log_process)
            if on_start is not None:
                on_start(partial)
            start_ns = seconds_to_ns(sc.start_time)
            log.metadata(
                "run", _run_metadata(sc, fmu, _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
            )
            log.metadata("parameters", fmu.parameter_values())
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
            for note in notes:
                log.log(start_ns, "warning", note)
            log.flush()
        result = _loop(sc, fmu, source, log, progress, handle_signals)
        t = result.t_end
    except BaseException as exc:
        t = getattr(exc, "maggibot_time", t)
        fmu_text = "; ".join(m for _, _, m in fmu.messages[-3:])
        message = f"run failed at t={t:.6g} s: {exc}" + (f" [FMU: {fmu_text}]" if fmu_text else "")
        failed_path: Path | None = None
        if log is not None and partial is not None:
            try:
                t_ns = seconds_to_ns(t)
                _drain(fmu, log, t_ns)
                log.log(t_ns, "error", message)
                log.metadata("result", {"status": "failed", "error": message, "t_end": repr(t)})
                log.finish()
                failed_path = _failed_name(partial.with_name(partial.name.removesuffix(".partial")))
                check_replaceable(failed_path, "log")
                os.replace(partial, failed_path)
            except Exception:
                failed_path = partial
                if isinstance(log, ProcessSink):
                    log.kill()
        fmu.close()
        if isinstance(exc, KeyboardInterrupt | SystemExit):
            raise
        if isinstance(exc, ScenarioError):
            raise
        raise RunError(message, failed_path) from exc
    fmu.close()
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
        log.metadata(
            "result",
            {
                "status": result.status,
                "t_end": repr(result.t_end),
                "steps": str(result.steps),
                "samples": str(result.samples),
                "wall_time_s": f"{result.wall_time:.3f}",
            },
        )
        result.counts, result.samples = log.finish()
        try:
            check_replaceable(out, "log")
            os.replace(partial, out)
        except (OutputError, OSError) as exc:
            raise RunError(f"the finished log stays at {partial}: {exc}") from None
        failed = _failed_name(out)
        with suppress(OutputError, OSError):  # a stale failed log of an earlier run would mislead
            if check_replaceable(failed, "log"):
                failed.unlink()
        result.path = out
    result.notes = notes
    return result


def _failed_name(out: Path) -> Path:
    return out.with_name(out.stem + ".failed" + (out.suffix or ".mcap"))


def _drain(fmu: _Fmu, log: Sink | None, t_ns: int) -> None:
    if log is not None:
        for status, category, text in fmu.messages:
            log.log(
                t_ns, _LEVEL.get(status, "info"), f"[{category}] {text}" if category else text, name="fmu"
            )
    fmu.messages.clear()


def _loop(
    sc: Scenario, fmu: _Fmu, source: Any, log: Sink | None, progress: bool, handle_signals: bool
) -> RunResult:
    s = fmu.slave
    out_names = [v.name for v in OUTPUTS]
    out_vrs = [fmu.vr[n] for n in out_names]
    m_vrs = [fmu.vr["M1"], fmu.vr["M2"]]
    get_real, set_real, do_step = s.getReal, s.setReal, s.doStep
    needs = source.needs_outputs
    n = sc.n_steps
    h, t0, stop = sc.step, sc.start_time, sc.stop_time
    every = sc.log_every if log is not None else 0
    empty: dict[str, float] = {}
    bar = _progress(stop - t0, progress)
    bar_every = max(1, n // 200)
    status, sig = "finished", ""
    t = t0
    k = 0
    try:
        with _stop_on_signals(handle_signals) as stop_flag:
            while k < n:
                t = t0 + k * h
                outs = dict(zip(out_names, get_real(out_vrs), strict=True)) if needs else empty
                M1, M2 = source.torques(t, outs)
                if not (math.isfinite(M1) and math.isfinite(M2)):
                    raise RunError(f"torque source {source.type_name!r} returned M1={M1}, M2={M2} at t={t} s")
                set_real(m_vrs, [M1, M2])
                if log is not None and k % every == 0:
                    log.sample(t, get_real(out_vrs), M1, M2)
                if fmu.messages:
                    _drain(fmu, log, seconds_to_ns(t))
                h_k = h if k < n - 1 else stop - t
                try:
                    do_step(t, h_k)
                except BaseException:
                    if len(stop_flag) > 1:  # a second signal cut this step short: the FMU stays at t
                        status, sig = "interrupted", stop_flag[0]
                        break
                    raise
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
                    log.sample(t, values, M1, M2)
                log.write_path(seconds_to_ns(t), outs["xA"], outs["yA"])
                _drain(fmu, log, seconds_to_ns(t))
    except BaseException as exc:
        exc.maggibot_time = t  # type: ignore[attr-defined]  # where the run stopped [s]
        bar.close()
        raise
    bar.update(round(t - t0 - bar.n, 6))
    bar.close()
    return RunResult(None, status, t, k, 0, 0.0, final=outs, signal=sig)
