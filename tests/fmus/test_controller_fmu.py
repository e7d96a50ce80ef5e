"""MaggiController.fmu held to the robot FMU's standard: valid, described, bounded, restorable."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from maggibot.core.control_law import DEFAULT_TORQUE_LIMIT, TrackingController


def test_fmpy_validate_units_descriptions_experiment(controller_fmu: Path) -> None:
    assert validate_fmu(str(controller_fmu)) == []
    md = read_model_description(str(controller_fmu))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert float(md.defaultExperiment.stopTime) == pytest.approx(21.471975511965978, abs=1e-9)
    for v in md.modelVariables:
        assert v.description, v.name
        assert v.type == "Integer" or v.unit, v.name
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["M_max"].unit == "N.m" and float(by_name["M_max"].start) == DEFAULT_TORQUE_LIMIT
    assert by_name["rolling_model"].start == "1"  # smooth, like the robot FMUs
    # no feed-through: a host sees no algebraic loop with the robot's feed-through outputs
    assert {u.variable.name for u in md.outputs} == {"M1", "M2", "xA_ref", "yA_ref", "beta_ref", "e_pos"}
    assert all(u.dependencies == [] for u in md.outputs)
    init = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert init["e_pos"] == {"xA", "yA"} and init["xA_ref"] == set()
    assert {"m4", "Iz4", "rolling_model", "M_max"} <= init["M1"] and not init["M1"] & {"xA", "yA", "beta"}


def test_defaults_with_open_inputs_stay_bounded(controller_fmu: Path) -> None:
    """With every default (the robot 'measured' at rest at the origin) the PI no longer winds up."""
    res = simulate_fmu(str(controller_fmu))
    assert res["time"][-1] == pytest.approx(21.47, abs=0.01)
    M = np.abs(np.column_stack([res["M1"], res["M2"]]))
    assert M.max() == DEFAULT_TORQUE_LIMIT  # held at the limit, not kN.m
    res = simulate_fmu(str(controller_fmu), start_values={"M_max": 0.5}, stop_time=3.0)
    assert np.abs(res["M1"]).max() == 0.5


def test_integrators_hold_at_the_limit_instead_of_winding_up() -> None:
    """The same open-input run with the library's controller: without a limit the PI winds up
    to kN.m (the old FMU's behaviour); with it the integrals stop where the torque saturated."""
    from maggibot.core.params import Params
    from maggibot.numerics.tracking import reference_for

    ref = reference_for()
    runs = {}
    for limit in (DEFAULT_TORQUE_LIMIT, float("inf")):
        ctl = TrackingController(Params(), ref, torque_limit=limit)
        peak, i_peak = 0.0, 0.0
        for k in range(2147):
            M1, M2 = ctl.step(0.01 * k, 0.0, 0.0, 0.0, 0.0, 0.0)
            peak = max(peak, abs(M1), abs(M2))
            i_peak = max(i_peak, abs(ctl.i1), abs(ctl.i2))
        runs[limit] = (peak, i_peak)
    assert runs[float("inf")][0] > 1000.0  # the wind-up this fixes
    assert runs[DEFAULT_TORQUE_LIMIT][0] == DEFAULT_TORQUE_LIMIT
    assert runs[DEFAULT_TORQUE_LIMIT][1] < 0.01 * runs[float("inf")][1]


def _slave(
    controller_fmu: Path, name: str, start: dict[str, float] | None = None
) -> tuple[FMU2Slave, dict[str, int]]:
    """An initialised instance (fmpy's default logger: messages go to stdout)."""
    md = read_model_description(str(controller_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(
        guid=md.guid, unzipDirectory=extract(str(controller_fmu)), modelIdentifier="MaggiController",
        instanceName=name,
    )  # fmt: skip
    s.instantiate(loggingOn=True)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for k, v in (start or {}).items():
        s.setReal([vr[k]], [v])
    s.exitInitializationMode()
    return s, vr


def _run(s: FMU2Slave, vr: dict[str, int], t0: float, n: int) -> list[tuple[float, ...]]:
    out = []
    for k in range(n):
        t = t0 + 0.01 * k
        s.setReal([vr["xA"], vr["yA"], vr["alpha1_dot"]], [0.3 * t, 0.01, 3.0])
        s.doStep(t, 0.01)
        out.append(tuple(s.getReal([vr["M1"], vr["M2"], vr["e_pos"]])))
    return out


def test_state_get_set_and_serialize_replay_the_integrators(controller_fmu: Path) -> None:
    s, vr = _slave(controller_fmu, "a")
    _run(s, vr, 0.0, 100)
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    want = _run(s, vr, 1.0, 100)
    s.setFMUstate(state)
    assert _run(s, vr, 1.0, 100) == want  # rollback: bit-identical
    other, _ = _slave(controller_fmu, "b")
    other.setFMUstate(other.deSerializeFMUstate(blob))
    assert _run(other, vr, 1.0, 100) == want  # restored in another instance
    s.freeFMUstate(state)
    for x in (s, other):
        x.terminate()
        x.freeInstance()


def test_bad_input_refused_with_a_message(controller_fmu: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from fmpy.fmi1 import FMICallException

    s, vr = _slave(controller_fmu, "nan")
    before = _run(s, vr, 0.0, 5)[-1]
    s.setReal([vr["xA"]], [float("nan")])
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        s.doStep(0.05, 0.01)
    assert "non-finite measurement at t=0.05 s (xA=nan): step refused" in capsys.readouterr().out
    assert tuple(s.getReal([vr["M1"], vr["M2"], vr["e_pos"]])) == before  # torques held, not NaN
    s.terminate()
    s.freeInstance()
    # (an fmpy simulate_fmu with a custom logger that fails leaves a pythonfmu instance unfreed,
    # after which the next pythonfmu FMU's log message can crash the process: free every instance)
    s, vr = _slave(controller_fmu, "bad_limit", {"M_max": 0.0})
    assert "M_max=0.0 N.m: must be > 0" in capsys.readouterr().out
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        s.doStep(0.0, 0.01)
    assert "refused the parameters" in capsys.readouterr().out
    s.terminate()
    s.freeInstance()
