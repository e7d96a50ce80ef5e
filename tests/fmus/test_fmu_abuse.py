"""MaggiRobot.fmu under abuse: nothing raises through pythonfmu (an exception there is fmi2Fatal and,
a few calls later, a segfault of the host), every bad call is refused with a logged message, bounded
work, the native FMU's state machine, and FMU states checked before any of them is used."""

from __future__ import annotations

import _thread
import json
import math
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from fmi_driver import FmuDriver
from maggibot.core.params import ParameterError, Params

DISCARD = r"status 2 \(discard\)"


class Host(FmuDriver):
    """One instance driven through fmpy, its log collected."""

    def __init__(self, unzipdir: str, md: Any, name: str = "abuse") -> None:
        self.messages: list[tuple[int, str]] = []

        def logger(env: object, inst: bytes, status: int, category: bytes, message: bytes) -> None:
            self.messages.append((status, message.decode(errors="replace")))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        super().__init__(unzipdir, md, name, callbacks=self.callbacks)

    def step(self, M1: float = 0.4, M2: float = 0.4, h: float = 0.01, t: float | None = None) -> None:
        super().step(M1, M2, h, t)

    def log(self) -> str:
        text = "\n".join(m for _, m in self.messages)
        self.messages.clear()
        return text

    def healthy(self) -> None:
        """The instance still works: a normal step moves the robot, no fatal was ever logged."""
        before = self.get("xA")
        self.step()
        assert self.get("xA") != before and all(s < 4 for s, _ in self.messages), self.messages


@pytest.fixture(scope="module")
def unzipped(robot_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Any]:
    d = extract(str(robot_fmu), unzipdir=str(tmp_path_factory.mktemp("abuse")))
    return d, read_model_description(str(robot_fmu))


@pytest.fixture
def host(unzipped: tuple[str, Any]) -> Iterator[Host]:
    h = Host(*unzipped)
    yield h
    h.fmu.freeInstance()


def test_finite_but_absurd_torque_and_rates_are_refused_not_fatal(host: Host) -> None:
    host.init()
    host.step()
    for M in (1e308, -1e308):
        x = host.get("xA")
        with pytest.raises(FMICallException, match=DISCARD):
            host.step(M, -M)
        assert "non-finite" in host.log() and host.get("xA") == x
    host.healthy()
    host.fmu.reset()
    host.init(alpha1_dot_0=1e200, alpha2_dot_0=-1e200)
    assert all(math.isfinite(v) for v in host.fmu.getReal(list(range(len(host.vr)))))
    with pytest.raises(FMICallException, match=DISCARD):
        host.step()
    assert all(s < 4 for s, _ in host.messages), host.messages


def test_tiny_rolling_eps_is_refused_by_the_rules(host: Host) -> None:
    with pytest.raises(ParameterError, match=r"rolling_eps=1e-320 rad/s: must be >= 1e-4"):
        Params(rolling_model="smooth", rolling_eps=1e-320)
    host.init(rolling_model=1, rolling_eps=1e-320)
    assert "rolling_eps=1e-320 rad/s: must be >= 1e-4" in host.log()
    with pytest.raises(FMICallException, match=DISCARD):
        host.step()
    host.fmu.setReal([host.vr["rolling_eps"]], [0.1])  # still in initialization mode: correct it
    host.fmu.exitInitializationMode()
    host.healthy()


def test_boolean_and_string_calls_are_answered(host: Host) -> None:
    host.init()
    assert host.fmu.getBoolean([0, 3]) == [0, 0]
    assert host.fmu.getString([1]) == [b""]
    host.fmu.setBoolean([0], [True])
    host.fmu.setString([0], ["x"])
    log = host.log()
    for call in ("fmi2GetBoolean", "fmi2GetString", "fmi2SetBoolean", "fmi2SetString"):
        assert f"{call}: no " in log
    host.healthy()


def test_work_is_bounded(host: Host) -> None:
    host.init()
    for h in (1e300, 1e4 * (1 + 1e-12)):
        with pytest.raises(FMICallException, match=DISCARD):
            host.step(h=h)
        assert "longer than the maximum 10000 s" in host.log()
    host.healthy()
    host.fmu.reset()
    host.init(rolling_model=1, rolling_eps=1e-4)  # at rest: the tanh is steep at once
    with pytest.raises(FMICallException, match=DISCARD):
        host.step(h=100.0)  # 8.6e10 sub-steps would be needed
    assert "more than 10000000" in host.log()
    host.healthy()


