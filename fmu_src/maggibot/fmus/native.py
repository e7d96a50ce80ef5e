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

import os
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .. import __version__
from ..core.errors import MaggibotError
from ..core.model import STATE_NAMES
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


def model_description(guid_: str) -> bytes:
    """modelDescription.xml of the native FMU (ME + CS, C sources listed)."""
    from .description import dependency_text, initial_dependencies, step_dependencies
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
    out_deps, der_deps = step_dependencies()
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
    init_deps = initial_dependencies()
    unknowns = [v.name for v in VARIABLES if v.causality == "output"] + [n for n, _, _ in _LOCALS]
    for name in sorted(unknowns, key=index.__getitem__):
        ET.SubElement(
            init,
            "Unknown",
            {"index": str(index[name]), "dependencies": dependency_text(init_deps[name], index)},
        )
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
            f"C sources {', '.join(missing)} not found in {NATIVE_DIR}: this installation lacks the "
            "package's native_src (reinstall maggibot from its wheel or a checkout)"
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
    "fmi_include_dir",
    "guid",
    "model_description",
]
