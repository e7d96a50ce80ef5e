"""The Modelica package MaggiRobot, checked with a real Modelica compiler (rumoca).

rumoca compiles every class against a test stand-in of the few MSL classes the package uses
(tests/symbolic/modelica_stub, not the MSL), reports the examples balanced, and its simulations (its
own adaptive explicit Runge-Kutta at rtol 1e-12) are compared with maggibot.numerics.reference /
maggibot.core.model.  Broken copies of the package must be rejected.
"""

from __future__ import annotations

import itertools
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from maggibot.core import model, variables
from maggibot.core.params import Params
from maggibot.numerics import reference
from maggibot.numerics.manoeuvre import Manoeuvre
from maggibot.symbolic import codegen_modelica

rm = pytest.importorskip("rumoca")

HERE = Path(__file__).resolve().parent
STUB = HERE / "modelica_stub"
CASES = HERE / "modelica_cases"
PACKAGE = codegen_modelica.PACKAGE_DIR
TOL = 1e-12  # rumoca's rtol = atol in these tests


def _session(package_parent: Path = PACKAGE.parent) -> rm.Session:
    # Absolute roots: rumoca reports relative and absolute paths to one file as duplicates.
    return rm.Session(roots=[str(STUB.resolve()), str(package_parent.resolve())])


def _load(session: rm.Session, name: str, package_parent: Path = PACKAGE.parent) -> rm.Model:
    return session.load(str(package_parent.resolve() / "MaggiRobot" / "package.mo"), model=name)


def _simulate(m: rm.Model, t_end: float, dt: float = 0.01, **kw: object) -> rm.Result:
    cfg = rm.SimConfig(solver="rk-like", rtol=TOL, atol=TOL)
    return m.simulate(t=(0.0, t_end), dt=dt, config=cfg, **kw)


def _col(res: rm.Result, name: str) -> np.ndarray:
    return np.asarray(res[name], dtype=float)


def _classes() -> list[tuple[str, str, bool]]:
    """(full name, restriction, partial) of every class in the package's files."""
    pat = re.compile(r"^\s*((?:partial\s+)?)(model|block|package|connector|record|function)\s+(\w+)\b", re.M)
    out = []
    for path in sorted(PACKAGE.rglob("*.mo")):
        text = path.read_text(encoding="utf-8")
        within = re.search(r"^within\s*([\w.]*)\s*;", text, re.M)
        assert within, f"{path}: no within clause"
        prefix = within.group(1)
        found = pat.findall(text)
        assert found, f"{path}: no class"
        top = f"{prefix}.{found[0][2]}" if prefix else found[0][2]
        out.append((top, found[0][1], bool(found[0][0])))
        for partial, kind, name in found[1:]:
            out.append((f"{top}.{name}", kind, bool(partial)))
    return out


@pytest.fixture(scope="module")
def session() -> rm.Session:
    return _session()


# --- the package as text -------------------------------------------------------------------------------
def test_generated_files_are_up_to_date() -> None:
    """The checked-in equation classes equal a fresh generation from the sympy derivation."""
    for rel, text in codegen_modelica.render_all().items():
        assert (PACKAGE / rel).read_text(encoding="utf-8") == text, (
            f"{rel} differs from the derivation: run python -m maggibot.symbolic.codegen_modelica"
        )


def test_package_order_lists_every_class_file() -> None:
    for order in PACKAGE.rglob("package.order"):
        listed = order.read_text().split()
        present = {p.stem for p in order.parent.glob("*.mo") if p.name != "package.mo"}
        present |= {p.name for p in order.parent.iterdir() if (p / "package.mo").exists()}
        assert sorted(listed) == sorted(present), order


def test_msl_conventions() -> None:
    """uses(Modelica 4.0.0); a description on every class and declaration; experiment on examples."""
    top = (PACKAGE / "package.mo").read_text()
    assert 'uses(Modelica(version="4.0.0"))' in top
    prefixes = ("parameter ", "final parameter ", "replaceable ", "Modelica.", "MaggiRobot.", "SI.", "Real ")
    for path in PACKAGE.rglob("*.mo"):
        text = re.sub(r'info="(?:[^"\\]|\\.)*"', 'info=""', path.read_text())
        text = re.sub(r"//[^\n]*", "", text)
        for stmt in text.split(";"):
            words = " ".join(stmt.split())
            for kw in ("protected ", "public ", "equation "):
                words = words.removeprefix(kw)
            if words.startswith(prefixes):
                assert '"' in words, f"{path.name}: declaration without a description: {words}"
        for m in re.finditer(r"^\s*(?:partial\s+)?(?:model|block|package)\s+\w+\s*\n?\s*(.)", text, re.M):
            assert m.group(1) == '"', f"{path.name}: class without a description at {m.start()}"
        if path.parent.name == "Examples" and "extends Modelica.Icons.Example;" in text:
            assert "experiment(StopTime=" in text, path.name
        if path.name != "package.mo":
            assert "Documentation(info=" in path.read_text(), path.name


