"""Building ``MaggiController.fmu``: the tracking controller as a pythonfmu FMI 2.0 CS FMU.

Like the robot FMU, the slave (:mod:`maggibot.fmus.controller_slave`) and the modules it imports
relatively are bundled into the resources (as the package ``_maggictl_runtime``), checked to
use only the standard library and pythonfmu.  The commanded motion is tabulated at build time
(``resources/reference.json``, from :func:`maggibot.numerics.tracking.reference_for`), so the runtime
needs neither numpy nor scipy.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from pathlib import Path

from ..numerics.manoeuvre import Manoeuvre
from ..numerics.tracking import reference_for
from .bundle import Bundle, forgetting_staged_modules, stage_runtime

MODEL_NAME = "MaggiController"
RUNTIME_PACKAGE = "_maggictl_runtime"
SLAVE_MODULE = "maggicontroller_fmu"
CONTROLLER = Bundle(
    "fmus/controller_slave.py", MODEL_NAME, RUNTIME_PACKAGE, SLAVE_MODULE, f"{MODEL_NAME}.fmu"
)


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
    with forgetting_staged_modules(CONTROLLER), tempfile.TemporaryDirectory(prefix="maggictl_build_") as tmp:
        stage = Path(tmp) / "stage"
        table = {c: ref.cols[i - 1] if i else ref.t for i, c in enumerate(ref.COLUMNS)}
        info = {"manoeuvre": dataclasses.asdict(man), "dt": dt}
        ref_json = json.dumps({"table": table, "info": info})
        script, package = stage_runtime(stage, CONTROLLER, extra=ref_json.encode())
        (stage / "reference.json").write_text(ref_json)
        raw = FmuBuilder.build_FMU(
            script, dest=Path(tmp) / "raw", project_files=[stage / package, stage / "reference.json"]
        )
        partial = out_dir / f".{target.name}.{os.getpid()}.part"
        shutil.move(raw, partial)
        os.replace(partial, target)
    return target
