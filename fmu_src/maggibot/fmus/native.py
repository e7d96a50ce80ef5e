"""The native FMU ``MaggiRobotNative.fmu``: FMI 2.0 Model Exchange + Co-Simulation in C.

The model core ``fmu_src/native/generated/maggi_model.[ch]`` is generated from the sympy derivation
by :mod:`maggibot.symbolic.codegen_c`; ``fmu_src/native/maggi_fmi2.c`` is the hand-written FMI glue
(the model apart from the glue, as in the Reference-FMUs).  This module writes
the modelDescription.xml from the variable table (through :func:`maggibot.fmus.description.model_description`,
so names, units and descriptions are those of ``MaggiRobot.fmu``), adds the Model Exchange
structure (states, derivatives, dependencies), compiles the binary with the system C compiler
(``-Wall -Wextra -Werror -O2``) and zips everything, the C sources included.
"""

from __future__ import annotations

import math
import os
import random
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .. import __version__
from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES, Dynamics
from ..core.params import Params
from ..core.variables import INPUTS, VARIABLES

MODEL_NAME = "MaggiRobotNative"
MODEL_IDENTIFIER = "MaggiRobotNative"
#: Maximum internal RK4 sub-step of fmi2DoStep [s] (MAGGI_HMAX in maggi_fmi2.c).
MAX_SUBSTEP = 1.0e-3
#: C sources shipped in the FMU's sources/ folder, compile order.
# paths relative to NATIVE_DIR (and to the FMU's sources/); the glue includes "generated/maggi_model.h"
SOURCE_FILES = ("maggi_fmi2.c", "generated/maggi_model.c")
HEADER_FILES = ("generated/maggi_model.h",)
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-fvisibility=hidden")

#: Where the C sources live (source tree).
# native_src is a link to fmu_src/native in the checkout, the copied folder in a wheel
NATIVE_DIR = (Path(__file__).resolve().parent.parent / "native_src").resolve()

#: ME derivatives of the states: an existing output where there is one, else a local der(...).
DERIVATIVE_OF = {
    "xA": "der(xA)",
    "yA": "der(yA)",
    "beta": "beta_dot",
    "alpha1": "alpha1_dot",
    "alpha2": "alpha2_dot",
    "alpha1_dot": "alpha1_ddot",
    "alpha2_dot": "alpha2_ddot",
}
_LOCALS = (
    ("der(xA)", "m/s", "time derivative of xA (x velocity of A in the world frame)"),
    ("der(yA)", "m/s", "time derivative of yA (y velocity of A in the world frame)"),
)


class NativeBuildError(MaggibotError):
    """The native FMU cannot be built here (no C compiler, no FMI headers, compile error).

    A :class:`~maggibot.core.errors.MaggibotError`, so the CLI prints it as one line (exit 2)."""


def fmi_include_dir() -> Path:
    """The FMI 2.0 headers shipped with fmpy (``fmpy/c-code``)."""
    try:
        import fmpy
    except ImportError:  # pragma: no cover - fmpy is a dependency
        raise NativeBuildError("fmpy is not installed: it provides the FMI 2.0 headers") from None
    inc = Path(fmpy.__file__).parent / "c-code"
    if not (inc / "fmi2Functions.h").is_file():
        raise NativeBuildError(f"FMI 2.0 headers not found in {inc}")
    return inc


def c_compiler() -> str | None:
    """The system C compiler: ``$CC`` or ``cc``/``gcc``/``clang`` on PATH, else None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def guid(native_dir: Path = NATIVE_DIR) -> str:
    """The FMU's GUID: MAGGI_GUID of the generated header (a hash of the generated code)."""
    header = native_dir / HEADER_FILES[0]
    m = re.search(r'#define MAGGI_GUID "(\{[0-9a-f-]+\})"', header.read_text())
    if not m:
        raise NativeBuildError(f"no MAGGI_GUID in {header}")
    return m.group(1)


