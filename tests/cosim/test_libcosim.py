"""A second co-simulation engine: DNV's libcosim (Open Simulation Platform, PyPI ``libcosimpy``).

Both robot FMUs and the tracking SSP run in it and give fmpy's results; the SSP's parameter
bindings are applied and its step size is read from the package (none passed).  libcosim runs
in a subprocess (``libcosim_runner.py``): its and pythonfmu's exit-time clean-up can abort a
process after the work is done.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest

from maggibot.core.control_law import mismatched
from maggibot.core.params import Params
from maggibot.cosim import ssp

pytest.importorskip("libcosimpy", reason="libcosimpy (pip install '.[test]') is not installed")

RUNNER = Path(__file__).with_name("libcosim_runner.py")


def _libcosim(*args: object) -> dict[str, list[float]]:
    proc = subprocess.run(
        [sys.executable, str(RUNNER), *map(str, args)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)["samples"]  # type: ignore[no-any-return]


@pytest.mark.parametrize("which", ["robot_fmu", "native_fmu"])
def test_robot_fmu_in_libcosim_equals_fmpy(which: str, request: pytest.FixtureRequest) -> None:
    path: Path = request.getfixturevalue(which)
    n, h, M1, M2 = 300, 0.01, 0.4, 0.3
    got = _libcosim("fmu", path, n, h, M1, M2, "xA", "yA", "beta", "alpha1_dot")
    want = fmpy.simulate_fmu(
        str(path), fmi_type="CoSimulation", stop_time=n * h, step_size=h, output_interval=h,
        start_values={"M1": M1, "M2": M2},
    )  # fmt: skip
    assert len(want) == n + 1  # row 0 is t = 0; libcosim reports after each step
    for name in ("xA", "yA"):
        assert np.max(np.abs(np.asarray(got[f"robot.{name}"]) - want[name][1:])) <= 1e-12, name
    assert np.asarray(got["robot.beta"])[-1] > 0.1  # it did turn (more torque on the right)


def test_ssp_from_the_cli_runs_in_libcosim_with_its_bindings_and_step(tmp_path: Path) -> None:
    from maggibot.cli import main

    assert main(["build", "--ssp", "--out", str(tmp_path)]) == 0
    pkg = tmp_path / "tracking.ssp"
    assert ssp.validate(pkg) == []
    stop, step = ssp.default_experiment(pkg)
    n = round(stop / step)
    got = {k: np.asarray(v) for k, v in _libcosim("ssp", pkg, n).items()}
    # the bindings were applied: the 5 cm offset, the robot's and the controller's (20 % off) model
    assert got["robot.yA"][0] == 0.05 and np.all(got["robot.m4"] == Params().m4)
    assert np.all(got["controller.m4"] == mismatched(Params()).m4) and np.all(got["robot.rolling_model"] == 1)
    want = ssp.simulate(pkg)
    # fmpy's SSP master labels each row with the step's start time (row k = after step k + 1)
    # and runs while t < stop, one step more than libcosim's n
    assert len(want) == n + 1
    for name in ("xA", "yA"):
        assert np.max(np.abs(got[f"robot.{name}"] - want[f"robot.{name}"][:n])) <= 1e-12, name
    # in the first step fmpy's controller has not yet received the robot's outputs (e_pos = 0,
    # its inputs' start values), libcosim's has (0.05); the torques agree all the same
    assert np.max(np.abs(got["controller.e_pos"][1:] - want["controller.e_pos"][1:n])) <= 1e-12
    assert np.max(np.abs(got["controller.M1"] - want["controller.M1"][:n])) <= 1e-12
    e_fmpy = ssp.summary(want)
    assert float(got["controller.e_pos"].max()) == pytest.approx(e_fmpy["e_max"], abs=1e-12)
    assert e_fmpy["e_max"] > 0.049 and e_fmpy["e_final"] < 0.002  # the offset, then held
