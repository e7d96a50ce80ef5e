"""What a new user gets from "simulate with defaults" in any tool: a robot at rest stays at rest.

The defaults are the smooth rolling model (the paper's constant N*f is not passive at rest: it
would drive a robot at rest backwards); the paper's model stays one parameter away.
"""

from __future__ import annotations

from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from maggibot.core.model import STATE_NAMES
from maggibot.core.params import PAPER, Params
from maggibot.core.variables import BY_NAME, ROLLING_CODES


def test_library_and_variable_table_default_to_the_smooth_model() -> None:
    assert Params().rolling_model == "smooth" and PAPER.rolling_model == "paper"
    assert BY_NAME["rolling_model"].start == ROLLING_CODES["smooth"]
    assert PAPER.replace(rolling_model="smooth") == Params()


@pytest.mark.parametrize("which", ["robot_fmu", "native_fmu"])
def test_robot_fmu_at_rest_with_defaults_stays_at_rest(which: str, request: pytest.FixtureRequest) -> None:
    path: Path = request.getfixturevalue(which)
    md = read_model_description(str(path))
    start = {v.name: v.start for v in md.modelVariables}
    assert start["rolling_model"] == "1"
    stop = float(md.defaultExperiment.stopTime)
    assert stop == pytest.approx(21.471975511965978)
    res = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation")  # every default: torques 0
    assert res["time"][-1] == pytest.approx(stop)
    for name in (*STATE_NAMES, "vA", "beta_dot", "E"):
        assert np.max(np.abs(res[name])) == 0.0, name


@pytest.mark.parametrize("which", ["robot_fmu", "native_fmu"])
def test_the_papers_model_is_one_parameter_away(which: str, request: pytest.FixtureRequest) -> None:
    """...and it is what the README warns about: at rest it rolls backwards (here for 2 s)."""
    path: Path = request.getfixturevalue(which)
    res = fmpy.simulate_fmu(
        str(path), fmi_type="CoSimulation", stop_time=2.0, start_values={"rolling_model": 0}
    )
    assert res["vA"][-1] < -0.1 and res["xA"][-1] < -0.1


@pytest.mark.parametrize("which", ["robot_fmu", "native_fmu", "controller_fmu"])
def test_every_unknown_declares_its_dependencies(which: str, request: pytest.FixtureRequest) -> None:
    """No Unknown without ``dependencies`` (which would mean "depends on everything, inputs too"
    and makes OMSimulator see an algebraic loop between controller and robot)."""
    import xml.etree.ElementTree as ET
    import zipfile

    path: Path = request.getfixturevalue(which)
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    unknowns = list(root.iter("Unknown"))
    assert unknowns and all("dependencies" in u.attrib for u in unknowns)
    if which == "controller_fmu":
        return
    md = read_model_description(str(path))
    out = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    init = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    for s in STATE_NAMES:
        assert not out[s] & {"M1", "M2"} and init[s] == {f"{s}_0"}
    for name in ("alpha1_ddot", "T_P", "lambda1"):
        assert {"M1", "M2"} <= out[name] and {"M1", "M2", "m4", "alpha1_dot_0"} <= init[name]
    assert init["vA"] == {"r", "alpha1_dot_0", "alpha2_dot_0"}