# --- rumoca compiles every class ----------------------------------------------------------------------
def test_every_file_parses_and_every_class_loads(session: rm.Session) -> None:
    for path in sorted(PACKAGE.rglob("*.mo")):
        assert list(rm.validate(str(path))) == [], path  # rumoca's syntax diagnostics
    names = _classes()
    assert len(names) >= 12
    for name, kind, partial in names:
        if kind == "package":
            continue
        m = _load(session, name)
        st = m.structure()
        if not partial:
            assert st.is_balanced, f"{name}: {st}"


def test_examples_balanced_and_simulate(session: rm.Session) -> None:
    examples = [
        n for n, kind, partial in _classes() if n.startswith("MaggiRobot.Examples.") and kind == "model"
    ]
    examples = [n for n in examples if "Utilities" not in n]
    assert set(examples) == {"MaggiRobot.Examples.PaperManoeuvre", "MaggiRobot.Examples.MotorGearDrive"}
    for name in examples:
        m = _load(session, name)
        st = m.structure()
        assert st.is_balanced and st.is_matched, f"{name}: {st}"
        text = (PACKAGE / "Examples" / f"{name.rsplit('.', 1)[1]}.mo").read_text()
        stop = float(re.search(r"StopTime=([0-9.eE+-]+)", text).group(1))  # type: ignore[union-attr]
        res = _simulate(m, stop, dt=0.05)
        assert abs(res.time[-1] - stop) < 1e-9
        for col in res.names:
            assert np.all(np.isfinite(_col(res, col))), f"{name}: {col} not finite"


def test_robot_variables_match_the_fmu_contract(session: rm.Session) -> None:
    m = _load(session, "MaggiRobot.Robot")
    assert [(v.name, v.unit) for v in m.inputs] == [(v.name, v.unit) for v in variables.INPUTS]
    got = {v.name: v.unit for v in list(m.states) + list(m.outputs)}
    assert got == {v.name: v.unit for v in variables.OUTPUTS}
    for v in variables.PARAMETERS:
        info = m.parameters[v.name]
        assert info.value == pytest.approx(v.start), v.name
        if v.unit:
            assert info.unit == v.unit, v.name
        assert info.description == v.description, v.name
    flange = _load(session, "MaggiRobot.RobotFlange")
    assert {v.name for v in list(flange.states) + list(flange.outputs)} >= set(got)


# --- simulations against the reference -------------------------------------------------------------------
def _paper_errors(m: rm.Model, p: Params, man: Manoeuvre) -> dict[str, float]:
    res = _simulate(m, man.duration)
    t = np.asarray(res.time)
    ref = reference.simulate(p, man.torque_function(p), man.duration, t_eval=t, breakpoints=man.breakpoints)
    return {k: float(np.max(np.abs(_col(res, f"robot.{k}") - ref[k]))) for k in model.STATE_NAMES}


def test_paper_manoeuvre_matches_reference(session: rm.Session) -> None:
    p, man = Params(), Manoeuvre()
    err = _paper_errors(_load(session, "MaggiRobot.Examples.PaperManoeuvre"), p, man)
    assert err["xA"] < 1e-9 and err["yA"] < 1e-9, err
    assert err["beta"] < 1e-9, err
    assert max(err.values()) < 1e-7, err


