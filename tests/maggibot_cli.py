"""Running the ``maggibot`` command line in a subprocess, as a user's shell would (shared by tests)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def spawn_simulate(scen: Path, out: Path, fmu: Path, *extra: str, text: bool = False) -> subprocess.Popen:
    """``maggibot simulate SCEN --out OUT --fmu FMU EXTRA...`` started with stdout/stderr piped."""
    cmd = [
        sys.executable,
        "-m",
        "maggibot",
        "simulate",
        str(scen),
        "--out",
        str(out),
        "--fmu",
        str(fmu),
        *extra,
    ]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=text)
