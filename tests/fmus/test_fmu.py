"""MaggiRobot.fmu (pythonfmu, FMI 2.0 CS): the real FMU, built once per session, run through fmpy."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmi_driver import FmuDriver
from maggibot.core.integrator import MAX_SUBSTEP, smooth_substeps, substeps
from maggibot.core.model import Dynamics
from maggibot.core.params import Params
from maggibot.core.variables import DEFAULT_STEP, DEFAULT_STOP_TIME, OUTPUTS, UNIT_DEFINITIONS, VARIABLES
from maggibot.fmus import BuildError, runtime_modules
from maggibot.fmus.bundle import _check_absolute
from maggibot.fmus.validation import (
    OUTPUT_NAMES,
    TOLERANCES,
    Case,
    compare,
    manoeuvre_case,
    random_case,
    reference_outputs,
    validate,
)
from maggibot.numerics.reference import TorqueTable, simulate


@pytest.fixture(scope="module")
def unzipped(robot_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, object]:
    return extract(str(robot_fmu), unzipdir=str(tmp_path_factory.mktemp("unzipped"))), read_model_description(
        str(robot_fmu)
    )


class Robot(FmuDriver):
    """A thin driver of one FMU instance by variable name."""

    def __init__(self, unzipped: tuple[str, object], name: str = "robot") -> None:
        super().__init__(*unzipped, name=name)

    def free(self) -> None:
        self.fmu.freeInstance()


@pytest.fixture
def robot(unzipped: tuple[str, object]) -> Iterator[Robot]:
    r = Robot(unzipped)
    yield r
    r.free()


def _run(robot: Robot, torques: Sequence[tuple[float, float]], h: float) -> list[list[float]]:
    rows = []
    for M1, M2 in torques:
        robot.step(M1, M2, h)
        rows.append(robot.outputs())
    return rows


TORQUES = [(0.45 + 0.1 * math.sin(0.3 * k), 0.40 + 0.1 * math.cos(0.2 * k)) for k in range(60)]


# -- the model description ----------------------------------------------------------------------
def test_fmpy_validation_reports_nothing(robot_fmu: Path) -> None:
    assert validate_fmu(str(robot_fmu)) == []


def test_variables_units_and_capabilities(robot_fmu: Path) -> None:
    md = read_model_description(str(robot_fmu))
    assert md.modelName == "MaggiRobot"
    assert md.coSimulation.modelIdentifier == "MaggiRobot"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    by_name = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables] == [v.name for v in VARIABLES]
    for v in VARIABLES:
        mv = by_name[v.name]
        assert mv.valueReference == v.vr
        assert mv.causality == v.causality
        assert mv.type == v.type
        assert mv.description
        if v.type == "Real":
            assert mv.unit == v.unit and v.unit
        if v.start is not None:
            assert float(mv.start) == v.start
    units = {u.name: u for u in md.unitDefinitions}
    assert set(units) == {v.unit for v in VARIABLES if v.unit}
    assert units["N"].baseUnit.kg == 1 and units["N"].baseUnit.s == -2
    assert set(units) <= set(UNIT_DEFINITIONS)
    assert float(md.defaultExperiment.stopTime) == DEFAULT_STOP_TIME
    assert float(md.defaultExperiment.stepSize) == DEFAULT_STEP
    assert [u.variable.name for u in md.outputs] == [v.name for v in OUTPUTS]
    assert [u.variable.name for u in md.initialUnknowns] == [v.name for v in OUTPUTS]
    feed = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert feed["xA"] == [] and feed["E"] == [] and feed["T_P"] == ["M1", "M2"]


def test_runtime_bundles_the_library_and_no_numpy(robot_fmu: Path) -> None:
    mods = runtime_modules()
    assert {
        "core/model.py",
        "core/params.py",
        "core/variables.py",
        "fmus/robot_slave.py",
        "core/integrator.py",
    } <= set(mods)
    names = zipfile.ZipFile(robot_fmu).namelist()
    for rel in mods:
        assert any(n.endswith("/" + rel) and n.startswith("resources/_maggirobot_runtime_") for n in names)
    with pytest.raises(BuildError, match="numpy"):
        _check_absolute("numpy", "core/model.py")
    with pytest.raises(BuildError, match="scipy"):
        _check_absolute("scipy.integrate", "core/model.py")


# -- trajectories against the reference ---------------------------------------------------------
@pytest.mark.parametrize("step", [0.01, 0.05, 0.2])
def test_manoeuvre_matches_reference(robot_fmu: Path, step: float) -> None:
    report = validate(robot_fmu, cases=[manoeuvre_case(step)])
    errors = report.results[0].errors
    assert errors["xA"] <= 1e-9 and errors["yA"] <= 1e-9, report.table()
    assert report.ok, report.table()


@pytest.mark.parametrize(("seed", "step"), [(1, 0.01), (2, 0.01), (5, 0.004), (7, 0.03)])
def test_random_profiles_match_reference(robot_fmu: Path, seed: int, step: float) -> None:
    report = validate(robot_fmu, cases=[random_case(seed, step, t_end=4.0)])
    assert report.ok, report.table()


def test_profiles_that_failed_with_2_5_ms_substeps_pass(robot_fmu: Path) -> None:
    """Seeds 10, 16, 17, 18 of ``maggibot validate --random 20`` failed with 2.5 ms RK4 sub-steps
    (seed 18: xA 1.03e-9 m against 1e-9); with the native FMU's 1 ms they pass."""
    report = validate(robot_fmu, cases=[random_case(seed) for seed in (10, 16, 17, 18)])
    assert report.ok, report.table()