def test_paper_manoeuvre_profile_torques_and_outputs(session: rm.Session) -> None:
    """Profile = Manoeuvre.profile, inverse block = model.inverse_v, robot outputs = model.Dynamics."""
    p, man = Params(), Manoeuvre()
    res = _simulate(_load(session, "MaggiRobot.Examples.PaperManoeuvre"), man.duration, dt=0.05)
    t = np.asarray(res.time)
    prof = np.array([man.profile(float(tk)) for tk in t])
    for j, k in enumerate(("vA", "vA_dot", "beta_dot", "beta_ddot")):
        np.testing.assert_allclose(_col(res, f"profile.{k}"), prof[:, j], rtol=0, atol=1e-12, err_msg=k)
    ff = np.array([man.torque_function(p)(float(tk)) for tk in t])
    np.testing.assert_allclose(_col(res, "inverse.M1"), ff[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(_col(res, "inverse.M2"), ff[:, 1], rtol=0, atol=1e-12)
    dyn = model.Dynamics(p)
    x = np.column_stack([_col(res, f"robot.{k}") for k in model.STATE_NAMES])
    M1, M2 = _col(res, "robot.M1"), _col(res, "robot.M2")
    for i in range(0, t.size, 7):
        want = dyn.outputs(list(x[i]), float(M1[i]), float(M2[i]))
        for k, v in want.items():
            assert _col(res, f"robot.{k}")[i] == pytest.approx(v, rel=1e-9, abs=1e-9), (k, t[i])
    # the commanded end: at rest, facing 90 degrees
    assert abs(x[-1, 2] - math.pi / 2) < 1e-9 and abs(_col(res, "robot.vA")[-1]) < 1e-9


@pytest.mark.parametrize(
    "case, overrides",
    [
        ("SineTorques", {}),
        (
            "SineTorques",
            {"robot.m2": 2.1, "robot.Iz1": 0.011, "robot.l2": 0.12, "robot.f1": 0.02, "b2": -0.4},
        ),
        ("SmoothRolling", {}),
    ],
)
def test_torque_driven_cases_match_reference(case: str, overrides: dict[str, float]) -> None:
    """Asymmetric parameters, both rolling models, a moving start: Modelica == reference."""
    s = _session()
    m = s.load(str(CASES / f"{case}.mo"), model=case)
    if overrides:
        m = m.with_params(**overrides)
    res = _simulate(m, 6.0)
    t = np.asarray(res.time)
    pv = {k: v.value for k, v in ((n, m.parameters[n]) for n in m.parameters.names)}
    pv.update(overrides)
    fields = {n: pv[f"robot.{n}"] for n in variables.BY_NAME if f"robot.{n}" in pv and not n.endswith("_0")}
    fields["rolling_model"] = "smooth" if fields.pop("rolling_model") == 1 else "paper"
    p = Params(**fields)
    x0 = [pv[f"robot.{k}_0"] for k in model.STATE_NAMES]
    if case == "SineTorques":
        a1, b1, a2, b2 = (pv[k] for k in ("a1", "b1", "a2", "b2"))

        def torques(tk: float) -> tuple[float, float]:
            return a1 + b1 * math.sin(2 * tk), a2 + b2 * math.cos(tk)
    else:

        def torques(tk: float) -> tuple[float, float]:
            return 0.2 * math.sin(3 * tk), -0.1 + 0.3 * math.sin(tk)

    ref = reference.simulate(p, torques, 6.0, x0=x0, t_eval=t)
    for k in model.STATE_NAMES:
        err = float(np.max(np.abs(_col(res, f"robot.{k}") - ref[k])))
        assert err < 1e-8, (k, err)
    out = ref.outputs()
    for k in ("T_P", "T_10", "T_20", "lambda1", "lambda2", "E"):
        np.testing.assert_allclose(_col(res, f"robot.{k}"), out[k], rtol=1e-7, atol=1e-7, err_msg=k)


def test_motor_gear_drive_matches_model(session: rm.Session) -> None:
    """DC motors through gears on RobotFlange == model.Dynamics with the rotor inertia reflected."""
    m = _load(session, "MaggiRobot.Examples.MotorGearDrive")
    res = _simulate(m, 4.0)
    t = np.asarray(res.time)
    n, J = m.parameters["ratio"].value, m.parameters["J_rotor"].value
    Ra, La, k = (m.parameters[f"motor1.{q}"].value for q in ("Ra", "La", "k"))
    h1, h2 = m.parameters["voltage1.height"].value, m.parameters["voltage2.height"].value
    p0 = Params(rolling_model="smooth")
    p = p0.replace(Iz1=p0.Iz1 + n * n * J, Iz2=p0.Iz2 + n * n * J)
    dyn = model.Dynamics(p)

    def volt(tk: float, h: float) -> float:
        return 0.0 if tk < 0.5 else (tk - 0.5) * h if tk < 1.5 else h

    def rhs(tk: float, y: np.ndarray) -> list[float]:
        i1, i2 = y[7], y[8]
        dx = dyn.rhs(list(y[:7]), n * k * i1, n * k * i2)
        di1 = (volt(tk, h1) - Ra * i1 - k * n * y[5]) / La
        di2 = (volt(tk, h2) - Ra * i2 - k * n * y[6]) / La
        return [*dx, di1, di2]

    y = np.zeros(9)
    cols = []
    edges = [0.0, 0.5, 1.5, 4.0]
    for a, b in itertools.pairwise(edges):
        mask = (t >= a) & ((t < b) if b != edges[-1] else (t <= b))
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
        cols.append(sol.sol(t[mask]).T)
        y = sol.y[:, -1]
    want = np.vstack(cols)
    for j, name in enumerate(model.STATE_NAMES):
        err = float(np.max(np.abs(_col(res, f"robot.{name}") - want[:, j])))
        assert err < 1e-8, (name, err)
    np.testing.assert_allclose(_col(res, "motor1.i"), want[:, 7], atol=1e-8)
    # the right motor gets more voltage: the robot turns left
    assert _col(res, "robot.beta")[-1] > 0.1


# --- bad input and broken packages -----------------------------------------------------------------
def test_non_physical_parameter_is_refused() -> None:
    s = _session()
    m = s.load(str(CASES / "SineTorques.mo"), model="SineTorques")
    with pytest.raises(rm.SimulationError, match=r"parameter m1 = -1(\.0)? kg: must be > 0"):
        _simulate(m.with_params(**{"robot.m1": -1.0}), 1.0)
    # negative rather than 0: the default smooth model would divide by rolling_eps = 0 (NaN)
    # before the assertion is reached
    with pytest.raises(rm.SimulationError, match=r"parameter rolling_eps = -0\.1 rad/s: must be > 0"):
        _simulate(m.with_params(**{"robot.rolling_eps": -0.1}), 1.0)


def _broken_copy(tmp_path: Path, rel: str, old: str, new: str) -> Path:
    parent = tmp_path / "lib"
    shutil.copytree(PACKAGE, parent / "MaggiRobot")
    path = parent / "MaggiRobot" / rel
    text = path.read_text()
    assert text.count(old) >= 1, old
    path.write_text(text.replace(old, new, 1))
    return parent


def test_broken_copy_missing_equation_is_rejected(tmp_path: Path) -> None:
    """A Maggi equation removed: the compiler reports the model unbalanced (or refuses it)."""
    text = (PACKAGE / codegen_modelica.GENERATED[1]).read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("  M_21*alpha1_ddot"))
    parent = _broken_copy(tmp_path, codegen_modelica.GENERATED[1], line + "\n", "")
    s = _session(parent)
    try:
        st = _load(s, "MaggiRobot.Examples.PaperManoeuvre", parent).structure()
    except rm.RumocaError:
        return
    assert not st.is_balanced, st


def test_broken_copy_wrong_sign_is_rejected(tmp_path: Path) -> None:
    """A sign flipped in a Maggi equation: still balanced, but the comparison with the reference catches it
    (and test_generated_files_are_up_to_date would catch it in the checked-in file)."""
    rel = codegen_modelica.GENERATED[1]
    parent = _broken_copy(tmp_path, rel, "= -R1 + tau1;", "= R1 + tau1;")
    s = _session(parent)
    m = _load(s, "MaggiRobot.Examples.PaperManoeuvre", parent)
    assert m.structure().is_balanced
    err = _paper_errors(m, Params(), Manoeuvre())
    assert err["xA"] > 1e-3, err  # would fail test_paper_manoeuvre_matches_reference


def test_mu_req_equals_cli_at_the_same_state(tmp_path: Path) -> None:
    """Modelica's mu_req at the CLI's state and torques = the CLI's (1e-9) = derivation(own T)."""
    import csv

    from maggibot.cli import main
    from maggibot.symbolic import derivation as d

    out = tmp_path / "paper.csv"
    assert main(["torques", "--csv", str(out), "--dt", "0.01"]) == 0
    with out.open() as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    rows = [r for r in rows if any(abs(r["t"] - t) < 1e-9 for t in (1.0, 5.5, 15.9, 20.47))]
    fu = d.friction_use()
    f = sp.lambdify([d.T_P, d.T_10, d.T_20, d.N1, d.N2], [fu.mu_req1, fu.mu_req2])
    p = Params()
    m = _session().load(str(CASES / "ConstantTorques.mo"), model="ConstantTorques")
    assert len(rows) == 4
    for r in rows:
        start = {"robot.beta_0": r["beta"], "robot.alpha1_dot_0": r["alpha1_dot"]}
        start.update({"robot.alpha2_dot_0": r["alpha2_dot"], "M1c": r["M1"], "M2c": r["M2"], "robot.mu": 0.2})
        res = _simulate(m.with_params(**start), 0.01)
        y = {k: float(_col(res, f"robot.{k}")[0]) for k in ("T_P", "T_10", "T_20", "mu_req1", "mu_req2")}
        own = f(y["T_P"], y["T_10"], y["T_20"], p.N1, p.N2)
        for k in (1, 2):
            got = y[f"mu_req{k}"]
            assert abs(got - r[f"mu_req{k}"]) < 1e-9 * r[f"mu_req{k}"], (r["t"], k)
            assert abs(got - own[k - 1]) < 1e-12 * got, (r["t"], k)
            margin = float(_col(res, f"robot.slip_margin{k}")[0])
            assert margin == pytest.approx(1.0 - got / 0.2, rel=1e-12)


# --- strictness: what a stricter tool and a diagram editor need --------------------------------------
_CONNECTOR = re.compile(
    r"^\s*(Modelica\.Blocks\.Interfaces\.Real(?:Input|Output)|Modelica\.Mechanics\.Rotational\.Interfaces\.Flange_[ab])"
    r"\s+(\w+)[^;]*;",
    re.M | re.S,
)


def _public(text: str) -> str:
    """The text of a class file without its protected sections (up to the next equation/end)."""
    return re.sub(
        r"\bprotected\b.*?(?=^\s*(?:equation|algorithm|public|end|annotation)\b)", "", text, flags=re.S | re.M
    )


def test_no_causality_changing_redeclaration() -> None:
    for path in sorted(PACKAGE.rglob("*.mo")):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"redeclare\s+Modelica\.Blocks\.Interfaces\.Real(Input|Output)", text), path
        assert "replaceable Real" not in text, path


