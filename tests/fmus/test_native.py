"""The native FMU MaggiRobotNative.fmu: built once per session, run through fmpy (CS and ME),
checked against maggibot.core.model, the reference solver and the pythonfmu MaggiRobot.fmu; its own
C test driver under valgrind and the sanitizers; fmpy compile on a source-only copy.
"""

from __future__ import annotations

import ctypes
import math
import random
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.validation import validate_fmu

from maggibot.core.model import STATE_NAMES, Dynamics
from maggibot.core.params import ParameterError, Params
from maggibot.core.variables import BY_NAME, OUTPUTS, VARIABLES
from maggibot.fmus import native, validation
from maggibot.numerics.manoeuvre import Manoeuvre
from maggibot.numerics.reference import TorqueTable, simulate
from maggibot.symbolic import codegen_c as codegen

pytestmark = pytest.mark.skipif(native.c_compiler() is None, reason="no C compiler on this machine")

ROOT = Path(__file__).resolve().parents[2]
DRIVER = ROOT / "tests" / "fmus" / "native" / "driver.c"
FORCES = ("T_P", "T_10", "T_20", "lambda1", "lambda2")


class Logged:
    """An fmpy callbacks structure whose logger records (status, message)."""

    def __init__(self) -> None:
        self.messages: list[tuple[int, str]] = []

        def log(env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
            self.messages.append((status, message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory

    def text(self) -> str:
        return "\n".join(m for _, m in self.messages)


@pytest.fixture(scope="module")
def unzipped(native_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, object]]:
    d = extract(str(native_fmu), str(tmp_path_factory.mktemp("native_unzip")))
    yield d, read_model_description(d)


def _slave(unzipped: tuple[str, object], cls: type = FMU2Slave, name: str = "t") -> tuple[object, Logged]:
    d, md = unzipped
    log = Logged()
    ident = md.coSimulation.modelIdentifier  # type: ignore[attr-defined]
    fmu = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=ident, instanceName=name)  # type: ignore[attr-defined]
    fmu.instantiate(callbacks=log.callbacks)
    return fmu, log


def _set_params(fmu: object, p: Params, x0: list[float] | None = None) -> None:
    vals = {n: float(getattr(p, n)) for n in p.as_dict() if n != "rolling_model"}
    if x0 is not None:
        vals.update({f"{s}_0": v for s, v in zip(STATE_NAMES, x0, strict=True)})
    fmu.setReal([BY_NAME[n].vr for n in vals], list(vals.values()))  # type: ignore[attr-defined]
    fmu.setInteger([BY_NAME["rolling_model"].vr], [1 if p.smooth else 0])  # type: ignore[attr-defined]


def _random_params(rng: random.Random, smooth: bool) -> Params:
    return Params(
        m1=rng.uniform(1, 2),
        m2=rng.uniform(1, 2),
        m4=rng.uniform(3, 8),
        r=rng.uniform(0.05, 0.12),
        l1=rng.uniform(0.1, 0.25),
        l2=rng.uniform(-0.1, 0.1),
        Iz1=rng.uniform(0.003, 0.01),
        Iz2=rng.uniform(0.003, 0.01),
        Ix1=rng.uniform(0.001, 0.005),
        Ix2=rng.uniform(0.001, 0.005),
        Iz4=rng.uniform(0.05, 0.3),
        N1=rng.uniform(20, 40),
        N2=rng.uniform(20, 40),
        f1=rng.uniform(0, 0.02),
        f2=rng.uniform(0, 0.02),
        rolling_model="smooth" if smooth else "paper",
        rolling_eps=rng.uniform(0.05, 0.5),
    )


# --- generated code and description -------------------------------------------------------
def test_generated_c_is_up_to_date() -> None:
    for name, text in codegen.generate().items():
        assert (codegen.GENERATED_DIR / name).read_text() == text, (
            f"{name} is stale: run python -m maggibot.symbolic.codegen_c"
        )


def test_fmpy_validate_reports_nothing(native_fmu: Path) -> None:
    assert validate_fmu(str(native_fmu)) == []


def test_same_variables_as_pythonfmu(native_fmu: Path, robot_fmu: Path) -> None:
    def table(path: Path) -> dict[str, tuple[object, ...]]:
        md = read_model_description(str(path))
        vs = md.modelVariables
        return {v.name: (v.valueReference, v.causality, v.type, v.unit, v.description) for v in vs}

    native_vars, py_vars = table(native_fmu), table(robot_fmu)
    assert {k: native_vars[k] for k in py_vars} == py_vars
    assert set(native_vars) - set(py_vars) == {"der(xA)", "der(yA)"}


def test_model_description(native_fmu: Path) -> None:
    md = read_model_description(str(native_fmu))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.guid == native.guid()
    by = {v.name: v for v in md.modelVariables}
    for v in VARIABLES:  # same contract as MaggiRobot.fmu
        assert by[v.name].valueReference == v.vr
        assert by[v.name].causality == v.causality
        assert (by[v.name].unit or "") == v.unit
        assert by[v.name].description == v.description
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states == list(STATE_NAMES)
    outs = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert outs["xA"] == {"xA"}
    assert outs["T_10"] >= {"M1", "M2"} and "M1" not in outs["vA"] and "M1" not in outs["E"]
    assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles == list(native.SOURCE_FILES)
    with zipfile.ZipFile(native_fmu) as z:
        names = set(z.namelist())
    assert {
        "binaries/linux64/MaggiRobotNative.so",
        "sources/generated/maggi_model.h",
        "sources/maggi_fmi2.c",
    } <= names


# --- the equations equal maggibot.core.model ------------------------------------------------------
@pytest.mark.parametrize("smooth", [False, True])
def test_derivatives_and_outputs_equal_model(unzipped: tuple[str, object], smooth: bool) -> None:
    rng = random.Random(11 + smooth)
    out_names = [v.name for v in OUTPUTS if v.name not in STATE_NAMES]
    out_vrs = [BY_NAME[n].vr for n in out_names]
    worst = 0.0
    for _ in range(4):
        p = _random_params(rng, smooth)
        dyn = Dynamics(p)
        fmu, _ = _slave(unzipped, FMU2Model)
        _set_params(fmu, p)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        for _ in range(25):
            x = np.array([rng.uniform(-3, 3) for _ in range(5)] + [rng.uniform(-15, 15) for _ in range(2)])
            M1, M2 = rng.uniform(-2, 2), rng.uniform(-2, 2)
            fmu.setReal([0, 1], [M1, M2])
            fmu.setContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 7)
            dx = np.zeros(7)
            fmu.getDerivatives(dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 7)
            want = dyn.rhs(list(x), M1, M2)
            nv = len(VARIABLES)
            assert fmu.getReal([nv, nv + 1]) == [dx[0], dx[1]]  # der(xA), der(yA)
            got = dict(zip(out_names, fmu.getReal(out_vrs), strict=True))
            ref = dyn.outputs(list(x), M1, M2)
            for a, b in zip(dx, want, strict=True):
                assert abs(a - b) <= 1e-12 * max(abs(b), 1.0), (a, b)
                worst = max(worst, abs(a - b) / max(abs(b), 1.0))
            # forces: relative to the force scale of this point (terms can cancel)
            scale_N = max(abs(ref[k]) for k in FORCES) + 1.0
            for k in out_names:
                scale = scale_N if k in FORCES else max(abs(ref[k]), 1.0)
                assert abs(got[k] - ref[k]) <= 1e-12 * scale, (k, got[k], ref[k])
        fmu.terminate()
        fmu.freeInstance()
    assert worst < 1e-12


