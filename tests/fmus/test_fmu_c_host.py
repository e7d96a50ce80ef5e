"""MaggiRobot.fmu in a C host without Python: what it needs (the README's claims, checked).

A small FMI 2.0 host (tests/fmus/c_host/fmi2_cs_host.c) is compiled with the FMI headers that
fmpy ships and loads the FMU's binary with dlopen.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from maggibot.core.params import Params
from maggibot.core.variables import BY_NAME
from maggibot.numerics.reference import TorqueTable, simulate

HOST_SRC = Path(__file__).parent / "c_host" / "fmi2_cs_host.c"


def _libpython() -> Path | None:
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    libdir = sysconfig.get_config_var("LIBDIR")
    if not name or not libdir or ".so" not in str(name):
        return None
    path = Path(libdir) / str(name)
    return path if path.is_file() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler on this machine (.ci/run installs gcc)")
    import fmpy

    include = Path(fmpy.__file__).parent / "c-code"
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_cs_host"
    subprocess.run(
        [cc, "-O1", "-Wall", "-Werror", f"-I{include}", "-o", str(exe), str(HOST_SRC), "-ldl"], check=True
    )
    return exe


@pytest.fixture(scope="module")
def unzipped_fmu(robot_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    d = Path(extract(str(robot_fmu), unzipdir=str(tmp_path_factory.mktemp("c_host_fmu"))))
    return d, read_model_description(str(robot_fmu)).guid


def _args(host: Path, d: Path, guid: str, steps: int, h: float, M1: float, M2: float) -> list[str]:
    vrs = [str(BY_NAME[n].vr) for n in ("M1", "M2", "xA", "yA", "beta")]
    binary = d / "binaries" / "linux64" / "MaggiRobot.so"
    return [
        str(host),
        str(binary),
        (d / "resources").as_uri(),
        guid,
        str(steps),
        str(h),
        str(M1),
        str(M2),
        *vrs,
    ]


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the C host uses dlopen and linux64 binaries"
)
def test_binary_needs_libpython_in_the_host(host: Path, unzipped_fmu: tuple[Path, str]) -> None:
    d, guid = unzipped_fmu
    env = {"PATH": "/usr/bin:/bin"}
    run = subprocess.run(_args(host, d, guid, 10, 0.01, 0.5, 0.4), capture_output=True, text=True, env=env)
    assert run.returncode == 4
    assert "undefined symbol: _Py" in run.stderr or "undefined symbol: Py" in run.stderr


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the C host uses dlopen and linux64 binaries"
)
def test_runs_in_a_c_host_with_libpython_and_pythonhome(host: Path, unzipped_fmu: tuple[Path, str]) -> None:
    lib = _libpython()
    if lib is None:
        pytest.skip(f"this Python ({sys.executable}) has no shared libpython to preload")
    d, guid = unzipped_fmu
    env = {"PATH": "/usr/bin:/bin", "LD_PRELOAD": str(lib), "PYTHONHOME": sys.base_prefix}
    steps, h, M1, M2 = 150, 0.01, 0.5, 0.4
    run = subprocess.run(
        _args(host, d, guid, steps, h, M1, M2), capture_output=True, text=True, env=env, timeout=120
    )
    assert run.returncode == 0, run.stderr
    xA, yA, beta = (float(v) for v in run.stdout.split())
    ref = simulate(Params(), TorqueTable((0.0,), (M1,), (M2,)), steps * h, t_eval=[steps * h])
    assert abs(xA - ref["xA"][-1]) < 1e-9 and abs(yA - ref["yA"][-1]) < 1e-9
    assert abs(beta - ref["beta"][-1]) < 1e-9
    assert os.path.isfile(lib)


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the C host uses dlopen and linux64 binaries"
)
def test_the_line_maggibot_build_prints_runs_the_c_host(
    host: Path, unzipped_fmu: tuple[Path, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from maggibot.cli import main
    from maggibot.fmus.bundle import c_host_environment

    line = c_host_environment()
    if line is None:
        pytest.skip(f"this Python ({sys.executable}) has no shared libpython to preload")
    assert main(["build", "--out", str(tmp_path)]) == 0
    assert f"\n  {line}\n" in capsys.readouterr().out
    d, guid = unzipped_fmu
    env = {"PATH": "/usr/bin:/bin", **dict(kv.split("=", 1) for kv in line.split())}
    run = subprocess.run(_args(host, d, guid, 20, 0.01, 0.5, 0.4), capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