def test_every_public_connector_has_a_placement() -> None:
    seen = 0
    for path in sorted(PACKAGE.rglob("*.mo")):
        for m in _CONNECTOR.finditer(_public(path.read_text(encoding="utf-8"))):
            seen += 1
            assert "Placement(" in m.group(0), f"{path.relative_to(PACKAGE)}: {m.group(2)} has no Placement"
    assert seen == 37  # 21 robot outputs, 2 torque inputs, 2 flanges, 6 + 4 of the two blocks, 2 of the motor


def test_si_units_only_and_flanges_drawn_on_their_wheels_side() -> None:
    for path in sorted(PACKAGE.rglob("*.mo")):
        assert 'unit="deg"' not in path.read_text(encoding="utf-8"), path
    flange = (PACKAGE / "RobotFlange.mo").read_text()
    right = re.search(r"Flange_b flange1\b[^;]*extent=\{\{(-?\d+),", flange, re.S)
    left = re.search(r"Flange_a flange2\b[^;]*extent=\{\{(-?\d+),", flange, re.S)
    assert right and left and int(right.group(1)) > 0 > int(left.group(1))  # wheel 1 is the right wheel
    assert "grounded to the frame" in flange and "m4" in flange and "Iz4" in flange


def test_initial_state_is_the_users_choice(session: rm.Session, tmp_path: Path) -> None:
    """fixed_initial_state = false frees the seven states, as MSL components let a model fix
    its own speeds: the same robot started through an initial equation on its speed."""
    partial = (PACKAGE / codegen_modelica.GENERATED[1]).read_text()
    assert partial.count("fixed=fixed_initial_state, stateSelect=StateSelect.prefer") == 7
    case = tmp_path / "FreeStart.mo"
    case.write_text(
        "within;\nmodel FreeStart\n"
        "  MaggiRobot.Robot robot(fixed_initial_state=false);\n"
        "initial equation\n"
        "  robot.xA = 0; robot.yA = 0; robot.beta = 0; robot.alpha1 = 0; robot.alpha2 = 0;\n"
        "  robot.alpha1_dot = 2; robot.alpha2_dot = 2;\n"
        "equation\n  robot.M1 = 0.3125; robot.M2 = 0.3125;\n"
        '  annotation (uses(Modelica(version="4.0.0"), MaggiRobot(version="0.1.0")));\nend FreeStart;\n'
    )
    res = _simulate(session.load(str(case), model="FreeStart"), 1.0)
    v = Params().r * 2.0  # rolling at 2 rad/s against exactly N f: constant speed
    np.testing.assert_allclose(_col(res, "robot.xA")[-1], v * 1.0, rtol=1e-6)