def _fmu_integration(case: Case, refine: int = 1, max_substep: float = MAX_SUBSTEP) -> list[list[float]]:
    """The states at the case's communication points as MaggiRobot.fmu's do_step computes them
    (Dynamics.rk4, sub-steps of integrator.substeps / smooth_substeps), sub-steps times ``refine``."""
    p = case.params
    dyn = Dynamics(p)
    x = list(case.x0)
    t, M1, M2 = case.t.tolist(), case.M1.tolist(), case.M2.tolist()
    out = []
    for k in range(len(t) - 1):
        H = t[k + 1] - t[k]
        n = substeps(H, max_substep)
        if p.smooth:
            acc = dyn.accelerations(x[5], x[6], M1[k], M2[k])
            n = max(n, smooth_substeps(H, (x[5], x[6]), acc, p.rolling_eps, dyn.stiffness))
        x = dyn.rk4(x, M1[k], M2[k], H, n * refine)
        out.append(x)
    return out


def _truncation_error(case: Case, max_substep: float = MAX_SUBSTEP) -> list[float]:
    """Max RK4 truncation error per state over the run, by step doubling (error ~ h^4, so the
    coarse run's error is 16/15 of its distance to the run with half the sub-step)."""
    coarse, fine = _fmu_integration(case, 1, max_substep), _fmu_integration(case, 2, max_substep)
    return [max(abs(a[i] - b[i]) for a, b in zip(coarse, fine, strict=True)) * 16 / 15 for i in range(7)]


def test_integrator_meets_the_tolerance_on_many_seeds() -> None:
    """The FMU's integration of 30 seeded validation profiles: truncation error (which is what
    ``maggibot validate`` measures: step doubling gives seed 18's 1.03e-9 m at 2.5 ms) well under
    the 1e-9 tolerance of positions, angles and rates, and under it with margin 10 in xA, yA."""
    for seed in range(1, 31):
        err = _truncation_error(random_case(seed))
        assert max(err) < 0.5e-9 and max(err[:2]) < 1e-10, (seed, err)
    # the old 2.5 ms sub-step fails seed 18 (paper rolling model)
    assert _truncation_error(random_case(18), max_substep=2.5e-3)[0] > 1e-9


def test_result_independent_of_communication_step(unzipped: tuple[str, object]) -> None:
    a, b = Robot(unzipped, "a"), Robot(unzipped, "b")
    try:
        a.init()
        b.init()
        for M1, M2 in TORQUES[:20]:
            a.step(M1, M2, 0.1)
            for _ in range(10):
                b.step(M1, M2, 0.01)
        assert np.allclose(a.outputs(), b.outputs(), rtol=0, atol=1e-10)
    finally:
        a.free()
        b.free()


