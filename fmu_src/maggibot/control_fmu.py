"""Building ``MaggiController.fmu``: the tracking controller as a pythonfmu FMI 2.0 CS FMU.

Like the robot FMU, the slave (:mod:`maggibot.control_slave`) and the modules it imports
relatively are bundled into the resources (as the package ``_maggictl_runtime``), checked to
use only the standard library and pythonfmu.  The commanded motion is tabulated at build time
(``resources/reference.json``, from :func:`maggibot.tracking.reference_for`), so the runtime
needs neither numpy nor scipy.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .fmu.build import runtime_modules
from .manoeuvre import Manoeuvre
from .tracking import reference_for

MODEL_NAME = "MaggiController"
RUNTIME_PACKAGE = "_maggictl_runtime"
SLAVE_MODULE = "maggicontroller_fmu"
_PKG_DIR = Path(__file__).resolve().parent  # the maggibot package


def build_controller_fmu(
    out_dir: Path = Path("build"), manoeuvre: Manoeuvre | None = None, dt: float = 0.005
) -> Path:
    """Build ``<out_dir>/MaggiController.fmu`` for ``manoeuvre`` (default: the paper's)."""
    from pythonfmu.builder import FmuBuilder

    man = manoeuvre or Manoeuvre()
    ref = reference_for(man, dt)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL_NAME}.fmu"
    before = set(sys.modules)
    path_before = list(sys.path)
    try:
        with tempfile.TemporaryDirectory(prefix="maggictl_build_") as tmp:
            stage = Path(tmp) / "stage"
            modules = runtime_modules("control_slave.py")
            table = {c: ref.cols[i - 1] if i else ref.t for i, c in enumerate(ref.COLUMNS)}
            info = {"manoeuvre": dataclasses.asdict(man), "dt": dt}
            ref_json = json.dumps({"table": table, "info": info})
            # names carry a hash of the bundle: a process imports a module name once, so two
            # different builds loaded into one process must not share names
            digest = hashlib.sha256(ref_json.encode())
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
                if not (d / "__init__.py").exists():
                    (d / "__init__.py").write_text('"""Runtime of MaggiController.fmu (from maggibot)."""\n')
            (stage / "reference.json").write_text(ref_json)
            script = stage / f"{SLAVE_MODULE}_{tag}.py"
            # the class is defined in the entry module itself: pythonfmu's wrapper looks it up
            # there, and a merely imported class fails from the second load in a process on
            script.write_text(
                '"""Entry point of MaggiController.fmu for pythonfmu."""\n\n'
                "from typing import Any\n\n"
                f"from {package}.control_slave import MaggiController as _Slave\n\n\n"
                "class MaggiController(_Slave):\n"
                '    """The slave class, defined in the entry module."""\n\n'
                "    def __init__(self, **kwargs: Any) -> None:\n"
                "        super().__init__(**kwargs)\n"
            )
            raw = FmuBuilder.build_FMU(
                script, dest=Path(tmp) / "raw", project_files=[pkg, stage / "reference.json"]
            )
            partial = out_dir / f".{target.name}.{os.getpid()}.part"
            shutil.move(raw, partial)
            os.replace(partial, target)
    finally:
        for name in set(sys.modules) - before:
            if name.startswith((SLAVE_MODULE, RUNTIME_PACKAGE)):
                del sys.modules[name]
        sys.path[:] = path_before
    return target
