"""A thin driver of one FMU instance by variable name through fmpy's FMU2Slave (shared by tests)."""

from __future__ import annotations

from typing import Any

from fmpy.fmi2 import FMU2Slave

from maggibot.fmus.validation import OUTPUT_NAMES


class FmuDriver:
    """One Co-Simulation instance of an extracted FMU (``unzipdir``, model description ``md``)."""

    def __init__(self, unzipdir: str, md: Any, name: str, callbacks: Any = None) -> None:
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self.t = 0.0

    def init(self, **values: float) -> None:
        """Start at t = 0 with these values (``rolling_model`` as an Integer, the rest Real)."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in values.items():
            if name == "rolling_model":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def step(self, M1: float, M2: float, h: float, t: float | None = None) -> None:
        """Torques M1, M2 [N.m], then one step of ``h`` [s] from ``t`` (default: where it is)."""
        self.fmu.setReal([self.vr["M1"], self.vr["M2"]], [M1, M2])
        self.fmu.doStep(currentCommunicationPoint=self.t if t is None else t, communicationStepSize=h)
        self.t += h

    def outputs(self) -> list[float]:
        return list(self.fmu.getReal([self.vr[n] for n in OUTPUT_NAMES]))

    def get(self, name: str) -> float:
        return float(self.fmu.getReal([self.vr[name]])[0])