def test_parameter_change_follows_reference(robot: Robot) -> None:
    p = Params(m4=7.5, l2=0.02, Iz4=0.2)
    robot.init(m4=7.5, l2=0.02, Iz4=0.2)
    h = 0.02
    rows = _run(robot, TORQUES, h)
    t = [k * h for k in range(len(TORQUES) + 1)]
    table = TorqueTable.from_arrays(t, [m[0] for m in TORQUES] + [0.0], [m[1] for m in TORQUES] + [0.0])
    ref = simulate(p, table, t[-1], t_eval=t[1:])
    default = simulate(Params(), table, t[-1], t_eval=t[1:])
    got = np.array([r[OUTPUT_NAMES.index("xA")] for r in rows])
    assert np.max(np.abs(got - ref["xA"])) < 1e-10
    assert np.max(np.abs(got - default["xA"])) > 1e-3  # the parameter matters


def test_asymmetric_wheels_turn_as_the_reference_says(robot_fmu: Path) -> None:
    """An asymmetric robot under the symmetric robot's manoeuvre torques drifts off the turn,
    exactly as the reference says."""
    asym = Params(m1=1.2, m2=1.9, Iz1=0.006, Iz2=0.009, N1=28.0, N2=34.5, f1=0.012)
    case = dataclasses.replace(manoeuvre_case(0.01), name="asymmetric", params=asym)
    report = validate(robot_fmu, cases=[case])
    assert report.ok, report.table()
    ref = reference_outputs(case)
    assert abs(ref["beta"][-1] - math.pi / 2) > 1e-2


# -- FMU state, instances, reset ----------------------------------------------------------------
def test_rollback_replays_bit_identically(robot: Robot) -> None:
    robot.init(rolling_model=1)
    _run(robot, TORQUES[:10], 0.01)
    state = robot.fmu.getFMUstate()
    t_saved = robot.t
    first = _run(robot, TORQUES[10:30], 0.013)
    robot.fmu.setFMUstate(state)
    robot.t = t_saved
    again = _run(robot, TORQUES[10:30], 0.013)
    assert first == again
    robot.fmu.freeFMUstate(state)


def test_serialized_state_restores_in_another_instance(unzipped: tuple[str, object], robot: Robot) -> None:
    robot.init(m1=1.7, rolling_model=1, rolling_eps=0.2)
    _run(robot, TORQUES[:15], 0.01)
    state = robot.fmu.getFMUstate()
    blob = robot.fmu.serializeFMUstate(state)
    robot.fmu.freeFMUstate(state)
    t_saved = robot.t
    first = _run(robot, TORQUES[15:40], 0.01)
    other = Robot(unzipped, "other")
    try:
        other.init()
        restored = other.fmu.deSerializeFMUstate(blob)
        other.fmu.setFMUstate(restored)
        other.t = t_saved  # the state's time (a wrong communication point is refused)
        assert _run(other, TORQUES[15:40], 0.01) == first
        other.fmu.freeFMUstate(restored)
    finally:
        other.free()


def test_two_instances_are_independent(unzipped: tuple[str, object]) -> None:
    solo = Robot(unzipped, "solo")
    solo.init(m4=6.0)
    expected = _run(solo, TORQUES[:30], 0.01)
    solo.free()
    a, b = Robot(unzipped, "a"), Robot(unzipped, "b")
    try:
        a.init(m4=6.0)
        b.init(m4=4.0, rolling_model=1)
        got = []
        for M1, M2 in TORQUES[:30]:
            a.step(M1, M2, 0.01)
            b.step(M2, M1, 0.02)
            got.append(a.outputs())
        assert got == expected
        assert b.get("xA") != a.get("xA")
    finally:
        a.free()
        b.free()


def test_reset_and_reinitialise(unzipped: tuple[str, object], robot: Robot) -> None:
    robot.init(m4=6.0)
    _run(robot, TORQUES[:20], 0.01)
    robot.fmu.reset()
    robot.init(m2=1.8)
    after_reset = _run(robot, TORQUES[:20], 0.01)
    fresh = Robot(unzipped, "fresh")
    try:
        fresh.init(m2=1.8)
        assert _run(fresh, TORQUES[:20], 0.01) == after_reset
    finally:
        fresh.free()