# --- trajectories ---------------------------------------------------------------------------
def _manoeuvre_zoh(H: float) -> tuple[np.ndarray, np.ndarray, TorqueTable, float]:
    p = Params()
    man = Manoeuvre()
    f = man.torque_function(p)
    T = man.duration
    n = math.ceil(T / H - 1e-9)
    te = np.array([min(k * H, T) for k in range(n + 1)])
    M = np.array([f(t) for t in te[:-1]])
    return te, M, TorqueTable.from_arrays(te[:-1], M[:, 0], M[:, 1]), T


def _run_cs(unzipped: tuple[str, object], te: np.ndarray, M: np.ndarray, names: list[str]) -> np.ndarray:
    fmu, _ = _slave(unzipped)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vrs = [BY_NAME[n].vr for n in names]
    rows = [fmu.getReal(vrs)]
    for k in range(len(te) - 1):
        fmu.setReal([0, 1], [float(M[k, 0]), float(M[k, 1])])
        fmu.doStep(float(te[k]), float(te[k + 1] - te[k]))
        rows.append(fmu.getReal(vrs))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(rows)


@pytest.fixture(scope="module")
def manoeuvre_10ms() -> tuple[np.ndarray, np.ndarray, object, float]:
    te, M, table, T = _manoeuvre_zoh(0.01)
    ref = simulate(Params(), table, T, t_eval=te)
    return te, M, ref, T