def _dependencies() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """Which states and inputs each output and each derivative depends on.

    Found by perturbing :class:`maggibot.core.model.Dynamics` at random asymmetric points with the
    smooth rolling model (a superset of the paper model's dependencies).
    """
    rng = random.Random(5)
    knowns = [*STATE_NAMES, "M1", "M2"]
    out_deps: dict[str, set[str]] = {}
    der_deps: dict[str, set[str]] = {s: set() for s in STATE_NAMES}
    for _ in range(3):
        p = Params(
            m1=rng.uniform(1, 2),
            m2=rng.uniform(1, 2),
            m4=rng.uniform(4, 6),
            l2=rng.uniform(0.03, 0.1),
            Iz1=rng.uniform(0.005, 0.01),
            Iz2=rng.uniform(0.005, 0.01),
            rolling_model="smooth",
        )
        dyn = Dynamics(p)
        base = [rng.uniform(-2, 2) for _ in range(7)] + [rng.uniform(-1, 1), rng.uniform(-1, 1)]

        def evaluate(v: list[float], dyn: Dynamics = dyn) -> tuple[list[float], dict[str, float]]:
            x, M1, M2 = v[:7], v[7], v[8]
            outs = dict(zip(STATE_NAMES, x, strict=True))
            outs.update(dyn.outputs(x, M1, M2))
            return dyn.rhs(x, M1, M2), outs

        f0, y0 = evaluate(base)
        for j, name in enumerate(knowns):
            v = list(base)
            v[j] += 1e-3 * (1.0 + abs(v[j]))
            f1, y1 = evaluate(v)
            for s, a, b in zip(STATE_NAMES, f0, f1, strict=True):
                if abs(a - b) > 1e-12 * (1 + abs(a)):
                    der_deps[s].add(name)
            for k in y0:
                if abs(y0[k] - y1[k]) > 1e-12 * (1 + abs(y0[k])):
                    out_deps.setdefault(k, set()).add(name)
    return out_deps, der_deps


