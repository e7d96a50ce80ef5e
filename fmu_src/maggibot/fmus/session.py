"""One FMU driven through fmpy: extracted once, instantiated once, reset between runs, cleaned up.

Every master in maggibot (the scenario loop, the closed loop, the sweep, the CS and ME
validation runners) opens its FMUs here, on fmpy's own :func:`fmpy.simulation.instantiate_fmu`
and :func:`fmpy.simulation.apply_start_values`::

    with FmuSession.open(path) as s:       # extract + read modelDescription.xml
        s.start(start_values(p, x0))       # instantiate (first time), setup, start values, init
        s.fmu.setReal(...); s.fmu.doStep(t, h); s.fmu.getReal(...)
        s.reset()                          # fmi2Reset: start() again for the next run
    # terminated, freed, extracted folder removed (also after an error)

The FMU's log messages (logging on) are captured in :attr:`FmuSession.messages` as ``(status,
category, text)``; an exception leaving the ``with`` block carries the last ones as a note.

The logger is one module-level function that routes a message to the open session of the
instance that sent it, and every callback structure handed to an FMU is kept for the life of
the process: a pythonfmu FMU may call a logger it was given by an earlier, already freed
instance in the same process (measured: a segfault when that callback had been collected).
"""

from __future__ import annotations

import io
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from ..core.errors import MaggibotError

#: fmi2Status codes as log levels.
LEVELS = {0: "info", 1: "warning", 2: "warning", 3: "error", 4: "fatal", 5: "info"}


#: Open sessions with an instance, oldest first (the logger's routing table).
_OPEN: list[FmuSession] = []
#: Every fmi2CallbackFunctions handed to an FMU in this process (never freed; see above).
_CALLBACKS: list[Any] = []