# --- a second checker: the PyPI `modelica` toolchain (Python >= 3.12, its own venv) -------------------
SECOND_CHECKER = HERE / "modelica_second_checker.py"
SECOND_VENV = HERE.parents[1] / "build" / "modelica-venv"
SECOND_VERSION = "0.0.205"


def _python312() -> str | None:
    """A Python >= 3.12 that runs (pyenv's shim exists even where 3.12 is not selected)."""
    import subprocess

    cands = [*sorted(Path("/root/.pyenv/versions").glob("3.1[2-9]*/bin/python")), shutil.which("python3.12")]
    for cand in cands:
        if cand and Path(cand).is_file():
            ok = subprocess.run(
                [str(cand), "-c", "import sys; assert sys.version_info >= (3, 12)"], capture_output=True
            )
            if ok.returncode == 0:
                return str(cand)
    return None


@pytest.fixture(scope="module")
def second_checker() -> Path:
    """The venv's python with `modelica[sim]` installed (build/modelica-venv, made once)."""
    import subprocess

    py = SECOND_VENV / "bin" / "python"
    probe = [
        str(py),
        "-c",
        f"import modelica, modelica.sim; assert modelica.__version__ == '{SECOND_VERSION}'",
    ]
    if py.is_file() and subprocess.run(probe, capture_output=True).returncode == 0:
        return py
    base = _python312()
    if base is None:
        pytest.skip(
            "the `modelica` toolchain needs Python >= 3.12, and none was found (python3.12, pyenv 3.12.1)"
        )
    steps = [
        [base, "-m", "venv", "--clear", str(SECOND_VENV)],
        [str(py), "-m", "pip", "install", "-q", f"modelica[sim]=={SECOND_VERSION}"],
    ]
    for cmd in steps:
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if run.returncode != 0:
            pytest.skip(f"cannot set up the `modelica` toolchain ({' '.join(cmd[:3])}): {run.stderr[-300:]}")
    return py