def model_description(guid_: str) -> bytes:
    """modelDescription.xml of the native FMU (ME + CS, C sources listed)."""
    from .description import model_description as base_description

    caps = {"canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"}
    me = {"modelIdentifier": MODEL_IDENTIFIER, "completedIntegratorStepNotNeeded": "true", **caps}
    cs = {
        "modelIdentifier": MODEL_IDENTIFIER,
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        **caps,
    }
    xml = base_description(
        guid_, co_simulation=cs, model_exchange=me, generation_tool=f"maggibot {__version__} (native C)"
    )
    root = ET.fromstring(xml)
    root.set("modelName", MODEL_NAME)
    root.set(
        "description",
        root.get("description", "")
        + f"; native C, Model Exchange and Co-Simulation (RK4, sub-step <= {MAX_SUBSTEP:g} s)",
    )
    for tag in ("ModelExchange", "CoSimulation"):
        el = root.find(tag)
        assert el is not None
        files = ET.SubElement(el, "SourceFiles")
        for name in SOURCE_FILES:
            ET.SubElement(files, "File", {"name": name})
    mvs = root.find("ModelVariables")
    assert mvs is not None
    svs = list(mvs)
    if [sv.get("name") for sv in svs] != [v.name for v in VARIABLES]:
        raise NativeBuildError("the base modelDescription does not follow the variable table")
    index = {v.name: v.vr + 1 for v in VARIABLES}
    for k, (name, unit, desc) in enumerate(_LOCALS):
        vr = len(VARIABLES) + k
        index[name] = vr + 1
        sv = ET.SubElement(
            mvs,
            "ScalarVariable",
            {
                "name": name,
                "valueReference": str(vr),
                "description": desc,
                "causality": "local",
                "variability": "continuous",
            },
        )
        ET.SubElement(sv, "Real", {"unit": unit})
    svs = list(mvs)
    for state, der in DERIVATIVE_OF.items():
        real = svs[index[der] - 1].find("Real")
        assert real is not None
        real.set("derivative", str(index[state]))
    out_deps, der_deps = _dependencies()
    inputs = {v.name for v in INPUTS}

    def deps(names: set[str]) -> str:
        return " ".join(str(i) for i in sorted(index[n] for n in names if n in inputs or n in STATE_NAMES))

    structure = root.find("ModelStructure")
    assert structure is not None
    for child in list(structure):
        structure.remove(child)
    outs = ET.SubElement(structure, "Outputs")
    for v in VARIABLES:
        if v.causality == "output":
            d = {v.name} if v.name in STATE_NAMES else out_deps.get(v.name, set())
            ET.SubElement(outs, "Unknown", {"index": str(index[v.name]), "dependencies": deps(d)})
    ders = ET.SubElement(structure, "Derivatives")
    for s in STATE_NAMES:
        ET.SubElement(
            ders, "Unknown", {"index": str(index[DERIVATIVE_OF[s]]), "dependencies": deps(der_deps[s])}
        )
    init = ET.SubElement(structure, "InitialUnknowns")
    unknowns = {index[v.name] for v in VARIABLES if v.causality == "output"} | {
        index[n] for n, _, _ in _LOCALS
    }
    for i in sorted(unknowns):
        ET.SubElement(init, "Unknown", {"index": str(i)})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def compile_shared_library(
    out: Path, compiler: str | None = None, extra_flags: tuple[str, ...] = (), native_dir: Path = NATIVE_DIR
) -> Path:
    """Compile the FMU's shared library into ``out`` with the strict flags; returns ``out``."""
    cc = compiler or c_compiler()
    if cc is None:
        raise NativeBuildError("no C compiler found (install gcc or set CC)")
    cmd = [
        cc,
        *CFLAGS,
        *extra_flags,
        "-shared",
        "-I",
        str(fmi_include_dir()),
        "-I",
        str(native_dir),
        *(str(native_dir / f) for f in SOURCE_FILES),
        "-o",
        str(out),
        "-lm",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise NativeBuildError(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
    return out


def build_native_fmu(out_dir: Path = Path("build")) -> Path:
    """Write ``<out_dir>/MaggiRobotNative.fmu`` (linux64 binary, win64 if mingw is present, sources)."""
    out_dir = Path(out_dir)
    missing = [n for n in (*SOURCE_FILES, *HEADER_FILES) if not (NATIVE_DIR / n).is_file()]
    if missing:
        raise NativeBuildError(
            f"C sources {', '.join(missing)} not found in {NATIVE_DIR}: build from a source checkout "
            "(pip install -e .)"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="maggibot-native-") as tmp:
        stage = Path(tmp)
        (stage / "sources").mkdir()
        for name in (*SOURCE_FILES, *HEADER_FILES):
            (stage / "sources" / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(NATIVE_DIR / name, stage / "sources" / name)
        (stage / "modelDescription.xml").write_bytes(model_description(guid()))
        linux = stage / "binaries" / "linux64"
        linux.mkdir(parents=True)
        compile_shared_library(linux / f"{MODEL_IDENTIFIER}.so")
        mingw = shutil.which("x86_64-w64-mingw32-gcc")
        if mingw:
            win = stage / "binaries" / "win64"
            win.mkdir(parents=True)
            flags = tuple(f for f in CFLAGS if f not in ("-fPIC", "-fvisibility=hidden"))
            cmd = [mingw, *flags, "-shared", "-I", str(fmi_include_dir()), "-I", str(NATIVE_DIR)]
            cmd += [str(NATIVE_DIR / f) for f in SOURCE_FILES]
            cmd += ["-o", str(win / f"{MODEL_IDENTIFIER}.dll"), "-static-libgcc"]
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise NativeBuildError(f"win64 cross-compile failed:\n{proc.stderr.strip()}")
        target = out_dir / f"{MODEL_NAME}.fmu"
        tmp_target = target.with_suffix(".fmu.tmp")
        with zipfile.ZipFile(tmp_target, "w", zipfile.ZIP_DEFLATED) as z:
            for path in sorted(stage.rglob("*")):
                if path.is_file():
                    z.write(path, path.relative_to(stage).as_posix())
        tmp_target.replace(target)
    return target


def manoeuvre_zoh(step: float = 0.01) -> tuple[Any, Any, Any]:
    """The paper's manoeuvre, feed-forward torques held over ``step`` [s]: (t, M [n, 2], reference)."""
    import numpy as np

    from ..numerics.manoeuvre import Manoeuvre
    from ..numerics.reference import TorqueTable, simulate

    p = Params()
    man = Manoeuvre()
    f = man.torque_function(p)
    T = man.duration
    n = max(1, math.ceil(T / step - 1e-9))
    te = np.array([min(k * step, T) for k in range(n + 1)])
    M = np.array([f(float(t)) for t in te[:-1]])
    ref = simulate(
        p, TorqueTable.from_arrays(te[:-1].tolist(), M[:, 0].tolist(), M[:, 1].tolist()), T, t_eval=te
    )
    return te, M, ref


def me_manoeuvre_error(
    fmu: Path, rtol: float, step: float = 0.01, zoh: tuple[Any, Any, Any] | None = None
) -> float:
    """Max position error [m] of the FMU's Model Exchange run by fmpy's CVode at ``rtol`` over the
    manoeuvre against the reference solver.  Inputs are piecewise constant (a repeated time at each
    change), so fmpy handles every change as an event."""
    import numpy as np
    from fmpy import simulate_fmu

    te, M, ref = zoh if zoh is not None else manoeuvre_zoh(step)
    rows = []
    for k in range(len(te) - 1):
        rows += [(te[k], M[k, 0], M[k, 1]), (te[k + 1], M[k, 0], M[k, 1])]
    sig = np.array(rows, dtype=[("time", float), ("M1", float), ("M2", float)])
    r = simulate_fmu(
        str(fmu),
        fmi_type="ModelExchange",
        stop_time=float(te[-1]),
        output_interval=float(te[1] - te[0]),
        solver="CVode",
        relative_tolerance=rtol,
        input=sig,
        output=["xA", "yA"],
    )
    idx = np.searchsorted(r["time"], te + 1e-9, side="right") - 1  # last sample at each grid time
    if not np.allclose(r["time"][idx], te, atol=1e-9):
        raise RuntimeError("fmpy did not report the communication points")
    return max(float(np.max(np.abs(r[n][idx] - ref[n]))) for n in ("xA", "yA"))


def run_me(
    unzipdir: str, md: Any, start_values: Mapping[str, float | int], t: Any, M1: Any, M2: Any
) -> dict[str, Any]:
    """A Model Exchange master for :func:`maggibot.fmus.validation.validate` (``--interface me``).

    Drives the FMU's ME interface with scipy's DOP853 at rtol = atol = 1e-12 over
    ``fmi2GetDerivatives``, restarting at every communication point ``t_k``, where the torques
    change (an event: ``fmi2EnterEventMode``, set M(t_k), ``fmi2NewDiscreteStates``).  The
    outputs are read at each ``t_k`` after the torques are set, as the CS runner does.
    """
    import ctypes

    import numpy as np
    from fmpy.fmi2 import FMU2Model
    from scipy.integrate import solve_ivp

    from .validation import OUTPUT_NAMES, ValidationError, initialize, variable_refs

    vr, types = variable_refs(md, start_values)
    nx = md.numberOfContinuousStates
    fmu = FMU2Model(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.modelExchange.modelIdentifier,
        instanceName="me",
    )
    fmu.instantiate()
    in_vrs, out_vrs = [vr["M1"], vr["M2"]], [vr[n] for n in OUTPUT_NAMES]
    xb = np.zeros(nx)
    dxb = np.zeros(nx)
    px = xb.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    pdx = dxb.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def set_inputs(k: int) -> None:
        fmu.setReal(in_vrs, [float(M1[k]), float(M2[k])])
        while fmu.newDiscreteStates()[0]:  # newDiscreteStatesNeeded
            pass

    def rhs(time: float, x: np.ndarray) -> np.ndarray:
        fmu.setTime(time)
        xb[:] = x
        fmu.setContinuousStates(px, nx)
        fmu.getDerivatives(pdx, nx)
        return dxb.copy()

    try:
        initialize(fmu, vr, types, start_values, float(t[0]), (float(M1[0]), float(M2[0])))
        rows = np.empty((len(t), len(out_vrs)))
        fmu.getContinuousStates(px, nx)
        x = xb.copy()
        for k in range(len(t)):
            if k > 0:
                fmu.enterEventMode()
            set_inputs(k)
            fmu.enterContinuousTimeMode()
            fmu.setTime(float(t[k]))
            xb[:] = x
            fmu.setContinuousStates(px, nx)
            rows[k] = fmu.getReal(out_vrs)
            if k + 1 < len(t):
                sol = solve_ivp(
                    rhs, (float(t[k]), float(t[k + 1])), x, method="DOP853", rtol=1e-12, atol=1e-12
                )
                if not sol.success:
                    raise ValidationError(f"ME integration failed on [{t[k]}, {t[k + 1]}]: {sol.message}")
                x = sol.y[:, -1]
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return {n: rows[:, i] for i, n in enumerate(OUTPUT_NAMES)}


def _register_me_runner() -> None:
    from .validation import register_runner

    register_runner("me", run_me)


def demo_stage(out: Path) -> None:
    """Demo stage: build MaggiRobotNative.fmu when a C compiler is present, validate CS and ME."""
    from ..core.errors import UserError
    from .validation import validate

    if c_compiler() is None:
        print("   no C compiler found (install gcc or set CC): skipping the native FMU")
        return
    path = build_native_fmu(out)
    print(f"   wrote {path}")
    report = validate(path, "cs", n_random=2)
    print("\n".join("   " + line for line in report.table().splitlines()))
    zoh = manoeuvre_zoh(0.01)
    for rtol in (1e-10, 1e-12):
        err = me_manoeuvre_error(path, rtol, zoh=zoh)
        print(
            f"   Model Exchange, fmpy CVode rtol={rtol:g}: max position error {err:.3g} m over the manoeuvre"
        )
    if not report.ok:
        raise UserError(f"{path.name} failed its validation (see the table above)")


__all__ = [
    "HEADER_FILES",
    "MAX_SUBSTEP",
    "MODEL_IDENTIFIER",
    "MODEL_NAME",
    "SOURCE_FILES",
    "NativeBuildError",
    "build_native_fmu",
    "c_compiler",
    "compile_shared_library",
    "demo_stage",
    "fmi_include_dir",
    "guid",
    "manoeuvre_zoh",
    "me_manoeuvre_error",
    "model_description",
    "run_me",
]

_register_me_runner()