def test_cs_matches_reference_on_manoeuvre(unzipped: tuple[str, object], manoeuvre_10ms: tuple) -> None:
    te, M, ref, _ = manoeuvre_10ms
    got = _run_cs(unzipped, te, M, ["xA", "yA", "beta"])
    err = max(np.max(np.abs(got[:, 0] - ref["xA"])), np.max(np.abs(got[:, 1] - ref["yA"])))
    assert err <= 1e-9, err
    assert np.max(np.abs(got[:, 2] - ref["beta"])) <= 1e-9


def test_cs_matches_pythonfmu(unzipped: tuple[str, object], manoeuvre_10ms: tuple, robot_fmu: Path) -> None:
    te, M, _, _ = manoeuvre_10ms
    got = _run_cs(unzipped, te, M, ["xA", "yA"])
    py = _run_cs_generic(robot_fmu, te, M, ["xA", "yA"])
    assert np.max(np.abs(got - py)) <= 1e-9


def _run_cs_generic(fmu_path: Path, te: np.ndarray, M: np.ndarray, names: list[str]) -> np.ndarray:
    d = extract(str(fmu_path))
    try:
        md = read_model_description(d)
        return _run_cs((d, md), te, M, names)
    finally:
        shutil.rmtree(d, ignore_errors=True)


def test_me_cvode_matches_reference(native_fmu: Path, manoeuvre_10ms: tuple) -> None:
    te, M, ref, _ = manoeuvre_10ms
    # fmpy's CVode (BDF, no stop time at the 2148 input events) at rtol 1e-12: ~1e-7 m
    assert validation.me_manoeuvre_error(native_fmu, 1e-12, zoh=(te, M, ref)) <= 1e-6


def test_me_cvode_rtol_1e10(native_fmu: Path, manoeuvre_10ms: tuple) -> None:
    te, M, ref, _ = manoeuvre_10ms
    # at rtol 1e-10 the solver's own error, amplified by the yaw instability, is ~1.2e-5 m
    # (it scales with rtol; CS with the same equations is at 1e-13): bound it, don't hide it
    assert validation.me_manoeuvre_error(native_fmu, 1e-10, zoh=(te, M, ref)) <= 3e-5


# --- bad input, state, instances -------------------------------------------------------------
def _initialised(unzipped: tuple[str, object], **params: float) -> tuple[object, Logged]:
    fmu, log = _slave(unzipped)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if params:
        fmu.setReal([BY_NAME[n].vr for n in params], list(params.values()))
    fmu.exitInitializationMode()
    return fmu, log


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("m4", -1.0, "parameter m4=-1 kg: must be > 0"),
        ("Iz1", -0.1, "parameter Iz1="),
        ("l2", math.inf, "parameter l2=inf: must be finite"),
        ("rolling_eps", 0.0, "parameter rolling_eps=0"),
        ("beta_0", math.nan, "parameter beta_0=nan rad: must be finite"),
    ],
)
def test_bad_parameter_refused_at_initialisation(unzipped: tuple, name: str, value: float, text: str) -> None:
    fmu, log = _slave(unzipped)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([BY_NAME[name].vr], [value])
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert text in log.text()
    fmu.freeInstance()


def test_singular_mass_matrix_refused(unzipped: tuple) -> None:
    tiny = {"m1": 1e-300, "m2": 1e-300, "m4": 1e-300}
    tiny.update({n: 0.0 for n in ("Iz1", "Iz2", "Ix1", "Ix2", "Iz4")})
    with pytest.raises(ParameterError) as py:
        Params(**tiny)
    fmu, log = _slave(unzipped)
    fmu.enterInitializationMode()
    fmu.setReal([BY_NAME[n].vr for n in tiny], list(tiny.values()))
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert "is not positive definite" in log.text() and "is not positive definite" in str(py.value)
    fmu.freeInstance()