def test_keyboard_interrupt_inside_do_step_refuses_the_step(host: Host) -> None:
    host.init(rolling_model=0)  # paper model: the smooth one at rest would refuse a 9000 s step
    x = host.get("xA")

    def raise_interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGINT, raise_interrupt)
    timer = threading.Timer(0.3, _thread.interrupt_main, args=(signal.SIGINT,))
    try:
        timer.start()
        with pytest.raises(FMICallException, match=DISCARD):
            host.step(h=9000.0)  # 3.6e6 sub-steps: the interrupt lands inside do_step
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    assert "interrupted (KeyboardInterrupt)" in host.log() and host.get("xA") == x
    host.healthy()


def test_illegal_call_sequences_are_refused(host: Host) -> None:
    host.init()
    for _ in range(3):
        host.step()
    x = host.get("xA")
    host.fmu.exitInitializationMode()  # a second one must not reset the state
    host.fmu.setupExperiment(startTime=5.0)
    host.fmu.enterInitializationMode()
    log = host.log()
    assert "fmi2ExitInitializationMode: not allowed in step mode" in log
    assert "fmi2SetupExperiment: not allowed" in log and "fmi2EnterInitializationMode: not allowed" in log
    assert host.get("xA") == x
    with pytest.raises(FMICallException, match=DISCARD):
        host.step(t=host.t + 0.5)  # a wrong communication point
    assert "but the FMU is at t=0.03" in host.log()
    host.healthy()
    host.fmu.terminate()
    with pytest.raises(FMICallException, match=DISCARD):
        host.step()
    assert "after fmi2Terminate" in host.log()
    host.fmu.reset()
    host.init()
    host.healthy()


def _blob(host: Host) -> bytes:
    state = host.fmu.getFMUstate()
    blob = bytes(host.fmu.serializeFMUstate(state))
    host.fmu.freeFMUstate(state)
    return blob


def test_foreign_or_damaged_states_are_refused_before_use(host: Host) -> None:
    host.init()
    host.step()
    good = json.loads(_blob(host))
    nan_state = dict(good, x=[math.nan, *good["x"][1:]])
    method = dict(good, values={**good["values"], "do_step": 5})
    bad_params = dict(good, values={**good["values"], "m1": -1.0})
    foreign = [
        b"\x00\xffMAGG native state bytes",
        b"{}",
        b"[1, 2]",
        json.dumps({"values": {"do_step": 5}}).encode(),
        json.dumps(nan_state).encode(),
        json.dumps(method).encode(),
        json.dumps(bad_params).encode(),
    ]
    for raw in foreign:
        x = host.get("xA")
        state = host.fmu.deSerializeFMUstate(raw)
        host.fmu.setFMUstate(state)
        host.fmu.freeFMUstate(state)
        assert "state refused, the FMU is unchanged" in host.log(), raw
        assert host.get("xA") == x
        host.healthy()
    t, x = host.t, host.get("xA")  # and a good one still restores
    state = host.fmu.deSerializeFMUstate(json.dumps(good).encode())
    host.fmu.setFMUstate(state)
    host.fmu.freeFMUstate(state)
    host.t = 0.01
    assert host.get("xA") != x and not host.log()
    host.step()
    assert host.t < t + 1e-12


def test_controller_fmu_refuses_without_raising(controller_fmu: Path, tmp_path: Path) -> None:
    """MaggiController.fmu: refused parameters and foreign calls, 30 times in one process."""
    md = read_model_description(str(controller_fmu))
    d = extract(str(controller_fmu), unzipdir=str(tmp_path / "ctl"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for k in range(30):
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="MaggiController", instanceName=f"c{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr["m4"]], [-1.0])
        s.exitInitializationMode()
        assert s.getBoolean([0]) == [0] and s.getString([0]) == [b""]
        s.setReal([10_000], [1.0])
        with pytest.raises(FMICallException, match=DISCARD):
            s.doStep(0.0, 0.01)
        s.freeInstance()


def test_validate_says_when_the_fmu_refused_a_step(robot_fmu: Path) -> None:
    """Our master does not compare a run the FMU cut short (fmpy's simulate_fmu returns it silently)."""
    import numpy as np

    from maggibot.fmus.validation import Case, ValidationError, validate

    t = np.arange(0.0, 0.2, 0.01)
    M = np.full(t.size, 0.3)
    M[10:] = 1e305  # the state overflows: the FMU refuses the step at t = 0.1 s
    with pytest.raises(
        ValidationError, match=r"case huge: fmi2DoStep failed with status 2.*state became non-finite"
    ):
        validate(robot_fmu, cases=[Case("huge", Params(), t, M, -M)])
