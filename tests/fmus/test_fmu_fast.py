"""The fast paths of MaggiRobot.fmu: fused RK4 and output functions in maggibot.core.model, and the
output cache of the slave (computed once per state and inputs), through the real FMU in fmpy."""

from __future__ import annotations

import math
import random
from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from maggibot.core.integrator import rk4
from maggibot.core.model import DERIVED_NAMES, STATE_NAMES, Dynamics
from maggibot.core.params import Params
from maggibot.core.variables import OUTPUTS

MODELS = [Params(), Params(rolling_model="smooth"), Params(rolling_model="smooth", rolling_eps=0.5, m1=1.3)]


def _random_state(rng: random.Random, scale: float) -> list[float]:
    return [rng.uniform(-scale, scale) for _ in STATE_NAMES]


@pytest.mark.parametrize("p", MODELS, ids=["paper", "smooth", "smooth-asym"])
def test_fused_rk4_is_bit_identical_to_rk4_on_rhs(p: Params) -> None:
    dyn = Dynamics(p)
    rng = random.Random(3)
    for _ in range(300):
        x = _random_state(rng, rng.choice([0.01, 1.0, 30.0]))
        M1, M2 = rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)
        h, n = rng.uniform(1e-4, 2e-2), rng.randint(1, 4)
        assert dyn.rk4(x, M1, M2, h, n) == rk4(dyn.rhs, x, M1, M2, h, n)
    assert dyn.rk4(tuple(x), M1, M2, h, n) == rk4(dyn.rhs, x, M1, M2, h, n)


@pytest.mark.parametrize("p", MODELS, ids=["paper", "smooth", "smooth-asym"])
def test_output_values_equal_outputs(p: Params) -> None:
    dyn = Dynamics(p)
    rng = random.Random(4)
    for _ in range(300):
        x = _random_state(rng, rng.choice([0.01, 1.0, 30.0]))
        M1, M2 = rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)
        fast = dyn.output_values(x, M1, M2)
        slow = dyn.outputs(x, M1, M2)
        assert len(fast) == len(DERIVED_NAMES)
        scale = max(abs(v) for v in slow.values())
        for name, value in zip(DERIVED_NAMES, fast, strict=True):
            assert math.isclose(value, slow[name], rel_tol=1e-12, abs_tol=1e-12 * scale), name


def test_derived_names_are_the_fmu_outputs_in_order() -> None:
    assert tuple(Dynamics(Params()).outputs([0.0] * 7, 0.0, 0.0)) == DERIVED_NAMES
    assert tuple(v.name for v in OUTPUTS) == STATE_NAMES + DERIVED_NAMES


# -- through the FMU ------------------------------------------------------------------------------
class _Fmu:
    def __init__(self, fmu_path: Path, unzipdir: Path) -> None:
        md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(fmu_path), unzipdir=str(unzipdir)),
            modelIdentifier="MaggiRobot",
            instanceName="fast",
        )
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set_torques(self, M1: float, M2: float) -> None:
        self.fmu.setReal([self.vr["M1"], self.vr["M2"]], [M1, M2])

    def step(self, M1: float, M2: float, h: float = 1e-3) -> None:
        self.set_torques(M1, M2)
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def read(self, names: list[str]) -> dict[str, float]:
        return dict(zip(names, self.fmu.getReal([self.vr[n] for n in names]), strict=True))


@pytest.fixture
def fmu(robot_fmu: Path, tmp_path: Path) -> Iterator[_Fmu]:
    f = _Fmu(robot_fmu, tmp_path / "unzipped")
    yield f
    f.fmu.terminate()
    f.fmu.freeInstance()


ALL = list(STATE_NAMES + DERIVED_NAMES)


def test_every_way_of_reading_outputs_agrees(fmu: _Fmu) -> None:
    for k in range(20):
        fmu.step(0.5 + 0.01 * k, 0.3)
    every = fmu.read(ALL)  # the master's per-step call (fast path)
    assert fmu.read(ALL[::-1]) == every
    assert {n: fmu.read([n])[n] for n in ALL} == every
    assert fmu.read(list(DERIVED_NAMES)) == {n: every[n] for n in DERIVED_NAMES}
    assert fmu.read(["M1", "vA", "xA"]) == {"M1": 0.5 + 0.19, "vA": every["vA"], "xA": every["xA"]}
    x = [every[n] for n in STATE_NAMES]
    expected = Dynamics(Params()).output_values(x, 0.5 + 0.19, 0.3)
    assert [every[n] for n in DERIVED_NAMES] == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert every["vA"] > 0.0 and every["E"] > 0.0


def test_cached_outputs_follow_inputs_steps_and_state_restore(fmu: _Fmu) -> None:
    for _ in range(5):
        fmu.step(0.5, 0.4)
    state = fmu.fmu.getFMUstate()
    before = fmu.read(ALL)
    fmu.set_torques(1.5, -0.2)  # torques feed through to the accelerations and contact forces
    fed = fmu.read(ALL)
    assert {n: fed[n] for n in STATE_NAMES} == {n: before[n] for n in STATE_NAMES}
    assert fed["alpha1_ddot"] > before["alpha1_ddot"] and fed["alpha2_ddot"] < before["alpha2_ddot"]
    x = [fed[n] for n in STATE_NAMES]
    assert [fed[n] for n in DERIVED_NAMES] == pytest.approx(
        Dynamics(Params()).output_values(x, 1.5, -0.2), rel=1e-12, abs=1e-12
    )
    fmu.set_torques(0.5, 0.4)
    assert fmu.read(ALL) == before
    fmu.step(0.5, 0.4)
    after = fmu.read(ALL)
    assert after["xA"] > before["xA"] and after["E"] != before["E"]
    fmu.fmu.setFMUstate(state)
    assert fmu.read(ALL) == before
    fmu.fmu.freeFMUstate(state)