EXAMPLES = {  # model: (stop time [s], output interval [s])
    "MaggiRobot.Examples.PaperManoeuvre": (Manoeuvre().duration, 0.01),
    "MaggiRobot.Examples.MotorGearDrive": (10.0, 0.01),
}


def test_second_toolchain_flattens_simulates_and_agrees_with_rumoca(
    second_checker: Path, session: rm.Session
) -> None:
    import json
    import subprocess

    names = ["robot.xA", "robot.yA", "robot.beta"]
    specs = [f"{m}:{stop!r}:{dt!r}:{','.join(names)}" for m, (stop, dt) in EXAMPLES.items()]
    stub = STUB / "Modelica" / "package.mo"
    cmd = [str(second_checker), str(SECOND_CHECKER), str(PACKAGE), str(stub), "1e-11", *specs]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    other = json.loads(run.stdout)
    for name, (stop, dt) in EXAMPLES.items():
        got = other[name]
        assert {f"robot.{s}" for s in model.STATE_NAMES} <= set(got["states"]), name
        res = _simulate(_load(session, name), stop, dt=dt)
        t = np.asarray(res.time)
        for var in names:
            want = np.interp(got["time"], t, _col(res, var))
            err = float(np.max(np.abs(np.asarray(got[var]) - want)))
            assert err <= 1e-8, (name, var, err)


def test_robot_at_rest_with_zero_torque_stays_at_rest(session: rm.Session, tmp_path: Path) -> None:
    """The defaults (smooth rolling) are passive at rest; the paper's N*f would drive the robot
    backwards (-1.41 m/s after 2 s, energy from nowhere)."""
    case = tmp_path / "AtRest.mo"
    case.write_text(
        "within;\nmodel AtRest\n  MaggiRobot.Robot robot;\nequation\n  robot.M1 = 0; robot.M2 = 0;\n"
        '  annotation (uses(Modelica(version="4.0.0"), MaggiRobot(version="0.1.0")));\nend AtRest;\n'
    )
    res = _simulate(session.load(str(case), model="AtRest"), 2.0)
    for name in ("robot.xA", "robot.yA", "robot.beta", "robot.vA", "robot.E"):
        assert np.max(np.abs(_col(res, name))) == 0.0, name