def test_bad_inputs_and_calls_refused(unzipped: tuple) -> None:
    fmu, log = _initialised(unzipped)
    for bad in (math.nan, math.inf):
        with pytest.raises(FMICallException):
            fmu.setReal([BY_NAME["M1"].vr], [bad])
    assert "input M1=nan N.m must be finite" in log.text()
    for h in (0.0, -0.01):
        with pytest.raises(FMICallException):
            fmu.doStep(0.0, h)
    assert "communicationStepSize" in log.text()
    with pytest.raises(FMICallException):
        fmu.setReal([BY_NAME["m1"].vr], [2.0])
    assert "parameter m1 is fixed" in log.text()
    with pytest.raises(FMICallException):
        fmu.setInteger([BY_NAME["rolling_model"].vr], [0])
    with pytest.raises(FMICallException):
        fmu.getReal([999])
    with pytest.raises(FMICallException):
        fmu.enterInitializationMode()
    assert "not allowed in step mode" in log.text()
    fmu.doStep(0.0, 0.01)  # still usable after refused calls
    assert all(math.isfinite(v) for v in fmu.getReal([v.vr for v in OUTPUTS]))
    fmu.freeInstance()


def test_wrong_guid_refused(unzipped: tuple) -> None:
    d, _ = unzipped
    log = Logged()
    fmu = FMU2Slave(
        guid="{00000000-0000-0000-0000-000000000000}",
        unzipDirectory=d,
        modelIdentifier=native.MODEL_IDENTIFIER,
        instanceName="g",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=log.callbacks)
    assert "wrong GUID" in log.text()


def test_rollback_and_serialize_replay_bit_identically(unzipped: tuple) -> None:
    fmu, _ = _initialised(unzipped, l2=0.05, m1=1.7)
    vrs = [v.vr for v in OUTPUTS]
    t = 0.0
    for k in range(30):
        fmu.setReal([0, 1], [0.3 + 0.01 * k, 0.25])
        fmu.doStep(t, 0.01)
        t += 0.01
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)

    def run(f: object, t0: float) -> list[list[float]]:
        out = []
        for k in range(40):
            f.setReal([0, 1], [0.2, 0.35 - 0.005 * k])  # type: ignore[attr-defined]
            f.doStep(t0 + 0.01 * k, 0.01)  # type: ignore[attr-defined]
            out.append(f.getReal(vrs))  # type: ignore[attr-defined]
        return out

    first = run(fmu, t)
    fmu.setFMUstate(state)
    assert run(fmu, t) == first
    other, _ = _initialised(unzipped)
    s2 = other.deSerializeFMUstate(blob)
    other.setFMUstate(s2)
    assert run(other, t) == first
    fmu.freeFMUstate(state)
    other.freeFMUstate(s2)
    # reset and re-initialise: back to the start values
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert fmu.getReal([BY_NAME["xA"].vr, BY_NAME["alpha1_dot"].vr]) == [0.0, 0.0]
    fmu.freeInstance()
    other.freeInstance()


def test_two_instances_independent(unzipped: tuple) -> None:
    a, _ = _initialised(unzipped)
    b, _ = _initialised(unzipped, m4=8.0)
    for k in range(20):
        a.setReal([0, 1], [0.4, 0.3])
        b.setReal([0, 1], [0.4, 0.3])
        a.doStep(0.01 * k, 0.01)
        b.doStep(0.01 * k, 0.01)
    ya, yb = a.getReal([BY_NAME["xA"].vr]), b.getReal([BY_NAME["xA"].vr])
    assert ya != yb and ya[0] > yb[0] > 0.0  # the heavier robot accelerates less
    a.freeInstance()
    b.freeInstance()