def _route(env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
    """fmi2CallbackLogger of every session: to the newest open session of instance ``name``; a
    message of no open session is printed as fmpy's default logger does (never dropped)."""
    for s in reversed(_OPEN):
        if s.fmu is not None and s.fmu.instanceName.encode() == name:
            text = (message or b"").decode(errors="replace")
            s.messages.append((status, (category or b"").decode(errors="replace"), text))
            return
    from fmpy.fmi2 import printLogMessage

    printLogMessage(env, name, status, category, message)


class FmuError(MaggibotError, RuntimeError):
    """An FMU that cannot be opened or set up (unreadable, wrong interface, unknown variable)."""


class FmuSession:
    """An FMU's extracted folder, model description and (once started) fmpy instance."""

    def __init__(
        self,
        unzipdir: str,
        md: Any,
        *,
        fmi_type: str = "CoSimulation",
        logging_on: bool = True,
        source: str = "",
    ) -> None:
        self.unzipdir = unzipdir
        self.md = md
        self.fmi_type = fmi_type
        self.logging_on = logging_on
        self.source = source
        #: value reference of every model variable, by name
        self.vr: dict[str, int] = {v.name: v.valueReference for v in md.modelVariables}
        #: ``(status, category, text)`` of every message the FMU logged, oldest first
        self.messages: list[tuple[int, str, str]] = []
        self.fmu: Any = None  # the fmpy FMU2Slave / FMU2Model once instantiated
        self.initialized = False

    # -- opening -------------------------------------------------------------------------------
    @classmethod
    def open(
        cls, fmu: Path | str | bytes, *, fmi_type: str = "CoSimulation", logging_on: bool = True
    ) -> FmuSession:
        """Extract ``fmu`` (a path or the bytes of a .fmu) into a temporary folder and read its
        model description; FmuError if it is no FMI 2.0 FMU with the ``fmi_type`` interface."""
        from fmpy import extract, read_model_description

        if fmi_type not in ("CoSimulation", "ModelExchange"):
            raise ValueError(f"fmi_type={fmi_type!r}: 'CoSimulation' or 'ModelExchange'")
        source = "<bytes>" if isinstance(fmu, bytes) else str(fmu)
        unzipdir = tempfile.mkdtemp(prefix="maggibot-fmu-")
        try:
            extract(io.BytesIO(fmu) if isinstance(fmu, bytes) else str(fmu), unzipdir=unzipdir)
        except Exception as exc:  # zipfile and fmpy raise assorted errors for a non-FMU
            shutil.rmtree(unzipdir, ignore_errors=True)
            raise FmuError(f"{source}: not a readable FMU: {exc}") from None
        try:
            md = read_model_description(unzipdir)
            if md.fmiVersion != "2.0":
                raise FmuError(f"{source}: FMI {md.fmiVersion}, needs FMI 2.0")
            interface = md.coSimulation if fmi_type == "CoSimulation" else md.modelExchange
            if interface is None:
                raise FmuError(f"{source}: has no {fmi_type} interface")
        except BaseException as exc:
            shutil.rmtree(unzipdir, ignore_errors=True)
            if isinstance(exc, Exception) and not isinstance(exc, FmuError):
                raise FmuError(f"{source}: cannot read modelDescription.xml ({exc})") from None
            raise
        return cls(unzipdir, md, fmi_type=fmi_type, logging_on=logging_on, source=source)

    @property
    def model_description_xml(self) -> bytes:
        """The FMU's modelDescription.xml as shipped."""
        return (Path(self.unzipdir) / "modelDescription.xml").read_bytes()

    def refs(self, names: Sequence[str]) -> list[int]:
        """Value references of ``names``; FmuError naming every missing one."""
        missing = [n for n in names if n not in self.vr]
        if missing:
            raise FmuError(f"{self.source}: lacks variable(s) {', '.join(missing)}")
        return [self.vr[n] for n in names]

    # -- life cycle ----------------------------------------------------------------------------
    def instantiate(self) -> Any:
        """fmi2Instantiate through fmpy (once; :meth:`reset` keeps the instance)."""
        if self.fmu is None:
            from fmpy.simulation import instantiate_fmu

            self.fmu = instantiate_fmu(
                self.unzipdir,
                self.md,
                fmi_type=self.fmi_type,
                debug_logging=self.logging_on,
                logger=_route,
            )
            _CALLBACKS.append(self.fmu.callbacks)
            _OPEN.append(self)
        return self.fmu

    def start(
        self,
        values: Mapping[str, float | int],
        *,
        start_time: float = 0.0,
        stop_time: float | None = None,
        inputs: Mapping[str, float] | None = None,
    ) -> None:
        """Set up an experiment at ``start_time``: the start values ``values`` (and ``inputs``) in
        initialization mode, then exit it.  Instantiates the FMU on first use."""
        unknown = [n for n in (*values, *(inputs or {})) if n not in self.vr]
        if unknown:
            raise FmuError(f"{self.source}: lacks variable(s) {', '.join(unknown)}")
        from fmpy.simulation import apply_start_values

        fmu = self.instantiate()
        fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        fmu.enterInitializationMode()
        apply_start_values(fmu, self.md, dict(values))
        if inputs:
            fmu.setReal(self.refs(list(inputs)), [float(v) for v in inputs.values()])
        fmu.exitInitializationMode()
        self.initialized = True

    def reset(self) -> None:
        """fmi2Reset: back to the instantiated state; :meth:`start` sets up the next run."""
        if self.fmu is not None:
            if self.initialized:
                self.fmu.terminate()
            self.fmu.reset()
        self.initialized = False

    def close(self) -> None:
        """Terminate and free the instance (errors ignored) and remove the extracted folder."""
        try:
            if self.fmu is not None:
                try:
                    if self.initialized:
                        self.fmu.terminate()
                except Exception:  # a failed FMU may refuse fmi2Terminate; free it all the same
                    pass
                self.fmu.freeInstance()
        finally:
            if self in _OPEN:
                _OPEN.remove(self)
            self.fmu = None
            self.initialized = False
            shutil.rmtree(self.unzipdir, ignore_errors=True)

    def message_text(self, last: int = 3) -> str:
        """The last ``last`` FMU messages, ``; ``-separated ("" if none)."""
        return "; ".join(m for _, _, m in self.messages[-last:])

    def __enter__(self) -> FmuSession:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc is not None and self.messages:
            exc.add_note(f"FMU messages: {self.message_text()}")
        self.close()


__all__ = ["LEVELS", "FmuError", "FmuSession"]