def test_initial_state_parameters(robot: Robot) -> None:
    robot.init(xA_0=1.5, yA_0=-2.0, beta_0=0.7, alpha1_dot_0=3.0, alpha2_dot_0=3.0)
    assert robot.get("xA") == 1.5 and robot.get("yA") == -2.0 and robot.get("beta") == 0.7
    assert robot.get("vA") == pytest.approx(3.0 * 0.0825)


REUSE_SCRIPT = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
for copy in range(2):  # two extracted copies of the binary in one process
    d = extract(fmu)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="MaggiRobot", instanceName="r")
    for run in range(3):  # fmpy's freeInstance unloads the library; the object is used again
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 0.01)
        slave.terminate()
        slave.freeInstance()
print("done")
"""


def test_library_survives_free_and_reuse_across_copies(robot_fmu: Path) -> None:
    """Run in a subprocess: before the library was pinned this segfaulted the process."""
    run = subprocess.run(
        [sys.executable, "-c", REUSE_SCRIPT, str(robot_fmu)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "done"


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("m1", -1.0, "m1=-1.0 kg: must be > 0"),
        ("r", 0.0, "r=0.0 m: must be > 0"),
        ("Iz4", math.nan, "Iz4=nan"),
        ("rolling_model", 3, "rolling_model=3: must be 0 (paper) or 1 (smooth)"),
        ("rolling_eps", -0.1, "rolling_eps"),
        ("beta_0", math.inf, "beta_0=inf: must be finite"),
    ],
)
def test_bad_parameter_refused_at_initialisation(
    robot: Robot, capsys: pytest.CaptureFixture[str], name: str, value: float, message: str
) -> None:
    """Logged at initialisation, then every step is refused (pythonfmu cannot return fmi2Error)."""
    robot.init(**{name: value})
    assert message in capsys.readouterr().out
    for _ in range(2):
        with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2"):
            robot.step(0.4, 0.4, 0.01)
        assert "parameters were refused at initialisation" in capsys.readouterr().out
    assert all(math.isfinite(v) for v in robot.outputs())
    robot.fmu.reset()
    robot.init()
    robot.step(0.4, 0.4, 0.01)  # after a reset and a valid initialisation it runs
    assert robot.get("alpha1_dot") > 0.0


def test_many_refusals_in_one_process(unzipped: tuple[str, object]) -> None:
    """Refusals must not hurt the host process (pythonfmu crashes after repeated exceptions)."""
    for k in range(40):
        r = Robot(unzipped, f"bad{k}")
        r.init(m1=-1.0)
        with pytest.raises(FMICallException):
            r.step(0.4, 0.4, 0.01)
        r.free()


@pytest.mark.parametrize(("which", "value"), [("M1", math.nan), ("M2", math.inf), ("M1", -math.inf)])
def test_non_finite_torque_refused(
    robot: Robot, capsys: pytest.CaptureFixture[str], which: str, value: float
) -> None:
    robot.init()
    _run(robot, TORQUES[:5], 0.01)
    before = robot.outputs()
    M = {"M1": 0.4, "M2": 0.4, which: value}
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        robot.step(M["M1"], M["M2"], 0.01)
    assert f"input {which}={value}" in capsys.readouterr().out
    states = [
        OUTPUT_NAMES.index(n) for n in ("xA", "yA", "beta", "alpha1", "alpha2", "alpha1_dot", "alpha2_dot")
    ]
    after = robot.outputs()
    assert [after[i] for i in states] == [before[i] for i in states]  # the state did not move
    robot.step(0.4, 0.4, 0.01)  # and the FMU goes on from where it was
    assert all(math.isfinite(v) for v in robot.outputs())


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan])
def test_bad_step_size_refused(robot: Robot, capsys: pytest.CaptureFixture[str], h: float) -> None:
    robot.init()
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        robot.step(0.4, 0.4, h)
    assert "communication step size" in capsys.readouterr().out
    assert all(math.isfinite(v) for v in robot.outputs())


def test_fixed_parameter_cannot_change_after_initialisation(
    robot: Robot, capsys: pytest.CaptureFixture[str]
) -> None:
    robot.init()
    robot.fmu.setReal([robot.vr["m4"]], [9.0])
    assert "parameter m4 is fixed: value 9.0 ignored" in capsys.readouterr().out
    assert robot.get("m4") == Params().m4


def test_wrong_types_and_references_are_logged_not_fatal(
    robot: Robot, capsys: pytest.CaptureFixture[str]
) -> None:
    robot.fmu.setupExperiment(startTime=0.0)
    robot.fmu.enterInitializationMode()
    robot.fmu.setReal([robot.vr["rolling_model"]], [1.0])
    robot.fmu.setInteger([robot.vr["m1"]], [2])
    robot.fmu.setReal([robot.vr["xA"]], [5.0])
    robot.fmu.exitInitializationMode()
    assert robot.fmu.getInteger([robot.vr["xA"]]) == [0]
    assert robot.fmu.getReal([robot.vr["rolling_model"], robot.vr["m1"]]) == [0.0, Params().m1]
    assert robot.fmu.getReal([len(VARIABLES) + 5]) == [0.0]
    log = capsys.readouterr().out
    assert f"fmi2SetReal: value reference {robot.vr['rolling_model']} is not a settable Real" in log
    assert f"fmi2SetInteger: value reference {robot.vr['m1']} is not a settable Integer" in log
    assert f"fmi2SetReal: value reference {robot.vr['xA']} is not a settable Real" in log
    assert f"fmi2GetReal: value reference {len(VARIABLES) + 5} is not a Real variable" in log
    assert robot.get("xA") == 0.0  # the output was not overwritten
    robot.step(0.4, 0.4, 0.01)  # still healthy
    assert robot.get("alpha1_dot") > 0.0


def test_outputs_stay_finite_with_a_non_finite_torque_set(robot: Robot) -> None:
    robot.init()
    _run(robot, TORQUES[:3], 0.01)
    before = robot.outputs()
    robot.fmu.setReal([robot.vr["M1"]], [math.nan])
    assert robot.outputs() == before


# -- the command line ---------------------------------------------------------------------------
def test_cli_validate_passes_and_prints_the_table(robot_fmu: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "maggibot", "validate", str(robot_fmu), "--random", "1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "fmpy validate: no problems" in run.stdout and "result: PASS" in run.stdout
    for name in OUTPUT_NAMES:
        assert f"\n{name} " in run.stdout


def test_cli_validate_fails_for_an_inaccurate_fmu(robot_fmu: Path, tmp_path: Path) -> None:
    """A copy of the FMU whose bundled integrator takes 1 s sub-steps must fail the tolerances."""
    broken = tmp_path / "MaggiRobot.fmu"
    with zipfile.ZipFile(robot_fmu) as zin, zipfile.ZipFile(broken, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename.endswith("core/integrator.py"):
                data = data.replace(b"MAX_SUBSTEP = 1.0e-3", b"MAX_SUBSTEP = 1.0")
                assert b"MAX_SUBSTEP = 1.0" in data
            zout.writestr(info, data)
    run = subprocess.run(
        [sys.executable, "-m", "maggibot", "validate", str(broken), "--random", "0", "--step", "0.25"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 1, run.stdout + run.stderr
    assert "result: FAIL" in run.stdout and " NO" in run.stdout


def test_cli_build_and_bad_requests(tmp_path: Path) -> None:
    from maggibot.cli import main

    assert main(["build", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "MaggiRobot.fmu").is_file()
    assert validate_fmu(str(tmp_path / "MaggiRobot.fmu")) == []
    assert main(["validate", str(tmp_path / "missing.fmu")]) == 2
    (tmp_path / "text.fmu").write_text("not a zip")
    assert main(["validate", str(tmp_path / "text.fmu")]) == 2
    assert main(["validate", str(tmp_path / "MaggiRobot.fmu"), "--step", "-1"]) == 2
    assert main(["validate", str(tmp_path / "MaggiRobot.fmu"), "--interface", "xyz"]) == 2


def test_tolerances_cover_every_output() -> None:
    assert set(TOLERANCES) == set(OUTPUT_NAMES)
    nan = {n: np.array([math.nan]) for n in OUTPUT_NAMES}
    zero = {n: np.array([0.0]) for n in OUTPUT_NAMES}
    assert compare(nan, zero)["xA"] == math.inf
