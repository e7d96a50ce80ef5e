"""Building ``MaggiRobot.fmu`` with pythonfmu, then writing our own modelDescription.xml.

The slave class and every module it imports relatively are copied into the FMU's resources
as the package ``_maggirobot_runtime`` (same layout as :mod:`maggibot`), found by following
the imports, so the FMU runs the library's own dynamics.  Only the standard library and
pythonfmu may be imported on that path: numpy, scipy or sympy in a bundled module is a build error.
"""

from __future__ import annotations

import ast
import hashlib
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .description import MODEL_NAME, model_description

RUNTIME_PACKAGE = "_maggirobot_runtime"
SLAVE_MODULE = "maggirobot_fmu"
#: Absolute imports a bundled module may use (besides the standard library).
ALLOWED_THIRD_PARTY = frozenset({"pythonfmu"})
_FORBIDDEN = frozenset({"numpy", "scipy", "sympy", "matplotlib"})
_PKG_DIR = Path(__file__).resolve().parent.parent  # the maggibot package

CO_SIMULATION = {
    "modelIdentifier": MODEL_NAME,
    "needsExecutionTool": "true",  # the host's Python interpreter (see README)
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}


class BuildError(RuntimeError):
    """The FMU cannot be built (the message says why)."""


def runtime_modules(entry: str = "fmu/slave.py") -> list[str]:
    """Paths (relative to the package) of ``entry`` and every module it imports relatively."""
    todo, seen = [entry], set()
    while todo:
        rel = todo.pop()
        if rel in seen:
            continue
        seen.add(rel)
        tree = ast.parse((_PKG_DIR / rel).read_text(encoding="utf-8"), filename=rel)
        here = Path(rel).parent.parts
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    _check_absolute(alias.name, rel)
            elif isinstance(node, ast.ImportFrom):
                if node.level == 0:
                    _check_absolute(node.module or "", rel)
                    continue
                base = list(here[: len(here) - (node.level - 1)] if node.level > 1 else here)
                if node.level - 1 > len(here):
                    raise BuildError(f"{rel}: relative import beyond the package")
                targets = (
                    [[*base, *node.module.split(".")]]
                    if node.module
                    else [[*base, a.name] for a in node.names]
                )
                for parts in targets:
                    path = Path(*parts).with_suffix(".py")
                    if not (_PKG_DIR / path).is_file():
                        raise BuildError(
                            f"{rel}: imports {'.'.join(parts)}, which is not a module file to bundle"
                        )
                    todo.append(path.as_posix())
    return sorted(seen)


def _check_absolute(module: str, rel: str) -> None:
    top = module.split(".")[0]
    if top in _FORBIDDEN or not (top in sys.stdlib_module_names or top in ALLOWED_THIRD_PARTY):
        raise BuildError(
            f"{rel} imports {module}: not allowed in the FMU runtime (stdlib and pythonfmu only)"
        )


def _stage(stage: Path) -> tuple[Path, str]:
    """Write the runtime package and the slave script into ``stage``; return (script, package).

    The module names carry a hash of the bundled sources: a Python process imports a module
    name once, so two different builds of MaggiRobot.fmu loaded into one process (fmpy runs
    pythonfmu FMUs in-process) must not share names, or the second would run the first's code.
    """
    modules = runtime_modules()
    digest = hashlib.sha256()
    for rel in modules:
        digest.update(rel.encode() + b"\0" + (_PKG_DIR / rel).read_bytes() + b"\0")
    tag = digest.hexdigest()[:12]
    package = f"{RUNTIME_PACKAGE}_{tag}"
    pkg = stage / package
    for rel in modules:
        dst = pkg / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(_PKG_DIR / rel, dst)
    for d in [pkg, *(p for p in pkg.rglob("*") if p.is_dir())]:
        init = d / "__init__.py"
        if not init.exists():
            init.write_text('"""Runtime of MaggiRobot.fmu, bundled from the maggibot package."""\n')
    script = stage / f"{SLAVE_MODULE}_{tag}.py"
    script.write_text(
        '"""Entry point of MaggiRobot.fmu for pythonfmu."""\n\n'
        "from typing import Any\n\n"
        f"from {package}.fmu.slave import MaggiRobot as _Slave\n\n\n"
        "class MaggiRobot(_Slave):\n"
        '    """The slave, defined in this module: pythonfmu\'s wrapper finds its class in the module\n'
        '    it imports and fails from the second instance on if the class is only imported."""\n\n'
        "    def __init__(self, **kwargs: Any) -> None:\n"
        "        super().__init__(**kwargs)\n"
    )
    return script, package


def build_fmu(out_dir: Path = Path("build")) -> Path:
    """Build ``<out_dir>/MaggiRobot.fmu`` (FMI 2.0 Co-Simulation) and return its path."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL_NAME}.fmu"
    before = set(sys.modules)
    path_before = list(sys.path)
    try:
        with tempfile.TemporaryDirectory(prefix="maggirobot_build_") as tmp:
            stage = Path(tmp) / "stage"
            stage.mkdir()
            script, package = _stage(stage)
            raw = FmuBuilder.build_FMU(script, dest=Path(tmp) / "raw", project_files=[stage / package])
            with zipfile.ZipFile(raw) as zin:
                guid = ET.fromstring(zin.read("modelDescription.xml")).attrib["guid"]
                entries = [(i, zin.read(i)) for i in zin.infolist() if i.filename != "modelDescription.xml"]
            partial = out_dir / f".{target.name}.{os.getpid()}.part"
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
                zout.writestr("modelDescription.xml", model_description(guid, co_simulation=CO_SIMULATION))
                for info, data in entries:
                    zout.writestr(info.filename, data)
            os.replace(partial, target)
    finally:
        # the builder imported the staged modules from the temporary folder: forget them, so an
        # FMU loaded into this process later imports its own bundled copy
        for name in set(sys.modules) - before:
            if name.startswith((SLAVE_MODULE, RUNTIME_PACKAGE)):
                del sys.modules[name]
        sys.path[:] = path_before
    return target