# --- sources: fmpy compile, C driver under valgrind and sanitizers -------------------------------
@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy compile needs cmake")
def test_fmpy_compile_source_only_copy(native_fmu: Path, tmp_path: Path, manoeuvre_10ms: tuple) -> None:
    src_only = tmp_path / "MaggiRobotNative.fmu"
    with zipfile.ZipFile(native_fmu) as zin, zipfile.ZipFile(src_only, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item.filename))
    proc = subprocess.run(
        [sys.executable, "-m", "fmpy", "compile", str(src_only)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with zipfile.ZipFile(src_only) as z:
        assert "binaries/linux64/MaggiRobotNative.so" in z.namelist()
    te, M, ref, _ = manoeuvre_10ms
    n = 300
    d = extract(str(src_only), str(tmp_path / "unzipped"))
    got = _run_cs((d, read_model_description(d)), te[: n + 1], M[:n], ["xA", "yA"])
    assert np.max(np.abs(got[:, 0] - ref["xA"][: n + 1])) <= 1e-9


def _compile_driver(out: Path, flags: list[str]) -> Path:
    cc = native.c_compiler()
    assert cc is not None
    cmd = [
        cc,
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-g",
        *flags,
        "-I",
        str(native.fmi_include_dir()),
        "-I",
        str(native.NATIVE_DIR),
        str(DRIVER),
        *(str(native.NATIVE_DIR / f) for f in native.SOURCE_FILES),
        "-o",
        str(out),
        "-lm",
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def test_driver_clean_under_sanitizers(tmp_path: Path) -> None:
    exe = _compile_driver(
        tmp_path / "driver_san",
        ["-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=all"],
    )
    proc = subprocess.run(
        [str(exe)],
        capture_output=True,
        text=True,
        timeout=120,
        env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "driver: ok" in proc.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_driver_clean_under_valgrind(tmp_path: Path) -> None:
    exe = _compile_driver(tmp_path / "driver", ["-O1"])
    proc = subprocess.run(
        [
            "valgrind",
            "-q",
            "--error-exitcode=3",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,indirect",
            str(exe),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "driver: ok" in proc.stdout


def test_maggibot_validate_accepts_native_fmu(native_fmu: Path) -> None:
    from maggibot.fmus.validation import validate

    report = validate(native_fmu, "cs", n_random=3)  # random profiles: asymmetric, both rolling models
    assert report.problems == []
    assert report.ok, report.table()


def test_build_without_compiler_is_one_clear_line(tmp_path: Path) -> None:
    env = {"PATH": str(tmp_path), "HOME": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-m", "maggibot", "build", "--native", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "maggibot build: error: no C compiler found (install gcc or set CC)"


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the C host uses dlopen and linux64 binaries"
)
def test_runs_in_a_plain_c_host_without_python(unzipped: tuple, tmp_path: Path) -> None:
    """The generic C host of tests/fmus/c_host (dlopen, no libpython, empty environment)."""
    cc = native.c_compiler()
    assert cc is not None
    exe = tmp_path / "host"
    src = ROOT / "tests" / "fmus" / "c_host" / "fmi2_cs_host.c"
    subprocess.run([cc, "-O1", f"-I{native.fmi_include_dir()}", "-o", str(exe), str(src), "-ldl"], check=True)
    d, md = unzipped
    steps, h, M1, M2 = 150, 0.01, 0.5, 0.4
    vrs = [str(BY_NAME[n].vr) for n in ("M1", "M2", "xA", "yA", "beta")]
    binary = Path(d) / "binaries" / "linux64" / "MaggiRobotNative.so"
    args = [
        str(exe),
        str(binary),
        (Path(d) / "resources").as_uri(),
        md.guid,
        str(steps),
        str(h),
        str(M1),
        str(M2),
    ]
    run = subprocess.run(
        [*args, *vrs], capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"}, timeout=60
    )
    assert run.returncode == 0, run.stderr
    xA, yA, beta = (float(v) for v in run.stdout.split())
    ref = simulate(Params(), TorqueTable((0.0,), (M1,), (M2,)), steps * h, t_eval=[steps * h])
    assert abs(xA - ref["xA"][-1]) < 1e-9 and abs(yA - ref["yA"][-1]) < 1e-9
    assert abs(beta - ref["beta"][-1]) < 1e-9


def test_maggibot_validate_model_exchange(native_fmu: Path) -> None:
    """The ME interface driven by scipy's DOP853 over fmi2GetDerivatives (validation.run_me)."""
    from maggibot.fmus.validation import validate

    report = validate(native_fmu, "me", n_random=2)
    assert report.ok, report.table()
    assert max(r.errors["xA"] for r in report.results) < 1e-11


def test_cli_validate_interface_me(native_fmu: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "maggibot", "validate", str(native_fmu), "--interface", "me", "--random", "0"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "result: PASS" in proc.stdout and "(me)" in proc.stdout
