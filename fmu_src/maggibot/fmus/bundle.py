"""Bundling a pythonfmu slave with the library modules it runs on.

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
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import MaggibotError

#: Absolute imports a bundled module may use (besides the standard library).
ALLOWED_THIRD_PARTY = frozenset({"pythonfmu"})
_FORBIDDEN = frozenset({"numpy", "scipy", "sympy", "matplotlib"})
_PKG_DIR = Path(__file__).resolve().parent.parent  # the maggibot package


def c_host_environment() -> str | None:
    """The environment a C host (OMSimulator, fmusim, libcosim, the FMI Compliance Checker)
    needs to run our pythonfmu FMUs with this machine's Python: its shared libpython preloaded
    and its prefix as PYTHONHOME.  None if this Python has no shared libpython."""
    import sysconfig

    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if not (sysconfig.get_config_var("Py_ENABLE_SHARED") and libdir and soname):
        return None
    lib = Path(libdir) / soname
    if not lib.is_file():
        return None
    return f"LD_PRELOAD={lib} PYTHONHOME={sys.base_prefix}"


class BuildError(MaggibotError, RuntimeError):
    """The FMU cannot be built (the message says why)."""


def runtime_modules(entry: str = "fmus/robot_slave.py") -> list[str]:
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


@dataclass(frozen=True)
class Bundle:
    """What a pythonfmu FMU of ours bundles: its slave module and the names it runs under."""

    slave: str  # slave module, relative to the maggibot package, e.g. "fmus/robot_slave.py"
    class_name: str  # the slave class, e.g. "MaggiRobot"
    runtime_package: str  # bundled copy of the package: "<runtime_package>_<hash>"
    entry_module: str  # pythonfmu's entry script: "<entry_module>_<hash>.py"
    title: str  # for docstrings, e.g. "MaggiRobot.fmu"


def stage_runtime(stage: Path, bundle: Bundle, extra: bytes = b"") -> tuple[Path, str]:
    """Write the runtime package and the entry script into ``stage``; return (script, package).

    The module names carry a hash of the bundled sources (and of ``extra``, e.g. data the FMU
    ships): a Python process imports a module name once, so two different builds loaded into
    one process (fmpy runs pythonfmu FMUs in-process) must not share names, or the second
    would run the first's code.
    """
    modules = runtime_modules(bundle.slave)
    digest = hashlib.sha256(extra)
    for rel in modules:
        digest.update(rel.encode() + b"\0" + (_PKG_DIR / rel).read_bytes() + b"\0")
    tag = digest.hexdigest()[:12]
    package = f"{bundle.runtime_package}_{tag}"
    pkg = stage / package
    for rel in modules:
        dst = pkg / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(_PKG_DIR / rel, dst)
    for d in [pkg, *(p for p in pkg.rglob("*") if p.is_dir())]:
        init = d / "__init__.py"
        if not init.exists():
            init.write_text(f'"""Runtime of {bundle.title}, bundled from the maggibot package."""\n')
    script = stage / f"{bundle.entry_module}_{tag}.py"
    slave_module = bundle.slave.removesuffix(".py").replace("/", ".")
    script.write_text(
        f'"""Entry point of {bundle.title} for pythonfmu."""\n\n'
        "from typing import Any\n\n"
        f"from {package}.{slave_module} import {bundle.class_name} as _Slave\n\n\n"
        f"class {bundle.class_name}(_Slave):\n"
        '    """The slave, defined in this module: pythonfmu\'s wrapper finds its class in the module\n'
        '    it imports and fails from the second instance on if the class is only imported."""\n\n'
        "    def __init__(self, **kwargs: Any) -> None:\n"
        "        super().__init__(**kwargs)\n"
    )
    return script, package


@contextmanager
def forgetting_staged_modules(bundle: Bundle) -> Iterator[None]:
    """Undo what pythonfmu's builder did to this process: it imported the staged modules from
    a temporary folder; forget them, so an FMU loaded later imports its own bundled copy."""
    before = set(sys.modules)
    path_before = list(sys.path)
    try:
        yield
    finally:
        for name in set(sys.modules) - before:
            if name.startswith((bundle.entry_module, bundle.runtime_package)):
                del sys.modules[name]
        sys.path[:] = path_before


def co_simulation_capabilities(model_identifier: str) -> dict[str, str]:
    """The ``<CoSimulation>`` attributes of our pythonfmu FMUs."""
    return {
        "modelIdentifier": model_identifier,
        "needsExecutionTool": "true",  # the host's Python interpreter (see README)
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    }


def build_pythonfmu(
    bundle: Bundle,
    out_dir: Path,
    describe: Callable[[ET.Element], bytes],
    resources: Mapping[str, str] | None = None,
) -> Path:
    """Build ``<out_dir>/<bundle.title>`` with pythonfmu and return its path.

    ``resources``: extra text files shipped beside the runtime (name -> text; they enter the
    module-name hash).  ``describe`` gets pythonfmu's own modelDescription.xml (its GUID and value
    references) and returns ours, which replaces it.  Written beside the target and renamed.
    """
    from pythonfmu.builder import FmuBuilder

    files = dict(resources or {})
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / bundle.title
    with forgetting_staged_modules(bundle), tempfile.TemporaryDirectory(prefix="maggibot_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        extra = b"".join(text.encode() for text in files.values())
        script, package = stage_runtime(stage, bundle, extra=extra)
        for name, text in files.items():
            (stage / name).write_text(text)
        raw = FmuBuilder.build_FMU(
            script, dest=Path(tmp) / "raw", project_files=[stage / package, *(stage / n for n in files)]
        )
        with zipfile.ZipFile(raw) as zin:
            md = ET.fromstring(zin.read("modelDescription.xml"))
            entries = [(i, zin.read(i)) for i in zin.infolist() if i.filename != "modelDescription.xml"]
        xml = describe(md)
        partial = out_dir / f".{target.name}.{os.getpid()}.part"
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
            zout.writestr("modelDescription.xml", xml)
            for info, data in entries:
                zout.writestr(info.filename, data)
        os.replace(partial, target)
    return target
